"""Fig. 2: the tip trajectory (Y/2R vs Z/2R) before and after linear-polarisation cooling."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..plots import plt
from .common import Summary, paper_config, run_to_file

WINDOW = 0.3e-3  # s shown in each panel


def run(out: Path, trajectories: int = 1, seed: int = 1, workers=None, progress=None):
    out.mkdir(parents=True, exist_ok=True)
    cfg = paper_config(
        run={"trajectories": 1, "seed": seed},
        output={"sample_interval": "0.25 us", "variables": ["tip_y", "tip_z", "energy"]},
    )
    ds = run_to_file(cfg, out / "fig2.nc", workers=workers, progress=progress)
    d = ds.isel(trajectory=0)
    t = d["time"].values
    y, z = d["tip_y"].values, d["tip_z"].values
    first = t <= WINDOW
    last = t >= t[-1] - WINDOW
    fig, axes = plt.subplots(1, 2, figsize=(9, 4.3))
    for ax, sel, title in (
        (axes[0], first, "(a) t = 0-0.3 ms, uncooled"),
        (axes[1], last, "(b) t = 79.7-80 ms, after linear cooling"),
    ):
        ax.plot(y[sel], z[sel], lw=0.5)
        ax.set_aspect("equal", adjustable="datalim")
        ax.set_xlabel("Y/2R")
        ax.set_ylabel("Z/2R")
        ax.set_title(title, fontsize=10)
    fig.tight_layout()
    fig.savefig(out / "fig2.png", dpi=120)
    plt.close(fig)
    r = np.hypot(y, z)
    s = Summary("fig2")
    spread0 = float(r[first].std() / r[first].mean())
    spread1 = float(r[last].std() / r[last].mean())
    s.add(
        "tip distance from the axis, relative spread, first 0.3 ms",
        spread0,
        paper="libration + precession",
        note="std/mean of sqrt(Y^2+Z^2)/2R",
    )
    s.add(
        "tip distance from the axis, relative spread, last 0.3 ms",
        spread1,
        paper="pure precession (a circle)",
        note="0 for a circle",
    )
    s.add(
        "energy at 80 ms",
        float(d["energy"].values[-1]),
        unit="K",
        note=f"from {float(d['energy'].values[0]):.4g} K at t = 0",
    )
    return s, ["fig2.png"]
