"""Fig. 4: (a) the chi ramp cooling one trajectory far down; (b) <eps> after 80 ms vs theta."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from ..plots import plt
from .common import THETA_ELLIPTICAL, Summary, mean_sem, paper_config, run_to_file

THETAS = [k * math.pi / 32 for k in range(8)]  # 0 .. 7 pi/32


def ramp_schedule(start=1e7, first=3e-3, every=1e-3, factor=10.0, stop=1e12):
    """The schedule of Fig. 4(a) as config entries."""
    out, chi, t = [], start, first
    while chi * factor <= stop * (1 + 1e-9):
        chi *= factor
        out.append({"time": t, "strength": chi})
        t += every
    return out


def run(out: Path, trajectories: int = 1000, seed: int = 1, workers=None, progress=None,
        ramp_duration: str = "80 ms"):
    out.mkdir(parents=True, exist_ok=True)
    ramp = paper_config(run={"trajectories": 1, "seed": seed, "duration": ramp_duration},
                        trap={"ellipticity": THETA_ELLIPTICAL},
                        feedback={"signal": "xi+eta", "schedule": ramp_schedule()},
                        output={"sample_interval": "10 us", "variables": ["energy"]})
    ds_a = run_to_file(ramp, out / "fig4a.nc", workers=workers, progress=progress)
    means, sems = [], []
    for k, th in enumerate(THETAS):
        cfg = paper_config(run={"trajectories": trajectories, "seed": seed},
                           trap={"ellipticity": th}, feedback={"signal": "xi+eta"},
                           output={"sample_interval": "1 ms", "variables": ["energy"]})
        ds = run_to_file(cfg, out / f"fig4b_theta{k}.nc", workers=workers, progress=progress)
        m, se = mean_sem(ds["energy"].isel(time=-1).values)
        means.append(m)
        sems.append(se)
    fig, axes = plt.subplots(1, 2, figsize=(11, 4))
    e = ds_a["energy"].isel(trajectory=0).values
    t_ms = ds_a["time"].values * 1e3
    axes[0].semilogy(t_ms, e)
    axes[0].set_xlabel("time (ms)")
    axes[0].set_ylabel(r"$\varepsilon$ (K)")
    axes[0].set_title(r"(a) $\chi$: $10^7$, $\times10$ every ms from 3 ms to $10^{12}$ s/m$^2$",
                      fontsize=9)
    axes[1].errorbar(np.array(THETAS) * 32 / math.pi, means, yerr=sems, fmt="o-")
    axes[1].set_xlabel(r"$\theta$ ($\pi/32$)")
    axes[1].set_ylabel(r"$\langle\varepsilon\rangle$ after 80 ms (K)")
    axes[1].set_yscale("log")
    axes[1].set_title(f"(b) {trajectories} runs per point", fontsize=9)
    fig.tight_layout()
    fig.savefig(out / "fig4.png", dpi=120)
    plt.close(fig)
    s = Summary("fig4")
    s.add("(a) energy at the end of the ramp run", float(e[-1]), unit="K", paper="~1e-9",
          note=f"after {t_ms[-1]:g} ms")
    s.add("(a) lowest energy reached", float(e.min()), unit="K",
          note="the floor of the numerics is far lower: eps is computed without cancellation")
    for th, m, se in zip(THETAS, means, sems, strict=True):
        paper = "~300" if th == 0 else ("plateau" if th >= THETA_ELLIPTICAL else None)
        s.add(f"(b) <eps> at theta = {th * 32 / math.pi:.0f} pi/32", m, se, unit="K",
              paper=paper)
    return s, ["fig4.png"]
