"""Issue 15: the cost of the on-the-fly reductions, side by side with the kernel alone.

    python benchmarks/bench_outputs.py [--quick] [--repeat K]

One invocation measures, each in a fresh child process (so that peak memory is its own):

1. ``kernel``: the Fig. 3(d) workload (12,000 thermal trajectories x 80 ms, theta = 4 pi/32,
   signal xi+eta, chi = 1e7 s/m^2, samples every 10 us) through ``integrate_states`` alone,
   chunk by chunk as a run cuts it (``run.chunk_size`` = 256), samples discarded: no
   observables, no files.
2. ``run``: the same workload through ``run_ensemble`` with ``[output] variables = []``,
   ``statistics = ["energy"]``, ``final = ["energy"]``: observables, partials, checkpoints,
   merge, exact quantiles, results file.
3. scipy ``solve_ivp`` DOP853 (rtol 1e-10) on the same vector-form equations
   (``integrators.reference.integrate_reference(form="vector")``), a few trajectories.

Printed: wall and CPU seconds (the process's user + system time, all threads), peak RSS,
the file size, trajectory-ms per CPU-second and the ratios (run / kernel <= 1.1 and run vs
scipy), as a markdown table. ``--quick``: 1,200 trajectories x 8 ms and 1 scipy trajectory.
"""

from __future__ import annotations

import json
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

QUICK = "--quick" in sys.argv
#: kernel/run pairs, alternated (``--repeat K``)
REPEAT = int(sys.argv[sys.argv.index("--repeat") + 1]) if "--repeat" in sys.argv else 1
CORES = len(os.sched_getaffinity(0))
N, DURATION_MS = (1200, 8) if QUICK else (12000, 80)


def fig3d(n: int = N, duration_ms: float = DURATION_MS, **output):
    from nanorotor.reproduce.common import THETA_ELLIPTICAL, paper_config

    return paper_config(
        run={"trajectories": n, "duration": f"{duration_ms} ms", "seed": 1},
        trap={"ellipticity": THETA_ELLIPTICAL},
        feedback={"signal": "xi+eta"},
        output={"sample_interval": "10 us", **output},
    )


REDUCED = {"variables": [], "statistics": ["energy"], "final": ["energy"]}


def _cpu() -> float:
    t = os.times()
    return t.user + t.system


def _warm() -> None:
    """Compile the kernels (numba) outside the timings."""
    from nanorotor.ensemble import chunk_result

    chunk_result(fig3d(4, 0.1, **REDUCED), np.arange(4), workers=CORES)


def child_kernel() -> dict:
    from nanorotor.ensemble import initial_states, integrate_states

    cfg = fig3d(**REDUCED)
    _warm()
    system, times, size = cfg.system(), cfg.sample_times(), cfg.run.chunk_size
    t, c = time.perf_counter(), _cpu()
    for start in range(0, N, size):
        idx = np.arange(start, min(N, start + size))
        states = initial_states(cfg, system, idx)
        n, L = integrate_states(cfg, system, states, times, workers=CORES, indices=idx)
        del n, L
    return {"wall": time.perf_counter() - t, "cpu": _cpu() - c}


def child_run() -> dict:
    import xarray as xr

    from nanorotor import ensemble
    from nanorotor.ensemble import run_ensemble

    cfg = fig3d(**REDUCED)
    _warm()
    inner = [0.0]  # wall time the run spends in the kernel-alone route's two calls

    def timed(f):
        def call(*args, **kwargs):
            t0 = time.perf_counter()
            try:
                return f(*args, **kwargs)
            finally:
                inner[0] += time.perf_counter() - t0

        return call

    ensemble.initial_states = timed(ensemble.initial_states)
    ensemble.integrate_states = timed(ensemble.integrate_states)
    with tempfile.TemporaryDirectory(dir=os.environ.get("BENCH_TMP")) as d:
        out = Path(d) / "fig3d.nc"
        t, c = time.perf_counter(), _cpu()
        run_ensemble(cfg, out, workers=CORES)
        wall, cpu = time.perf_counter() - t, _cpu() - c
        size = out.stat().st_size
        with xr.open_dataset(out, engine="h5netcdf") as ds:
            e_final = float(ds["energy_final"].mean())
            e_mean = float(ds["energy_mean"][-1])
    return {
        "wall": wall,
        "cpu": cpu,
        "inner": inner[0],
        "bytes": size,
        "e_final": e_final,
        "e_mean": e_mean,
    }


def child_scipy() -> dict:
    from nanorotor.ensemble import initial_states
    from nanorotor.integrators.reference import integrate_reference

    k, dur_ms = (1, 0.5) if QUICK else (3, 1.0)
    cfg = fig3d(k, dur_ms, **REDUCED)
    system = cfg.system()
    states = initial_states(cfg, system, np.arange(k))
    c = _cpu()
    integrate_reference(system, states, cfg.sample_times(), form="vector", rtol=1e-10)
    return {"cpu": _cpu() - c, "traj_ms": k * dur_ms}


def _child(name: str) -> dict:
    args = [sys.executable, __file__, "--child", name] + (["--quick"] if QUICK else [])
    res = subprocess.run(args, capture_output=True, text=True, check=False)
    if res.returncode != 0:
        raise SystemExit(f"child {name} failed:\n{res.stderr}")
    return json.loads(res.stdout.strip().splitlines()[-1])


def main() -> None:
    if "--child" in sys.argv:
        name = sys.argv[sys.argv.index("--child") + 1]
        out = {"kernel": child_kernel, "run": child_run, "scipy": child_scipy}[name]()
        out["rss_mb"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
        print(json.dumps(out))
        return
    load0 = os.getloadavg()
    pairs = []
    for _ in range(REPEAT):  # kernel and run alternated: contention hits both alike
        pairs.append((_child("kernel"), _child("run"), os.getloadavg()[0]))
    scipy_ = _child("scipy")
    load1 = os.getloadavg()
    print(
        "| pair | kernel wall / CPU (s) | run wall / CPU (s) | ratio wall / CPU | "
        "run: its kernel-route calls (s) | run wall / those | load |"
    )
    print("|---|---|---|---|---|---|---|")
    for i, (k, r, load) in enumerate(pairs, 1):
        print(
            f"| {i} | {k['wall']:.1f} / {k['cpu']:.1f} | {r['wall']:.1f} / {r['cpu']:.1f} | "
            f"{r['wall'] / k['wall']:.3f} / {r['cpu'] / k['cpu']:.3f} | {r['inner']:.1f} | "
            f"{r['wall'] / r['inner']:.3f} | {load:.2f} |"
        )
    print()
    # the table below: the pair whose wall ratio is the median of the pairs
    kernel, run, _ = sorted(pairs, key=lambda p: p[1]["wall"] / p[0]["wall"])[len(pairs) // 2]
    traj_ms = N * DURATION_MS
    print(
        f"machine: {CORES} cores, {os.uname().machine}, python {sys.version.split()[0]}; "
        f"load average before {load0[0]:.2f}, after {load1[0]:.2f} (1 min)\n"
    )
    print(f"Fig. 3(d) workload: {N} trajectories x {DURATION_MS} ms, samples every 10 us\n")
    print("| route | wall (s) | CPU (s) | traj·ms per CPU-s | peak RSS (MB) | file |")
    print("|---|---|---|---|---|---|")
    print(
        f"| kernel alone (integrate_states, chunks of 256) | {kernel['wall']:.1f} | "
        f"{kernel['cpu']:.1f} | {traj_ms / kernel['cpu']:,.0f} | {kernel['rss_mb']:.0f} | – |"
    )
    print(
        f"| run_ensemble, variables = [], statistics = final = [energy] | {run['wall']:.1f} | "
        f"{run['cpu']:.1f} | {traj_ms / run['cpu']:,.0f} | {run['rss_mb']:.0f} | "
        f"{run['bytes'] / 1e6:.2f} MB |"
    )
    sp = scipy_["traj_ms"] / scipy_["cpu"]
    print(
        f"| scipy DOP853 rtol 1e-10, {scipy_['traj_ms']:g} traj·ms | – | {scipy_['cpu']:.1f} | "
        f"{sp:.3f} | {scipy_['rss_mb']:.0f} | – |\n"
    )
    print(
        f"run / kernel: wall {run['wall'] / kernel['wall']:.3f}x, "
        f"CPU {run['cpu'] / kernel['cpu']:.3f}x (required <= 1.1x); within the run, its wall "
        f"time / the time in the kernel route's calls (initial_states + integrate_states) "
        f"{run['wall'] / run['inner']:.3f}x"
    )
    print(f"run vs scipy, traj·ms per CPU-second: {traj_ms / run['cpu'] / sp:,.0f}x")
    print(
        f"mean final energy {run['e_final']:.4f} K (energy_final), "
        f"energy_mean at the end {run['e_mean']:.4f} K; file {run['bytes']:,} B"
    )


if __name__ == "__main__":
    main()
