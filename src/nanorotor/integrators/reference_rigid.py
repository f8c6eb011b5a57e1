"""The reference route of a general rigid body: scipy's DOP853 at tight tolerances on y = (q, pi).

The equations are those of :mod:`nanorotor.models.rigid` (docs/rigid_body.md Eqs. R3-R4):

    q' = 1/2 q (x) (0, Omega),   pi' = pi x Omega + m(t) R^T tau,   Omega = I^-1 pi,
    m(t) = clip(1 + chi(t) R_f^2 q q', m_min, m_max),

with R = R(q/|q|) in the right-hand side. Each trajectory is integrated separately, piecewise
between the breakpoints of the chi schedule so that no step straddles a jump of chi; q is
renormalised at output. Slow (a Python right-hand side, written on plain floats and tested
against :func:`nanorotor.models.rigid.rhs`) but accurate: the energy of an uncooled asymmetric
body is conserved to ~1e-12 relative over 1 ms, and rtol 1e-12 and 1e-13 agree to ~1e-12 in eps
(tests/test_rigid.py). The fast kernel is to be checked against this route.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
from scipy.integrate import solve_ivp

from ..models.rigid import (
    RigidFeedback,
    RigidRotor,
    libration_frequencies,
    normalize_quaternion,
    parse_rigid_signal,
)

__all__ = ["integrate_rigid", "make_rhs", "DEFAULT_RTOL"]

#: the energy of an uncooled asymmetric body drifts by ~2e-11 over 1 ms at 1e-13, ~1.7e-10 at 1e-12
DEFAULT_RTOL = 1e-13


def make_rhs(
    rotor: RigidRotor, feedback: RigidFeedback | None = None
) -> Callable[[float, np.ndarray], np.ndarray]:
    """A closure f(t, y) = d/dt (q, pi) for scipy, on plain floats (Eqs. R3-R4)."""
    I1, I2, I3 = rotor.moments_of_inertia
    a = rotor.polarizability_tensor
    axx, axy, axz, ayy, ayz, azz = a[0, 0], a[0, 1], a[0, 2], a[1, 1], a[1, 2], a[2, 2]
    wx, wy = (float(x) for x in rotor.field_weights)
    e1 = [float(x) for x in rotor.long_axis]
    e2 = [float(x) for x in rotor.middle_axis]
    fb = feedback if feedback is not None else RigidFeedback()
    active = fb.active
    terms = set(parse_rigid_signal(fb.signal))
    use_py, use_pz, use_xi, use_eta, use_zeta = (
        t in terms for t in ("py", "pz", "xi", "eta", "zeta")
    )
    times, values = fb.strength_table()
    times_list = [float(t) for t in times]
    values_list = [float(v) for v in values]
    R2 = rotor.feedback_length**2
    m_lo, m_hi = fb.clip_bounds()
    coef = None
    if active and fb.detector != "ideal":
        from ..feedback.rigid_detector import rigid_detector_signal

        coef = np.array(fb.detector_form, dtype=float)
        use_py = use_pz = False  # the detector measures the signal instead

    def f(t: float, y: np.ndarray) -> np.ndarray:
        w, x, yq, z, p1, p2, p3 = y.tolist()
        o1, o2, o3 = p1 / I1, p2 / I2, p3 / I3
        # q' = 1/2 q (x) (0, Omega), on the unnormalised q (the flow is linear in q)
        dw = 0.5 * (-x * o1 - yq * o2 - z * o3)
        dx = 0.5 * (w * o1 + yq * o3 - z * o2)
        dy = 0.5 * (w * o2 + z * o1 - x * o3)
        dz = 0.5 * (w * o3 + x * o2 - yq * o1)
        s = 1.0 / (w * w + x * x + yq * yq + z * z)
        w2, x2, y2, z2 = w * w * s, x * x * s, yq * yq * s, z * z * s
        xy, xz, yz = x * yq * s, x * z * s, yq * z * s
        wx_, wy_, wz_ = w * x * s, w * yq * s, w * z * s
        r00, r01, r02 = w2 + x2 - y2 - z2, 2 * (xy - wz_), 2 * (xz + wy_)
        r10, r11, r12 = 2 * (xy + wz_), w2 - x2 + y2 - z2, 2 * (yz - wx_)
        r20, r21, r22 = 2 * (xz - wy_), 2 * (yz + wx_), w2 - x2 - y2 + z2
        # body torque 2 w_x (alpha u) x u + 2 w_y (alpha v) x v, u, v = lab x, y in the body
        u0, u1, u2 = r00, r01, r02
        v0, v1, v2 = r10, r11, r12
        au0 = axx * u0 + axy * u1 + axz * u2
        au1 = axy * u0 + ayy * u1 + ayz * u2
        au2 = axz * u0 + ayz * u1 + azz * u2
        av0 = axx * v0 + axy * v1 + axz * v2
        av1 = axy * v0 + ayy * v1 + ayz * v2
        av2 = axz * v0 + ayz * v1 + azz * v2
        t1 = 2.0 * (wx * (au1 * u2 - au2 * u1) + wy * (av1 * v2 - av2 * v1))
        t2 = 2.0 * (wx * (au2 * u0 - au0 * u2) + wy * (av2 * v0 - av0 * v2))
        t3 = 2.0 * (wx * (au0 * u1 - au1 * u0) + wy * (av0 * v1 - av1 * v0))
        m = 1.0
        if active:
            # lab angular velocity, long and middle axes, their rates omega x n, omega x m
            ox = r00 * o1 + r01 * o2 + r02 * o3
            oy = r10 * o1 + r11 * o2 + r12 * o3
            oz = r20 * o1 + r21 * o2 + r22 * o3
            nx = r00 * e1[0] + r01 * e1[1] + r02 * e1[2]
            ny = r10 * e1[0] + r11 * e1[1] + r12 * e1[2]
            nz = r20 * e1[0] + r21 * e1[1] + r22 * e1[2]
            ndx, ndy, ndz = oy * nz - oz * ny, oz * nx - ox * nz, ox * ny - oy * nx
            qq = 0.0
            if use_py:
                qq += nx * ny * (ndx * ny + nx * ndy)
            if use_pz:
                qq += nx * nz * (ndx * nz + nx * ndz)
            if use_xi:
                qq += ny * ndy
            if use_eta:
                qq += nz * ndz
            if use_zeta:
                mx = r00 * e2[0] + r01 * e2[1] + r02 * e2[2]
                my = r10 * e2[0] + r11 * e2[1] + r12 * e2[2]
                mz = r20 * e2[0] + r21 * e2[1] + r22 * e2[2]
                qq += mz * (ox * my - oy * mx)
            if coef is not None:  # the calibrated detector's q q' = h . Omega (Eq. D4)
                rows = np.array([[r00, r01, r02], [r10, r11, r12], [r20, r21, r22]])
                _, h = rigid_detector_signal(rows, coef)
                qq = float(h[0] * o1 + h[1] * o2 + h[2] * o3)
            i = 0
            while i + 1 < len(times_list) and times_list[i + 1] <= t:
                i += 1
            m = 1.0 + values_list[i] * R2 * qq
            m = min(max(m, m_lo), m_hi)
        # pi' = pi x Omega + m tau_body
        return np.array(
            [
                dw,
                dx,
                dy,
                dz,
                p2 * o3 - p3 * o2 + m * t1,
                p3 * o1 - p1 * o3 + m * t2,
                p1 * o2 - p2 * o1 + m * t3,
            ]
        )

    return f


def _segments(times: np.ndarray, breakpoints: tuple[float, ...]):
    t0, t1 = float(times[0]), float(times[-1])
    cuts = [t0] + [b for b in breakpoints if t0 < b < t1] + [t1]
    for a, b in zip(cuts[:-1], cuts[1:], strict=True):
        last = b == t1
        sel = times[(times >= a) & ((times <= b) if last else (times < b))]
        yield a, b, sel


def integrate_rigid(
    rotor: RigidRotor,
    q0: np.ndarray,
    pi0: np.ndarray,
    times: np.ndarray,
    feedback: RigidFeedback | None = None,
    *,
    rtol: float = DEFAULT_RTOL,
    atol_scale: float = 1e-15,
) -> tuple[np.ndarray, np.ndarray]:
    """Integrate each state (q0 (N, 4) or (4,), pi0 (N, 3) or (3,), kg m^2/s) over ``times``
    (s, increasing, starting at the initial time); return (q, pi) samples, (N, len(times), 4) and
    (N, len(times), 3), q renormalised.

    DOP853 with relative tolerance ``rtol`` and absolute tolerance ``atol_scale`` times the
    scale of each component: 1 for q; for pi the larger of |pi0| and max(I) omega_max 1e-3 rad
    (omega_max the fastest libration frequency), so that atol stays meaningful for cold states.
    """
    times = np.asarray(times, dtype=float)
    if times.ndim != 1 or times.size < 2 or np.any(np.diff(times) <= 0):
        raise ValueError("times must be an increasing 1-D array with at least two entries")
    q0 = normalize_quaternion(np.atleast_2d(q0))
    pi0 = np.atleast_2d(np.asarray(pi0, dtype=float))
    if pi0.shape != (q0.shape[0], 3):
        raise ValueError(f"pi0 must have shape ({q0.shape[0]}, 3), got {pi0.shape}")
    fb = feedback if feedback is not None else RigidFeedback()
    f = make_rhs(rotor, fb)
    bps = fb.breakpoints if fb.active else ()
    w_scale = max(max(libration_frequencies(rotor)), 1.0)
    N, S = q0.shape[0], times.size
    q_out = np.empty((N, S, 4))
    p_out = np.empty((N, S, 3))
    for j in range(N):
        p_scale = max(float(np.linalg.norm(pi0[j])), 1e-3 * w_scale * max(rotor.inertia))
        atol = np.array([atol_scale] * 4 + [atol_scale * p_scale] * 3)
        y = np.concatenate([q0[j], pi0[j]])
        out = np.empty((S, 7))
        k = 0
        for a, b, sel in _segments(times, bps):
            if b <= a:
                continue
            # samples through t_eval: the dense-output stages only on steps that hold a sample
            # (and the segment's end, where the step ends exactly)
            inner = sel[sel < b]
            t_eval = np.append(inner, b)
            sol = solve_ivp(f, (a, b), y, method="DOP853", rtol=rtol, atol=atol, t_eval=t_eval)
            if not sol.success:
                raise RuntimeError(
                    f"rigid reference integration failed at t={sol.t[-1]:.6g} s: {sol.message}"
                )
            out[k : k + inner.size] = sol.y[:, :-1].T
            k += inner.size
            y = sol.y[:, -1]
        out[-1] = y  # the last sample is the end of the last segment
        q_out[j] = out[:, :4] / np.linalg.norm(out[:, :4], axis=1, keepdims=True)
        p_out[j] = out[:, 4:]
    if not math.isfinite(float(np.sum(p_out))):
        raise RuntimeError("rigid reference integration produced non-finite values")
    return q_out, p_out
