"""Plot helpers for results Datasets: ``nanorotor.plot`` (for notebooks and scripts).

Each helper takes the ``xarray.Dataset`` of a results file (``xarray.open_dataset(path)`` of
what ``nanorotor run`` or ``nanorotor sweep`` wrote), draws on ``ax`` (a new pyplot figure when
``ax`` is None) and returns the Axes::

    import xarray as xr
    from nanorotor import plot

    ds = xr.open_dataset("results.nc")
    plot.energy(ds, band="quantile", log=True)
    plot.spectrum(ds, "p_y")           # PSD with the small-angle libration frequencies
    plot.histogram(ds, time=[0, -1])   # energy histograms beside the Boltzmann law
    plot.sweep_map(sweep_ds, "final_energy_mean")

Importing this module does not touch matplotlib's backend (a notebook's inline backend stays):
pyplot is imported only when a helper has to make a figure itself. Units: time in ms on the
axes, frequencies in Hz, energies in K (the dataset's own units otherwise). A variable a helper
needs and the dataset lacks raises :class:`ValueError` naming it and what the dataset has.

The package's file figures (:mod:`nanorotor.plots`, ``reproduce``) draw through the same
functions, so each formula (ensemble band, Welch spectrum, Boltzmann law) has one place.
"""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:  # pragma: no cover
    import xarray as xr
    from matplotlib.axes import Axes

    from .config import Config

__all__ = [
    "BANDS",
    "boltzmann_density",
    "dataset_config",
    "draw_histograms",
    "energy",
    "energy_dof",
    "ensemble_band",
    "histogram",
    "libration_frequencies",
    "libration_marks",
    "sample_values",
    "spectrum",
    "sweep_map",
    "welch_spectrum",
]

#: band choices of :func:`energy`: standard error of the mean, standard deviation (ddof = 1),
#: the 5-95 % quantiles, or no band
BANDS = ("sem", "std", "quantile", None)
#: the lab axes of the libration frequencies
_AXES = ("x", "y", "z")


# --- dataset access ---------------------------------------------------------------------------


def _have(ds: xr.Dataset) -> str:
    names = sorted(str(v) for v in ds.data_vars)
    return ", ".join(names) if names else "no data variables"


def _missing(ds: xr.Dataset, what: str, wanted: Sequence[str]) -> ValueError:
    names = " or ".join(repr(w) for w in wanted)
    return ValueError(f"{what} needs {names}; the dataset has {_have(ds)}")


def _new_axes(ax: Axes | None) -> Axes:
    if ax is not None:
        return ax
    import matplotlib.pyplot as plt  # only here: importing the module leaves pyplot alone

    _, ax = plt.subplots()
    return ax


def _only_dims(da: xr.DataArray, dims: tuple[str, ...], what: str) -> None:
    """Refuse a variable with other dimensions than ``dims`` (e.g. a sweep's leading ones)."""
    extra = [d for d in da.dims if d not in dims]
    if extra or set(dims) - set(da.dims):
        raise ValueError(
            f"{what}: {da.name!r} has dims {tuple(da.dims)}, expected {dims}"
            + (
                f"; select one point first, e.g. ds.isel({{{extra[0]!r}: 0}})"
                if extra and extra[0] not in ("mode", "component")
                else ""
            )
        )


def dataset_config(ds: xr.Dataset) -> Config:
    """The run's resolved :class:`~nanorotor.config.Config`, from the ``config`` attribute that
    every results file carries (a sweep file: its base config)."""
    from .config import parse_config

    if "config" not in ds.attrs:
        raise ValueError(
            "the dataset has no 'config' attribute (not a nanorotor results file); "
            f"its attributes: {', '.join(sorted(ds.attrs)) or 'none'}"
        )
    return parse_config(json.loads(ds.attrs["config"]), "(results file attribute 'config')")


def libration_frequencies(ds: xr.Dataset) -> tuple[float, float, float]:
    """The small-angle libration frequencies (omega_x, omega_y, omega_z) (rad/s) about lab x, y,
    z of the run's system (``System.libration_frequencies`` or
    ``RigidSystem.libration_frequencies``; 0 for a free axis)."""
    w = dataset_config(ds).system().libration_frequencies
    return (float(w[0]), float(w[1]), float(w[2]))


def energy_dof(ds: xr.Dataset) -> int:
    """Quadratic degrees of freedom of the run's energy in the small-angle limit: two per
    libration (kinetic and potential), i.e. 4 for a symmetric top, 6 for a triaxial body."""
    return 2 * sum(1 for w in libration_frequencies(ds) if w > 0)


def _temperature(ds: xr.Dataset, temperature: float | None) -> float:
    if temperature is not None:
        return float(temperature)
    return float(dataset_config(ds).environment.temperature)


# --- ensemble mean and band -------------------------------------------------------------------


def ensemble_band(
    ds: xr.Dataset, variable: str = "energy", band: str | None = "sem"
) -> tuple[np.ndarray, np.ndarray, np.ndarray | None, np.ndarray | None]:
    """(time (s), mean, lower, upper) of ``variable`` over the trajectories, per sample.

    From the run's reductions when the file has them (``<var>_mean``, ``<var>_std``,
    ``<var>_quantile``), else from the per-trajectory series ``<var>`` (trajectory, time) with
    the same definitions (std ddof = 1, ``numpy.quantile`` at 5 % and 95 %). ``band``: "sem"
    (mean ± std/sqrt(N)), "std" (mean ± std), "quantile" (5 % to 95 %) or None (lower = upper =
    None)."""
    from .outputs.statistics import QUANTILES

    if band not in BANDS:
        raise ValueError(f"band must be one of {BANDS}, got {band!r}")
    mean_name, std_name, q_name = (f"{variable}_{k}" for k in ("mean", "std", "quantile"))
    series = ds[variable] if variable in ds else None
    if series is not None:
        _only_dims(series, ("trajectory", "time"), "energy")
    if mean_name in ds:
        _only_dims(ds[mean_name], ("time",), "energy")
        mean = ds[mean_name].values
    elif series is not None:
        mean = series.values.mean(axis=0)
    else:
        raise _missing(ds, f"the ensemble mean of {variable!r}", [mean_name, variable])
    t = ds["time"].values
    if band is None:
        return t, mean, None, None
    if band == "quantile":
        lo_q, hi_q = QUANTILES[0], QUANTILES[-1]
        if q_name in ds:
            q = ds[q_name]
            return t, mean, q.sel(quantile=lo_q).values, q.sel(quantile=hi_q).values
        if series is None:
            raise _missing(ds, f"the quantile band of {variable!r}", [q_name, variable])
        lo, hi = np.quantile(series.values, [lo_q, hi_q], axis=0)
        return t, mean, lo, hi
    if std_name in ds:
        std = ds[std_name].values
    elif series is not None:
        std = series.values.std(axis=0, ddof=1)
    else:
        raise _missing(ds, f"the {band} band of {variable!r}", [std_name, variable])
    if band == "sem":
        if "trajectory" not in ds.sizes:
            raise ValueError(
                f"the sem band of {variable!r} needs the number of trajectories: the dataset "
                f"has no 'trajectory' dimension (dims {dict(ds.sizes)})"
            )
        std = std / math.sqrt(ds.sizes["trajectory"])
    return t, mean, mean - std, mean + std


def _label(ds: xr.Dataset, variable: str, mean: bool = False) -> str:
    if variable == "energy":
        return r"$\langle\varepsilon\rangle$ (K)" if mean else r"$\varepsilon$ (K)"
    units = ds[variable].attrs.get("units") if variable in ds else None
    if units is None and f"{variable}_mean" in ds:
        units = ds[f"{variable}_mean"].attrs.get("units")
    name = f"<{variable}>" if mean else variable
    return f"{name} ({units})" if units else name


def energy(
    ds: xr.Dataset,
    ax: Axes | None = None,
    variable: str = "energy",
    band: str | None = "sem",
    log: bool = False,
    color: str = "C0",
    label: str | None = None,
) -> Axes:
    """The ensemble mean of ``variable`` (default the energy, K) against time (ms) with its band
    (:func:`ensemble_band`: "sem", "std", "quantile" 5-95 %, or None), on a log y axis if
    ``log``. The mean is the Axes' first line; the band a ``fill_between`` under it."""
    ax = _new_axes(ax)
    t, mean, lo, hi = ensemble_band(ds, variable, band)
    t_ms = t * 1e3
    ax.plot(t_ms, mean, color=color, label=label)
    if lo is not None and hi is not None:
        ax.fill_between(t_ms, lo, hi, color=color, alpha=0.3, lw=0)
    if log:
        ax.set_yscale("log")
    ax.set_xlabel("time (ms)")
    ax.set_ylabel(_label(ds, variable, mean=True))
    return ax


# --- spectra ----------------------------------------------------------------------------------


def welch_spectrum(
    series: np.ndarray, sample_interval: float, nperseg: int
) -> tuple[np.ndarray, np.ndarray]:
    """(frequency (Hz), PSD ((units)^2/Hz)) of (trajectory, time) series: each trajectory's
    Welch PSD as the ``[output] psd`` reduction computes it (``outputs.psd.welch_rows``: Hann,
    ``nperseg`` samples, half overlap, constant detrend), mean over the trajectories."""
    from .outputs.psd import psd_frequencies, welch_rows

    rows = np.atleast_2d(np.asarray(series, dtype=np.float64))
    return psd_frequencies(nperseg, sample_interval), welch_rows(
        rows, sample_interval, nperseg
    ).mean(axis=0)


def _series_psd(
    ds: xr.Dataset, variable: str, segment: float | None
) -> tuple[np.ndarray, np.ndarray]:
    from .outputs.psd import segment_samples

    x = ds[variable]
    _only_dims(x, ("trajectory", "time"), "spectrum")
    t = ds["time"].values
    if t.size < 2:
        raise ValueError(f"spectrum: {variable!r} has {t.size} sample; a PSD needs two or more")
    dt = float(t[1] - t[0])
    if segment is None:
        window = None
        if "config" in ds.attrs:
            window = dataset_config(ds).output.psd_window
        nperseg = segment_samples(window, dt) if window is not None else max(2, t.size // 8)
    else:
        nperseg = segment_samples(segment, dt)
    return welch_spectrum(x.values, dt, nperseg)


def libration_marks(
    ax: Axes,
    frequencies: Sequence[float],
    unit: float = 1.0,
    colors: Sequence[str] | None = None,
) -> None:
    """Dotted vertical lines at omega_k / (2 pi unit) for the libration frequencies (omega_x,
    omega_y, omega_z) (rad/s) about lab x, y, z (a free axis, 0, is left out); ``unit`` the
    axis' frequency unit in Hz (1e3: kHz). Each line's gid is ``libration_<axis>``."""
    for j, (axis, w) in enumerate(zip(_AXES, frequencies, strict=True)):
        if w > 0:
            f = w / (2 * math.pi)
            ax.axvline(
                f / unit,
                color="k" if colors is None else colors[j],
                ls=":",
                lw=1,
                label=rf"$\omega_{axis}/2\pi$ = {f * 1e-3:.4g} kHz",
                gid=f"libration_{axis}",
            )


def spectrum(
    ds: xr.Dataset,
    variable: str = "p_y",
    ax: Axes | None = None,
    theory: bool = True,
    segment: float | None = None,
    color: str = "C0",
) -> Axes:
    """The ensemble-mean one-sided PSD of ``variable`` on log axes (frequency in Hz).

    From the ``<var>_psd`` reduction when the file has it, else from the per-trajectory series
    by :func:`welch_spectrum` (the reduction's own Welch) with segments of ``segment`` s
    (default: the run's ``[output] psd_window``, else an eighth of the series). With ``theory``,
    dotted vertical lines at the small-angle libration frequencies omega_k / 2 pi of the run's
    config (:func:`libration_frequencies`; free axes left out), labelled with their lab axis."""
    ax = _new_axes(ax)
    name = f"{variable}_psd"
    if name in ds:
        psd = ds[name]
        _only_dims(psd, ("frequency",), "spectrum")
        f, p = ds["frequency"].values, psd.values
        units = psd.attrs.get("units", "")
    elif variable in ds:
        f, p = _series_psd(ds, variable, segment)
        from .outputs.results import psd_units

        units = psd_units(ds[variable].attrs.get("units", "1"))
    else:
        raise _missing(ds, f"the spectrum of {variable!r}", [name, variable])
    keep = f > 0  # the zero frequency has no place on a log axis
    ax.loglog(f[keep], p[keep], color=color, lw=0.8, label=variable)
    if theory:
        libration_marks(ax, libration_frequencies(ds))
    ax.set_xlabel("frequency (Hz)")
    ax.set_ylabel(f"PSD of {variable} ({units})" if units else f"PSD of {variable}")
    return ax


# --- histograms and the Boltzmann law ---------------------------------------------------------


def boltzmann_density(eps: np.ndarray, temperature: float, dof: int) -> np.ndarray:
    """Thermal density D(eps) (1/K) of an energy eps (K) that is a sum of ``dof`` quadratic
    terms at ``temperature`` (K): eps^(dof/2 - 1) exp(-eps/T) / (Gamma(dof/2) T^(dof/2)), i.e.
    exp(-eps/T)/T for 2 and eps exp(-eps/T)/T^2 for 4 (the symmetric top's four cooled DOF)."""
    if dof < 1 or not temperature > 0:
        raise ValueError(f"need dof >= 1 and temperature > 0 K, got {dof}, {temperature}")
    k = 0.5 * dof
    x = np.asarray(eps, dtype=np.float64) / temperature
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        d = np.exp((k - 1.0) * np.log(x) - x - math.lgamma(k)) / temperature
    at_zero = 1.0 / temperature if k == 1.0 else (0.0 if k > 1.0 else np.inf)
    return np.where(x > 0, d, np.where(x == 0, at_zero, 0.0))


def sample_values(ds: xr.Dataset, variable: str, time: int) -> tuple[np.ndarray, float]:
    """Per-trajectory values of ``variable`` at sample index ``time`` and that time (s): for
    the last sample from ``<var>_final`` when the file has it (the float64 values, also under
    ``precision = "float32"``), else from the series ``<var>`` (trajectory, time)."""
    t = ds["time"].values
    i = int(time)
    if not -t.size <= i < t.size:
        raise ValueError(f"histogram: time index {time} outside the {t.size} samples")
    i %= t.size
    final = f"{variable}_final"
    if i == t.size - 1 and final in ds:
        _only_dims(ds[final], ("trajectory",), "histogram")
        return ds[final].values, float(t[i])
    if variable in ds:
        x = ds[variable]
        _only_dims(x, ("trajectory", "time"), "histogram")
        return x.isel(time=i).values, float(t[i])
    wanted = [variable] if i != t.size - 1 else [variable, final]
    raise _missing(ds, f"the histogram of {variable!r} at sample {time}", wanted)


def draw_histograms(
    ax: Axes,
    samples: Sequence[tuple[np.ndarray, str]],
    temperature: float,
    dofs: Sequence[int],
    bins: int = 40,
) -> None:
    """Density histograms (1/K) of energies (K) on common bins from 0 to the 99.5th
    percentile, beside :func:`boltzmann_density` at ``temperature`` for each of ``dofs``
    (dashed, dotted, ...). Non-finite values (escaped trajectories) are left out, as are those
    beyond the last bin (``density``: normalised over the values in the bins)."""
    shown = [np.asarray(v, dtype=np.float64) for v, _ in samples]
    shown = [v[np.isfinite(v)] for v in shown]
    every = np.concatenate(shown) if shown else np.empty(0)
    hi = np.percentile(every, 99.5) if every.size else 5 * temperature
    if not hi > 0:
        hi = 5 * temperature
    edges = np.linspace(0, hi, bins)
    for values, label in zip(shown, (lab for _, lab in samples), strict=True):
        ax.hist(values, bins=edges, density=True, alpha=0.5, label=label)
    x = np.linspace(0, hi, 200)
    for dof, ls in zip(dofs, ("--", ":", "-.", "-"), strict=False):
        ax.plot(
            x,
            boltzmann_density(x, temperature, dof),
            color="k",
            ls=ls,
            lw=1,
            label=f"Boltzmann, {temperature:g} K, {dof} DOF",
            gid=f"boltzmann_{dof}",
        )
    ax.set_xlabel(r"$\varepsilon$ (K)")
    ax.set_ylabel(r"$D(\varepsilon)$ (1/K)")
    ax.legend(fontsize=8)


def histogram(
    ds: xr.Dataset,
    time: int | Sequence[int] = -1,
    ax: Axes | None = None,
    variable: str = "energy",
    temperature: float | None = None,
    dof: int | Sequence[int] | None = None,
    bins: int = 40,
) -> Axes:
    """Histogram(s) (density, 1/K) of ``variable`` (K) over the trajectories at sample index
    ``time`` (or each of several; -1: the last, also from ``<var>_final``), beside the
    Boltzmann law (:func:`boltzmann_density`) of ``temperature`` (default: the run's
    ``environment.temperature``, K) with ``dof`` quadratic degrees of freedom (default
    :func:`energy_dof`, the small-angle count of the run's body; several: one curve each)."""
    ax = _new_axes(ax)
    times = [time] if isinstance(time, int | np.integer) else list(time)
    if not times:
        raise ValueError("histogram: no time index given")
    samples = []
    for i in times:
        values, t = sample_values(ds, variable, i)
        samples.append((values, f"t = {t * 1e3:g} ms (mean {values.mean():.3g} K)"))
    if dof is None:
        dofs = [energy_dof(ds)]
    else:
        dofs = [dof] if isinstance(dof, int | np.integer) else list(dof)
    draw_histograms(ax, samples, _temperature(ds, temperature), dofs, bins)
    return ax


# --- sweeps -----------------------------------------------------------------------------------


def _sweep(ds: xr.Dataset) -> dict[str, Any]:
    return json.loads(ds.attrs["sweep"]) if "sweep" in ds.attrs else {}


def _log_parameters(ds: xr.Dataset) -> set[str]:
    """Swept keys given as log ranges (``scale = "log"``)."""
    out = set()
    for p in _sweep(ds).get("parameters", []):
        spec = p.get("spec")
        if isinstance(spec, dict) and spec.get("scale") == "log":
            out.add(p["name"])
    return out


def _positions(ds: xr.Dataset, dim: str) -> tuple[np.ndarray, list[str] | None, bool]:
    """Positions along a sweep dimension: its numeric coordinate (log when swept on a log
    scale) if it is monotonic, else the indices with tick labels (strings, a list given out
    of order, zip mode's ``point``)."""
    if dim in ds.coords and np.issubdtype(ds[dim].dtype, np.number) and dim != "point":
        x = ds[dim].values.astype(np.float64)
        step = np.diff(x)
        if np.all(np.isfinite(x)) and (np.all(step > 0) or np.all(step < 0)):
            return x, None, dim in _log_parameters(ds) and bool(np.all(x > 0))
    n = ds.sizes[dim]
    if dim == "point":  # zip mode: label each point with its parameters' values
        names = [c for c in ds.coords if ds[c].dims == ("point",) and c != "point"]
        labels = [", ".join(str(ds[c].values[i]) for c in names) for i in range(n)]
    elif dim in ds.coords:
        labels = [str(v) for v in ds[dim].values]
    else:
        labels = [str(i) for i in range(n)]
    return np.arange(n, dtype=np.float64), labels, False


def _edges(x: np.ndarray, log: bool) -> np.ndarray:
    """Cell edges around the centres ``x`` (midpoints; geometric on a log axis)."""
    if x.size == 1:
        return np.array([x[0] / 2, x[0] * 2]) if log else np.array([x[0] - 0.5, x[0] + 0.5])
    if log:
        return np.exp(_edges(np.log(x), False))
    mid = (x[1:] + x[:-1]) / 2
    return np.concatenate([[2 * x[0] - mid[0]], mid, [2 * x[-1] - mid[-1]]])


def _set_axis(ax: Axes, which: str, ds: xr.Dataset, dim: str, labels, log: bool) -> None:
    """Label one axis with the swept key (and units); ticks for labelled cells, or log."""
    (ax.set_xlabel if which == "x" else ax.set_ylabel)(_dim_label(ds, dim))
    if labels is not None:
        (ax.set_xticks if which == "x" else ax.set_yticks)(np.arange(len(labels)), labels)
    elif log:
        (ax.set_xscale if which == "x" else ax.set_yscale)("log")


def _dim_label(ds: xr.Dataset, dim: str) -> str:
    units = ds[dim].attrs.get("units") if dim in ds.coords else None
    return f"{dim} ({units})" if units else dim


def _error_name(ds: xr.Dataset, variable: str) -> str | None:
    """The standard error that goes with a sweep's per-point mean (``final_energy_mean`` ->
    ``final_energy_sem``)."""
    if variable.endswith("_mean") and f"{variable[: -len('_mean')]}_sem" in ds:
        return f"{variable[: -len('_mean')]}_sem"
    return None


def sweep_map(
    ds: xr.Dataset,
    variable: str = "final_energy_mean",
    ax: Axes | None = None,
    time: int = -1,
    log: bool = False,
    cmap: str = "viridis",
) -> Axes:
    """``variable`` of a sweep results file over its sweep dimensions.

    Two dimensions (grid mode): a heat map (``pcolormesh``, rows the first swept key, columns
    the second; log axes for keys swept on a log scale; string values as labelled cells) with a
    colour bar, log colour scale if ``log``. One dimension (one key, or zip mode's ``point``):
    a line with error bars from the matching ``*_sem`` (``final_energy_mean`` ->
    ``final_energy_sem``) when the file has it. A variable over time (``energy_mean``) is taken
    at sample index ``time``; per-trajectory variables are refused (pick a per-point summary)."""
    from matplotlib.colors import LogNorm

    if variable not in ds:
        raise _missing(ds, "sweep_map", [variable])
    da = ds[variable]
    if "time" in da.dims:
        da = da.isel(time=time)
    if "trajectory" in da.dims:
        raise ValueError(
            f"sweep_map: {variable!r} is per trajectory (dims {tuple(ds[variable].dims)}); "
            "take a per-point summary such as final_energy_mean, or reduce it first"
        )
    # the file's sweep dimensions in its order, less any selected away (ds.isel({key: i}))
    dims = tuple(d for d in _sweep(ds).get("dims", da.dims) if d in da.dims)
    if set(da.dims) != set(dims) or len(dims) not in (1, 2):
        raise ValueError(
            f"sweep_map: {variable!r} has dims {tuple(ds[variable].dims)}; a map needs one or "
            f"two sweep dimensions (the file's: {dims})"
        )
    ax = _new_axes(ax)
    units = da.attrs.get("units")
    vlabel = f"{variable} ({units})" if units else variable
    if len(dims) == 1:
        (dim,) = dims
        x, labels, xlog = _positions(ds, dim)
        err_name = _error_name(ds, variable)
        yerr = None
        if err_name is not None:
            err = ds[err_name]
            yerr = (err.isel(time=time) if "time" in err.dims else err).values
        ax.errorbar(x, da.values, yerr=yerr, marker="o", capsize=3)
        _set_axis(ax, "x", ds, dim, labels, xlog)
        ax.set_ylabel(vlabel)
        if log:
            ax.set_yscale("log")
        return ax
    row, col = dims
    values = da.transpose(row, col).values
    y, ylabels, ylog = _positions(ds, row)
    x, xlabels, xlog = _positions(ds, col)
    finite = values[np.isfinite(values)]
    norm = None
    if log and finite.size and finite.min() > 0:
        norm = LogNorm(vmin=finite.min(), vmax=finite.max())
    mesh = ax.pcolormesh(
        _edges(x, xlog and xlabels is None),
        _edges(y, ylog and ylabels is None),
        values,
        cmap=cmap,
        norm=norm,
        shading="flat",
    )
    _set_axis(ax, "x", ds, col, xlabels, xlog)
    _set_axis(ax, "y", ds, row, ylabels, ylog)
    ax.figure.colorbar(mesh, ax=ax, label=vlabel)
    return ax
