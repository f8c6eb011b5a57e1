"""Fig. 3: energy of one cooled trajectory; initial and final energy distributions."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from scipy import stats

from ..plots import plt
from .common import THETA_ELLIPTICAL, Summary, mean_sem, paper_config, run_to_file


def _hist(ax, e, T, dof, label):
    hi = np.percentile(e, 99.7)
    ax.hist(e, bins=np.linspace(0, hi, 50), density=True, color="0.6", label=label)
    x = np.linspace(0, hi, 300)
    if dof == 4:
        ax.plot(
            x, x * np.exp(-x / T) / T**2, "b-", label=rf"$A\varepsilon e^{{-\varepsilon/{T:g}K}}$"
        )
    elif dof == 2:
        ax.plot(x, np.exp(-x / T) / T, "b-", label=rf"$A e^{{-\varepsilon/{T:g}K}}$")
    ax.set_xlabel(r"$\varepsilon$ (K)")
    ax.set_ylabel(r"$D(\varepsilon)$ (1/K)")
    ax.legend(fontsize=8)


def _add_ks(s: Summary, quantity: str, energies, law) -> None:
    """A row of the Kolmogorov-Smirnov statistic of ``energies`` against the distribution
    ``law`` (the paper compares the histograms by eye), with its p-value."""
    ks = stats.kstest(energies, law.cdf)
    s.add(quantity, ks.statistic, paper="(by eye)", note=f"p = {ks.pvalue:.3g}")


#: the ensembles write their final energies only ([output] final, issue 15): no series
FINAL_ONLY = {"variables": [], "final": ["energy"]}


def run(out: Path, trajectories: int = 12000, seed: int = 1, workers=None, progress=None):
    """The ensembles keep only what the figure shows: final energies (``[output] final``),
    the initial energies (a run of one sample interval: trajectory k starts from the state
    of (seed, k) whatever the duration) and the series of trajectory 0 (a run of that one
    trajectory). The numbers are those of the runs that wrote every series."""
    out.mkdir(parents=True, exist_ok=True)
    T = 300.0
    run_keys = {"trajectories": trajectories, "seed": seed}
    lin = paper_config(run=run_keys, output=FINAL_ONLY)
    ell = paper_config(
        run=run_keys,
        trap={"ellipticity": THETA_ELLIPTICAL},
        feedback={"signal": "xi+eta"},
        output=FINAL_ONLY,
    )
    start = paper_config(run={**run_keys, "duration": "100 us"})
    one = paper_config(run={"trajectories": 1, "seed": seed})
    ds_l = run_to_file(lin, out / "fig3_linear.nc", workers=workers, progress=progress)
    ds_e = run_to_file(ell, out / "fig3_elliptical.nc", workers=workers, progress=progress)
    ds_0 = run_to_file(start, out / "fig3_initial.nc", workers=workers)
    ds_1 = run_to_file(one, out / "fig3_trajectory0.nc", workers=workers)
    e0 = ds_0["energy"].isel(time=0).values
    e_lin = ds_l["energy_final"].values
    e_ell = ds_e["energy_final"].values

    fig, axes = plt.subplots(1, 4, figsize=(17, 3.8))
    t_ms = ds_1["time"].values * 1e3
    axes[0].plot(t_ms, ds_1["energy"].isel(trajectory=0).values)
    axes[0].set_xlabel("time (ms)")
    axes[0].set_ylabel(r"$\varepsilon$ (K)")
    axes[0].set_title("(a) one trajectory, linear, $p_y\\dot p_y$")
    _hist(axes[1], e0, T, 4, f"t = 0, mean {e0.mean():.0f} K")
    axes[1].set_title("(b) initial")
    _hist(axes[2], e_lin, T, 2, f"80 ms, mean {e_lin.mean():.0f} K")
    axes[2].set_title(r"(c) final, linear, $\chi=10^7$ s/m$^2$")
    _hist(axes[3], e_ell, T, 0, f"80 ms, mean {e_ell.mean():.2g} K")
    axes[3].set_title(r"(d) final, $\theta=4\pi/32$, $\xi\dot\xi+\eta\dot\eta$")
    fig.tight_layout()
    fig.savefig(out / "fig3.png", dpi=120)
    plt.close(fig)

    s = Summary("fig3")
    m, se = mean_sem(e0)
    s.add(
        "(b) mean initial energy",
        m,
        se,
        paper=602,
        unit="K",
        note="exact canonical mean at omega=2.19e6 rad/s: 602.5 K (2 k_B T + k_B T^2/2A)",
    )
    _add_ks(s, "(b) KS statistic vs A eps exp(-eps/300K)", e0, stats.gamma(a=2, scale=T))
    m, se = mean_sem(e_lin)
    s.add("(c) mean final energy, linear, py", m, se, paper=312, unit="K")
    _add_ks(s, "(c) KS statistic vs A exp(-eps/300K)", e_lin, stats.expon(scale=T))
    m, se = mean_sem(e_ell)
    s.add("(d) mean final energy, theta=4pi/32, xi+eta", m, se, paper="~5", unit="K")
    s.add("(d) median final energy", float(np.median(e_ell)), unit="K")
    clips = int(ds_l["clip_count"].sum() + ds_e["clip_count"].sum())
    s.add("clipped samples (m < 0)", clips, note="both runs")
    return s, ["fig3.png"]
