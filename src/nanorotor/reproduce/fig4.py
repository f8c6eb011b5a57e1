"""Fig. 4: (a) the chi ramp cooling one trajectory far down; (b) <eps> after 80 ms vs theta."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import xarray as xr

from ..plots import plt
from .common import THETA_ELLIPTICAL, Summary, paper_config, run_to_file

THETAS = [k * math.pi / 32 for k in range(8)]  # 0 .. 7 pi/32
EXTENDED_STOP = 1e18  # s/m^2


def _default_spp(config) -> float:
    from ..integrators.fast import default_steps_per_period

    return float(default_steps_per_period(config.system()))


def ramp_schedule(start=1e7, first=3e-3, every=1e-3, factor=10.0, stop=1e12):
    """The schedule of Fig. 4(a) as config entries."""
    out, chi, t = [], start, first
    while chi * factor <= stop * (1 + 1e-9):
        chi *= factor
        out.append({"time": t, "strength": chi})
        t += every
    return out


def run(
    out: Path,
    trajectories: int = 1000,
    seed: int = 1,
    workers=None,
    progress=None,
    ramp_duration: str = "80 ms",
):
    out.mkdir(parents=True, exist_ok=True)
    ramp = paper_config(
        run={"trajectories": 1, "seed": seed, "duration": ramp_duration},
        trap={"ellipticity": THETA_ELLIPTICAL},
        feedback={"signal": "xi+eta", "schedule": ramp_schedule()},
        output={"sample_interval": "10 us", "variables": ["energy"]},
    )
    ds_a = run_to_file(ramp, out / "fig4a.nc", workers=workers, progress=progress)
    # "the same method" continued: x10 every ms up to 1e18 s/m^2, and the same at half the step
    # (the energy error of the splitting scales with eps itself, so this tests the floor)
    longer = dict(signal="xi+eta", schedule=ramp_schedule(stop=EXTENDED_STOP))

    def extended(spp=None):
        return paper_config(
            run={
                "trajectories": 1,
                "seed": seed,
                "duration": ramp_duration,
                **({"steps_per_period": spp} if spp else {}),
            },
            trap={"ellipticity": THETA_ELLIPTICAL},
            feedback=longer,
            output={"sample_interval": "10 us", "variables": ["energy"]},
        )

    base = extended()
    ext = [base, extended(2 * _default_spp(base))]
    ds_x = run_to_file(ext[0], out / "fig4a_extended.nc", workers=workers, progress=progress)
    ds_h = run_to_file(
        ext[1], out / "fig4a_extended_halfstep.nc", workers=workers, progress=progress
    )
    # panel (b): one ensemble per theta, on the sweep machinery (local cores by default)
    from ..sweeps import run_sweep

    base = paper_config(
        run={"trajectories": trajectories, "seed": seed},
        feedback={"signal": "xi+eta"},
        output={"sample_interval": "1 ms", "variables": ["energy"]},
    )
    path = run_sweep(
        base,
        {"trap.ellipticity": THETAS},
        out / "fig4b.nc",
        workers=workers,
        progress=progress,
        resume=True,
    )
    with xr.open_dataset(path, engine="h5netcdf") as ds_b:
        means = [float(v) for v in ds_b["final_energy_mean"].values]
        sems = [float(v) if np.isfinite(v) else 0.0 for v in ds_b["final_energy_sem"].values]
    fig, axes = plt.subplots(1, 2, figsize=(11, 4))
    e = ds_a["energy"].isel(trajectory=0).values
    t_ms = ds_a["time"].values * 1e3
    e_x = ds_x["energy"].isel(trajectory=0).values
    e_h = ds_h["energy"].isel(trajectory=0).values
    axes[0].semilogy(t_ms, e, label=r"ramp to $10^{12}$ s/m$^2$ (paper)")
    axes[0].semilogy(ds_x["time"].values * 1e3, e_x, label=r"continued to $10^{18}$ s/m$^2$")
    axes[0].axhline(16.7e-6, color="k", ls=":", lw=0.8, label=r"$\hbar\omega/k_B$")
    axes[0].legend(fontsize=8)
    axes[0].set_xlabel("time (ms)")
    axes[0].set_ylabel(r"$\varepsilon$ (K)")
    axes[0].set_title(
        r"(a) $\chi$: $10^7$, $\times10$ every ms from 3 ms to $10^{12}$ s/m$^2$", fontsize=9
    )
    axes[1].errorbar(np.array(THETAS) * 32 / math.pi, means, yerr=sems, fmt="o-")
    axes[1].set_xlabel(r"$\theta$ ($\pi/32$)")
    axes[1].set_ylabel(r"$\langle\varepsilon\rangle$ after 80 ms (K)")
    axes[1].set_yscale("log")
    axes[1].set_title(f"(b) {trajectories} runs per point", fontsize=9)
    fig.tight_layout()
    fig.savefig(out / "fig4.png", dpi=120)
    plt.close(fig)
    s = Summary("fig4")
    s.add(
        "(a) energy at the end of the ramp run",
        float(e[-1]),
        unit="K",
        paper="~1e-9",
        note=f"after {t_ms[-1]:g} ms",
    )
    s.add(
        "(a) energy after 80 ms, ramp continued to 1e18 s/m^2",
        float(e_x[-1]),
        unit="K",
        paper="~1e-9 reachable",
        note="x10 every 1 ms from 3 ms, as in Fig. 4(a)",
    )
    rel = abs(e_h[-1] / e_x[-1] - 1)
    s.add(
        "(a) same at half the step: relative change",
        rel,
        note="the integrator's floor: errors scale with eps itself (no cancellation in eps)",
    )
    s.add("(a) clipped samples (m < 0), continued ramp", int(ds_x["clip_count"].sum()))
    for th, m, se in zip(THETAS, means, sems, strict=True):
        paper = "~300" if th == 0 else ("plateau" if th >= THETA_ELLIPTICAL else None)
        s.add(f"(b) <eps> at theta = {th * 32 / math.pi:.0f} pi/32", m, se, unit="K", paper=paper)
    return s, ["fig4.png"]
