"""The exact sub-flows of the general rigid body's splitting (numba; inlined into the kernel).

State: a unit quaternion q = (w, x, y, z) (body -> lab) and the body angular momentum pi
(docs/rigid_body.md Eq. R3). The kinetic energy T = sum_i pi_i^2 / (2 I_i) is split as

    T = |pi|^2 / (2 I_r) + sum_{k != r} c_k pi_k^2 / 2,     c_k = 1/I_k - 1/I_r,

with r the reference axis (docs/integrator.md, "General rigid bodies"). The first part is a
Casimir of so(3)*: it commutes with every function of pi, so with the rest; its flow rotates the
body about pi by |pi| h / I_r with pi fixed (``rotate_about_pi``). Each remaining term is a
rotation about body axis k at the rate c_k pi_k (pi_k fixed), exactly solvable
(``rotate_about_axis``); the two that do not commute are composed symmetrically (the weights are
data, built by nanorotor.integrators.rigid_kernel). With two equal moments and r one of them,
only one axis term is left and the drift is the exact free symmetric top.

The torque kick at fixed orientation (``kick_exact``) is the exact flow of pi' = m tau_b with
m = clip(1 + c.pi, m_lo, m_hi): nanorotor.models.rigid.feedback_kick, compiled.
"""

from __future__ import annotations

import math

from numba import njit

from . import compile_target  # noqa: F401  (numba's CPU target, before any compile)

__all__ = [
    "SERIES_P2",
    "cos_sinc_series",
    "rotate_about_pi",
    "rotate_about_axis",
    "kick_exact",
]

#: half-angles b with b^2 below this use the series of cos_sinc_series (b < 1/4 rad)
SERIES_P2 = 0.0625

_FM = True  # fastmath: no cancellation-sensitive code paths


@njit(cache=True, fastmath=_FM, inline="always")
def cos_sinc_series(p2):
    """(cos p, sin p / p) by their Taylor series in p2 = p^2 (error < 2e-17 for p2 < SERIES_P2)."""
    c = 1.0 + p2 * (
        -0.5
        + p2
        * (
            1.0 / 24.0
            + p2
            * (-1.0 / 720.0 + p2 * (1.0 / 40320.0 + p2 * (-1.0 / 3628800.0 + p2 / 479001600.0)))
        )
    )
    s = 1.0 + p2 * (
        -1.0 / 6.0
        + p2
        * (
            1.0 / 120.0
            + p2
            * (-1.0 / 5040.0 + p2 * (1.0 / 362880.0 + p2 * (-1.0 / 39916800.0 + p2 / 6227020800.0)))
        )
    )
    return c, s


@njit(cache=True, fastmath=_FM, inline="always")
def cos_sinc(p2):
    """(cos p, sin p / p) for any p2 = p^2 >= 0 (series below SERIES_P2, else libm)."""
    if p2 < SERIES_P2:
        return cos_sinc_series(p2)
    p = math.sqrt(p2)
    return math.cos(p), math.sin(p) / p


@njit(cache=True, fastmath=_FM, inline="always")
def rotate_about_pi(w, x, y, z, ux, uy, uz, c, s):
    """q (x) (cos p, s u) for the half-angle vector u (|u| = p, s = sin p / p, c = cos p): the flow
    of |pi|^2 / (2 I_r) over h with u = pi h / (2 I_r)."""
    bx = s * ux
    by = s * uy
    bz = s * uz
    return (
        w * c - (x * bx + y * by + z * bz),
        w * bx + c * x + (y * bz - z * by),
        w * by + c * y + (z * bx - x * bz),
        w * bz + c * z + (x * by - y * bx),
    )


@njit(cache=True, fastmath=_FM, inline="always")
def rotate_about_axis(w, vi, vj, vk, pi_i, pi_j, c, s):
    """The flow of c_k pi_k^2 / 2 with half-angle b = c_k pi_k h / 2 (c = cos b, s = sin b), for
    (i, j, k) cyclic: q -> q (x) (cos b, sin b e_k), pi rotated by -2b about e_k. Returns
    (w, v_i, v_j, v_k, pi_i, pi_j)."""
    c2 = c * c - s * s
    s2 = 2.0 * s * c
    return (
        c * w - s * vk,
        c * vi + s * vj,
        c * vj - s * vi,
        c * vk + s * w,
        c2 * pi_i + s2 * pi_j,
        c2 * pi_j - s2 * pi_i,
    )


@njit(cache=True)  # no fastmath: m_hi may be inf, which 'ninf' would assume away
def kick_exact(s0, kappa, dt, lo, hi):
    """F = integral of m over the kick of length dt, so that pi(dt) = pi0 + tau_b F, for the exact
    flow of pi' = m tau_b, m = clip(s, lo, hi), s = 1 + c.pi with s' = kappa m (kappa = c.tau_b)
    (nanorotor.models.rigid.feedback_kick: the switching times at the bounds in closed form).
    Negative dt (compositions have negative weights) is the time-reversed flow: F(-t, kappa) =
    -F(t, -kappa)."""
    if dt < 0.0:
        return -_kick_forward(s0, -kappa, -dt, lo, hi)
    return _kick_forward(s0, kappa, dt, lo, hi)


@njit(cache=True)
def _kick_forward(s0, kappa, dt, lo, hi):
    """kick_exact for dt >= 0."""
    s = s0
    if s <= lo:
        region = 0
    elif s >= hi:
        region = 2
    else:
        region = 1
    t_left = dt
    total = 0.0
    for _ in range(8):  # at most a few switches per kick
        if t_left <= 0.0:
            break
        if region == 1:
            if s > 0.0 and kappa > 0.0 and math.isfinite(hi):
                t_sw = math.log(hi / s) / kappa
                nxt = 2
            elif s > 0.0 and kappa < 0.0 and lo > 0.0:
                t_sw = math.log(lo / s) / kappa
                nxt = 0
            elif s < 0.0 and kappa > 0.0 and math.isfinite(lo):  # unclipped: s < 0 grows to lo
                t_sw = math.log(lo / s) / kappa
                nxt = 0
            else:
                t_sw = math.inf
                nxt = 1
            step = min(t_left, t_sw)
            x = kappa * step
            grow = step if x == 0.0 else math.expm1(x) / kappa
            total += s * grow
            s = s * math.exp(x)
        else:
            m = lo if region == 0 else hi
            rate = kappa * m
            leaving = (region == 0 and rate > 0.0) or (region == 2 and rate < 0.0)
            t_sw = (m - s) / rate if leaving else math.inf
            nxt = 1
            step = min(t_left, max(t_sw, 0.0))
            total += m * step
            s = s + rate * step
        t_left -= step
        if step < t_sw:
            break
        region = nxt
        if nxt == 0:
            s = lo
        elif nxt == 2:
            s = hi
    return total
