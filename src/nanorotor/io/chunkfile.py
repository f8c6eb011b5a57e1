"""The checkpoint format: one chunk of trajectories in a raw file of its own (a JSON header,
then the arrays' bytes), written through a guarded file and hashed as it is written, and read
back whole.
"""

from __future__ import annotations

import hashlib
import json
import math
from pathlib import Path

import numpy as np

from .guarded import Failure, _guarded_file

__all__ = ["write_chunk_file", "read_chunk_file"]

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
