"""Fig. 5: PSD of p_y early and late in the cooling, linear and elliptical polarisation."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..models.small_angle import normal_mode_frequencies
from ..plots import plt
from .common import THETA_ELLIPTICAL, Summary, paper_config, run_to_file

WINDOW = 4e-3  # s of signal for each PSD
SAMPLE = 0.5e-6  # s between samples
NPERSEG = 4096  # Welch segment (samples): 2.048 ms
DURATION = 80e-3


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
        # the PSD of p_y over the first and the last 4 ms, computed while the trajectory runs
        # ([output] psd with psd_span): no series is written. The "after" run is one sample
        # longer so that its span is the samples 76 ms < t <= 80 ms of the 80 ms run.
        spans = (
            ("before (0-4 ms)", DURATION, 0.0, "C0"),
            ("after (76-80 ms)", DURATION + SAMPLE, DURATION - WINDOW + SAMPLE, "C3"),
        )
        for label, duration, start, style in spans:
            cfg = paper_config(
                run={"trajectories": 1, "seed": seed, "duration": duration},
                trap={"ellipticity": th},
                feedback={"signal": sig},
                output={
                    "sample_interval": SAMPLE,
                    "variables": [],
                    "psd": ["p_y"],
                    "psd_window": NPERSEG * SAMPLE,
                    "psd_span": [start, start + WINDOW],
                },
            )
            tag = "before" if start == 0 else "after"
            ds = run_to_file(cfg, out / f"fig5_{name}_{tag}.nc", workers=workers, progress=progress)
            system = cfg.system()
            wc = system.omega_c(float(ds["omega3"].isel(trajectory=0)))
            wp, wm = normal_mode_frequencies(system.omega_xi, system.omega_eta, wc)
            w = 2 * np.pi * ds["frequency"].values
            p = ds["p_y_psd"].values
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
