"""Results assembly: the netCDF results file of a run or a sweep, streamed from the chunk
store's checkpoints (the per-trajectory series, the per-trajectory values and the merged
reductions, point by point), and the atomic write of a whole xarray Dataset.
"""

from __future__ import annotations

import math
import os
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from .. import safety
from ..safety import WriteFailed
from ..variables import COMPONENTS, VARIABLE_ATTRS
from .guarded import _guarded_file, netcdf_writer
from .layout import _PARTIAL_PREFIX, _SERIES, _result_names, _width, chunk_shape
from .sizes import _FILE_OVERHEAD, _VAR_OVERHEAD, results_file_bytes

if TYPE_CHECKING:
    from .store import ChunkStore

__all__ = [
    "Coordinate",
    "PointGrid",
    "SINGLE_POINT",
    "write_results",
    "fill_results",
    "write_dataset_file",
]


@dataclass(frozen=True)
class Coordinate:
    """A coordinate variable of a results file: name, dimensions, data and attrs."""

    name: str
    dims: tuple[str, ...]
    data: np.ndarray
    attrs: dict = field(default_factory=dict)


@dataclass(frozen=True)
class PointGrid:
    """The leading dimensions of a sweep's results file: one point of the sweep per index of
    ``shape`` (row-major), each with its own chunks ``point * len(bounds) + c``."""

    dims: tuple[str, ...] = ()
    shape: tuple[int, ...] = ()
    coordinates: tuple[Coordinate, ...] = ()

    @property
    def points(self) -> int:
        return math.prod(self.shape)

    def index(self, i: int) -> tuple[int, ...]:
        return tuple(int(j) for j in np.unravel_index(i, self.shape)) if self.shape else ()


#: one run: a single point, no leading dimensions
SINGLE_POINT = PointGrid()

ChunkHook = Callable[[int, tuple[int, ...], int, dict[str, np.ndarray]], None]


def _string_kw(data: np.ndarray) -> dict:
    if data.dtype == object:
        import h5py

        return {"dtype": h5py.string_dtype()}
    return {}


def write_results(store: ChunkStore, output: Path, **layout) -> None:
    """The results writer of runs and sweeps: stream every chunk file into ``output``
    atomically (via ``output.partial``), in the fixed order of points and trajectory bounds.
    ``layout``: the keyword arguments of :func:`fill_results` (``simulate`` fills an in-memory
    file through the same function).

    ``check()`` is called before each chunk (it raises to stop: an interrupt); the partial file
    is then removed. A full disk raises :class:`~nanorotor.safety.WriteFailed`.
    """
    output = Path(output)
    tmp = output.with_name(output.name + ".partial")
    needed = results_file_bytes(
        _result_names(layout["variables"]),
        layout["n_traj"],
        len(layout["times"]),
        layout.get("grid", SINGLE_POINT).shape,
        reductions=layout.get("reductions"),
        itemsize=np.dtype(layout.get("series_dtype", "float64")).itemsize,
    )

    def failure(path: Path, n: int, cause: BaseException) -> WriteFailed:
        return store.failure(output, n, cause)

    with netcdf_writer(tmp, needed, failure) as f:
        fill_results(f, store, **layout)
    try:
        os.replace(tmp, output)
    except OSError as exc:
        tmp.unlink(missing_ok=True)
        raise store.failure(output, 0, exc) from None


def fill_results(
    f,
    store,
    *,
    variables,
    times,
    n_traj: int,
    bounds: list[tuple[int, int]],
    attrs: dict,
    grid: PointGrid = SINGLE_POINT,
    check: Callable[[], None] | None = None,
    on_chunk: ChunkHook | None = None,
    finish: Callable | None = None,
    reductions=None,
    series_dtype: str = "float64",
) -> None:
    """Fill the open results file ``f`` (an ``h5netcdf.File``, or the in-memory
    :class:`nanorotor.inmemory.MemoryFile` of the same interface) from ``store``'s chunks.

    Variables over (trajectory, time) and over trajectory get the grid's leading dimensions.
    ``on_chunk(point, index, start, arrays)`` sees each chunk as it is copied (a sweep's
    per-point summaries); ``finish(f)`` writes further variables before the file is closed.
    ``check()`` is called before each chunk (it raises to stop: an interrupt).

    ``reductions`` (an :class:`~nanorotor.outputs.OutputPlan`): the chunks' partials are
    merged point by point and the statistics, final values and PSDs written per point
    (``<var>_mean`` ... with the grid's leading dimensions); ``series_dtype``: dtype of the
    per-trajectory series ("float64" or "float32").
    """
    names = _result_names(variables)
    S = len(times)
    dims, shape = grid.dims, grid.shape
    for key, val in attrs.items():
        f.attrs[key] = val
    f.dimensions = {**dict(zip(dims, shape, strict=True)), "trajectory": n_traj, "time": S}
    for c in grid.coordinates:
        v = f.create_variable(c.name, c.dims, data=c.data, **_string_kw(c.data))
        for key, val in c.attrs.items():
            v.attrs[key] = val
    t = f.create_variable("time", ("time",), data=np.asarray(times, dtype=float))
    t.attrs["units"] = "s"
    t.attrs["long_name"] = "time since the start of the run"
    tr = f.create_variable("trajectory", ("trajectory",), data=np.arange(n_traj, dtype=np.int64))
    tr.attrs["long_name"] = "trajectory index k; its initial state depends only on (seed, k)"
    lead = (1,) * len(dims)
    for name in names:
        if name in COMPONENTS:
            dim, labels = COMPONENTS[name]
            if dim not in f.dimensions:
                f.dimensions[dim] = len(labels)
                data = np.array(labels, dtype=object)
                c = f.create_variable(dim, (dim,), data=data, **_string_kw(data))
                c.attrs["long_name"] = f"components of {name}"
    out = {}
    for name in names:
        series = name in _SERIES
        tdims = ("trajectory", "time") if series else ("trajectory",)
        dtype = np.int64 if name == "clip_count" else np.float64
        if series:
            chunks = lead + chunk_shape(n_traj, S)
            dtype = np.dtype(series_dtype)
            if name in COMPONENTS:
                tdims += (COMPONENTS[name][0],)
                chunks += (_width(name),)
        else:
            chunks = lead + (n_traj,) if dims else None
        v = f.create_variable(name, dims + tdims, dtype=dtype, chunks=chunks)
        for key, val in _attrs(name).items():
            v.attrs[key] = val
        out[name] = v
    reduced: dict = {}  # reduction variables, created with the first point's results
    for i in range(max(grid.points, 1)):
        idx = grid.index(i)
        total = reductions.empty() if reductions is not None else None
        for c, (lo, hi) in enumerate(bounds):
            if check is not None:
                check()
            k = i * len(bounds) + c
            start, arrays = store.read(k)
            stop = start + arrays["clip_count"].shape[0]
            if (start, stop) != (lo, hi):
                raise RuntimeError(
                    f"checkpoint chunk {k} holds trajectories {start}..{stop}, expected {lo}..{hi}"
                )
            for name in names:
                out[name][(*idx, slice(start, stop))] = arrays[name]
            if total is not None:
                parts = {
                    key[len(_PARTIAL_PREFIX) :]: a
                    for key, a in arrays.items()
                    if key.startswith(_PARTIAL_PREFIX)
                }
                total.merge(reductions.from_arrays(parts))
            if on_chunk is not None:
                on_chunk(i, idx, start, arrays)
            del arrays
        if total is not None:
            _write_reduced(f, reduced, reductions.dataset(total, times), dims, idx)
            del total
    if finish is not None:
        finish(f)


def _attrs(name: str) -> dict:
    if name in VARIABLE_ATTRS:
        return VARIABLE_ATTRS[name]
    from ..outputs.detector import DETECTOR_ATTRS

    return DETECTOR_ATTRS[name]


def _write_reduced(f, made: dict, ds, lead: tuple[str, ...], idx: tuple[int, ...]) -> None:
    """Write one point's reductions ``ds`` (OutputPlan.dataset) at grid index ``idx``; the
    variables (and their ``quantile``/``frequency`` coordinates) are created on first use."""
    if not made:
        for c in ("quantile", "frequency"):
            if c in ds.coords:
                f.dimensions[c] = ds.sizes[c]
                v = f.create_variable(c, (c,), data=ds[c].values)
                for key, val in ds[c].attrs.items():
                    v.attrs[key] = val
        for name, (c, labels) in COMPONENTS.items():  # a reduced series' components (mode)
            if c in ds.coords and c not in f.dimensions:
                f.dimensions[c] = len(labels)
                data = np.array(labels, dtype=object)
                v = f.create_variable(c, (c,), data=data, **_string_kw(data))
                v.attrs["long_name"] = f"components of {name}"
        for name, da in ds.data_vars.items():
            v = f.create_variable(name, lead + da.dims, dtype=np.float64)
            for key, val in da.attrs.items():
                v.attrs[key] = val
            made[name] = v
    for name, da in ds.data_vars.items():
        made[name][(*idx, Ellipsis)] = da.values


def write_dataset_file(ds, output: str | Path) -> None:
    """Write an xarray Dataset atomically (temporary name, then rename), safe on a full disk."""
    output = Path(output)
    tmp = output.with_name(output.name + ".partial")
    needed = _FILE_OVERHEAD + sum(v.nbytes + _VAR_OVERHEAD for v in ds.variables.values())

    def failure(path: Path, n: int, cause: BaseException) -> WriteFailed:
        return safety.write_failure(output, n, cause, "", "")

    with _guarded_file(tmp, needed, failure) as g:
        ds.to_netcdf(g, engine="h5netcdf")
    try:
        os.replace(tmp, output)
    except OSError as exc:
        tmp.unlink(missing_ok=True)
        raise failure(output, 0, exc) from None
