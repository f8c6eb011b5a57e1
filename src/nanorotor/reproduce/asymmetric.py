"""``nanorotor reproduce asymmetric``: a triaxial body in elliptical light (beyond the paper).

The body is a silica-like ellipsoid with semi-axes (150, 90, 60) nm (density 2000 kg/m^3, n =
1.458; exact inertia and depolarisation-factor polarizability, docs/bodies.md) in the paper's
laser (1550 nm, 500 mW, NA 0.45) with ellipticity theta = 0.2 rad. Its three librations, about lab
x, y, z, have small-angle frequencies (0.90, 4.34, 2.85)e6 rad/s (far from the low-order
resonances: (w_x + w_z)/w_y = 0.87, w_z/w_x = 3.2). A collinear dimer of unequal spheres would
not do: it is a symmetric top about its axis, whose lab-x libration is a free spin.

(a) The PSD of the signals xi = n_y, eta = n_z and zeta = m_z (n, m the long and middle axes) of
thermal ensembles at 1 K (small angles) and 300 K, with the three small-angle frequencies marked:
each signal's peak is the libration it measures (xi: about z, eta: about y, zeta: about x). At
300 K the soft lab-x libration is shifted down by its anharmonicity. The figure shows the
ensemble's Welch spectra (segments of FIGURE_SEGMENT, through ``outputs.psd`` as the ``[output]
psd`` reduction computes them): a single trajectory's periodogram is a comb of sharp lines (the
runs are noiseless), at 300 K one comb per trajectory. The reported peaks come from the
full-length periodograms (``signal_psd``: resolution 1/duration = 500 Hz).

(b) Parametric feedback on all three (``xi+eta+zeta``) beside feedback on two (``xi+eta``): the
mean small-angle energy of each mode over time. With ``xi+eta`` the libration about lab x is not
cooled.
"""

from __future__ import annotations

import copy
from pathlib import Path

import numpy as np
import xarray as xr

from ..config import Config, parse_config
from ..outputs.psd import segment_samples
from ..plot import libration_marks, welch_spectrum
from ..plots import plt
from .common import Summary, mean_sem, run_to_file

__all__ = ["BODY", "THETA", "asymmetric_config", "run"]

BODY = {"shape": "ellipsoid", "semi_axes": ["150 nm", "90 nm", "60 nm"]}
THETA = 0.2  #: rad
STRENGTH = "3e9 s/m^2"  #: chi of the cooling runs
COOLING_DURATION = "10 ms"
PSD_DURATION = "2 ms"
PSD_TRAJECTORIES = 16
PSD_TEMPERATURES = (1.0, 300.0)  #: K: small angles, and room temperature (anharmonic shifts)
#: s: the Welch segment of the figure's spectra (the peaks come from the full-length ones)
FIGURE_SEGMENT = 50e-6

_BASE = {
    "particle": BODY,
    "trap": {"wavelength": "1550 nm", "power": "500 mW", "numerical_aperture": 0.45},
    "environment": {"temperature": 300.0},
    "run": {"method": "fast"},
}


def asymmetric_config(**sections) -> Config:
    """The set-up above with section-wise overrides (as ``common.paper_config``)."""
    data = copy.deepcopy(_BASE)
    data["trap"]["ellipticity"] = THETA
    for name, values in sections.items():
        data.setdefault(name, {}).update(values)
    return parse_config(data, "(reproduce asymmetric)")


def _peak(freq: np.ndarray, psd: np.ndarray, near: float) -> float:
    """The PSD's peak frequency (Hz) within 20 % of ``near``, refined by a parabola through the
    log-PSD at the three bins about the maximum."""
    sel = np.flatnonzero((freq > 0.8 * near) & (freq < 1.2 * near))
    k = sel[np.argmax(psd[sel])]
    y0, y1, y2 = np.log(psd[k - 1 : k + 2])
    shift = 0.5 * (y0 - y2) / (y0 - 2 * y1 + y2)
    return float(freq[k] + shift * (freq[1] - freq[0]))


def signal_series(ds: xr.Dataset, config: Config) -> dict[str, np.ndarray]:
    """xi = n_y, eta = n_z, zeta = m_z (trajectory, time) from the quaternion series."""
    from ..models import rigid

    rotor = config.system().rotor
    n, m = rigid.axes(rotor, rigid.rotation_matrix(ds["quaternion"].values))
    return {"xi": n[..., 1], "eta": n[..., 2], "zeta": m[..., 2]}


def signal_psd(series: np.ndarray, interval: float) -> tuple[np.ndarray, np.ndarray]:
    """Ensemble-mean one-sided PSD (1/Hz) of (trajectory, time) series: one Hann segment per
    trajectory (the whole series, mean removed)."""
    from ..outputs.psd import psd_frequencies, welch_rows

    n = series.shape[-1]
    return psd_frequencies(n, interval), welch_rows(series, interval, n).mean(axis=0)


def _expected(config: Config) -> dict[str, float]:
    """The small-angle frequency (rad/s) each signal measures: zeta about lab x, eta about y,
    xi about z."""
    wx, wy, wz = config.system().libration_frequencies
    return {"zeta": wx, "eta": wy, "xi": wz}


def run(out: Path, trajectories: int = 100, seed: int = 1, workers=None, progress=None):
    out.mkdir(parents=True, exist_ok=True)
    s = Summary("asymmetric")
    # (a) spectra of thermal ensembles: cold (small angles) and at room temperature
    spectra, smooth, peaks = {}, {}, {}
    for temp in PSD_TEMPERATURES:
        psd_cfg = asymmetric_config(
            run={
                "trajectories": min(trajectories, PSD_TRAJECTORIES),
                "duration": PSD_DURATION,
                "seed": seed,
            },
            environment={"temperature": temp},
            output={"sample_interval": "0.25 us", "variables": ["quaternion"]},
        )
        ds = run_to_file(
            psd_cfg, out / f"asymmetric_psd_{temp:g}K.nc", workers=workers, progress=progress
        )
        signals = signal_series(ds, psd_cfg)
        interval = psd_cfg.output.sample_interval
        spectra[temp] = {k: signal_psd(v, interval) for k, v in signals.items()}
        nperseg = segment_samples(FIGURE_SEGMENT, interval)
        smooth[temp] = {k: welch_spectrum(v, interval, nperseg) for k, v in signals.items()}
        peaks[temp] = {
            k: 2 * np.pi * _peak(*spectra[temp][k], expect_w / (2 * np.pi))
            for k, expect_w in _expected(psd_cfg).items()
        }
    expect = _expected(psd_cfg)
    librations = psd_cfg.system().libration_frequencies
    # (b) cooling with three and with two signals
    cooling = {}
    for signal in ("xi+eta+zeta", "xi+eta"):
        cfg = asymmetric_config(
            run={"trajectories": trajectories, "duration": COOLING_DURATION, "seed": seed},
            feedback={"signal": signal, "strength": STRENGTH},
            output={"sample_interval": "50 us", "variables": ["energy", "mode_energy"]},
        )
        name = signal.replace("+", "_")
        cooling[signal] = run_to_file(
            cfg, out / f"asymmetric_{name}.nc", workers=workers, progress=progress
        )
    _figure(out / "asymmetric.png", smooth, librations, cooling, trajectories)
    for temp in PSD_TEMPERATURES:
        for k, axis in (("zeta", "x"), ("eta", "y"), ("xi", "z")):
            got = peaks[temp][k]
            s.add(
                f"(a) {temp:g} K: libration about lab {axis}, PSD peak of {k}",
                got,
                unit="rad/s",
                note=f"small-angle frequency {expect[k]:.4g} rad/s; {got / expect[k] - 1:+.2%}",
            )
    for signal, ds in cooling.items():
        me = ds["mode_energy"].values
        for j, axis in enumerate("xyz"):
            m0, e0 = mean_sem(me[:, 0, j])
            m1, e1 = mean_sem(me[:, -1, j])
            s.add(
                f"(b) {signal}: <E_{axis}> after {COOLING_DURATION}",
                m1,
                e1,
                unit="K",
                note=f"from {m0:.4g} ± {e0:.2g} K at t = 0",
            )
    return s, ["asymmetric.png"]


def _figure(path: Path, spectra, librations, cooling, trajectories: int) -> None:
    """(a) the Welch spectra (segments of FIGURE_SEGMENT, mean over the ensemble) of xi, eta,
    zeta with the small-angle frequencies about lab z, y, x marked in the signal's colour."""
    fig, grid = plt.subplots(2, 2, figsize=(12, 8))
    colors = {"xi": "C0", "eta": "C1", "zeta": "C2"}
    for ax, temp in zip(grid[0], PSD_TEMPERATURES, strict=True):
        top = max(float(p.max()) for _, p in spectra[temp].values())
        for k, (f, p) in spectra[temp].items():
            ax.semilogy(f[1:] * 1e-3, p[1:], color=colors[k], lw=0.8, label=k)
        # about lab x, y, z: measured by zeta, eta, xi
        libration_marks(
            ax, librations, unit=1e3, colors=(colors["zeta"], colors["eta"], colors["xi"])
        )
        ax.set_xlim(0, 1.3 * max(librations) / (2 * np.pi) * 1e-3)
        ax.set_ylim(top * 1e-6, top * 3)
        ax.set_xlabel("frequency (kHz)")
        ax.set_ylabel("PSD (1/Hz)")
        ax.set_title(
            f"(a) {temp:g} K thermal: PSD of xi, eta, zeta, mean of "
            f"{min(trajectories, PSD_TRAJECTORIES)} trajectories\n(Welch, "
            f"{FIGURE_SEGMENT * 1e6:g} us segments); dotted: small-angle w_x, w_y, w_z",
            fontsize=9,
        )
        ax.legend(fontsize=8)
    axes = [None, *grid[1]]
    for ax, (signal, ds) in zip(axes[1:], cooling.items(), strict=True):
        t_ms = ds["time"].values * 1e3
        me = ds["mode_energy"].values.mean(axis=0)
        for j, axis in enumerate("xyz"):
            ax.semilogy(t_ms, me[:, j], label=f"about lab {axis}")
        ax.set_xlabel("time (ms)")
        ax.set_ylabel("mean mode energy (K)")
        ax.set_title(f"(b) signal {signal}, {trajectories} trajectories", fontsize=9)
        ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
