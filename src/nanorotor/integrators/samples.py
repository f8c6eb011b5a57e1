"""Compiled passes over samples: energy and clip count in one pass over (n, L); Welford's
mean and M2 over trajectories for the ``[output] statistics``.

The formulas are those of :func:`nanorotor.state.energy_vector` (epsilon without cancellation)
and of the kernel's measured signal (``feedback.compiled.g_signal``: q q' = L.(n x g)/I_x); tests
check both against the numpy versions.
"""

from __future__ import annotations

import math
import mmap

import numpy as np
from numba import njit, prange

from .. import constants as sc
from ..feedback.compiled import g_signal, kernel_form
from ..feedback.signals import MeasuredSignal, parse_signal
from . import compile_target  # noqa: F401  (numba's CPU target, before any compile)

__all__ = ["energy_and_clips", "welford_columns", "slab_quantiles", "empty_small_pages"]

#: arrays from this many bytes get memory of their own with small pages (empty_small_pages)
_SMALL_PAGES_FROM = 1 << 22


def empty_small_pages(shape: tuple[int, ...]) -> np.ndarray:
    """``numpy.empty(shape)`` (float64), for an array that is kept: from 4 MiB on, in an
    anonymous mapping of its own advised against transparent huge pages (Linux).

    numpy advises huge pages for large arrays; where the kernel then compacts memory on the
    first touch it is slow: on this project's 2-core VM (THP "madvise", defrag "madvise")
    16 MiB arrays that are kept took 34 ms to touch first against 6.2 ms with small pages
    (median of 47), and the energy pass of a 256 x 8,001 chunk in a reducing run 39-48 ms
    against 27 ms with this function. Freed arrays are reused by the allocator and do not pay
    it again; the reductions keep every chunk's energies, so each chunk paid it. Elsewhere
    (no madvise, not Linux) plain ``numpy.empty``."""
    nbytes = 8 * math.prod(shape)
    advice = getattr(mmap, "MADV_NOHUGEPAGE", None)
    if nbytes < _SMALL_PAGES_FROM or advice is None:
        return np.empty(shape)
    region = mmap.mmap(-1, nbytes)
    try:
        region.madvise(advice)
    except OSError:
        pass
    return np.frombuffer(region, dtype=np.float64).reshape(shape)


@njit(cache=True, parallel=True)
def _energy_clips(n, L, inv_ix, depth, c2, s2, inv_kb, w, det, active, chir2, out_e, out_clip):
    N, S = n.shape[0], n.shape[1]
    wpy = w[0]
    wpz = w[1]
    wxi = w[2]
    weta = w[3]
    for i in prange(N):  # trajectories are independent: the same numbers on any threads
        count = 0
        for s in range(S):
            x, y, z = n[i, s, 0], n[i, s, 1], n[i, s, 2]
            lx, ly, lz = L[i, s, 0], L[i, s, 1], L[i, s, 2]
            cx = ly * z - lz * y
            cy = lz * x - lx * z
            cz = lx * y - ly * x
            norm2 = x * x + y * y + z * z
            total = (cx * cx + cy * cy + cz * cz) * (0.5 * inv_ix) + depth * (
                (c2 - s2) * y * y + c2 * z * z
            )
            out_e[i, s] = total / norm2 * inv_kb
            if active:
                gx, gy, gz = g_signal(x, y, z, wpy, wpz, wxi, weta, det)
                qq = inv_ix * (
                    lx * (y * gz - z * gy) + ly * (z * gx - x * gz) + lz * (x * gy - y * gx)
                )
                if 1.0 + chir2[s] * qq < 0.0:
                    count += 1
        out_clip[i] = count


def energy_and_clips(
    n: np.ndarray,
    L: np.ndarray,
    *,
    inertia_perp: float,
    depth: float,
    ellipticity: float,
    signal: MeasuredSignal | str | None = None,
    chi_r2: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """(epsilon (N, S) in K, clip counts (N,)) of samples n, L (N, S, 3).

    The clip count is the number of samples with 1 + chi R^2 q q' < 0; ``chi_r2`` (S,) is
    chi(t_s) R^2 (m^2 s/m^2 = s) and ``signal`` (an object of nanorotor.feedback.signals or a
    name) the measured signal (None: no feedback, no counting).
    """
    n = np.ascontiguousarray(n, dtype=np.float64)
    L = np.ascontiguousarray(L, dtype=np.float64)
    N, S = n.shape[0], n.shape[1]
    w, det, active = kernel_form(parse_signal(signal) if isinstance(signal, str) else signal)
    chir2 = np.zeros(S) if chi_r2 is None else np.ascontiguousarray(chi_r2, dtype=np.float64)
    c2, s2 = np.cos(ellipticity) ** 2, np.sin(ellipticity) ** 2
    out_e = empty_small_pages((N, S))  # kept by the reductions: cheap first touch
    out_clip = np.zeros(N, dtype=np.int64)
    _energy_clips(
        n,
        L,
        1.0 / inertia_perp,
        depth,
        c2,
        s2,
        1.0 / sc.k,
        w,
        det,
        active,
        chir2,
        out_e,
        out_clip,
    )
    return out_e, out_clip


@njit(cache=True, error_model="numpy")
def _welford_columns(rows, mean, m2):
    # rows outer, columns inner: contiguous, vectorised (numpy's error model: no division
    # checks); per column the operations and their order are those of statistics.welford
    n, S = rows.shape
    for s in range(S):
        mean[s] = rows[0, s]
        m2[s] = 0.0
    for i in range(1, n):
        count = float(i + 1)
        row = rows[i]
        for s in range(S):
            x = row[s]
            delta = x - mean[s]
            m = mean[s] + delta / count
            mean[s] = m
            m2[s] = m2[s] + delta * (x - m)


def welford_columns(rows: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(mean (S,), M2 (S,)) of ``rows`` (n >= 1, S) by Welford's update over the rows in order:
    compiled, the same operations in the same order per column as
    :func:`nanorotor.outputs.statistics.welford` (bitwise equal; tested)."""
    rows = np.ascontiguousarray(rows, dtype=np.float64)
    mean, m2 = np.empty(rows.shape[1]), np.empty(rows.shape[1])
    _welford_columns(rows, mean, m2)
    return mean, m2


@njit(cache=True, nogil=True, error_model="numpy")
def _slab_order_statistics(s, ranks, first, last, stats, has_nan):
    """stats[t, r] = the ranks[r]-th smallest of s[t] (s: (T, N) C array, one row per time),
    exactly; has_nan[t] = whether s[t] holds a NaN (its stats are then not set).

    ranks: sorted distinct ranks, in G groups of consecutive ranks (group g: ranks[first[g]]
    .. ranks[last[g]]), each with one bracket. The first row, and any row whose brackets do
    not hold, is sorted. Every other row is scanned against brackets [lo, hi] around the
    previous row's order statistics: a first pass counts the values below and inside each
    bracket (branch-free, vectorised); the bracket holds when below <= its first rank and
    below + inside > its last rank, and then a second pass collects the values inside, whose
    sorted order gives the order statistics (rank k is the (k - below)-th of them)."""
    T, N = s.shape
    R = ranks.shape[0]
    G = first.shape[0]
    width = np.zeros(R)
    buf = np.empty(N)
    previous = False  # whether stats[t - 1] holds
    for t in range(T):
        x = s[t]
        done = False
        if previous:
            nan = 0
            for i in range(N):
                nan += x[i] != x[i]
            if nan:
                has_nan[t] = True
                previous = False
                continue
            done = True
            for g in range(G):
                r0, r1 = first[g], last[g]
                k0, k1 = ranks[r0], ranks[r1]
                held = False
                for attempt in range(4):  # a bracket that misses is widened 8x, then 64x, ...
                    f = 8.0**attempt
                    a = stats[t - 1, r0] - f * width[r0]
                    b = stats[t - 1, r1] + f * width[r1]
                    below = 0
                    inside = 0
                    for i in range(N):
                        v = x[i]
                        below += v < a
                        inside += (v >= a) & (v <= b)
                    if below <= k0 and below + inside > k1:
                        held = True
                        break
                if not held:
                    done = False
                    break
                m = 0
                for i in range(N):
                    v = x[i]
                    if v >= a and v <= b:
                        buf[m] = v
                        m += 1
                sel = np.sort(buf[:m])
                for k in range(r0, r1 + 1):
                    stats[t, k] = sel[ranks[k] - below]
        if not done:
            xs = np.sort(x)
            if xs[N - 1] != xs[N - 1]:  # NaN sorts last
                has_nan[t] = True
                previous = False
                continue
            for r in range(R):
                stats[t, r] = xs[ranks[r]]
        # the next bracket's half-width: 4 times this step's change, or 0.8 of the last
        # half-width if that is more (a running maximum that decays), at least 1e-9 of the
        # value; 4x wider after the row had to be sorted
        for r in range(R):
            step = 4.0 * abs(stats[t, r] - stats[t - 1, r]) if previous else 0.0
            width[r] = max(step, 0.8 * width[r], 1e-9 * abs(stats[t, r]) + 1e-300)
            if previous and not done:
                width[r] *= 4.0
        previous = True


def slab_quantiles(s: np.ndarray, levels) -> np.ndarray:
    """numpy.quantile(s, levels, axis=1) (default "linear" method), bitwise up to the sign of
    a zero (numpy's selection orders -0.0 and 0.0 as it meets them), for a slab s
    (T, N) of T sample times x N trajectories: (len(levels), T).

    The order statistics come from :func:`_slab_order_statistics` (exact; one pass per row
    instead of a selection); the interpolation is numpy's own (``_lerp``: a + (b - a) g, and
    b - (b - a)(1 - g) where g >= 0.5, with numpy's indexes and g); rows with a NaN are left
    to numpy.quantile itself. Releases the GIL (threads may run slabs side by side)."""
    s = np.ascontiguousarray(s, dtype=np.float64)
    T, N = s.shape
    q = np.asanyarray(levels, dtype=np.float64)
    # numpy's virtual indexes, neighbours (the last value above the range) and gamma
    virtual = (N - 1) * q
    prev = np.floor(virtual)
    nxt = prev + 1
    above = virtual >= N - 1
    prev[above] = -1
    nxt[above] = -1
    prev = prev.astype(np.intp)
    nxt = nxt.astype(np.intp)
    gamma = np.asanyarray(virtual - prev, dtype=virtual.dtype)
    prev_rank, next_rank = prev % N, nxt % N
    ranks = np.unique(np.concatenate([prev_rank, next_rank])).astype(np.int64)
    starts = [0] + [r for r in range(1, len(ranks)) if ranks[r] != ranks[r - 1] + 1]
    first = np.array(starts, dtype=np.int64)  # consecutive ranks share a bracket
    last = np.array([*starts[1:], len(ranks)], dtype=np.int64) - 1
    stats = np.empty((T, len(ranks)))
    has_nan = np.zeros(T, dtype=np.bool_)
    _slab_order_statistics(s, ranks, first, last, stats, has_nan)
    a = stats[:, np.searchsorted(ranks, prev_rank)].T  # (Q, T)
    b = stats[:, np.searchsorted(ranks, next_rank)].T
    g = gamma[:, None]
    diff = b - a
    out = a + diff * g
    np.subtract(b, diff * (1 - g), out=out, where=np.broadcast_to(g >= 0.5, out.shape))
    for t in np.flatnonzero(has_nan):
        out[:, t] = np.quantile(s[t], q)
    return out
