"""Guarded writes: a file that a full disk cannot crash.

Every file nanorotor writes goes through :func:`_guarded_file` (:func:`netcdf_writer` for
netCDF): the space it needs is checked and reserved first, and HDF5 writes through a Python
file object that never hands HDF5 a failed write. (HDF5 that meets ENOSPC in the middle of a
write is left in a state in which it segfaults at interpreter exit; here the error is kept
aside, HDF5 closes normally, the temporary file is removed and one
:class:`~nanorotor.safety.WriteFailed` is raised.)
"""

from __future__ import annotations

import errno
import os
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import TYPE_CHECKING

from .. import safety
from ..safety import WriteFailed

if TYPE_CHECKING:
    import h5netcdf

__all__ = ["Failure", "netcdf_writer"]

#: ``failure(path, needed, cause)``: the error a failed write raises
Failure = Callable[[Path, int, BaseException], WriteFailed]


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
