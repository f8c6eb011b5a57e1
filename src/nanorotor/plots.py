"""Figures of results files, written to disk (the command line's and ``reproduce``'s).

The figures are :class:`matplotlib.figure.Figure` objects made without pyplot (:data:`plt`):
no display is needed and no backend is selected, so importing this module in a notebook
leaves its inline backend alone. The drawing of each panel is in :mod:`nanorotor.plot`.
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from matplotlib.figure import Figure

from . import plot

if TYPE_CHECKING:  # pragma: no cover
    import xarray as xr
    from matplotlib.axes import Axes

__all__ = [
    "plt",
    "open_results",
    "plot_run_summary",
    "plot_single_trajectory",
    "plot_detector_signals",
]


class _FileVariable:
    """One variable of an open results file as the figures read it (``dims``, ``attrs``,
    ``values``, ``isel``), read by h5netcdf only where it is indexed."""

    def __init__(self, name: str, var, sel: dict[str, int]) -> None:
        self.name, self._var, self._sel = name, var, sel
        self.dims = tuple(d for d in var.dimensions if d not in sel)
        self.attrs = dict(var.attrs)

    def isel(self, **sel: int) -> _FileVariable:
        return _FileVariable(self.name, self._var, {**self._sel, **sel})

    @property
    def values(self) -> np.ndarray:
        n = dict(zip(self._var.dimensions, self._var.shape, strict=True))
        index = tuple(
            self._sel[d] % n[d] if d in self._sel else slice(None) for d in self._var.dimensions
        )
        return np.asarray(self._var[index])


class _FileDataset:
    """An open results file with the part of ``xarray.Dataset``'s interface that the figures
    use (``attrs``, ``sizes``, ``in``, ``[name]``, ``isel``): ``nanorotor run`` draws its
    figures without importing xarray and pandas (0.4 s, longer than a figure)."""

    def __init__(self, f, sel: dict[str, int] | None = None) -> None:
        self._f, self._sel = f, dict(sel or {})
        self.attrs = dict(f.attrs)
        self.sizes = {k: int(v.size) for k, v in f.dimensions.items() if k not in self._sel}

    def __contains__(self, name: str) -> bool:
        return name in self._f.variables

    def __getitem__(self, name: str) -> _FileVariable:
        var = self._f.variables[name]
        return _FileVariable(name, var, {d: i for d, i in self._sel.items() if d in var.dimensions})

    def isel(self, **sel: int) -> _FileDataset:
        return _FileDataset(self._f, {**self._sel, **sel})


@contextmanager
def open_results(path: str | Path) -> Iterator[_FileDataset]:
    """A results file opened for the figures with h5netcdf (a figure reads only what it draws;
    every figure function takes this or an ``xarray.Dataset``)."""
    import h5netcdf

    with h5netcdf.File(path, "r") as f:
        yield _FileDataset(f)


class _FileFigures:
    """pyplot's ``subplots`` and ``close`` for figures that are only saved to files: a
    :class:`~matplotlib.figure.Figure` outside pyplot (saved through the Agg canvas), so no
    backend is switched or needed."""

    @staticmethod
    def subplots(
        nrows: int = 1, ncols: int = 1, *, figsize=None, constrained_layout=None, **kwargs: Any
    ):
        fig = Figure(figsize=figsize, layout="constrained" if constrained_layout else None)
        return fig, fig.subplots(nrows, ncols, **kwargs)

    @staticmethod
    def close(fig: Figure) -> None:
        fig.clear()


#: the file figures' factory, used as ``plt.subplots(...)`` / ``plt.close(fig)``
plt = _FileFigures()

#: PNG options of the run's figures: zlib level 1, not matplotlib's 6: faster to encode, and
#: the two figures' files stay within 15 % of their size (docs/performance.md, Start-up)
_FAST_PNG = {"compress_level": 1}
#: the energy labels of the run's figures in plain text: mathtext (``$\varepsilon$``) builds
#: its parser on first use, about as long as drawing a figure
_EPS, _MEAN_EPS, _DENSITY = "ε (K)", "⟨ε⟩ (K)", "D(ε) (1/K)"


def _title(ax: Axes, text: str) -> None:
    """An Axes title at its default place (6 pt above the axes); placed explicitly, it is not
    placed at each draw by measuring the tick labels of the Axes."""
    ax.set_title(text, y=1.0)


def _save(fig: Figure, path: Path, margins: dict[str, float]) -> Path:
    """Save ``fig`` at 120 dpi with fixed ``margins`` (figure fractions, as for
    :meth:`~matplotlib.figure.Figure.subplots_adjust`), not ``tight_layout``, which measures
    every text artist once more; the margins fit the run's figures' labels. The figure is not
    cleared after (``fig.clear()`` rebuilds each Axes' ticks): it is freed with its last
    reference."""
    fig.subplots_adjust(**margins)
    fig.savefig(path, dpi=120, pil_kwargs=_FAST_PNG)
    return path


def plot_run_summary(ds: xr.Dataset, path: str | Path, temperature: float = 300.0) -> Path:
    """Mean energy vs time and initial/final energy histograms of an ensemble.

    From the ``[output]`` reductions when the file has them (``energy_mean``/``energy_std``,
    ``energy_final``): then no per-trajectory series is read, only a column of it for the
    t = 0 histogram when ``energy`` is also written; else from the ``energy`` series."""
    path = Path(path)
    N = ds.sizes["trajectory"]
    fig, (ax0, ax1) = plt.subplots(1, 2, figsize=(10, 4))
    plot.energy(ds, ax0, band="sem")
    ax0.set_ylabel(_MEAN_EPS)
    _title(ax0, f"ensemble mean of {N} trajectories")
    samples = []
    if "energy" in ds:
        e0 = ds["energy"].isel(time=0).values
        samples.append((e0, f"t = 0 (mean {e0.mean():.0f} K)"))
    if "energy_final" in ds or "energy" in ds:
        e1, t1 = plot.sample_values(ds, "energy", -1)
        samples.append((e1, f"t = {t1 * 1e3:g} ms (mean {e1.mean():.3g} K)"))
    plot.draw_histograms(ax1, samples, temperature, (4, 2))
    ax1.set_xlabel(_EPS)
    ax1.set_ylabel(_DENSITY)
    return _save(fig, path, dict(left=0.07, right=0.985, bottom=0.12, top=0.92, wspace=0.22))


def plot_single_trajectory(
    ds: xr.Dataset, path: str | Path, trajectory: int = 0, window: float = 0.3e-3
) -> Path:
    """Tip trajectory (Fig. 2 style) over ``window`` s early and late, and energy vs time."""
    path = Path(path)
    d = ds.isel(trajectory=trajectory)
    t = d["time"].values
    n = t.size
    w = max(2, min(n // 2, int(round(window / (t[1] - t[0]))) + 1))
    fig, axes = plt.subplots(1, 3, figsize=(13, 4))
    for ax, sl, label in ((axes[0], slice(0, w), "start"), (axes[1], slice(n - w, n), "end")):
        ax.plot(d["tip_y"].values[sl], d["tip_z"].values[sl], lw=0.6)
        ax.set_aspect("equal", adjustable="datalim")
        ax.locator_params(nbins=5)  # the tick labels of a wide data range do not overlap
        ax.set_xlabel("Y/2R")
        ax.set_ylabel("Z/2R")
        _title(ax, f"tip, {label}: {t[sl][0] * 1e3:.2f}-{t[sl][-1] * 1e3:.2f} ms")
    axes[2].plot(t * 1e3, d["energy"].values)
    axes[2].set_xlabel("time (ms)")
    axes[2].set_ylabel(_EPS)
    _title(axes[2], "energy of the four cooled DOF")
    return _save(fig, path, dict(left=0.06, right=0.99, bottom=0.12, top=0.92, wspace=0.3))


def plot_detector_signals(particle, trap, path: str | Path, n: int = 361) -> Path:
    """P45 (45-degree PBS) and Px (split detector) against orientation, next to p_y and p_z.

    Left: alpha swept at beta = pi/2; right: beta swept at alpha = 0. The particle sits at the
    radiation-pressure offset z_d (Appendix B); p_y, p_z are drawn times the small-angle
    calibration slope, so the curves coincide where the detection is linear.
    """
    import math

    from .detection import (
        axial_offset_force_balance,
        detector_signals,
        rayleigh_range,
        signal_calibration,
    )
    from .state import axis_from_angles, dipole_components

    path = Path(path)
    zd = axial_offset_force_balance(particle, trap)
    cal = signal_calibration(particle=particle, trap=trap, offset=zd)
    angle = np.linspace(-math.pi, math.pi, n)
    half = np.full(n, math.pi / 2)
    s_a = detector_signals(angle, half, particle=particle, trap=trap, offset=zd)
    py, _ = dipole_components(axis_from_angles(angle, half))
    s_b = detector_signals(np.zeros(n), half - angle, particle=particle, trap=trap, offset=zd)
    _, pz = dipole_components(axis_from_angles(np.zeros(n), half - angle))
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.2), constrained_layout=True)
    for ax, sig, key, q, slope, xlabel, title in (
        (
            axes[0],
            s_a,
            "p45",
            py,
            cal["p45_per_py"],
            r"$\alpha$ (rad), $\beta=\pi/2$",
            r"45$^\circ$ PBS vs $p_y = n_x n_y$",
        ),
        (
            axes[1],
            s_b,
            "px",
            pz,
            cal["px_per_pz"],
            r"$\eta = \pi/2 - \beta$ (rad), $\alpha=0$",
            r"split detection vs $p_z = n_x n_z$",
        ),
    ):
        name = "P_{45}" if key == "p45" else "P_x"
        ax.plot(angle, sig[key] * 1e6, label=f"${name}$ total")
        ax.plot(angle, sig[f"{key}_homodyne"] * 1e6, ":", label="homodyne part")
        ax.plot(
            angle, slope * q * 1e6, "--", label="slope x " + ("$p_y$" if key == "p45" else "$p_z$")
        )
        ax.set_xlabel(xlabel)
        ax.set_ylabel(f"${name}$ ($\\mu$W)")
        ax.set_title(title)
        ax.legend(fontsize=8)
    fig.suptitle(
        f"{type(particle).__name__}, {trap.wavelength * 1e9:.0f} nm, {trap.power:g} W, "
        f"NA {trap.numerical_aperture:g}, $z_d/z_R$ = {zd / rayleigh_range(trap):.3f}",
        fontsize=10,
    )
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path
