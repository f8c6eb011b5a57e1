"""One thermal trajectory cooled with linear polarisation and the p_y signal (paper parameters).

Plots the tip trajectory early and late (as Fig. 2) and the energy vs time (as Fig. 3(a)).

    python examples/single_trajectory.py [OUTPUT_DIR]
"""

from __future__ import annotations

import sys
from pathlib import Path

import xarray as xr

from nanorotor.config import parse_config
from nanorotor.ensemble import run_ensemble
from nanorotor.plots import plot_single_trajectory

CONFIG = {
    "trap": {"angular_frequency": 2.19e6, "ellipticity": 0.0},
    "feedback": {"signal": "py", "strength": "1e7 s/m^2"},
    "run": {"trajectories": 1, "duration": "80 ms", "seed": 1},
    "output": {"sample_interval": "0.5 us", "variables": ["tip_y", "tip_z", "energy"]},
}


def main(out_dir: str = "nanorotor-results/examples") -> Path:
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    cfg = parse_config(CONFIG, "(example)")
    path = run_ensemble(cfg, out / "single_trajectory.nc")
    with xr.open_dataset(path, engine="h5netcdf") as ds:
        e = ds["energy"].isel(trajectory=0)
        print(
            f"energy: {float(e[0]):.1f} K at t = 0 -> {float(e[-1]):.1f} K at "
            f"{float(ds.time[-1]) * 1e3:g} ms (plateau: one normal mode remains)"
        )
        fig = plot_single_trajectory(ds, out / "single_trajectory.png")
    print(f"wrote {fig}")
    return fig


if __name__ == "__main__":
    main(*sys.argv[1:2])
