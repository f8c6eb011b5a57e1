"""Canonical reduction blocks: results independent of chunking and of chunk completion order.

Trajectories are grouped by index into blocks of :data:`BLOCK`: block b holds trajectories
[BLOCK b, BLOCK b + BLOCK) (the last block may be shorter). A reduction is defined by three
functions of a subclass of :class:`BlockedPartial`:

* ``_block(rows)``: the summary of one complete block from its rows (b, S) in index order
  (always called on exactly that array, however the rows arrived);
* ``_combine(acc, summary)``: fold the next block into the accumulator, blocks 0, 1, 2, ...
  in index order (``acc`` is None before block 0);
* ``_finish(acc)``: the results once every block is folded.

A chunk [start, stop) of any size gives a partial: the summaries of the blocks it covers
completely and the raw rows of the (at most two) blocks it covers partially. Merging partials
(in any order) unites them; a block whose rows are all present is summarised then, and the
accumulator folds the longest run of consecutive blocks from 0 as soon as it is there. Every
float operation is therefore a function of the trajectory data alone: the results are bitwise
identical for any chunk size, any number of workers and any merge order (tested).

A partial is picklable and serialises to plain numpy arrays (:meth:`BlockedPartial.to_arrays`,
:meth:`BlockedPartial.from_arrays`) for the chunk checkpoints of ``--resume``.
"""

from __future__ import annotations

import math
from typing import Any, ClassVar

import numpy as np

__all__ = [
    "BLOCK",
    "BlockedPartial",
    "block_bounds",
    "joined",
    "n_blocks",
    "PARTIAL_KINDS",
    "register",
]

#: trajectories per canonical reduction block
BLOCK = 64

#: partial classes by ``kind`` (for deserialisation)
PARTIAL_KINDS: dict[str, type[BlockedPartial]] = {}


def register(cls: type[BlockedPartial]) -> type[BlockedPartial]:
    """Class decorator: make ``cls`` known to :meth:`BlockedPartial.from_arrays` by its kind."""
    PARTIAL_KINDS[cls.kind] = cls
    return cls


def joined(parts: list[np.ndarray]) -> np.ndarray:
    """``numpy.concatenate(parts, axis=0)`` without the copy where it can be avoided: one part
    is returned as it is, and consecutive pieces of one C array (the blocks of a handed-over
    chunk) as a view of it. The result must not be modified."""
    first = parts[0]
    if len(parts) == 1:
        return first
    base = first.base
    row = math.prod(first.shape[1:])
    if (
        isinstance(base, np.ndarray)
        and base.flags.c_contiguous
        and base.dtype == first.dtype
        and row > 0
        and all(p.size for p in parts)
    ):
        at = first.ctypes.data
        for p in parts:
            if (
                p.base is not base
                or p.dtype != first.dtype
                or not p.flags.c_contiguous
                or p.shape[1:] != first.shape[1:]
                or p.ctypes.data != at
            ):
                break
            at += p.nbytes
        else:
            offset = (first.ctypes.data - base.ctypes.data) // first.itemsize
            count = sum(p.size for p in parts)
            flat = base.reshape(-1)[offset : offset + count]
            return flat.reshape((count // row, *first.shape[1:]))
    return np.concatenate(parts, axis=0)


def n_blocks(total: int, block: int = BLOCK) -> int:
    """Number of canonical blocks of ``total`` trajectories."""
    return -(-int(total) // int(block))


def block_bounds(b: int, total: int, block: int = BLOCK) -> tuple[int, int]:
    """Trajectory indices [start, stop) of block ``b``."""
    return b * block, min(int(total), (b + 1) * block)


class BlockedPartial:
    """Mergeable partial reduction of one variable over the trajectories (see module doc).

    ``total``: number of trajectories of the run (N); ``block``: block size (trajectories);
    ``params``: the reduction's parameters (floats), equal in partials that are merged.
    """

    kind: ClassVar[str] = ""
    #: names of the reduction's parameters, in ``params`` order
    param_names: ClassVar[tuple[str, ...]] = ()

    def __init__(self, total: int, *, block: int = BLOCK, **params: float) -> None:
        if int(total) < 1 or int(block) < 1:
            raise ValueError(f"total and block must be >= 1, got {total!r}, {block!r}")
        missing = set(self.param_names) ^ set(params)
        if missing:
            raise ValueError(f"{self.kind} needs parameters {self.param_names}, got {params}")
        self.total = int(total)
        self.block = int(block)
        self.params = {k: float(params[k]) for k in self.param_names}
        self._validate_params()
        self._summaries: dict[int, dict[str, np.ndarray]] = {}  # complete, not yet folded
        self._pending: dict[int, dict[int, np.ndarray]] = {}  # block -> {trajectory: row}
        self._acc: Any = None
        self._folded = 0  # blocks 0 .. _folded-1 are in _acc

    # ------------------------------------------------------------------ subclass hooks
    def _validate_params(self) -> None:
        """Raise ValueError for bad parameters (default: accept)."""

    def _block(self, rows: np.ndarray) -> dict[str, np.ndarray]:  # pragma: no cover
        """Summary of one complete block from ``rows`` (b, S), a float64 C array of the
        block's trajectories in index order that nobody modifies (the summary may keep it);
        every field has a leading axis (scalars as (1,))."""
        raise NotImplementedError

    def _combine(self, acc: Any, summary: dict[str, np.ndarray]) -> Any:  # pragma: no cover
        """The accumulator after folding ``summary`` in; must not modify ``acc`` in place
        (merged partials may share it)."""
        raise NotImplementedError

    def _finish(self, acc: Any) -> dict[str, np.ndarray]:  # pragma: no cover
        raise NotImplementedError

    def _acc_to_arrays(self, acc: Any) -> dict[str, np.ndarray]:
        """The accumulator as arrays (default: it is already a dict of arrays)."""
        return dict(acc)

    def _acc_from_arrays(self, arrays: dict[str, np.ndarray]) -> Any:
        """The accumulator from arrays (default: the dict itself; the arrays may be read-only
        views into a checkpoint, never modified: see :meth:`_combine`)."""
        return {k: np.asarray(v) for k, v in arrays.items()}

    # ------------------------------------------------------------------ building
    @classmethod
    def from_chunk(
        cls, start: int, rows: np.ndarray, total: int, *, block: int = BLOCK, **params: float
    ) -> BlockedPartial:
        """The partial of trajectories [start, start + len(rows)) with series ``rows`` (n, S)."""
        part = cls(total, block=block, **params)
        part.add_rows(start, rows)
        return part

    @property
    def n_blocks(self) -> int:
        return n_blocks(self.total, self.block)

    def add_rows(self, start: int, rows: np.ndarray, *, copy: bool = True) -> None:
        """Add the series ``rows`` (n, S) of trajectories start .. start + n - 1.

        ``copy=False``: the caller hands ``rows`` over (a float64 C array it never modifies
        again), and the partial may keep views of it instead of copies."""
        rows = np.asarray(rows, dtype=np.float64)
        copy = copy or not rows.flags.c_contiguous
        if rows.ndim != 2:
            raise ValueError(f"rows must be (trajectories, samples), got shape {rows.shape}")
        start, stop = int(start), int(start) + rows.shape[0]
        if start < 0 or stop > self.total:
            raise ValueError(f"trajectories [{start}, {stop}) outside [0, {self.total})")
        b = start // self.block
        while b * self.block < stop:
            lo, hi = block_bounds(b, self.total, self.block)
            a, z = max(lo, start), min(hi, stop)
            if a == lo and z == hi:
                self._check_new(b)
                # a fresh copy (or the handed-over rows): _block sees a C array nobody modifies
                block_rows = rows[a - start : z - start]
                self._summaries[b] = self._block(np.array(block_rows) if copy else block_rows)
            else:
                for k in range(a, z):
                    self._add_pending(b, k, rows[k - start])
            b += 1
        self._advance()

    def _check_new(self, b: int) -> None:
        if b < self._folded or b in self._summaries or self._pending.get(b):
            raise ValueError(f"block {b} of {self.kind!r}: trajectories given twice")

    def _add_pending(self, b: int, k: int, row: np.ndarray) -> None:
        if b < self._folded or b in self._summaries:
            raise ValueError(f"trajectory {k} of {self.kind!r} given twice")
        pend = self._pending.setdefault(b, {})
        if k in pend:
            raise ValueError(f"trajectory {k} of {self.kind!r} given twice")
        pend[k] = np.array(row, dtype=np.float64)
        lo, hi = block_bounds(b, self.total, self.block)
        if len(pend) == hi - lo:
            del self._pending[b]
            self._summaries[b] = self._block(np.stack([pend[i] for i in range(lo, hi)]))

    def _advance(self) -> None:
        while self._folded in self._summaries:
            self._acc = self._combine(self._acc, self._summaries.pop(self._folded))
            self._folded += 1

    def _compatible(self, other: BlockedPartial) -> None:
        if type(other) is not type(self):
            raise TypeError(f"cannot merge {type(other).__name__} into {type(self).__name__}")
        if (other.total, other.block, other.params) != (self.total, self.block, self.params):
            raise ValueError(
                f"cannot merge partials of different runs: {(other.total, other.block)} "
                f"{other.params} vs {(self.total, self.block)} {self.params}"
            )

    def merge(self, other: BlockedPartial) -> BlockedPartial:
        """Add ``other`` (disjoint trajectories of the same reduction) to this partial, in
        place; returns self. ``other`` is not modified."""
        self._compatible(other)
        if other._folded:
            if (
                self._folded
                or any(b < other._folded for b in self._summaries)
                or any(b < other._folded for b in self._pending)
            ):
                raise ValueError(f"{self.kind!r}: blocks 0..{other._folded - 1} given twice")
            self._acc, self._folded = other._acc, other._folded
        for b, summary in other._summaries.items():
            self._check_new(b)
            self._summaries[b] = summary
        for b, pend in other._pending.items():
            for k, row in pend.items():
                self._add_pending(b, k, row)
        self._advance()
        return self

    @property
    def complete(self) -> bool:
        """Whether every trajectory of the run is in."""
        return self._folded == self.n_blocks

    def result(self) -> dict[str, np.ndarray]:
        """The finished reduction; raises ValueError while trajectories are missing."""
        if not self.complete:
            missing = self.n_blocks - self._folded
            raise ValueError(f"{self.kind!r}: {missing} of {self.n_blocks} blocks not complete")
        return self._finish(self._acc)

    # ------------------------------------------------------------------ serialisation
    def to_arrays(self) -> dict[str, np.ndarray]:
        """Plain numpy arrays (int64 / float64) that :meth:`from_arrays` turns back into this
        partial. Keys: ``kind`` (uint8 codes of the kind name), ``meta`` = [total, block,
        folded], ``params``, ``acc_<field>`` (accumulator, absent if nothing is folded),
        ``summary_blocks`` and ``summary_<field>`` / ``summary_len_<field>`` (blocks complete
        but not folded, concatenated along axis 0), ``pending_index`` and ``pending_rows``."""
        out: dict[str, np.ndarray] = {
            "kind": np.frombuffer(self.kind.encode(), dtype=np.uint8).copy(),
            "meta": np.array([self.total, self.block, self._folded], dtype=np.int64),
            "params": np.array([self.params[k] for k in self.param_names], dtype=np.float64),
        }
        if self._folded:
            for k, v in self._acc_to_arrays(self._acc).items():
                out[f"acc_{k}"] = np.asarray(v)
        blocks = sorted(self._summaries)
        out["summary_blocks"] = np.array(blocks, dtype=np.int64)
        if blocks:
            for field in self._summaries[blocks[0]]:
                parts = [np.atleast_1d(self._summaries[b][field]) for b in blocks]
                out[f"summary_{field}"] = joined(parts)
                out[f"summary_len_{field}"] = np.array([p.shape[0] for p in parts], np.int64)
        index = sorted((k, b) for b, pend in self._pending.items() for k in pend)
        out["pending_index"] = np.array([k for k, _ in index], dtype=np.int64)
        rows = [self._pending[b][k] for k, b in index]
        out["pending_rows"] = np.stack(rows) if rows else np.zeros((0, 0))
        return out

    @staticmethod
    def from_arrays(arrays: dict[str, np.ndarray]) -> BlockedPartial:
        """The partial that :meth:`to_arrays` gave (of any registered kind)."""
        kind = np.asarray(arrays["kind"], dtype=np.uint8).tobytes().decode()
        cls = PARTIAL_KINDS[kind]
        total, block, folded = (int(x) for x in np.asarray(arrays["meta"]))
        params = dict(zip(cls.param_names, np.asarray(arrays["params"]).tolist(), strict=True))
        part = cls(total, block=block, **params)
        if folded:
            acc = {k[4:]: np.asarray(v) for k, v in arrays.items() if k.startswith("acc_")}
            part._acc, part._folded = part._acc_from_arrays(acc), folded
        blocks = [int(b) for b in np.asarray(arrays["summary_blocks"])]
        fields = [
            k[8:]
            for k in arrays
            if k.startswith("summary_") and not k.startswith(("summary_len_", "summary_blocks"))
        ]
        for field in fields:
            data = np.asarray(arrays[f"summary_{field}"])
            ends = np.cumsum(np.asarray(arrays[f"summary_len_{field}"]))
            for b, piece in zip(blocks, np.split(data, ends[:-1]), strict=True):
                part._summaries.setdefault(b, {})[field] = piece  # a view, never modified
        for k, row in zip(
            np.asarray(arrays["pending_index"]).tolist(),
            np.asarray(arrays["pending_rows"]),
            strict=False,
        ):
            part._add_pending(int(k) // block, int(k), row)
        part._advance()
        return part

    @property
    def nbytes(self) -> int:
        """Bytes of :meth:`to_arrays` (what a checkpoint stores), counted without copying."""
        acc: list[np.ndarray] = []
        if self._folded:
            acc = list(self._acc.values()) if isinstance(self._acc, dict) else list(self._acc)
        summaries = [np.atleast_1d(a) for s in self._summaries.values() for a in s.values()]
        fields = len(next(iter(self._summaries.values()), ()))
        rows = [r for p in self._pending.values() for r in p.values()]
        small = len(self.kind) + 8 * (3 + len(self.params))  # kind, meta, params
        small += 8 * len(self._summaries) * (1 + fields) + 8 * len(rows)  # blocks, lens, index
        return int(small + sum(a.nbytes for a in (*acc, *summaries, *rows)))

    def __repr__(self) -> str:
        return (
            f"{type(self).__name__}(total={self.total}, block={self.block}, params={self.params},"
            f" folded={self._folded}, summaries={sorted(self._summaries)},"
            f" pending={ {b: len(p) for b, p in self._pending.items()} })"
        )
