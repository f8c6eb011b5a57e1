"""End-to-end performance of the fast engine (issue 3) and the cost of noise (issue 4).

    python benchmarks/bench_engine.py [--quick] [--fig3d-only]

1. The Fig. 3(d) workload through `run_ensemble` (12,000 thermal trajectories, 80 ms,
   theta = 4 pi/32, signal xi+eta, chi = 1e7 s/m^2, samples every 10 us, energy written to
   netCDF): wall time, peak resident memory, mean final energy.
2. scipy `solve_ivp` DOP853 (rtol 1e-10) on the same vector-form equations, a few trajectories:
   CPU seconds per trajectory-ms, against the engine's trajectory-ms per CPU-second.
3. Cost vs number of trajectories and duration (kernel only, samples every 0.1 ms).
4. Gas (1e-3 Torr) + shot noise on vs off.
Results are printed as markdown tables (copy them into docs/performance.md with the machine).
"""

from __future__ import annotations

import os
import resource
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from scipy.integrate import solve_ivp

from nanorotor.ensemble import initial_states, integrate_states, run_ensemble
from nanorotor.models.vector import make_rhs
from nanorotor.reproduce.common import THETA_ELLIPTICAL, paper_config

QUICK = "--quick" in sys.argv
FIG3D_ONLY = "--fig3d-only" in sys.argv  # sections 1 and 2 only
CORES = len(os.sched_getaffinity(0))


def fig3d(n=12000, duration="80 ms", sample="10 us", **extra):
    return paper_config(
        run={"trajectories": n, "duration": duration, "seed": 1, **extra.pop("run", {})},
        trap={"ellipticity": THETA_ELLIPTICAL},
        feedback={"signal": "xi+eta"},
        output={"sample_interval": sample, "variables": ["energy"]},
        **extra,
    )


def kernel_time(cfg) -> float:
    sy = cfg.system()
    st = initial_states(cfg, sy, np.arange(cfg.run.trajectories))
    times = cfg.sample_times()
    integrate_states(cfg, sy, st.select(slice(0, 2)), times[:3], workers=CORES)  # compile
    t = time.perf_counter()
    integrate_states(cfg, sy, st, times, workers=CORES)
    return time.perf_counter() - t


def main() -> None:
    print(f"machine: {CORES} cores, {os.uname().machine}, python {sys.version.split()[0]}\n")
    # 1. the Fig. 3(d) workload, end to end
    n = 1200 if QUICK else 12000
    cfg = fig3d(n)
    kernel_time(fig3d(4, "0.1 ms"))  # compile outside the timing
    with tempfile.TemporaryDirectory() as d:
        out = Path(d) / "fig3d.nc"
        t = time.perf_counter()
        run_ensemble(cfg, out, workers=CORES)
        wall = time.perf_counter() - t
        size = out.stat().st_size / 1e6
        import xarray as xr

        with xr.open_dataset(out, engine="h5netcdf") as ds:
            e_final = float(ds["energy"].isel(time=-1).mean())
    rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    traj_ms = n * 80
    print("| workload | wall (s) | traj·ms/s | peak RSS (MB) | file (MB) | <eps> final (K) |")
    print("|---|---|---|---|---|---|")
    print(
        f"| Fig. 3(d): {n} x 80 ms, 10 us samples | {wall:.1f} | {traj_ms / wall:,.0f} | "
        f"{rss:.0f} | {size:.0f} | {e_final:.3f} |\n"
    )
    engine_per_cpu_s = traj_ms / (wall * CORES)

    # 2. scipy DOP853 on the same equations
    sy = cfg.system()
    st = initial_states(cfg, sy, np.arange(3))
    n0, L0 = st.to_vector(sy)
    f = make_rhs(sy)
    t = time.process_time()
    dur = 1e-3
    for k in range(3):
        solve_ivp(
            f,
            (0, dur),
            np.concatenate([n0[k], L0[k]]),
            method="DOP853",
            rtol=1e-10,
            atol=1e-13 * np.array([1, 1, 1] + [sy.inertia_perp * sy.omega] * 3),
        )
    cpu = time.process_time() - t
    scipy_per_cpu_s = 3 * dur * 1e3 / cpu
    print("| route | traj·ms per CPU-second |")
    print("|---|---|")
    print(f"| scipy solve_ivp DOP853 rtol 1e-10 (3 traj x 1 ms) | {scipy_per_cpu_s:.3f} |")
    print(f"| nanorotor fast engine (Fig. 3(d) run above) | {engine_per_cpu_s:,.0f} |")
    print(f"| ratio | {engine_per_cpu_s / scipy_per_cpu_s:,.0f}x |\n")
    if FIG3D_ONLY:
        return

    # 3. linearity in N and duration
    print("| N \\ duration | " + " | ".join(f"{d} ms" for d in (1, 10, 80)) + " |")
    print("|---|---|---|---|")
    for N in (100, 1000, 10000):
        row = []
        for d in (1, 10, 80):
            if QUICK and N * d > 80000:
                row.append("–")
                continue
            tk = kernel_time(fig3d(N, f"{d} ms", "0.1 ms"))
            row.append(f"{tk:.2f} s ({N * d / tk:,.0f}/s)")
        print(f"| {N} | " + " | ".join(row) + " |")
    print()

    # 4. noise on vs off
    N = 2000  # best of 3: timings on the shared machine scatter by tens of per cent
    noisy = fig3d(
        N, "10 ms", "0.1 ms", environment={"pressure": "1e-3 Torr"}, noise={"shot_noise": True}
    )
    off = min(kernel_time(fig3d(N, "10 ms", "0.1 ms")) for _ in range(3))
    on = min(kernel_time(noisy) for _ in range(3))
    print("| noise | kernel wall (s), 2000 x 10 ms |")
    print("|---|---|")
    print(f"| off | {off:.2f} |")
    print(f"| gas 1e-3 Torr + shot noise | {on:.2f} ({on / off:.2f}x) |")


if __name__ == "__main__":
    main()
