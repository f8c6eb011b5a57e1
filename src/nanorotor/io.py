"""Results files (netCDF4 via h5netcdf), written atomically, with verified chunk checkpoints.

A run writes each finished chunk of trajectories to ``<output>.chunks/chunk_<k>.ckpt`` (a raw
format of its own, :func:`write_chunk_file`; written to a temporary name and renamed) and
records its size and SHA-256 in ``<output>.chunks/manifest.json`` (also replaced atomically),
then streams the chunks into
``<output>.partial`` and renames it to ``<output>``. A file under the final name is therefore
always complete; after an interruption ``--resume`` reuses the finished chunks whose checksum
still matches and recomputes the others.

Every file is written through a guarded file (:func:`netcdf_writer` for netCDF): the space
it needs is checked and reserved first, and HDF5 writes through a Python file object that
never hands HDF5 a failed write. (HDF5 that meets ENOSPC in the middle of a write is left in
a state in which it segfaults at interpreter exit; here the error is kept aside, HDF5 closes
normally, the temporary file is removed and one :class:`~nanorotor.safety.WriteFailed` is
raised.)
"""

from __future__ import annotations

import errno
import hashlib
import json
import math
import os
import shutil
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from . import safety
from ._version import __version__
from .safety import RunRefused, WriteFailed, describe_difference, first_difference
from .variables import COMPONENTS, SERIES_VARIABLES, TRAJECTORY_VARIABLES, VARIABLE_ATTRS

if TYPE_CHECKING:
    import h5netcdf

#: per-trajectory series a results file may hold: the results contract and the detector traces
_SERIES = (*SERIES_VARIABLES, "p45", "px")
#: checkpoint array names of the reductions' partials start with this (outputs.wiring)
_PARTIAL_PREFIX = "partial__"

__all__ = [
    "ChunkStore",
    "Coordinate",
    "PointGrid",
    "write_results",
    "write_dataset_file",
    "netcdf_writer",
    "chunk_shape",
    "results_file_bytes",
]

#: 3: chunk files in the raw format of :func:`write_chunk_file` (2: netCDF chunk files)
MANIFEST_FORMAT = 3

#: HDF5/netCDF metadata allowance per file and per variable (bytes; measured: 12-32 kB a file)
_FILE_OVERHEAD = 24_576
_VAR_OVERHEAD = 2_048
_CHUNK_OVERHEAD = 96  # per HDF5 chunk: its B-tree entry

Failure = Callable[[Path, int, BaseException], WriteFailed]


def config_fingerprint(resolved: dict) -> str:
    """A stable hash of the resolved config (names the Dask tasks of a sweep)."""
    text = json.dumps(resolved, sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def file_sha256(path: Path) -> str:
    """SHA-256 of a file's bytes (hex)."""
    h = hashlib.sha256()
    with open(path, "rb") as f:
        while block := f.read(1 << 22):
            h.update(block)
    return h.hexdigest()


# ---------------------------------------------------------------------------------------------
# Writing a netCDF file that cannot crash on a full disk
# ---------------------------------------------------------------------------------------------


class _GuardedFile:
    """A file object for h5py's ``fileobj`` driver that never fails a write towards HDF5.

    The first OSError of a write is kept in :attr:`error` and every later write is dropped, so
    that HDF5 finishes and closes normally; the caller then removes the file and reports the
    error. ``reserve`` bytes are allocated up front (``posix_fallocate``), so that once the
    file is open the writes of an estimate that holds cannot meet a full disk. Truncation
    (HDF5 cuts the file to its end of allocation) is deferred to :meth:`finish`, so that the
    reservation is kept while the file is written.
    """

    def __init__(self, path: Path, reserve: int) -> None:
        self.fd = os.open(path, os.O_RDWR | os.O_CREAT | os.O_TRUNC, 0o644)
        self.pos = 0
        self.eof = 0
        self.error: OSError | None = None
        if reserve > 0:
            try:
                self._reserve(reserve)
            except OSError as exc:
                if exc.errno in safety.SPACE_ERRNOS:
                    os.close(self.fd)
                    raise
                # no fallocate on this file system: write without a reservation

    def _reserve(self, size: int) -> None:
        os.posix_fallocate(self.fd, 0, size)

    def _pwrite(self, view: memoryview, offset: int) -> int:
        return os.pwrite(self.fd, view, offset)

    # the file-object protocol h5py's driver uses: seek, tell, read, write, truncate, flush
    def seek(self, offset: int, whence: int = 0) -> int:
        if whence == 0:
            self.pos = offset
        elif whence == 1:
            self.pos += offset
        else:
            self.pos = self.eof + offset
        return self.pos

    def tell(self) -> int:
        return self.pos

    def read(self, size: int = -1) -> bytes:
        if size < 0:
            size = max(0, self.eof - self.pos)
        n = max(0, min(size, self.eof - self.pos))
        data = os.pread(self.fd, n, self.pos) if n else b""
        self.pos += size
        return data + bytes(size - len(data))  # like HDF5's own driver: zeros past the end

    def write(self, data) -> int:
        view = memoryview(data).cast("B")
        if self.error is None:
            done = 0
            try:
                while done < len(view):
                    done += self._pwrite(view[done:], self.pos + done)
            except OSError as exc:
                self.error = exc
        self.pos += len(view)
        self.eof = max(self.eof, self.pos)
        return len(view)

    def truncate(self, size: int | None = None) -> int:
        self.eof = self.pos if size is None else size
        return self.eof

    def flush(self) -> None:
        pass

    def readable(self) -> bool:
        return True

    def writable(self) -> bool:
        return True

    def seekable(self) -> bool:
        return True

    def close(self) -> None:
        """Nothing: a writer (xarray) that closes its target leaves the file to :meth:`finish`."""

    def finish(self, durable: bool = True) -> None:
        """Cut the file to HDF5's end and (``durable``) flush it to the device."""
        os.ftruncate(self.fd, self.eof)
        if durable:
            os.fsync(self.fd)

    def release(self) -> None:
        """Close the descriptor."""
        if self.fd >= 0:
            os.close(self.fd)
            self.fd = -1


@contextmanager
def _guarded_file(
    path: Path, needed: int, failure: Failure, *, durable: bool = True
) -> Iterator[_GuardedFile]:
    """A :class:`_GuardedFile` at ``path`` (see :func:`netcdf_writer`); ``durable``: fsync it
    when done (the chunk checkpoints skip that: their checksums catch a file lost in a crash)."""
    free = safety.free_bytes(path.parent)
    if free < needed:
        raise failure(path, needed, OSError(errno.ENOSPC, os.strerror(errno.ENOSPC)))
    try:
        g = _GuardedFile(path, needed)
    except OSError as exc:
        path.unlink(missing_ok=True)
        raise failure(path, needed, exc) from None
    ok = False
    try:
        try:
            yield g
        except Exception:
            if g.error is None:
                raise
            # HDF5 complained after a write that was kept from it: that write is the cause
        if g.error is not None:
            raise failure(path, needed, g.error) from None
        try:
            g.finish(durable)
        except OSError as exc:  # a delayed error (NFS, quota) surfaces at fsync
            raise failure(path, needed, exc) from None
        ok = True
    finally:
        g.release()
        if not ok:
            path.unlink(missing_ok=True)


@contextmanager
def netcdf_writer(path: str | Path, needed: int, failure: Failure) -> Iterator[h5netcdf.File]:
    """An ``h5netcdf.File`` open for writing at ``path``, safe against a full disk.

    ``needed``: the estimated size (bytes); it is checked against :func:`safety.free_bytes` and
    reserved before anything is written. Any write error raises ``failure(path, needed,
    error)`` after the file is closed and removed; an exception of the body (an interrupt)
    also removes the file. On success the file is complete and flushed to the device.
    """
    import h5netcdf  # here: the size estimates of nanorotor info need no HDF5

    with _guarded_file(Path(path), needed, failure) as g:
        f = h5netcdf.File(g, "w")
        try:
            yield f
        finally:
            f.close()


def _even(n: int, most: int) -> int:
    """The largest chunk length <= ``most`` that splits ``n`` evenly (no padded edge)."""
    return math.ceil(n / math.ceil(n / most)) if n else 1


def chunk_shape(n_traj: int, n_times: int) -> tuple[int, int]:
    """HDF5 chunk of a (trajectory, time) variable: <= 64 x 4096, split evenly."""
    return _even(n_traj, 64), _even(n_times, 4096)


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


def _width(name: str) -> int:
    """Values per sample of a series variable (its trailing component dimension, or 1)."""
    return len(COMPONENTS[name][1]) if name in COMPONENTS else 1


def chunk_file_bytes(arrays: dict[str, np.ndarray]) -> int:
    """An upper estimate of the size of a chunk file (:func:`write_chunk_file`)."""
    return _CHUNK_HEADER + sum(_aligned(a.nbytes) + _ENTRY_BYTES for a in arrays.values())


def planned_bytes(names, n_traj: int, n_times: int, *, reductions=None, itemsize: int = 8) -> int:
    """An upper estimate of a chunk file of ``n_traj`` trajectories before it is computed
    (with ``reductions``, an OutputPlan: its partials too; ``itemsize`` of the series)."""
    names = [v for v in _SERIES if v in names] + list(TRAJECTORY_VARIABLES)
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


# ---------------------------------------------------------------------------------------------
# Checkpoints
# ---------------------------------------------------------------------------------------------

#: file name suffix of the chunk checkpoints
CHUNK_SUFFIX = ".ckpt"
#: at most this many bytes of chunks are kept in memory for the merge (ChunkStore.write)
KEEP_BYTES = 1 << 30
#: first bytes of a chunk file (the format's name and version)
_CHUNK_MAGIC = b"NRCHUNK1"
#: alignment of the header and of every array in a chunk file (bytes)
_ALIGN = 64
#: a chunk file's fixed header allowance, and the header bytes per array (upper bounds)
_CHUNK_HEADER = 4096
_ENTRY_BYTES = 160


def _aligned(n: int) -> int:
    return -(-int(n) // _ALIGN) * _ALIGN


def write_chunk_file(
    path: Path, start: int, arrays: dict[str, np.ndarray], failure: Failure
) -> str:
    """Write a chunk checkpoint (raw format) at ``path``; returns the file's SHA-256 (hex).

    The format, private to the checkpoints: ``NRCHUNK1``, the header's length (uint64, little
    endian), the header (JSON: ``start`` and ``arrays`` = [[name, dtype, shape, offset], ...],
    offsets from the end of the padded header), then each array's bytes (C order), header and
    arrays padded with zeros to 64 bytes. The bytes are written once, in file order, through
    the same guarded file as the netCDF files (space reserved first, no failed write handed
    on) and hashed as they are written: no copy of the arrays, no read back, no fsync (a chunk
    lost in a crash fails its checksum and is recomputed)."""
    entries, offset, parts = [], 0, []
    for name, arr in arrays.items():
        a = np.ascontiguousarray(arr)
        if a.dtype.hasobject:
            raise TypeError(f"checkpoint array {name!r} has dtype {a.dtype}, not plain numbers")
        entries.append([name, a.dtype.str, list(a.shape), offset])
        parts.append(a)
        offset += _aligned(a.nbytes)
    header = json.dumps({"start": int(start), "arrays": entries}).encode()
    head = _aligned(16 + len(header))
    size = head + offset
    h = hashlib.sha256()
    with _guarded_file(Path(path), size, failure, durable=False) as g:

        def put(data) -> None:
            h.update(data)
            g.write(data)

        put(_CHUNK_MAGIC + len(header).to_bytes(8, "little") + header)
        put(bytes(head - 16 - len(header)))
        for a in parts:
            view = memoryview(a.reshape(-1)).cast("B") if a.size else b""
            put(view)
            put(bytes(_aligned(a.nbytes) - a.nbytes))
    return h.hexdigest()


def _read_file(path: Path) -> tuple[np.ndarray, str]:
    """(the bytes of ``path`` as a uint8 array, their SHA-256), read whole: readinto until the
    buffer is full (one read returns at most ~2 GiB on Linux) or the file ends."""
    size = Path(path).stat().st_size
    buf = np.empty(size, dtype=np.uint8)
    view, got = memoryview(buf), 0
    with open(path, "rb", buffering=0) as f:
        while got < size:
            n = f.readinto(view[got:])
            if not n:
                break
            got += n
    return buf[:got], hashlib.sha256(buf[:got]).hexdigest()


def _parse_chunk(buf: np.ndarray, path: Path) -> tuple[int, dict[str, np.ndarray]]:
    """(start, arrays) of the bytes of a chunk file; the arrays are views into ``buf``. Bytes
    that are not a chunk file (wrong magic, a header or an array past the end) raise
    ValueError."""
    size = buf.shape[0]
    if size < 16 or buf[:8].tobytes() != _CHUNK_MAGIC:
        raise ValueError(f"{path} is not a nanorotor chunk file")
    n = int.from_bytes(buf[8:16].tobytes(), "little")
    if 16 + n > size:
        raise ValueError(f"{path}: header past the end of the file")
    head = _aligned(16 + n)
    arrays = {}
    try:
        meta = json.loads(buf[16 : 16 + n].tobytes())
        for name, dtype, shape, offset in meta["arrays"]:
            dt = np.dtype(dtype)
            nbytes = dt.itemsize * math.prod(shape)
            lo = head + int(offset)
            if lo < head or lo + nbytes > size:
                raise ValueError(f"{path}: array {name!r} outside the file")
            arrays[name] = buf[lo : lo + nbytes].view(dt).reshape(shape)
        start = int(meta["start"])
    except (KeyError, TypeError, UnicodeDecodeError) as exc:
        raise ValueError(f"{path}: unreadable header ({exc})") from None
    return start, arrays


def read_chunk_file(path: Path) -> tuple[int, dict[str, np.ndarray], str]:
    """(start, arrays, SHA-256 of the file) of a chunk file of :func:`write_chunk_file`, from
    one read of the file (the arrays are views into it). A file that is not one (wrong magic,
    a header or an array past its end) raises ValueError."""
    buf, digest = _read_file(path)
    return (*_parse_chunk(buf, path), digest)


class ChunkStore:
    """The checkpoint directory of one run: chunk files and the manifest that vouches for them.

    ``identity``: what the chunks are results of (config, chunk size, ...); it is stored in
    the manifest with the nanorotor version, and ``resume`` reuses chunks only under the same
    identity and version. ``total``: trajectories of the whole run; ``hint``: how to shrink
    the files, for the disk-full message. Existing checkpoints without ``resume`` are refused
    unless ``overwrite`` (which discards them); so are checkpoints of another identity or
    version with ``resume``. Damaged chunks (size or checksum) are reported through
    ``notify``, deleted and recomputed.
    """

    def __init__(
        self,
        output: Path,
        identity: dict,
        *,
        resume: bool,
        overwrite: bool = True,
        total: int = 0,
        hint: str = "",
        notify: safety.Notify | None = None,
    ) -> None:
        self.output = Path(output)
        self.dir = self.output.with_name(self.output.name + ".chunks")
        self.manifest = self.dir / "manifest.json"
        self.identity = json.loads(json.dumps(identity))
        self.total = total
        self.hint = hint
        self.notify = notify or _log
        self.chunks: dict[int, dict] = {}
        self._kept: dict[int, tuple[int, dict[str, np.ndarray]]] = {}
        self._kept_bytes = 0
        if self.dir.exists():
            self._adopt(resume, overwrite)
        try:
            self.dir.mkdir(parents=True, exist_ok=True)
            if not self.manifest.exists():
                self._save()
        except OSError as exc:
            raise self.failure(self.manifest, 4096, exc) from None

    # -- opening ---------------------------------------------------------------------------

    def _adopt(self, resume: bool, overwrite: bool) -> None:
        """Reuse, discard or refuse what is in the checkpoint directory."""
        old = self._load()
        # chunk files of any format: those of an older format are refused or discarded by
        # the manifest's format below, like another version's, never silently removed here
        files = sorted(p for p in self.dir.glob("chunk_*") if p.suffix != ".tmp")
        entries = (old or {}).get("chunks", {})
        if not files:  # nothing worth keeping
            shutil.rmtree(self.dir)
            return
        try:
            done = sum(int(e["stop"]) - int(e["start"]) for e in entries.values())
        except (AttributeError, KeyError, TypeError, ValueError):
            done, old = "?", None  # a manifest that is not ours
        what = f"{self.dir} holds checkpoints of an unfinished run"
        if not resume:
            if overwrite:
                shutil.rmtree(self.dir)
                return
            raise RunRefused(
                f"{what} ({done} of {old.get('total', '?') if old else '?'} trajectories); "
                "give --resume to continue it, or --overwrite to discard it and start over"
            )
        version = old.get("nanorotor_version") if old else None
        if old is None:
            problem = (
                f"{what}, but its manifest is missing or unreadable: the chunks cannot be checked"
            )
            advice = "Give --overwrite to discard them and start over"
        elif version != __version__:
            by = f"nanorotor {version}" if version else "another nanorotor version"
            problem = (
                f"{what}, written by {by}; this is nanorotor {__version__}, and chunks are "
                "reused only by the version that wrote them"
            )
            advice = f"Finish the run with {by}, or give --overwrite to discard it"
        elif old.get("format") != MANIFEST_FORMAT:
            problem = (
                f"{what}, in checkpoint format {old.get('format')!r}; this build of nanorotor "
                f"{__version__} reads format {MANIFEST_FORMAT} only"
            )
            advice = "Give --overwrite to discard it and start over"
        else:
            diff = first_difference(old.get("identity", {}), self.identity)
            if diff is None:
                self._verify(entries, files)
                return
            shown = describe_difference(diff, "the checkpoints", "this run")
            problem = f"{what} of another config; the first key that differs is {shown}"
            advice = "Give --overwrite to discard it and start over"
        if overwrite:
            self.notify(f"discarding {problem}")
            shutil.rmtree(self.dir)
            return
        raise RunRefused(f"{problem}. {advice}")

    def _load(self) -> dict | None:
        try:
            data = json.loads(self.manifest.read_text())
        except (OSError, ValueError):
            return None
        return data if isinstance(data, dict) else None

    def _verify(self, entries: dict, files: list[Path]) -> None:
        """Keep the chunks whose size and checksum match; report and delete the others."""
        for key, e in sorted(entries.items(), key=lambda kv: int(kv[0])):
            k = int(key)
            path = self.path(k)
            span = f"trajectories {e['start']}..{int(e['stop']) - 1}"
            if not path.exists():
                problem = "is missing"
            elif path.stat().st_size != e["bytes"]:
                problem = f"is damaged (truncated: {path.stat().st_size} of {e['bytes']} bytes)"
            elif file_sha256(path) != e["sha256"]:
                problem = "is damaged (its checksum does not match the manifest)"
            else:
                self.chunks[k] = e
                continue
            self.notify(f"checkpoint {path.name} {problem}: recomputing {span}")
            path.unlink(missing_ok=True)
        listed = {self.path(k) for k in self.chunks}
        for f in files:  # written but never recorded (killed between rename and manifest)
            if f not in listed:
                f.unlink(missing_ok=True)
        for f in self.dir.glob("*.tmp"):
            f.unlink(missing_ok=True)
        try:
            self._save()
        except OSError as exc:
            raise self.failure(self.manifest, 4096, exc) from None

    # -- the manifest ----------------------------------------------------------------------

    def _save(self) -> None:
        data = {
            "format": MANIFEST_FORMAT,
            "nanorotor_version": __version__,
            "identity": self.identity,
            "total": self.total,
            "chunks": {str(k): e for k, e in sorted(self.chunks.items())},
        }
        tmp = self.manifest.with_suffix(".tmp")
        try:
            with open(tmp, "w") as f:
                json.dump(data, f, indent=1)
                f.flush()
                os.fsync(f.fileno())
            os.replace(tmp, self.manifest)
        except OSError:
            tmp.unlink(missing_ok=True)
            raise

    # -- chunks ----------------------------------------------------------------------------

    @property
    def done_trajectories(self) -> int:
        return sum(int(e["stop"]) - int(e["start"]) for e in self.chunks.values())

    def kept(self) -> str:
        """What survives a failure, and how to continue."""
        if not self.chunks:
            return "No checkpoint was finished; free some space and run the same command again."
        return (
            f"The finished checkpoints are kept in {self.dir} ({self.done_trajectories} of "
            f"{self.total} trajectories): free some space and run the same command with "
            "--resume to continue."
        )

    def failure(self, path: Path, needed: int, cause: BaseException) -> WriteFailed:
        """The disk-full (or other write error) message for ``path``."""
        return safety.write_failure(path, needed, cause, self.kept(), self.hint)

    def path(self, k: int) -> Path:
        return self.dir / f"chunk_{k:06d}{CHUNK_SUFFIX}"

    def done(self, k: int) -> bool:
        return k in self.chunks

    def write(self, k: int, start: int, arrays: dict[str, np.ndarray]) -> None:
        """Write chunk k (trajectories start .. start+len) atomically and record it.

        A chunk without per-trajectory series (only per-trajectory values and partials) is
        also kept in memory until :meth:`read` hands it out once, so that a run does not read
        back what it has just computed (the file is still written, for ``--resume``), as long
        as the kept chunks hold at most :data:`KEEP_BYTES` (a sweep's many points are read
        back from their files point by point instead of all held at once)."""
        final = self.path(k)
        tmp = final.with_suffix(".tmp")
        n_traj = next(a for n, a in arrays.items() if not n.startswith(_PARTIAL_PREFIX)).shape[0]

        def failure(path: Path, needed: int, cause: BaseException) -> WriteFailed:
            return self.failure(final, needed, cause)

        digest = write_chunk_file(tmp, start, arrays, failure)
        try:
            entry = {
                "start": int(start),
                "stop": int(start + n_traj),
                "bytes": tmp.stat().st_size,
                "sha256": digest,
            }
            os.replace(tmp, final)
            self.chunks[k] = entry
            self._save()
        except OSError as exc:
            tmp.unlink(missing_ok=True)
            self.chunks.pop(k, None)
            raise self.failure(self.manifest, 4096, exc) from None
        size = sum(a.nbytes for a in arrays.values())
        if not any(name in _SERIES for name in arrays) and self._kept_bytes + size <= KEEP_BYTES:
            self._kept[k] = (int(start), dict(arrays))
            self._kept_bytes += size

    def read(self, k: int) -> tuple[int, dict[str, np.ndarray]]:
        """Chunk k's first trajectory and arrays: the kept copy of a chunk written by this
        store (handed out once), else the file, checked against the manifest (size and the
        SHA-256 of the very bytes that are parsed, checked before they are)."""
        if k in self._kept:
            start, arrays = self._kept.pop(k)
            self._kept_bytes -= sum(a.nbytes for a in arrays.values())
            return start, arrays
        e = self.chunks[k]
        path = self.path(k)
        try:
            if path.stat().st_size != e["bytes"]:
                raise ValueError("size")
            buf, digest = _read_file(path)
            if digest != e["sha256"]:  # checked before anything is parsed
                raise ValueError("checksum")
            start, arrays = _parse_chunk(buf, path)
        except (OSError, ValueError):
            self.chunks.pop(k)
            self._save()
            raise RunRefused(
                f"checkpoint {path} changed after it was written (size or checksum); "
                "run the same command with --resume to recompute it"
            ) from None
        # the partials are copied out of the file's buffer: the merge keeps them, and views
        # would keep the whole buffer (the series too) alive until the point is written
        return start, {
            name: np.array(a) if name.startswith(_PARTIAL_PREFIX) else a
            for name, a in arrays.items()
        }

    def remove(self) -> None:
        shutil.rmtree(self.dir, ignore_errors=True)

    @contextmanager
    def lifetime(self) -> Iterator[ChunkStore]:
        """The checkpoints around a run's work: removed when the body finishes (the results
        file is complete), kept when it fails with finished chunks to resume from, and removed
        when it fails before any chunk was finished (no empty checkpoint directory is left)."""
        try:
            yield self
        except BaseException:
            if not self.chunks:
                self.remove()
            raise
        self.remove()

    @staticmethod
    def discard_redundant(output: Path, config: dict) -> None:
        """Remove the checkpoints beside a finished ``output`` if they are of the same config
        (left by a run killed between the final rename and the clean-up)."""
        d = Path(output).with_name(Path(output).name + ".chunks")
        try:
            old = json.loads((d / "manifest.json").read_text())
        except (OSError, ValueError):
            return
        if isinstance(old, dict) and old.get("identity", {}).get("config") == config:
            shutil.rmtree(d, ignore_errors=True)


def _log(message: str) -> None:
    import logging

    logging.getLogger("nanorotor").warning(message)


# ---------------------------------------------------------------------------------------------
# Results files
# ---------------------------------------------------------------------------------------------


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


def _result_names(variables) -> list[str]:
    """The variables of a results file: the written series, then the per-trajectory values."""
    return [v for v in _SERIES if v in variables] + list(TRAJECTORY_VARIABLES)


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
    from .outputs.detector import DETECTOR_ATTRS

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
