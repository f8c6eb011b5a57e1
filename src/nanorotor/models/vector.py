"""Equations of motion in vector form (PHYSICS.md Sec. 2): no trigonometry, no singularities.

    n' = (L x n) / I_x,     L' = m(t) n x F(n),     F = -grad U = 2A (cos^2 th n_x, sin^2 th n_y, 0)

with m(t) = max(0, 1 + chi(t) R^2 q q') the feedback modulation (Eqs. 20-21; within
``Feedback.clip_bounds()``: max_modulation, clip_modulation). State y = (n, L).
"""

from __future__ import annotations

import math

import numpy as np

from ..system import System

__all__ = ["torque", "axis_rate", "rhs", "make_rhs"]


def torque(n: np.ndarray, depth: float, ellipticity: float) -> np.ndarray:
    """Unmodulated optical torque n x (-grad U) (N m) for axes n (..., 3)."""
    n = np.asarray(n, dtype=float)
    c2, s2 = math.cos(ellipticity) ** 2, math.sin(ellipticity) ** 2
    force = np.stack([2 * depth * c2 * n[..., 0], 2 * depth * s2 * n[..., 1], 0 * n[..., 2]], -1)
    return np.cross(n, force)


def axis_rate(n: np.ndarray, L: np.ndarray, inertia_perp: float) -> np.ndarray:
    """n' = (L x n) / I_x (1/s)."""
    n, L = np.asarray(n, dtype=float), np.asarray(L, dtype=float)
    out = np.empty(np.broadcast_shapes(n.shape, L.shape))
    out[..., 0] = L[..., 1] * n[..., 2] - L[..., 2] * n[..., 1]
    out[..., 1] = L[..., 2] * n[..., 0] - L[..., 0] * n[..., 2]
    out[..., 2] = L[..., 0] * n[..., 1] - L[..., 1] * n[..., 0]
    out /= inertia_perp
    return out


def rhs(t: float, y: np.ndarray, system: System) -> np.ndarray:
    """d/dt (n, L) for a single state y = (n_x, n_y, n_z, L_x, L_y, L_z)."""
    n, L = y[:3], y[3:]
    ndot = axis_rate(n, L, system.inertia_perp)
    m = 1.0
    fb = system.feedback
    if fb.active:
        chi = float(fb.strength_at(t))
        lo, hi = fb.clip_bounds()
        m = min(max(1.0 + chi * system.feedback_length**2 * float(fb.product(n, ndot)), lo), hi)
    Ldot = m * torque(n, system.depth, system.ellipticity)
    return np.concatenate([ndot, Ldot])


def make_rhs(system: System):
    """A fast closure f(t, y) for scipy, specialised to the system (no attribute lookups)."""
    I_x = system.inertia_perp
    A = system.depth
    c2 = math.cos(system.ellipticity) ** 2
    s2 = math.sin(system.ellipticity) ** 2
    R2 = system.feedback_length**2
    fb = system.feedback
    active = fb.active
    qq_of = fb.measured.scalar_product()
    times, values = fb.strength_table()
    lo, hi = fb.clip_bounds()

    def f(t: float, y: np.ndarray) -> np.ndarray:
        nx, ny, nz, Lx, Ly, Lz = y
        dx = (Ly * nz - Lz * ny) / I_x
        dy = (Lz * nx - Lx * nz) / I_x
        dz = (Lx * ny - Ly * nx) / I_x
        m = 1.0
        if active:
            qq = qq_of(nx, ny, nz, dx, dy, dz)
            i = int(np.searchsorted(times, t, side="right")) - 1
            m = min(max(1.0 + values[max(i, 0)] * R2 * qq, lo), hi)
        Fx, Fy = 2 * A * c2 * nx * m, 2 * A * s2 * ny * m
        # n x F with F_z = 0
        return np.array([dx, dy, dz, -nz * Fy, nz * Fx, nx * Fy - ny * Fx])

    return f
