"""The exact sub-flows of the splitting (numba; inlined into the kernel).

* **drift** D(h): free symmetric-top motion, L constant, n rotated about L by the angle |L| h / I_x
  (Rodrigues formula written with the even functions sin(p)/p and (1 - cos p)/p^2 of p^2 = |u|^2,
  u = L h / I_x, so that small angles need no sqrt/sin/cos);
* **kick** K(h): n fixed. Every signal is q q' = g(n).n' = L.(n x g)/I_x
  (nanorotor.feedback.signals), so s = 1 + chi R^2 q q' = 1 + c.L is affine in L and
  ds/dt = (c.tau) s with tau = n x F. Hence s(t) = s0 exp(k t), k = c.tau, and
  L(h) = L0 + tau s0 (exp(k h) - 1)/k, exactly. s keeps its sign during the kick, so the clip
  m = max(0, s) is exact as well: when s0 <= 0 the kick applies no torque (unclipped, with
  m_lo < 0, the same formula holds for s0 < 0).

Both flows conserve |n| and L.n exactly (docs/integrator.md).
"""

from __future__ import annotations

import math

from numba import njit

from ..feedback.compiled import g_signal
from . import compile_target  # noqa: F401  (numba's CPU target, before any compile)

__all__ = ["SERIES_P2", "drift", "rotate_series", "kick_series", "kick_exact"]

#: rotation angles p with p^2 below this use the series of rotate_series (p < 1/4 rad; at
#: 300 K and 10 steps per period p is ~0.03); larger ones are redone with sin/cos (drift)
SERIES_P2 = 0.0625

_FM = True  # fastmath: the flows have no cancellation-sensitive code paths


@njit(cache=True, fastmath=_FM, inline="always")
def drift(nx, ny, nz, Lx, Ly, Lz, c):
    """Rotate n about L by the angle |L| c (c = h / I_x): exact free motion (scalar, any angle)."""
    ux = Lx * c
    uy = Ly * c
    uz = Lz * c
    p2 = ux * ux + uy * uy + uz * uz
    if p2 < SERIES_P2:
        s1, s2 = _rotation_factors_series(p2)
    else:
        p = math.sqrt(p2)
        s1 = math.sin(p) / p
        sh = math.sin(0.5 * p)
        s2 = 2.0 * sh * sh / p2
    return _rodrigues(nx, ny, nz, ux, uy, uz, p2, s1, s2)


@njit(cache=True, fastmath=_FM, inline="always")
def _rotation_factors_series(p2):
    """(sin p / p, (1 - cos p) / p^2) by their Taylor series in p2 = p^2 (error < 1e-17 for
    p2 < SERIES_P2, i.e. p < 1/4)."""
    s1 = 1.0 + p2 * (
        -1.0 / 6.0
        + p2
        * (
            1.0 / 120.0
            + p2
            * (-1.0 / 5040.0 + p2 * (1.0 / 362880.0 + p2 * (-1.0 / 39916800.0 + p2 / 6227020800.0)))
        )
    )
    s2 = 0.5 + p2 * (
        -1.0 / 24.0
        + p2
        * (
            1.0 / 720.0
            + p2
            * (
                -1.0 / 40320.0
                + p2 * (1.0 / 3628800.0 + p2 * (-1.0 / 479001600.0 + p2 / 87178291200.0))
            )
        )
    )
    return s1, s2


@njit(cache=True, fastmath=_FM, inline="always")
def _rodrigues(x, y, z, ux, uy, uz, p2, s1, s2):
    """n rotated about u (|u|^2 = p2) given s1 = sin p / p, s2 = (1 - cos p)/p^2:
    n + s1 (u x n) + s2 (u (u.n) - n p2)."""
    cx = uy * z - uz * y
    cy = uz * x - ux * z
    cz = ux * y - uy * x
    un = ux * x + uy * y + uz * z
    return (
        x + s1 * cx + s2 * (ux * un - x * p2),
        y + s1 * cy + s2 * (uy * un - y * p2),
        z + s1 * cz + s2 * (uz * un - z * p2),
    )


@njit(cache=True, fastmath=_FM, inline="always")
def rotate_series(x, y, z, ux, uy, uz, p2):
    """n rotated about u by |u| = sqrt(p2) < 1/4 (the kernel's common path)."""
    s1, s2 = _rotation_factors_series(p2)
    return _rodrigues(x, y, z, ux, uy, uz, p2, s1, s2)


@njit(cache=True, fastmath=_FM, inline="always")
def kick_series(x, y, z, lx, ly, lz, gx, gy, gz, a2c2, a2s2, gain, tk, shift, m_lo, m_hi):
    """The kick for |k tk| < 1e-2 ((e^x - 1)/x by its series): (L', x = k tk). gain = chi R^2 /
    I_x, so s0 = 1 + gain L.(n x g) + shift is the unclipped modulation at the kick's start."""
    fx = a2c2 * x
    fy = a2s2 * y
    tx = -z * fy
    ty = z * fx
    tz = x * fy - y * fx
    wx = y * gz - z * gy
    wy = z * gx - x * gz
    wz = x * gy - y * gx
    s0 = 1.0 + gain * (wx * lx + wy * ly + wz * lz) + shift
    xx = gain * (wx * tx + wy * ty + wz * tz) * tk
    e = 1.0 + xx * (0.5 + xx * (1.0 / 6.0 + xx * (1.0 / 24.0 + xx * (1.0 / 120.0 + xx / 720.0))))
    f = tk * s0 * e
    f = tk * m_lo if s0 <= m_lo else f
    f = tk * m_hi if s0 >= m_hi else f
    return lx + tx * f, ly + ty * f, lz + tz * f, xx


@njit(cache=True, fastmath=_FM)
def kick_exact(
    nx, ny, nz, Lx, Ly, Lz, tk, a2c2, a2s2, gain, wpy, wpz, wxi, weta, m_lo, m_hi, shift, det
):
    """Exact flow of L' = m tau(n) for time tk with n fixed (scalar; the kernel's rare cases).

    s = 1 + shift + c.L with c.L = chi R^2 q q' (q q' = g(n).n' is affine in L) obeys
    ds/dt = k s, k = c.tau, so s = s0 exp(k t) and L(tk) = L0 + tau s0 (exp(k tk) - 1)/k. s keeps
    its sign, so the clip at 0 is exact (m_lo < 0, unclipped: a negative s is followed exactly);
    with a modulation limit the kick's mean modulation s0 (exp(k tk) - 1)/(k tk) is clipped to
    [m_lo, m_hi] (crossings within a kick are not resolved). ``shift`` is the
    detection noise times chi R^2, constant over the kick; (wpy, wpz, wxi, weta) and det are
    the signal's compiled form (nanorotor.feedback.compiled)."""
    fx = a2c2 * nx
    fy = a2s2 * ny
    tx = -nz * fy
    ty = nz * fx
    tz = nx * fy - ny * fx
    gx, gy, gz = g_signal(nx, ny, nz, wpy, wpz, wxi, weta, det)
    wx = ny * gz - nz * gy
    wy = nz * gx - nx * gz
    wz = nx * gy - ny * gx
    s0 = 1.0 + shift + gain * (wx * Lx + wy * Ly + wz * Lz)
    mean = 0.0  # laser off: s keeps its sign during the kick
    if s0 > 0.0 or m_lo < 0.0:  # m_lo < 0: unclipped, s = s0 exp(k t) of either sign
        x = gain * (wx * tx + wy * ty + wz * tz) * tk
        mean = s0 * (math.expm1(x) / x if abs(x) > 1e-12 else 1.0 + 0.5 * x)
    f = tk * min(max(mean, m_lo), m_hi)  # the mean modulation over the kick, clipped
    return Lx + tx * f, Ly + ty * f, Lz + tz * f
