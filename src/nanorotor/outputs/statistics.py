"""Statistics over trajectories at every sample time: mean, standard deviation, quantiles.

Mean and standard deviation (ddof = 1): within each canonical block (:mod:`.reduction`) a
Welford pass over its trajectories in index order; blocks folded in index order with the
pairwise update of Chan, Golub & LeVeque (1979),

    n = n_a + n_b,  d = m_b - m_a,  m = m_a + d n_b / n,  M2 = M2_a + M2_b + d^2 n_a n_b / n,

std = sqrt(M2 / (n - 1)). The float operations depend only on the data, never on the chunking,
so the results are bitwise reproducible; they differ from numpy's pairwise sums by rounding
only (relative ~1e-15 for data whose mean is not small against its spread; tested to 1e-12).

Quantiles (5 %, 50 %, 95 %) are **exact**: the partial keeps the rows of the variable and the
finished reduction is ``numpy.quantile(..., QUANTILES)`` (default "linear" method) over the
trajectories -- bitwise the numpy result on the full (N, S) array up to the sign of a zero
(numpy orders -0.0 and 0.0 arbitrarily; energies are not negative), computed over slabs of 256
sample times on threads, each by :func:`nanorotor.integrators.samples.slab_quantiles` (the
order statistics of a sample time found by one bracketed pass around those of the previous
sample time, checked by counting, sorted where the check fails; numpy's interpolation).

Why exact rather than a mergeable histogram: integer counts would merge exactly in any order,
but at relative resolution eps it needs ~log2(max/min)/eps bins per sample time, and a chunk
of n trajectories occupies at most n of them at a key and a count each, so the checkpoints
save nothing unless n >> bins; merged, for 12,000 thermal (exponential) energies at bin width
2^-7 (error <= 0.4 %) 1,215 bins per sample time are occupied (measured): 5x less than the
rows, for an error in the plotted numbers.

The cost of exactness: N x S x 8 bytes per quantile variable, in the chunk checkpoints (each
chunk stores its own rows) and in memory once merged (for the Fig. 3(d) workload, 12,000 x
8,001 samples: 768 MB for ``energy``, and ~4 s for the final quantile pass). Mean and std cost
(2 S + 1) x 8 bytes per block in the checkpoints (1/32 of the rows at BLOCK = 64) and O(S)
once merged.
"""

from __future__ import annotations

import os
from concurrent.futures import ThreadPoolExecutor
from typing import Any

import numpy as np

from .reduction import BlockedPartial, joined, register

__all__ = ["QUANTILES", "MomentsPartial", "QuantilePartial", "welford", "chan_merge"]

#: quantile levels of ``<var>_quantile``
QUANTILES: tuple[float, ...] = (0.05, 0.5, 0.95)


def welford(rows: np.ndarray) -> tuple[int, np.ndarray, np.ndarray]:
    """(count, mean (S,), M2 (S,)) of ``rows`` (n, S) by Welford's update over the rows in order.

    M2 is the sum of squared deviations from the mean (units of the data squared).
    """
    rows = np.asarray(rows, dtype=np.float64)
    mean = rows[0].copy()
    m2 = np.zeros_like(mean)
    for i in range(1, rows.shape[0]):
        x = rows[i]
        delta = x - mean
        mean = mean + delta / (i + 1)
        m2 = m2 + delta * (x - mean)
    return rows.shape[0], mean, m2


def chan_merge(
    a: tuple[int, np.ndarray, np.ndarray], b: tuple[int, np.ndarray, np.ndarray]
) -> tuple[int, np.ndarray, np.ndarray]:
    """(count, mean, M2) of the union of two disjoint sets (Chan et al.'s pairwise formula)."""
    na, ma, m2a = a
    nb, mb, m2b = b
    n = na + nb
    delta = mb - ma
    mean = ma + delta * (nb / n)
    m2 = m2a + m2b + delta * delta * (na * nb / n)
    return n, mean, m2


@register
class MomentsPartial(BlockedPartial):
    """Mean and standard deviation (ddof = 1) over trajectories at each sample time.

    ``result()``: {"mean": (S,), "std": (S,)} in the variable's units (std NaN for N = 1).
    """

    kind = "moments"

    def _block(self, rows: np.ndarray) -> dict[str, np.ndarray]:
        # the compiled twin of welford() (bitwise equal; tested), imported here so that
        # nanorotor.outputs loads numba only when a run reduces
        from ..integrators.samples import welford_columns

        mean, m2 = welford_columns(rows)
        return {"count": np.array([rows.shape[0]], dtype=np.int64), "mean": mean, "m2": m2}

    def _combine(self, acc: Any, summary: dict[str, np.ndarray]) -> Any:
        new = (int(summary["count"][0]), summary["mean"], summary["m2"])
        if acc is None:
            return {"count": np.array([new[0]], dtype=np.int64), "mean": new[1], "m2": new[2]}
        n, mean, m2 = chan_merge((int(acc["count"][0]), acc["mean"], acc["m2"]), new)
        return {"count": np.array([n], dtype=np.int64), "mean": mean, "m2": m2}

    def _finish(self, acc: Any) -> dict[str, np.ndarray]:
        n = int(acc["count"][0])
        with np.errstate(invalid="ignore", divide="ignore"):
            std = np.sqrt(acc["m2"] / (n - 1)) if n > 1 else np.full_like(acc["m2"], np.nan)
        return {"mean": acc["mean"], "std": std}


@register
class QuantilePartial(BlockedPartial):
    """Exact quantiles :data:`QUANTILES` over trajectories at each sample time.

    Keeps the rows (N x S x 8 bytes once complete). ``result()``: {"quantile": (3, S)}, equal
    bitwise to ``numpy.quantile(all_rows, QUANTILES, axis=0)`` up to the sign of a zero.
    """

    kind = "quantile"

    def _block(self, rows: np.ndarray) -> dict[str, np.ndarray]:
        return {"rows": rows}

    def _combine(self, acc: Any, summary: dict[str, np.ndarray]) -> Any:
        return [*(acc or []), summary["rows"]]

    def _acc_to_arrays(self, acc: Any) -> dict[str, np.ndarray]:
        return {"rows": joined(acc)}

    def _acc_from_arrays(self, arrays: dict[str, np.ndarray]) -> Any:
        return [np.asarray(arrays["rows"])]

    #: sample times per slab of the final quantile pass (memory N x SLAB x 8 bytes a thread)
    SLAB = 256

    def _finish(self, acc: Any) -> dict[str, np.ndarray]:
        # numpy.quantile's numbers over contiguous (times, trajectories) slabs built from the
        # blocks, without a second copy of all rows: the order statistics of each sample time
        # by one bracketed pass (samples.slab_quantiles; exact, 2.6x faster than numpy's
        # selection on the Fig. 3(d) energies) and numpy's interpolation -- bitwise
        # numpy.quantile over axis 0 of the (N, S) array (tested). The slabs are independent
        # and release the GIL, so they run on threads: the same numbers for any thread count.
        from ..integrators.samples import slab_quantiles  # compiled: loaded when used

        n_times = acc[0].shape[1]
        out = np.empty((len(QUANTILES), n_times))

        def slab(j: int) -> None:
            jj = min(n_times, j + self.SLAB)
            s, lo = np.empty((jj - j, self.total)), 0
            for rows in acc:
                # assigned through the transposed target, numpy copies along the rows'
                # memory (2.6x faster than assigning rows.T, which strides through pages)
                s[:, lo : lo + rows.shape[0]].T[...] = rows[:, j:jj]
                lo += rows.shape[0]
            out[:, j:jj] = slab_quantiles(s, QUANTILES)

        starts = range(0, n_times, self.SLAB)
        threads = min(len(starts), _threads())
        if threads > 1:
            with ThreadPoolExecutor(threads) as pool:
                list(pool.map(slab, starts))
        else:
            for j in starts:
                slab(j)
        return {"quantile": out}


def _threads() -> int:
    """Threads of the quantile pass: the CPUs this process may use (at most 8)."""
    try:
        return max(1, min(8, len(os.sched_getaffinity(0))))
    except AttributeError:  # not on Linux
        return max(1, min(8, os.cpu_count() or 1))
