"""Size estimates: upper bounds on the bytes of results files and chunk checkpoints, by
arithmetic (before anything is computed), and the refusal of a run that would not fit.
"""

from __future__ import annotations

import errno
import math
import os
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from .. import safety
from .chunkfile import _ALIGN, _CHUNK_HEADER, _ENTRY_BYTES, _aligned
from .layout import _SERIES, _result_names, _width, chunk_shape

if TYPE_CHECKING:
    from .store import ChunkStore

__all__ = [
    "results_file_bytes",
    "reductions_file_bytes",
    "chunk_file_bytes",
    "planned_bytes",
    "chunks_bytes",
    "ensure_space",
]

#: HDF5/netCDF metadata allowance per file and per variable (bytes; measured: 12-32 kB a file)
_FILE_OVERHEAD = 24_576
_VAR_OVERHEAD = 2_048
_CHUNK_OVERHEAD = 96  # per HDF5 chunk: its B-tree entry


def results_file_bytes(
    names,
    n_traj: int,
    n_times: int,
    lead: tuple[int, ...] = (),
    *,
    reductions=None,
    itemsize: int = 8,
) -> int:
    """An upper estimate of the size of a results file (bytes).

    ``names``: the variables; ``lead``: the sweep dimensions before (trajectory, time);
    ``reductions``: the run's :class:`~nanorotor.outputs.OutputPlan` (statistics, final, PSD
    variables, per point); ``itemsize``: bytes per value of the series (``precision``).
    """
    n_lead = math.prod(lead)
    ct, cs = chunk_shape(n_traj, n_times)
    n = _FILE_OVERHEAD + 8 * (n_traj + n_times) + 8 * n_lead * (n_times + 8)
    for name in names:
        if name in _SERIES:
            chunks = n_lead * math.ceil(n_traj / ct) * math.ceil(n_times / cs)
            n += (
                itemsize * chunks * ct * cs * _width(name)
                + _CHUNK_OVERHEAD * chunks
                + _VAR_OVERHEAD
            )
        else:
            n += 8 * n_lead * n_traj + _CHUNK_OVERHEAD * n_lead + _VAR_OVERHEAD
    if reductions is not None:
        n += reductions_file_bytes(reductions, lead)
    return n


def reductions_file_bytes(plan, lead: tuple[int, ...] = ()) -> int:
    """Bytes the reductions of ``plan`` add to a results file with sweep dimensions ``lead``."""
    names = 3 * len(plan.statistics) + len(plan.final) + len(plan.psd)
    return math.prod(lead) * plan.results_bytes() + (names + 3) * (_VAR_OVERHEAD + _CHUNK_OVERHEAD)


def chunk_file_bytes(arrays: dict[str, np.ndarray]) -> int:
    """An upper estimate of the size of a chunk file (:func:`write_chunk_file`)."""
    return _CHUNK_HEADER + sum(_aligned(a.nbytes) + _ENTRY_BYTES for a in arrays.values())


def planned_bytes(names, n_traj: int, n_times: int, *, reductions=None, itemsize: int = 8) -> int:
    """An upper estimate of a chunk file of ``n_traj`` trajectories before it is computed
    (with ``reductions``, an OutputPlan: its partials too; ``itemsize`` of the series)."""
    names = _result_names(names)
    per = sum(itemsize * n_times * _width(v) if v in _SERIES else 8 for v in names)
    n = _CHUNK_HEADER + n_traj * per + (_ALIGN + _ENTRY_BYTES) * len(names)
    if reductions is not None:
        # each partial has about 10 arrays (kind, meta, params, acc/summary fields, pending),
        # each with a header entry and its alignment padding
        partials = 2 * len(reductions.statistics) + len(reductions.final) + len(reductions.psd)
        n += reductions.checkpoint_bytes(n_traj) + 12 * (_ALIGN + _ENTRY_BYTES) * partials
    return n


def chunks_bytes(
    names,
    n_traj: int,
    n_times: int,
    chunk_size: int,
    copies: int = 1,
    *,
    reductions=None,
    itemsize: int = 8,
) -> int:
    """Estimated bytes of all the chunk files of ``copies`` ensembles of ``n_traj``
    trajectories cut into chunks of ``chunk_size``, by arithmetic (no list of chunks)."""
    full, last = divmod(n_traj, chunk_size)
    kw = {"reductions": reductions, "itemsize": itemsize}
    one = full * planned_bytes(names, chunk_size, n_times, **kw)
    return copies * (one + (planned_bytes(names, last, n_times, **kw) if last else 0))


def ensure_space(store: ChunkStore, chunks: list[int], output: Path, results: int) -> None:
    """Refuse before any work (:class:`~nanorotor.safety.WillNotFit`, exit 2) a run whose
    remaining chunk files (``chunks``: their estimated bytes) and results file (``results``
    bytes; written while the chunks still exist) do not fit in the free space."""
    needed = sum(chunks) + results
    if safety.free_bytes(output.parent) < needed:
        detail = (
            f": checkpoints {safety.format_bytes(sum(chunks))} + results file "
            f"{safety.format_bytes(results)}"
        )
        cause = OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
        raise safety.write_failure(
            output, needed, cause, store.kept(), store.hint, detail, kind=safety.WillNotFit
        )
