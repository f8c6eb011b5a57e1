"""Sec. V: gas collisions and shot noise at 760, 1e-3 and 1e-7 Torr, linear polarisation.

Final energy distributions after 80 ms with signal py and chi = 1e7 s/m^2 at each pressure
(shot noise on), beside the noiseless run with the same initial states; and at 760 Torr the
final mean energy for a range of chi (the paper: "increasing the cooling strength ... heats").
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from scipy import stats

from .. import constants as sc
from ..plots import plt
from .common import Summary, mean_sem, paper_config, run_to_file

PRESSURES = ("760 Torr", "1e-3 Torr", "1e-7 Torr")
CHIS_ATM = (1e7, 1e9, 1e10, 1e11)


def run(out: Path, trajectories: int = 1000, seed: int = 1, workers=None, progress=None):
    out.mkdir(parents=True, exist_ok=True)
    s = Summary("noise")
    T = 300.0
    finals = {}
    base = {"run": {"trajectories": trajectories, "seed": seed}}
    ds0 = run_to_file(
        paper_config(**base), out / "noise_none.nc", workers=workers, progress=progress
    )
    finals["no noise"] = ds0["energy"].isel(time=-1).values
    for k, p in enumerate(PRESSURES):
        cfg = paper_config(**base, environment={"pressure": p}, noise={"shot_noise": True})
        ds = run_to_file(cfg, out / f"noise_p{k}.nc", workers=workers, progress=progress)
        finals[p] = ds["energy"].isel(time=-1).values
    for label, e in finals.items():
        m, se = mean_sem(e)
        paper = {
            "760 Torr": "thermal (no cooling)",
            "1e-3 Torr": "as noiseless",
            "1e-7 Torr": "as noiseless",
            "no noise": 312,
        }[label]
        ks = stats.kstest(
            e, stats.expon(scale=T).cdf if label != "760 Torr" else stats.gamma(a=2, scale=T).cdf
        )
        s.add(
            f"<eps> after 80 ms, {label}",
            m,
            se,
            unit="K",
            paper=paper,
            note=f"KS vs {'4' if label == '760 Torr' else '2'}-DOF Boltzmann at 300 K: "
            f"{ks.statistic:.3f}",
        )
    diff = finals["1e-7 Torr"] - finals["no noise"]
    s.add(
        "1e-7 Torr minus noiseless, mean per trajectory",
        float(diff.mean()),
        float(diff.std(ddof=1) / np.sqrt(diff.size)),
        paper=0.0,
        unit="K",
        note="same initial states; the noise makes each trajectory diffuse "
        f"(spread {diff.std(ddof=1):.3g} K, median {np.median(diff):.3g} K)",
    )
    means, sems = [], []
    for chi in CHIS_ATM:
        cfg = paper_config(
            run={"trajectories": max(1, trajectories // 4), "seed": seed, "duration": "2 ms"},
            environment={"pressure": "760 Torr"},
            noise={"shot_noise": True},
            feedback={"strength": chi},
            output={"sample_interval": "0.1 ms", "variables": ["energy"]},
        )
        ds = run_to_file(
            cfg, out / f"noise_atm_chi{chi:.0e}.nc", workers=workers, progress=progress
        )
        e = ds["energy"].isel(time=slice(10, None)).values
        barrier = cfg.system().depth / sc.k  # above it the particle has left the trap
        escaped = float(np.mean(~(e[:, -1] < barrier)))
        m, se = mean_sem(
            np.where(e < barrier, e, np.nan).ravel()[
                np.isfinite(np.where(e < barrier, e, np.nan).ravel())
            ]
        )
        means.append(m)
        sems.append(se)
        s.add(
            f"760 Torr, chi = {chi:.0e} s/m^2: <eps> over 1-2 ms (trapped)",
            m,
            se,
            unit="K",
            paper="heats with chi" if chi > 1e7 else "thermal",
            note=f"fraction escaped the trap by 2 ms: {escaped:.2f}",
        )
    fig, axes = plt.subplots(1, 2, figsize=(11, 4))
    hi = np.percentile(np.concatenate(list(finals.values())), 99.5)
    bins = np.linspace(0, hi, 50)
    for label, e in finals.items():
        axes[0].hist(
            e, bins=bins, density=True, histtype="step", label=f"{label}: {e.mean():.0f} K"
        )
    x = np.linspace(0, hi, 200)
    axes[0].plot(x, np.exp(-x / T) / T, "k:", label="2 DOF, 300 K")
    axes[0].plot(x, x * np.exp(-x / T) / T**2, "k--", label="4 DOF, 300 K")
    axes[0].set_xlabel(r"$\varepsilon$ after 80 ms (K)")
    axes[0].set_ylabel(r"$D(\varepsilon)$ (1/K)")
    axes[0].set_title(r"linear, $p_y$, $\chi=10^7$ s/m$^2$, gas + shot noise", fontsize=9)
    axes[0].legend(fontsize=7)
    axes[1].errorbar(CHIS_ATM, means, yerr=sems, fmt="o-")
    axes[1].axhline(602.5, color="k", ls=":", label="canonical 602.5 K")
    axes[1].set_xscale("log")
    axes[1].set_xlabel(r"$\chi$ (s/m$^2$)")
    axes[1].set_ylabel(r"$\langle\varepsilon\rangle$ (K)")
    axes[1].set_title("760 Torr", fontsize=9)
    axes[1].legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out / "noise.png", dpi=120)
    plt.close(fig)
    return s, ["noise.png"]
