"""Results files (netCDF4 via h5netcdf), written atomically, with verified chunk checkpoints.

A run writes each finished chunk of trajectories to ``<output>.chunks/chunk_<k>.ckpt`` (a raw
format of its own, :func:`write_chunk_file`; written to a temporary name and renamed) and
records its size and SHA-256 in ``<output>.chunks/manifest.json`` (also replaced atomically),
then streams the chunks into ``<output>.partial`` and renames it to ``<output>``. A file under
the final name is therefore always complete; after an interruption ``--resume`` reuses the
finished chunks whose checksum still matches and recomputes the others.

Every file is written through a guarded file (:func:`netcdf_writer` for netCDF): the space
it needs is checked and reserved first, and no failed write is handed to HDF5.

One module a concept; this package re-exports the names the rest of nanorotor imports:

* :mod:`.guarded`: guarded writes (a file a full disk cannot crash);
* :mod:`.layout`: what a results file and a checkpoint hold (series, order, HDF5 chunks);
* :mod:`.sizes`: size estimates of results files and checkpoints, and the space check;
* :mod:`.chunkfile`: the checkpoint format (write, read);
* :mod:`.digests`: SHA-256 of a file and of a resolved config;
* :mod:`.store`: the chunk store (checkpoint directory and manifest, ``--resume``);
* :mod:`.results`: results assembly (chunks into the netCDF file; a Dataset written whole).

The constants are read where they are defined: a test that changes one (``KEEP_BYTES``) sets
it on its module (``nanorotor.io.store``), not on this package.
"""

from __future__ import annotations

from .chunkfile import read_chunk_file, write_chunk_file
from .digests import config_fingerprint, file_sha256
from .guarded import Failure, netcdf_writer
from .guarded import _GuardedFile as _GuardedFile  # private, reached by the tests
from .layout import _PARTIAL_PREFIX as _PARTIAL_PREFIX  # private, reached by the tests
from .layout import chunk_shape
from .results import (
    SINGLE_POINT,
    ChunkHook,
    Coordinate,
    PointGrid,
    fill_results,
    write_dataset_file,
    write_results,
)
from .sizes import (
    chunk_file_bytes,
    chunks_bytes,
    ensure_space,
    planned_bytes,
    reductions_file_bytes,
    results_file_bytes,
)
from .store import CHUNK_SUFFIX, KEEP_BYTES, MANIFEST_FORMAT, ChunkStore

__all__ = [
    "CHUNK_SUFFIX",
    "ChunkHook",
    "ChunkStore",
    "Coordinate",
    "Failure",
    "KEEP_BYTES",
    "MANIFEST_FORMAT",
    "PointGrid",
    "SINGLE_POINT",
    "chunk_file_bytes",
    "chunk_shape",
    "chunks_bytes",
    "config_fingerprint",
    "ensure_space",
    "file_sha256",
    "fill_results",
    "netcdf_writer",
    "planned_bytes",
    "read_chunk_file",
    "reductions_file_bytes",
    "results_file_bytes",
    "write_chunk_file",
    "write_dataset_file",
    "write_results",
]
