"""Results in memory: the chunk store and results "file" behind :func:`nanorotor.simulate`.

A run in memory goes through the same code as a run to disk — the same chunks, the same
:func:`nanorotor.io.fill_results` that streams them into a results file, the same reductions —
with two stand-ins: :class:`MemoryStore` for the checkpoint directory (chunks are held, not
written) and :class:`MemoryFile` for the open ``h5netcdf.File`` (variables are numpy arrays).
:meth:`MemoryFile.to_dataset` then decodes the variables as ``xarray.open_dataset`` decodes the
file (CF conventions, ``coordinates`` attributes), so the Dataset equals the one read back from
``nanorotor run``'s file (tested with ``xarray.testing.assert_identical``).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from . import safety
from .safety import WriteFailed

__all__ = ["MemoryFile", "MemoryStore"]


class MemoryStore:
    """The chunk store of a run in memory: :class:`nanorotor.io.ChunkStore`'s interface
    (``chunks``, ``done``, ``write``, ``read``, ``failure``, ``remove``) without files. Each
    chunk is handed out once by :meth:`read` (the writer copies it into the results)."""

    def __init__(self) -> None:
        self.chunks: dict[int, dict] = {}
        self._arrays: dict[int, tuple[int, dict[str, np.ndarray]]] = {}

    def done(self, k: int) -> bool:
        return k in self.chunks

    def write(self, k: int, start: int, arrays: dict[str, np.ndarray]) -> None:
        n = arrays["clip_count"].shape[0]
        self.chunks[k] = {"start": int(start), "stop": int(start + n)}
        self._arrays[k] = (int(start), dict(arrays))

    def read(self, k: int) -> tuple[int, dict[str, np.ndarray]]:
        return self._arrays.pop(k)

    def failure(self, path: Path, needed: int, cause: BaseException) -> WriteFailed:
        return safety.write_failure(path, needed, cause, "", "")

    def remove(self) -> None:
        self._arrays.clear()
        self.chunks.clear()


class _MemoryVariable:
    """One variable of a :class:`MemoryFile`: a numpy array with its dimensions and attrs."""

    def __init__(self, name: str, dimensions: tuple[str, ...], data: np.ndarray) -> None:
        self.name = name
        self.dimensions = dimensions
        self.data = data
        self.attrs: dict = {}

    def __setitem__(self, key, value) -> None:
        self.data[key] = value


class MemoryFile:
    """The subset of ``h5netcdf.File`` that :func:`nanorotor.io.fill_results` and the sweep's
    summaries use (``attrs``, ``dimensions``, ``variables``, ``create_variable``), over numpy
    arrays. Storage options of the file (``chunks``, an HDF5 string dtype) are accepted and
    ignored: strings are kept as Python objects, as xarray reads them back."""

    def __init__(self) -> None:
        self.attrs: dict = {}
        self.dimensions: dict[str, int] = {}
        self.variables: dict[str, _MemoryVariable] = {}

    def create_variable(
        self,
        name: str,
        dimensions: tuple[str, ...],
        dtype=None,
        data=None,
        chunks=None,
        **_storage,
    ) -> _MemoryVariable:
        if name in self.variables:
            raise ValueError(f"variable {name!r} exists already")
        shape = tuple(self.dimensions[d] for d in dimensions)
        if data is not None:
            arr = np.asarray(data)
            if arr.dtype != object and dtype is not None:  # (strings stay Python objects)
                arr = arr.astype(dtype, copy=False)
            array = np.array(arr, copy=True).reshape(shape)
        else:
            array = np.empty(shape, dtype=np.dtype(dtype if dtype is not None else np.float64))
        v = _MemoryVariable(name, tuple(dimensions), array)
        self.variables[name] = v
        return v

    def to_dataset(self):
        """The ``xarray.Dataset`` of these variables, decoded as ``xarray.open_dataset``
        decodes a netCDF file (``xarray.decode_cf``: the ``coordinates`` attributes make the
        coordinates of a zip sweep). The arrays are not copied."""
        import xarray as xr

        raw = xr.Dataset(
            {
                name: xr.Variable(v.dimensions, v.data, attrs=dict(v.attrs))
                for name, v in self.variables.items()
            },
            attrs=dict(self.attrs),
        )
        return xr.decode_cf(raw)
