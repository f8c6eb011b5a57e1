"""The chunk store: a run's checkpoint directory, its chunk files and the manifest that vouches
for them (reused on ``--resume`` when their checksums still match, refused or discarded when
they belong to another config or version).
"""

from __future__ import annotations

import json
import os
import shutil
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import numpy as np

from .. import safety
from .._version import __version__
from ..safety import RunRefused, WriteFailed, describe_difference, first_difference
from .chunkfile import _parse_chunk, _read_file, write_chunk_file
from .digests import file_sha256
from .layout import _PARTIAL_PREFIX, _SERIES

__all__ = ["ChunkStore", "CHUNK_SUFFIX", "KEEP_BYTES", "MANIFEST_FORMAT"]

#: 3: chunk files in the raw format of :func:`write_chunk_file` (2: netCDF chunk files)
MANIFEST_FORMAT = 3

#: file name suffix of the chunk checkpoints
CHUNK_SUFFIX = ".ckpt"
#: at most this many bytes of chunks are kept in memory for the merge (ChunkStore.write)
KEEP_BYTES = 1 << 30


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
