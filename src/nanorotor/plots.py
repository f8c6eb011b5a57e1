"""Figures of results files (matplotlib, Agg backend: no display needed).

The figures take an ``xarray.Dataset`` or, cheaper, a results file opened with
:func:`open_results` (numpy arrays read with h5netcdf: ``nanorotor run`` draws its figures
without importing xarray and pandas, which take longer than a figure).
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import TYPE_CHECKING

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

if TYPE_CHECKING:
    import xarray as xr

__all__ = ["plot_run_summary", "plot_single_trajectory", "plot_detector_signals", "open_results"]


class ResultsArrays:
    """The variables of an open results file as numpy arrays (what the figures read): ``name in
    arrays``, ``sizes``, and :meth:`full`, :meth:`row` (one trajectory), :meth:`column` (one
    time) of a variable over (trajectory, time) or over one of them."""

    def __init__(self, f) -> None:
        self._f = f  # an open h5netcdf.File
        self.sizes = {k: int(v.size) for k, v in f.dimensions.items()}

    def __contains__(self, name: str) -> bool:
        return name in self._f.variables

    def _var(self, name: str):
        v = self._f.variables[name]
        if v.dimensions not in (("trajectory", "time"), ("trajectory",), ("time",)):
            raise ValueError(f"{name} has dimensions {v.dimensions}, not (trajectory, time)")
        return v

    def full(self, name: str) -> np.ndarray:
        return np.asarray(self._var(name)[...])

    def row(self, name: str, k: int) -> np.ndarray:
        """Trajectory ``k`` of a variable over (trajectory, time)."""
        return np.asarray(self._var(name)[k, :])

    def column(self, name: str, j: int) -> np.ndarray:
        """Time index ``j`` (negative: from the end) of a variable over (trajectory, time)."""
        v = self._var(name)
        return np.asarray(v[:, j % v.shape[1]])


class _DatasetArrays:
    """The same for an ``xarray.Dataset`` (lazy: a row or a column reads only that)."""

    def __init__(self, ds) -> None:
        self._ds = ds
        self.sizes = dict(ds.sizes)

    def __contains__(self, name: str) -> bool:
        return name in self._ds

    def _var(self, name: str):
        da = self._ds[name]
        return da.transpose("trajectory", "time") if da.ndim == 2 else da

    def full(self, name: str) -> np.ndarray:
        return self._var(name).values

    def row(self, name: str, k: int) -> np.ndarray:
        return self._var(name).isel(trajectory=k).values

    def column(self, name: str, j: int) -> np.ndarray:
        return self._var(name).isel(time=j).values


@contextmanager
def open_results(path: str | Path) -> Iterator[ResultsArrays]:
    """A results file's variables for the figures, read with h5netcdf (no xarray)."""
    import h5netcdf

    with h5netcdf.File(path, "r") as f:
        yield ResultsArrays(f)


def _arrays(ds) -> ResultsArrays | _DatasetArrays:
    return ds if isinstance(ds, ResultsArrays) else _DatasetArrays(ds)


def plot_run_summary(
    ds: xr.Dataset | ResultsArrays, path: str | Path, temperature: float = 300.0
) -> Path:
    """Mean energy vs time and initial/final energy histograms of an ensemble.

    From the ``[output]`` reductions when the file has them (``energy_mean``/``energy_std``,
    ``energy_final``): then no per-trajectory series is read, only a column of it for the
    t = 0 histogram when ``energy`` is also written; else from the ``energy`` series (mean
    and standard deviation over trajectories, NaN skipped as xarray's ``mean``/``std`` do)."""
    path = Path(path)
    ds = _arrays(ds)
    t_ms = ds.full("time") * 1e3
    N = ds.sizes["trajectory"]
    fig, (ax0, ax1) = plt.subplots(1, 2, figsize=(10, 4))
    if "energy_mean" in ds and "energy_std" in ds:
        mean = ds.full("energy_mean")
        sem = ds.full("energy_std") / np.sqrt(N)
    else:
        e = ds.full("energy")
        mean = np.nanmean(e, axis=0)
        sem = np.nanstd(e, axis=0) / np.sqrt(N)
    ax0.plot(t_ms, mean, color="C0")
    ax0.fill_between(t_ms, mean - sem, mean + sem, color="C0", alpha=0.3, lw=0)
    ax0.set_xlabel("time (ms)")
    ax0.set_ylabel(r"$\langle\varepsilon\rangle$ (K)")
    ax0.set_title(f"ensemble mean of {N} trajectories")
    e0 = ds.column("energy", 0) if "energy" in ds else None
    if "energy_final" in ds:
        e1 = ds.full("energy_final")
    elif "energy" in ds:
        e1 = ds.column("energy", -1)
    else:
        e1 = None
    shown = [e for e in (e0, e1) if e is not None]
    hi = np.percentile(np.concatenate(shown), 99.5) if shown else 5 * temperature
    bins = np.linspace(0, hi, 40)
    if e0 is not None:
        ax1.hist(e0, bins=bins, density=True, alpha=0.5, label=f"t = 0 (mean {e0.mean():.0f} K)")
    if e1 is not None:
        ax1.hist(
            e1,
            bins=bins,
            density=True,
            alpha=0.5,
            label=f"t = {t_ms[-1]:g} ms (mean {e1.mean():.3g} K)",
        )
    x = np.linspace(0, hi, 200)
    ax1.plot(
        x,
        x * np.exp(-x / temperature) / temperature**2,
        "k--",
        lw=1,
        label=rf"$\varepsilon e^{{-\varepsilon/{temperature:g}\,K}}$ (4 DOF)",
    )
    ax1.plot(
        x,
        np.exp(-x / temperature) / temperature,
        "k:",
        lw=1,
        label=rf"$e^{{-\varepsilon/{temperature:g}\,K}}$ (2 DOF)",
    )
    ax1.set_xlabel(r"$\varepsilon$ (K)")
    ax1.set_ylabel(r"$D(\varepsilon)$ (1/K)")
    ax1.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def plot_single_trajectory(
    ds: xr.Dataset | ResultsArrays, path: str | Path, trajectory: int = 0, window: float = 0.3e-3
) -> Path:
    """Tip trajectory (Fig. 2 style) over ``window`` s early and late, and energy vs time."""
    path = Path(path)
    ds = _arrays(ds)
    tip_y, tip_z = ds.row("tip_y", trajectory), ds.row("tip_z", trajectory)
    t = ds.full("time")
    n = t.size
    w = max(2, min(n // 2, int(round(window / (t[1] - t[0]))) + 1))
    fig, axes = plt.subplots(1, 3, figsize=(13, 4))
    for ax, sl, label in ((axes[0], slice(0, w), "start"), (axes[1], slice(n - w, n), "end")):
        ax.plot(tip_y[sl], tip_z[sl], lw=0.6)
        ax.set_aspect("equal", adjustable="datalim")
        ax.set_xlabel("Y/2R")
        ax.set_ylabel("Z/2R")
        ax.set_title(f"tip, {label}: {t[sl][0] * 1e3:.2f}-{t[sl][-1] * 1e3:.2f} ms")
    axes[2].plot(t * 1e3, ds.row("energy", trajectory))
    axes[2].set_xlabel("time (ms)")
    axes[2].set_ylabel(r"$\varepsilon$ (K)")
    axes[2].set_title("energy of the four cooled DOF")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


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
