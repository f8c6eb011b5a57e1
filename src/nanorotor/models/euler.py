"""Equations of motion in Euler angles, z-y'-z'' convention: the paper's Eqs. (A10)-(A12).

    a'' = -2 a' b' cot b + b' csc b (I_z/I_x) omega3 - m dU/da / (I_x sin^2 b)
    b'' = sin b (a'^2 cos b - a' (I_z/I_x) omega3) - m dU/db / I_x
    g'  = omega3 - a' cos b

with U(a, b) = -A sin^2 b (cos^2 th cos^2 a + sin^2 th sin^2 a) (Appendix A, constant dropped),
omega3 conserved, and m(t) the feedback modulation. State y = (a, b, g, a', b').
Singular at b = 0, pi (the axis along the beam), far from the trapped states.
"""

from __future__ import annotations

import math

import numpy as np

from ..state import axis_from_angles, axis_rate_from_angles
from ..system import System

__all__ = ["potential_gradient", "rhs", "make_rhs"]


def potential_gradient(alpha, beta, depth: float, ellipticity: float):
    """(dU/dalpha, dU/dbeta) (J/rad)."""
    c2, s2 = math.cos(ellipticity) ** 2, math.sin(ellipticity) ** 2
    sb, cb = np.sin(beta), np.cos(beta)
    sa, ca = np.sin(alpha), np.cos(alpha)
    dU_da = 2.0 * depth * sb**2 * sa * ca * (c2 - s2)
    dU_db = -2.0 * depth * sb * cb * (c2 * ca**2 + s2 * sa**2)
    return dU_da, dU_db


def make_rhs(system: System, omega3: float):
    """f(t, y) for y = (alpha, beta, gamma, alpha_dot, beta_dot) at fixed omega3 (rad/s)."""
    I_x, I_z = system.inertia_perp, system.inertia_axial
    A, th = system.depth, system.ellipticity
    R2 = system.feedback_length**2
    fb = system.feedback
    sig = fb.signal if fb.active else "none"
    times, values = fb.strength_table()
    lo, hi = fb.clip_bounds()
    wc = I_z / I_x * omega3

    def f(t: float, y: np.ndarray) -> np.ndarray:
        a, b, _g, ad, bd = y
        sb, cb = math.sin(b), math.cos(b)
        m = 1.0
        if sig != "none":
            n = axis_from_angles(a, b)
            nd = axis_rate_from_angles(a, b, ad, bd)
            qq = float(fb.product(n, nd))
            i = int(np.searchsorted(times, t, side="right")) - 1
            m = min(max(1.0 + values[max(i, 0)] * R2 * qq, lo), hi)
        dU_da, dU_db = potential_gradient(a, b, A, th)
        add = -2.0 * ad * bd * cb / sb + bd / sb * wc - m * dU_da / (I_x * sb * sb)
        bdd = sb * (ad * ad * cb - ad * wc) - m * dU_db / I_x
        gd = omega3 - ad * cb
        return np.array([ad, bd, gd, add, bdd])

    return f


def rhs(t: float, y: np.ndarray, system: System, omega3: float) -> np.ndarray:
    """d/dt (alpha, beta, gamma, alpha_dot, beta_dot) (Eqs. A10-A12)."""
    return make_rhs(system, omega3)(t, y)
