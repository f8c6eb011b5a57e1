"""SHA-256 digests: of a file's bytes (the checkpoints the manifest vouches for) and of a
resolved config (the names of a sweep's Dask tasks).
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

__all__ = ["config_fingerprint", "file_sha256"]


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
