"""Fig. 5: PSD of p_y early and late in the cooling, linear and elliptical polarisation."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from scipy.signal import welch

from ..models.small_angle import normal_mode_frequencies
from ..plots import plt
from .common import THETA_ELLIPTICAL, Summary, paper_config, run_to_file

WINDOW = 4e-3  # s of signal for each PSD


def _psd(x, dt):
    f, p = welch(x, fs=1 / dt, nperseg=min(x.size, 4096))
    return 2 * np.pi * f, p


def _peaks(w, p, targets):
    """Height and position of the PSD maximum within 20 % of omega_c of each target."""
    out = []
    for wt, width in targets:
        sel = np.abs(w - wt) < width
        i = np.flatnonzero(sel)[np.argmax(p[sel])]
        out.append((w[i], p[i]))
    return out


def run(out: Path, trajectories: int = 1, seed: int = 1, workers=None, progress=None):
    out.mkdir(parents=True, exist_ok=True)
    s = Summary("fig5")
    fig, axes = plt.subplots(1, 2, figsize=(11, 4))
    cases = (("linear", 0.0, "py"), ("elliptical", THETA_ELLIPTICAL, "xi+eta"))
    for ax, (name, th, sig) in zip(axes, cases, strict=True):
        cfg = paper_config(
            run={"trajectories": 1, "seed": seed},
            trap={"ellipticity": th},
            feedback={"signal": sig},
            output={"sample_interval": "0.5 us", "variables": ["p_y"]},
        )
        ds = run_to_file(cfg, out / f"fig5_{name}.nc", workers=workers, progress=progress)
        d = ds.isel(trajectory=0)
        t, py = d["time"].values, d["p_y"].values
        dt = t[1] - t[0]
        system = cfg.system()
        wc = system.omega_c(float(d["omega3"]))
        wp, wm = normal_mode_frequencies(system.omega_xi, system.omega_eta, wc)
        for label, sel, style in (
            ("before (0-4 ms)", t < WINDOW, "C0"),
            ("after (76-80 ms)", t > t[-1] - WINDOW, "C3"),
        ):
            w, p = _psd(py[sel], dt)
            ax.semilogy(w / 1e6, p, color=style, lw=0.8, label=label)
            width = max(0.4 * abs(wc), 2e4)
            (w1, h1), (w2, h2) = _peaks(w, p, [(wm, width), (wp, width)])
            s.add(
                f"{name}: {label} peak near omega_-",
                w1,
                unit="rad/s",
                note=f"height {h1:.3g} /Hz; analytic omega_- = {wm:.7g}",
            )
            s.add(
                f"{name}: {label} peak near omega_+",
                w2,
                unit="rad/s",
                note=f"height {h2:.3g} /Hz; analytic omega_+ = {wp:.7g}",
            )
        for wv in (wm, wp):
            ax.axvline(wv / 1e6, color="k", ls=":", lw=0.8)
        lo, hi = min(wm, wp) - 3 * abs(wc) - 5e4, max(wm, wp) + 3 * abs(wc) + 5e4
        ax.set_xlim(lo / 1e6, hi / 1e6)
        top = ax.get_ylim()[1]
        ax.set_ylim(top * 1e-12, top)
        ax.set_xlabel(r"$\omega$ ($10^6$ rad/s)")
        ax.set_ylabel(r"PSD of $p_y$ (1/Hz)")
        ax.set_title(
            f"({'a' if th == 0 else 'b'}) {name}, signal {sig}; dotted: "
            r"$\omega_\pm$",
            fontsize=9,
        )
        ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out / "fig5.png", dpi=120)
    plt.close(fig)
    return s, ["fig5.png"]
