"""Quasi-static discrete-dipole approximation (DDA) for an arbitrary voxelised body: an
independent polarizability solver used to check the closed forms and the multipole solver.

The body is replaced by point dipoles on a cubic lattice of spacing d (the cells whose centres
lie inside it), each with the Clausius-Mossotti polarizability of its cell (the k -> 0 limit of
the lattice-dispersion relation; B. T. Draine and P. J. Flatau, J. Opt. Soc. Am. A 11, 1491
(1994), Sec. 2; E. M. Purcell and C. R. Pennypacker, Astrophys. J. 186, 705 (1973)),

    a_cell = 3 eps0 d^3 (eps - 1) / (eps + 2),   p_i = a_cell (E0 + sum_j G_ij p_j),
    G_ij = (3 r r^T - r^2 1) / (4 pi eps0 r^5)  (static dipole field, r = x_i - x_j).

The sum is a discrete convolution, applied with zero-padded FFTs (Goodman, Draine & Flatau, Opt.
Lett. 16, 1198 (1991)); the symmetric positive-definite system is solved by conjugate gradients.
The polarizability is ``alpha = sum_i p_i / E0``. Following Draine & Flatau the lattice is
rescaled so that the dipoles fill the true volume (N d'^3 = V; in the static limit this
multiplies alpha by V / (N d^3)). The remaining error falls roughly like d (the staircase
surface) with an irregular part; :func:`dda_extrapolated` fits alpha(h) = alpha_0 + c h over
several resolutions, h = (V / N)^(1/3) / (size), and returns alpha_0.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from scipy.fft import irfftn, next_fast_len, rfftn
from scipy.sparse.linalg import LinearOperator, cg

from .. import constants as sc

__all__ = ["DDAResult", "dda_polarizability", "dda_extrapolated", "voxelize"]


def voxelize(
    inside: Callable[[np.ndarray, np.ndarray, np.ndarray], np.ndarray],
    lower,
    upper,
    spacing: float,
    offset=(0.0, 0.0, 0.0),
) -> np.ndarray:
    """Boolean mask of the cells (spacing ``spacing``) of the box [lower, upper] whose centres
    satisfy ``inside(x, y, z)``. The box is centred on its midpoint with a whole number of cells
    per side (plus one), the lattice shifted by ``offset`` (in cells, each in [-1/2, 1/2])."""
    lower = np.asarray(lower, dtype=float)
    upper = np.asarray(upper, dtype=float)
    mid = 0.5 * (lower + upper)
    n = np.maximum(1, np.ceil((upper - lower) / spacing - 1e-9).astype(int)) + 1
    axes = [mid[k] + (np.arange(n[k]) - (n[k] - 1) / 2.0 + offset[k]) * spacing for k in range(3)]
    x, y, z = np.meshgrid(*axes, indexing="ij")
    return np.asarray(inside(x, y, z), dtype=bool)


def _padded(shape: tuple[int, ...]) -> tuple[int, ...]:
    """Zero-padded FFT sizes >= 2 s - 1 (no wrap-around of separations), fast lengths."""
    return tuple(next_fast_len(2 * s - 1, real=True) for s in shape)


def _kernel_ffts(shape: tuple[int, int, int], spacing: float) -> dict[tuple[int, int], np.ndarray]:
    padded = _padded(shape)
    # signed separations on the periodic padded grid: 0..s-1 and -(p-s)..-1
    coords = [
        np.where(np.arange(p) < p // 2 + 1, np.arange(p), np.arange(p) - p) * spacing
        for p in padded
    ]
    x = np.meshgrid(*coords, indexing="ij")
    r2 = x[0] ** 2 + x[1] ** 2 + x[2] ** 2
    r2[0, 0, 0] = 1.0
    r5 = r2**2.5
    out: dict[tuple[int, int], np.ndarray] = {}
    for a in range(3):
        for b in range(a, 3):
            g = 3.0 * x[a] * x[b] / r5 - (r2 / r5 if a == b else 0.0)
            g[0, 0, 0] = 0.0
            out[(a, b)] = out[(b, a)] = rfftn(g, axes=(0, 1, 2), workers=-1)
    return out


@dataclass(frozen=True)
class DDAResult:
    """``tensor`` (C m^2/V, volume-corrected), number of dipoles, CG iterations (all fields)."""

    tensor: np.ndarray
    dipoles: int
    iterations: int


def dda_polarizability(
    mask: np.ndarray, spacing: float, permittivity: float, volume: float | None = None
) -> DDAResult:
    """Static DDA polarizability (C m^2/V) of the occupied cells of ``mask`` (lattice spacing in
    m, real ``permittivity`` > 1). ``volume`` (m^3), when given, rescales to N d^3 = volume."""
    mask = np.asarray(mask, dtype=bool)
    shape = mask.shape
    idx = np.flatnonzero(mask.ravel())
    n = idx.size
    if n == 0:
        raise ValueError("mask holds no cells")
    # units inside: 4 pi eps0 = 1
    a_cell = 3.0 / (4.0 * math.pi) * spacing**3 * (permittivity - 1.0) / (permittivity + 2.0)
    kern = _kernel_ffts(shape, spacing)
    padded = _padded(shape)
    flat = int(np.prod(shape))

    def field(p: np.ndarray) -> np.ndarray:
        spectra = []
        for c in range(3):
            tmp = np.zeros(flat)
            tmp[idx] = p[c]
            full = np.zeros(padded)
            full[: shape[0], : shape[1], : shape[2]] = tmp.reshape(shape)
            spectra.append(rfftn(full, workers=-1))
        out = np.empty((3, n))
        for a in range(3):
            acc = kern[(a, 0)] * spectra[0] + kern[(a, 1)] * spectra[1] + kern[(a, 2)] * spectra[2]
            e = irfftn(acc, s=padded, axes=(0, 1, 2), workers=-1)
            out[a] = e[: shape[0], : shape[1], : shape[2]].ravel()[idx]
        return out

    def matvec(x: np.ndarray) -> np.ndarray:
        p = x.reshape(3, n)
        return (p / a_cell - field(p)).ravel()

    op = LinearOperator((3 * n, 3 * n), matvec=matvec, dtype=float)
    tensor = np.zeros((3, 3))
    iterations = 0
    for k in range(3):
        b = np.zeros((3, n))
        b[k] = 1.0
        count = [0]

        def tick(_xk, count=count) -> None:
            count[0] += 1

        sol, info = cg(op, b.ravel(), rtol=1e-9, maxiter=2000, callback=tick)
        if info != 0:
            raise RuntimeError(f"DDA conjugate gradients did not converge (info={info})")
        iterations += count[0]
        tensor[:, k] = sol.reshape(3, n).sum(axis=1)
    tensor = 0.5 * (tensor + tensor.T) * 4.0 * math.pi * sc.epsilon_0
    if volume is not None:
        tensor *= volume / (n * spacing**3)
    return DDAResult(tensor=tensor, dipoles=n, iterations=iterations)


def dda_extrapolated(
    inside: Callable[[np.ndarray, np.ndarray, np.ndarray], np.ndarray],
    lower,
    upper,
    volume: float,
    permittivity: float,
    cells_across: tuple[int, ...] = (12, 16, 20, 24),
) -> tuple[np.ndarray, list[tuple[float, np.ndarray]]]:
    """alpha_0 (C m^2/V) from a least-squares fit alpha(h) = alpha_0 + c h over DDA solutions
    with ``cells_across`` cells along the largest extent of the box (h = 1 / cells_across).
    Returns (alpha_0, [(h, alpha(h)), ...])."""
    size = float(np.max(np.asarray(upper, float) - np.asarray(lower, float)))
    runs = []
    for n in cells_across:
        d = size / n
        res = dda_polarizability(voxelize(inside, lower, upper, d), d, permittivity, volume)
        runs.append((1.0 / n, res.tensor))
    h = np.array([r[0] for r in runs])
    a = np.array([r[1] for r in runs]).reshape(len(runs), 9)
    design = np.vstack([np.ones_like(h), h]).T
    coef, *_ = np.linalg.lstsq(design, a, rcond=None)
    return coef[0].reshape(3, 3), runs
