"""The compiled splitting kernel of a general rigid body (issue 13).

State per trajectory: a unit quaternion q = (w, x, y, z) (body -> lab) and the body angular
momentum pi (docs/rigid_body.md Eqs. R3-R4)::

    q' = 1/2 q (x) (0, I^-1 pi),   pi' = pi x I^-1 pi + m(t) tau_b(q),
    m = clip(1 + chi(t) R_f^2 c0(q) . pi, m_min, m_max)

A step is a composition (nanorotor.integrators.compositions, the symmetric top's table) of the
drift (free rigid body, .rigid_flows: a Casimir rotation about pi and symmetrically composed
rotations about body axes; or, kinetic="exact", the exact free rotation of .rigid_exact,
lane-blocked, the lanes outside its series range redone one by one) and the exact torque kick
at fixed q. As in the symmetric top's kernel
(.kernel): a step ending with a drift has it merged into the next leading drift, FSAL methods merge
the last kick of a step into the next first kick (not at sample ends, across a chi breakpoint, or
with noise), and the noise (.rigid_kernel's Ornstein-Uhlenbeck and shot-noise step, per body axis)
is placed symmetrically around the deterministic steps. Everything besides the states is one
record, :class:`RigidKernelParameters`, built by nanorotor.integrators.fast_rigid.

Lanes: blocks of _LANES trajectories, one short array per quantity, branch-free loops; the rare
cases (a half-angle >= 1/4 rad in a drift, a kick exponent >= 1e-2, a kick touching a finite
modulation bound) are redone per lane by exact scalar code from saved copies, so a lane's result
never depends on its neighbours (bitwise reproducible for any chunking or thread count).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import njit, prange

from ..feedback.rigid_detector import detector_rate_vector, detector_signal_value
from . import compile_target  # noqa: F401  (numba's CPU target, before any compile)
from .com_step import alpha_times, com_acceleration, com_acceleration_from
from .history import delayed_weights, history_rows
from .loop_step import loop_estimate, loop_update, mode_angles, riccati_step
from .rigid_exact import free_rotation, free_rotation_block
from .rigid_flows import (
    SERIES_P2,
    cos_sinc,
    cos_sinc_series,
    kick_exact,
    rotate_about_axis,
    rotate_about_pi,
)
from .rng import normal

__all__ = ["RigidKernelParameters", "rigid_kernel"]

_LANES = 32
_FMV = {"contract", "nsz", "arcp"}  # no reassociation: lane results do not depend on neighbours


class RigidKernelParameters(NamedTuple):
    """Everything the rigid kernel needs besides the states (SI units)."""

    inv_i: np.ndarray  #: (1/I_x, 1/I_y, 1/I_z) (1/(kg m^2))
    alpha: np.ndarray  #: body alpha (a_xx, a_xy, a_xz, a_yy, a_yz, a_zz) (C m^2/V)
    w2x: float  #: 2 w_x = E0^2 cos^2 th / 2 (V^2/m^2)
    w2y: float  #: 2 w_y = E0^2 sin^2 th / 2
    e1: np.ndarray  #: long axis (body frame)
    e2: np.ndarray  #: middle axis (body frame)
    weights: np.ndarray  #: term weights (py, pz, xi, eta, zeta), 0 or 1
    has_signal: bool  #: any signal term
    r2: float  #: R_f^2 (m^2)
    chi_times: np.ndarray  #: breakpoints of chi(t) (s), chi_times[0] = 0
    chi_values: np.ndarray  #: chi on each interval (s/m^2)
    t0: float  #: time of the initial state (s)
    dt: float  #: step (s)
    steps_per_sample: int
    n_samples: int
    drift: np.ndarray  #: the composition's drift weights
    kick: np.ndarray  #: the composition's kick weights
    inv_iref: float  #: 1/I_r of the Casimir part |pi|^2/(2 I_r) of the drift
    rot_axis: np.ndarray  #: (drifts, K) int64: body axes of each drift's axis rotations, in order
    rot_coef: np.ndarray  #: (drifts, K): their half-angle rates, b = rot_coef * pi_axis * tau
    rot_len: np.ndarray  #: (drifts,) int64: how many of the K entries each drift uses
    exact: int  #: the drift is the exact free rotation (.rigid_exact), rot_* unused: 1 lane by
    #: lane (two equal moments), 2 lane-blocked (free_rotation_block); 0: the splitting
    inertia: np.ndarray  #: (I_x, I_y, I_z) (kg m^2), for the exact drift
    exact_perm: np.ndarray  #: (lo, mid, hi) int64: body axes by moment (canonical_frame)
    exact_sgn: float  #: +1 or -1: the sign of the hi axis in the canonical frame
    exact_cs: np.ndarray  #: the canonical frame's constants (rigid_exact.canonical_frame)
    m_lo: float  #: lower bound of the modulation
    m_hi: float  #: upper bound of the modulation
    noise: int  #: 1 if gas or shot noise is on
    ou: np.ndarray  #: (e_x, e_y, e_z, s_x, s_y, s_z) of the OU step over dt
    ou_half: np.ndarray  #: the same over dt / 2
    shot: np.ndarray  #: (sqrt(2 K dt), E0 cos th, E0 sin th), K = hbar k^3 / (24 pi eps0)
    shot_half: np.ndarray  #: the same over dt / 2
    det_sigma: float  #: standard deviation of the detection noise on q q' per step (1/s)
    delay: float  #: feedback delay in steps (0: none)
    detector: np.ndarray  #: the calibrated detector's coefficients (rigid_detector), or zeros
    has_detector: bool  #: the loop measures the detector's signal, not the ideal one
    # the measured loop of a linear law ([measurement], issue 23; .loop_step)
    ctl: bool  #: a measured linear loop is on
    ctl_r0: np.ndarray  #: (9,) the principal equilibrium R0, row-major
    ctl_free: int  #: the free lab axis at equilibrium (-1: none)
    ctl_angle: np.ndarray  #: (9,) M, theta = M phi (row-major)
    ctl_torque: np.ndarray  #: (9,) D, lab torque tau = D T (row-major; column k: mode k)
    ctl_coef: np.ndarray  #: (3, COEFFICIENTS) each mode's estimator and law (zeros: off)
    ctl_sigma: np.ndarray  #: (3,) the imprecision's standard deviation per sample (rad)
    ctl_tmax: float  #: |T_k| <= ctl_tmax (N m)
    ctl_kalman: np.ndarray  #: (3, KALMAN) each Kalman mode's Riccati data (R = 0: not Kalman)
    ctl_parametric: bool  #: the modulation's q q' is the estimate's, theta_hat^T H rate_hat
    ctl_signal: np.ndarray  #: (9,) H row-major (parametric feedback on the record)
    ctl_omega: np.ndarray  #: (3,) the measured modes' frequencies (rad/s; 0: not measured)
    ctl_delay: int  #: the torque acts this many loop samples (steps) after its estimate
    ctl_sensor: np.ndarray  #: (FORM_SIZE,) a detector sensor's calibrated form q(R)
    ctl_sensor_gain: np.ndarray  #: (3,) 1/c_k: y_k = f_k q / c_k (0: the mode's angle)
    # the centre of mass in the Gaussian focus (issue 25; .com_step)
    com_p: np.ndarray  #: (COM_SIZE,) .com_step.com_parameters (zeros: rotation only)


# --------------------------------------------------------------------------------------------
# drift
# --------------------------------------------------------------------------------------------


@njit(cache=True, fastmath=_FMV, inline="always")
def _axis_loop(qw, qi, qj, qk, pi_, pj, pk, cf, fl):
    """The rotation about body axis k with half-angle b = cf pi_k for every lane (series path);
    fl[l] keeps the largest b^2 of the lane (>= SERIES_P2: redone exactly)."""
    for l in range(qw.shape[0]):
        b = cf * pk[l]
        b2 = b * b
        fl[l] = max(fl[l], b2)
        c, sn = cos_sinc_series(b2)
        qw[l], qi[l], qj[l], qk[l], pi_[l], pj[l] = rotate_about_axis(
            qw[l], qi[l], qj[l], qk[l], pi_[l], pj[l], c, sn * b
        )


@njit(cache=True, fastmath=_FMV, inline="always")
def _drift_block(S, C, fl, tau, inv_iref, rot_axis, rot_coef, nrot):
    """The drift of length tau for every lane (series path) of the state S = (qw, qx, qy, qz, px,
    py, pz); lanes with a large angle are redone exactly from the saved copies C."""
    qw, qx, qy, qz, px, py, pz = S
    cw, cx, cy, cz, cpx, cpy, cpz = C
    W = qw.shape[0]
    h = 0.5 * tau * inv_iref
    for l in range(W):
        w = qw[l]
        x = qx[l]
        y = qy[l]
        z = qz[l]
        cw[l] = w
        cx[l] = x
        cy[l] = y
        cz[l] = z
        ux = px[l] * h
        uy = py[l] * h
        uz = pz[l] * h
        cpx[l] = px[l]
        cpy[l] = py[l]
        cpz[l] = pz[l]
        p2 = ux * ux + uy * uy + uz * uz
        fl[l] = p2
        c, s = cos_sinc_series(p2)
        qw[l], qx[l], qy[l], qz[l] = rotate_about_pi(w, x, y, z, ux, uy, uz, c, s)
    for r in range(nrot):
        k = rot_axis[r]
        cf = rot_coef[r] * tau
        if k == 0:  # (i, j, k) = (y, z, x)
            _axis_loop(qw, qy, qz, qx, py, pz, px, cf, fl)
        elif k == 1:  # (z, x, y)
            _axis_loop(qw, qz, qx, qy, pz, px, py, cf, fl)
        else:  # (x, y, z)
            _axis_loop(qw, qx, qy, qz, px, py, pz, cf, fl)
    big = 0.0
    for l in range(W):
        big = max(big, fl[l])
    if big >= SERIES_P2:
        for l in range(W):
            if fl[l] >= SERIES_P2:
                _drift_lane(S, C, l, tau, inv_iref, rot_axis, rot_coef, nrot)


@njit(cache=True, fastmath=_FMV)
def _drift_lane(S, C, l, tau, inv_iref, rot_axis, rot_coef, nrot):
    """The drift of one lane from its saved copy, any angle (libm sin/cos where large)."""
    qw, qx, qy, qz, px, py, pz = S
    cw, cx, cy, cz, cpx, cpy, cpz = C
    h = 0.5 * tau * inv_iref
    p = [cpx[l], cpy[l], cpz[l]]
    ux = p[0] * h
    uy = p[1] * h
    uz = p[2] * h
    c, s = cos_sinc(ux * ux + uy * uy + uz * uz)
    w, x, y, z = rotate_about_pi(cw[l], cx[l], cy[l], cz[l], ux, uy, uz, c, s)
    q = [w, x, y, z]
    for r in range(nrot):
        k = rot_axis[r]
        i = (k + 1) % 3
        j = (k + 2) % 3
        b = rot_coef[r] * tau * p[k]
        c, sn = cos_sinc(b * b)
        q[0], q[1 + i], q[1 + j], q[1 + k], p[i], p[j] = rotate_about_axis(
            q[0], q[1 + i], q[1 + j], q[1 + k], p[i], p[j], c, sn * b
        )
    qw[l] = q[0]
    qx[l] = q[1]
    qy[l] = q[2]
    qz[l] = q[3]
    px[l] = p[0]
    py[l] = p[1]
    pz[l] = p[2]


# --------------------------------------------------------------------------------------------
# torque and kick
# --------------------------------------------------------------------------------------------


@njit(cache=True, fastmath=_FMV, inline="always")
def _rows(w, x, y, z):
    """The rows u = R^T x, v = R^T y, r3 = R^T z of R(q) (unit q)."""
    return (
        1.0 - 2.0 * (y * y + z * z),
        2.0 * (x * y - w * z),
        2.0 * (x * z + w * y),
        2.0 * (x * y + w * z),
        1.0 - 2.0 * (x * x + z * z),
        2.0 * (y * z - w * x),
        2.0 * (x * z - w * y),
        2.0 * (y * z + w * x),
        1.0 - 2.0 * (x * x + y * y),
    )


@njit(cache=True, fastmath=_FMV, inline="always")
def _body_torque(u0, u1, u2, v0, v1, v2, al, w2x, w2y):
    """tau_b = 2 w_x (alpha u) x u + 2 w_y (alpha v) x v (Eq. R2 in the body frame)."""
    au0, au1, au2 = alpha_times(al, u0, u1, u2)
    av0, av1, av2 = alpha_times(al, v0, v1, v2)
    return _torque_of(u0, u1, u2, v0, v1, v2, au0, au1, au2, av0, av1, av2, w2x, w2y)


@njit(cache=True, fastmath=_FMV, inline="always")
def _torque_of(u0, u1, u2, v0, v1, v2, au0, au1, au2, av0, av1, av2, w2x, w2y):
    """tau_b of :func:`_body_torque` from the products alpha u, alpha v."""
    return (
        w2x * (au1 * u2 - au2 * u1) + w2y * (av1 * v2 - av2 * v1),
        w2x * (au2 * u0 - au0 * u2) + w2y * (av2 * v0 - av0 * v2),
        w2x * (au0 * u1 - au1 * u0) + w2y * (av0 * v1 - av1 * v0),
    )


@njit(cache=True)
def _torque_coefficients(al, w2x, w2y):
    """(2 w_x d_x, 2 w_y d_x, 2 w_x d_y, 2 w_y d_y, 2 w_x d_z, 2 w_y d_z) of
    :func:`_body_torque_diag`, d = (a_yy - a_zz, a_zz - a_xx, a_xx - a_yy)."""
    dx = al[3] - al[5]
    dy = al[5] - al[0]
    dz = al[0] - al[3]
    return (w2x * dx, w2y * dx, w2x * dy, w2y * dy, w2x * dz, w2y * dz)


@njit(cache=True, fastmath=_FMV, inline="always")
def _body_torque_diag(u0, u1, u2, v0, v1, v2, dc):
    """tau_b of :func:`_body_torque` for a diagonal body alpha: (alpha u) x u = ((a_y - a_z) u_y
    u_z, (a_z - a_x) u_z u_x, (a_x - a_y) u_x u_y), so tau_b,k = d_k (2 w_x u_i u_j + 2 w_y v_i
    v_j) with (i, j, k) cyclic; dc = (2 w_x d_x, 2 w_y d_x, 2 w_x d_y, 2 w_y d_y, 2 w_x d_z,
    2 w_y d_z) (:func:`_torque_coefficients`)."""
    return (
        dc[0] * (u1 * u2) + dc[1] * (v1 * v2),
        dc[2] * (u2 * u0) + dc[3] * (v2 * v0),
        dc[4] * (u0 * u1) + dc[5] * (v0 * v1),
    )


@njit(cache=True, fastmath=_FMV, inline="always")
def _feedback_vector(u0, u1, u2, v0, v1, v2, r0, r1, r2, e1, e2, wt, inv_i):
    """c0 (body) with q q' = c0 . pi (Eq. R6): c0 = I^-1 R^T (n x g_n + m x g_m)."""
    nx = u0 * e1[0] + u1 * e1[1] + u2 * e1[2]
    ny = v0 * e1[0] + v1 * e1[1] + v2 * e1[2]
    nz = r0 * e1[0] + r1 * e1[1] + r2 * e1[2]
    qy = wt[0] * nx * ny
    qz = wt[1] * nx * nz
    gx = qy * ny + qz * nz
    gy = qy * nx + wt[2] * ny
    gz = qz * nx + wt[3] * nz
    hx = ny * gz - nz * gy
    hy = nz * gx - nx * gz
    hz = nx * gy - ny * gx
    if wt[4] != 0.0:
        mx = u0 * e2[0] + u1 * e2[1] + u2 * e2[2]
        my = v0 * e2[0] + v1 * e2[1] + v2 * e2[2]
        mz = r0 * e2[0] + r1 * e2[1] + r2 * e2[2]
        gm = wt[4] * mz
        hx += my * gm
        hy -= mx * gm
    return (
        inv_i[0] * (hx * u0 + hy * v0 + hz * r0),
        inv_i[1] * (hx * u1 + hy * v1 + hz * r1),
        inv_i[2] * (hx * u2 + hy * v2 + hz * r2),
    )


@njit(cache=True, fastmath=_FMV, inline="always")
def _feedback_kick(cx, cy, cz, tx, ty, tz, ax, ay, az, chir2, tk, m_lo, m_hi, bnd, shift):
    """The series kick of one lane with feedback: (F, need, s0, kappa), pi -> pi + tau_b F
    (F = tk s0 (1 + x/2 + ...), x = kappa tk, clipped where s0 is outside the bounds), c0 =
    (cx, cy, cz) the measured signal's vector (q q' = c0 . pi); need: the lane is redone by
    kick_exact (|x| >= 1e-2, or a bound is touched when bnd). ``shift``: chi R_f^2 times the
    step's detection noise on the measured q q' (0 without)."""
    s0 = 1.0 + chir2 * (cx * ax + cy * ay + cz * az) + shift
    kp = chir2 * (cx * tx + cy * ty + cz * tz)
    xx = kp * tk
    e = 1.0 + xx * (0.5 + xx * (1.0 / 6.0 + xx * (1.0 / 24.0 + xx * (1.0 / 120.0 + xx / 720.0))))
    f = tk * s0 * e
    f = tk * m_lo if s0 <= m_lo else f
    f = tk * m_hi if s0 >= m_hi else f
    need = abs(xx) >= 1e-2
    if bnd:
        s1 = s0 + xx * s0 * e
        need |= (s0 <= m_lo and m_lo > 0.0) or s0 >= m_hi
        need |= s1 <= m_lo or s1 >= m_hi
    return f, need, s0, kp


# --------------------------------------------------------------------------------------------
# noise
# --------------------------------------------------------------------------------------------


@njit(cache=True, fastmath=_FMV, inline="always")
def _shot_columns(al, u0, u1, u2):
    """The columns b = x, y, z of M(u) = -[alpha u]_x + alpha [u]_x: M e_b = e_b x (alpha u) -
    alpha (e_b x u) (body frame), so that the shot-noise diffusion from the field component along
    the lab axis whose body components are u is K E_u^2 M^T M (nanorotor.noise.rigid_noise)."""
    axx, axy, axz, ayy, ayz, azz = al[0], al[1], al[2], al[3], al[4], al[5]
    a0 = axx * u0 + axy * u1 + axz * u2
    a1 = axy * u0 + ayy * u1 + ayz * u2
    a2 = axz * u0 + ayz * u1 + azz * u2
    # u x e_x = (0, u2, -u1); u x e_y = (-u2, 0, u0); u x e_z = (u1, -u0, 0)
    # e_x x a = (0, -a2, a1); e_y x a = (a2, 0, -a0); e_z x a = (-a1, a0, 0)
    xa0 = axy * u2 - axz * u1
    xa1 = ayy * u2 - ayz * u1
    xa2 = ayz * u2 - azz * u1
    ya0 = -axx * u2 + axz * u0
    ya1 = -axy * u2 + ayz * u0
    ya2 = -axz * u2 + azz * u0
    za0 = axx * u1 - axy * u0
    za1 = axy * u1 - ayy * u0
    za2 = axz * u1 - ayz * u0
    return (
        xa0,
        -a2 + xa1,
        a1 + xa2,
        a2 + ya0,
        ya1,
        -a0 + ya2,
        -a1 + za0,
        a0 + za1,
        za2,
    )


@njit(cache=True, fastmath=_FMV)  # a call, not inlined: used twice, compiled once
def _noise_block(S, st, spare, has, use_gas, use_shot, ou, shot, al):
    """Gas (exact OU per body axis) and shot noise (Gaussian kick of pi with covariance
    2 D_shot h, D_shot from the body alpha at the current q) over one (sub)step: their additive
    covariance diag(s_i^2) + sigma^2 D is drawn with a 3 x 3 Cholesky factor (3 normals)."""
    qw, qx, qy, qz, px, py, pz = S
    W = qw.shape[0]
    for l in range(W):
        c11 = 0.0
        c22 = 0.0
        c33 = 0.0
        c12 = 0.0
        c13 = 0.0
        c23 = 0.0
        if use_gas:
            c11 = ou[3] * ou[3]
            c22 = ou[4] * ou[4]
            c33 = ou[5] * ou[5]
        if use_shot:
            u0, u1, u2, v0, v1, v2, _r0, _r1, _r2 = _rows(qw[l], qx[l], qy[l], qz[l])
            a = shot[0] * shot[1]
            b = shot[0] * shot[2]
            m00, m10, m20, m01, m11, m21, m02, m12, m22 = _shot_columns(al, u0, u1, u2)
            n00, n10, n20, n01, n11, n21, n02, n12, n22 = _shot_columns(al, v0, v1, v2)
            a2 = a * a
            b2 = b * b
            c11 += a2 * (m00 * m00 + m10 * m10 + m20 * m20) + b2 * (
                n00 * n00 + n10 * n10 + n20 * n20
            )
            c22 += a2 * (m01 * m01 + m11 * m11 + m21 * m21) + b2 * (
                n01 * n01 + n11 * n11 + n21 * n21
            )
            c33 += a2 * (m02 * m02 + m12 * m12 + m22 * m22) + b2 * (
                n02 * n02 + n12 * n12 + n22 * n22
            )
            c12 += a2 * (m00 * m01 + m10 * m11 + m20 * m21) + b2 * (
                n00 * n01 + n10 * n11 + n20 * n21
            )
            c13 += a2 * (m00 * m02 + m10 * m12 + m20 * m22) + b2 * (
                n00 * n02 + n10 * n12 + n20 * n22
            )
            c23 += a2 * (m01 * m02 + m11 * m12 + m21 * m22) + b2 * (
                n01 * n02 + n11 * n12 + n21 * n22
            )
        l11 = math.sqrt(c11)
        l21 = c12 / l11 if l11 > 0.0 else 0.0
        l31 = c13 / l11 if l11 > 0.0 else 0.0
        l22 = math.sqrt(max(c22 - l21 * l21, 0.0))
        l32 = (c23 - l31 * l21) / l22 if l22 > 0.0 else 0.0
        l33 = math.sqrt(max(c33 - l31 * l31 - l32 * l32, 0.0))
        g1 = normal(st, spare, has, l)
        g2 = normal(st, spare, has, l)
        g3 = normal(st, spare, has, l)
        if use_gas:
            px[l] *= ou[0]
            py[l] *= ou[1]
            pz[l] *= ou[2]
        px[l] += l11 * g1
        py[l] += l21 * g1 + l22 * g2
        pz[l] += l31 * g1 + l32 * g2 + l33 * g3


# --------------------------------------------------------------------------------------------
# the measured loop (.loop_step)
# --------------------------------------------------------------------------------------------


@njit(cache=True, fastmath=_FMV)
def _loop_block(S, rec, flip, c_r0, c_free, c_ang, c_sf, c_sg):
    """The mode angles theta of every lane into rec[0:3] (the record before its noise), the
    nearest equilibrium's flips into flip; with a detector sensor (c_sg[k] != 0) mode k's
    entry is its calibrated signal, f_k q(R) / c_k (docs/feedback.md, Eq. F26)."""
    qw, qx, qy, qz = S[0], S[1], S[2], S[3]
    sensed = c_sg[0] != 0.0 or c_sg[1] != 0.0 or c_sg[2] != 0.0
    for l in range(qw.shape[0]):
        u0, u1, u2, v0, v1, v2, r0, r1, r2 = _rows(qw[l], qx[l], qy[l], qz[l])
        t0, t1, t2, fx, fy, fz = mode_angles(
            u0, u1, u2, v0, v1, v2, r0, r1, r2, c_r0, c_free, c_ang
        )
        if sensed:
            q = detector_signal_value(u0, u1, u2, v0, v1, v2, r0, r1, r2, c_sf)
            if c_sg[0] != 0.0:
                t0 = fx * q * c_sg[0]
            if c_sg[1] != 0.0:
                t1 = fy * q * c_sg[1]
            if c_sg[2] != 0.0:
                t2 = fz * q * c_sg[2]
        rec[0, l] = t0
        rec[1, l] = t1
        rec[2, l] = t2
        flip[0, l] = fx
        flip[1, l] = fy
        flip[2, l] = fz


@njit(cache=True, fastmath=_FMV)
def _loop_laws(st, spare, has, es, tl, rec, flip, c_cf, c_sig, c_tmax, c_tq, tbuf, pos, dly):
    """The record y = theta + imprecision, each mode's estimator and law, and the lab torque
    tl = F_e D U of every lane (rec: y, theta_hat, rate_hat); U = T, or with a delay of dly
    samples the T commanded dly samples before (the ring buffer tbuf, row pos)."""
    W = es.shape[1]
    for k in range(3):
        sig = c_sig[k]
        if sig == 0.0:  # an unmeasured mode (free, or outside the loop): no record, no torque
            for l in range(W):
                rec[k, l] = math.nan
                rec[3 + k, l] = math.nan
                rec[6 + k, l] = math.nan
                tl[k, l] = 0.0
            continue
        c = c_cf[k]
        for l in range(W):
            y = rec[k, l] + sig * normal(st, spare, has, l)
            s0, s1 = es[2 * k, l], es[2 * k + 1, l]
            e0, e1, T = loop_estimate(y, s0, s1, c, c_tmax)
            U = T
            if dly > 0:
                U = tbuf[pos, k, l]
                tbuf[pos, k, l] = T
            n0, n1 = loop_update(y, s0, s1, c, U)
            es[2 * k, l] = n0
            es[2 * k + 1, l] = n1
            rec[k, l] = y
            rec[3 + k, l] = e0
            rec[6 + k, l] = e1
            tl[k, l] = U  # the mode torques first, carried to the lab below
    for l in range(W):
        T0, T1, T2 = tl[0, l], tl[1, l], tl[2, l]
        tl[0, l] = flip[0, l] * (c_tq[0] * T0 + c_tq[1] * T1 + c_tq[2] * T2)
        tl[1, l] = flip[1, l] * (c_tq[3] * T0 + c_tq[4] * T1 + c_tq[5] * T2)
        tl[2, l] = flip[2, l] * (c_tq[6] * T0 + c_tq[7] * T1 + c_tq[8] * T2)


@njit(cache=True, fastmath=_FMV)
def _loop_signal(rec, H, qqe):
    """The estimate's q q' = theta_hat^T H rate_hat of every lane (1/s; a mode without a record
    contributes nothing), for parametric feedback on the record."""
    for l in range(qqe.shape[0]):
        a0 = rec[3, l] if rec[3, l] == rec[3, l] else 0.0  # NaN: not measured
        a1 = rec[4, l] if rec[4, l] == rec[4, l] else 0.0
        a2 = rec[5, l] if rec[5, l] == rec[5, l] else 0.0
        b0 = rec[6, l] if rec[6, l] == rec[6, l] else 0.0
        b1 = rec[7, l] if rec[7, l] == rec[7, l] else 0.0
        b2 = rec[8, l] if rec[8, l] == rec[8, l] else 0.0
        qqe[l] = (
            a0 * (H[0] * b0 + H[1] * b1 + H[2] * b2)
            + a1 * (H[3] * b0 + H[4] * b1 + H[5] * b2)
            + a2 * (H[6] * b0 + H[7] * b1 + H[8] * b2)
        )


@njit(cache=True, fastmath=_FMV)
def _delay_signal(qqe, qbuf, pos):
    """Parametric feedback on the record with a delay of d samples: the q q' applied now is the
    estimate's of d samples before (ring buffer qbuf, row pos; zero, m = 1, before the first),
    swapped into qqe, the one the modulation and the filter's prediction use."""
    for l in range(qqe.shape[0]):
        applied = qbuf[pos, l]
        qbuf[pos, l] = qqe[l]
        qqe[l] = applied


@njit(cache=True, fastmath=_FMV)
def _loop_modulated_prediction(es, rec, qqe, chir2, m_lo, m_hi, c_w, dt):
    """Parametric feedback on the record: the estimator's prediction over the step with the
    modulation m = clip(1 + chi R_f^2 q q'_est) the controller applies (it knows it), the
    modes' stiffness scaled by m: s' = A(m) est with A(m) the undamped oscillator's propagator
    at omega sqrt(m) (cosh for m < 0, unclipped). The gain stays that of the unmodulated filter
    (its Riccati); without this prediction the filter's model, the bare oscillator, loses the
    phase of a deeply modulated mode and the modulation heats it (docs/feedback.md)."""
    for l in range(qqe.shape[0]):
        m = min(max(1.0 + chir2 * qqe[l], m_lo), m_hi)
        for k in range(3):
            w = c_w[k]
            if w == 0.0:
                continue
            a = rec[3 + k, l]
            b = rec[6 + k, l]
            if m > 0.0:
                W = w * math.sqrt(m)
                c = math.cos(W * dt)
                sn = math.sin(W * dt)
                es[2 * k, l] = c * a + (sn / W) * b
                es[2 * k + 1, l] = -W * sn * a + c * b
            elif m < 0.0:
                W = w * math.sqrt(-m)
                c = math.cosh(W * dt)
                sn = math.sinh(W * dt)
                es[2 * k, l] = c * a + (sn / W) * b
                es[2 * k + 1, l] = W * sn * a + c * b
            else:
                es[2 * k, l] = a + dt * b
                es[2 * k + 1, l] = b


# --------------------------------------------------------------------------------------------
# the centre of mass (.com_step)
# --------------------------------------------------------------------------------------------


@njit(cache=True, fastmath=_FMV, inline="always")
def _com_kick(S, T, gk, tk, al, w2x, w2y, cp):
    """The centre of mass's kick of length tk at the fixed (r, q) of every lane, v += a tk, and
    gk = g(r) tk, the optical torque's kick time at the lane's position."""
    qw, qx, qy, qz = S[0], S[1], S[2], S[3]
    rx, ry, rz, vx, vy, vz = T
    for l in range(qw.shape[0]):
        u0, u1, u2, v0, v1, v2, _r0, _r1, _r2 = _rows(qw[l], qx[l], qy[l], qz[l])
        g, ax, ay, az = com_acceleration(
            rx[l], ry[l], rz[l], u0, u1, u2, v0, v1, v2, al, w2x, w2y, cp
        )
        vx[l] += ax * tk
        vy[l] += ay * tk
        vz[l] += az * tk
        gk[l] = g * tk


@njit(cache=True, fastmath=_FMV, inline="always")
def _com_plain_kick(S, T, tk, al, w2x, w2y, cp, diag, dc):
    """The kick of length tk without feedback, rotation and centre of mass in one pass per lane
    (the products alpha u, alpha v shared): pi += g(r) tau_b tk, v += a tk; the torque is
    :func:`_body_torque` (or :func:`_body_torque_diag`), the same arithmetic, so that at g = 1
    the rotation is the rotation-only kernel's bitwise."""
    qw, qx, qy, qz, px, py, pz = S
    rx, ry, rz, vx, vy, vz = T
    for l in range(qw.shape[0]):
        u0, u1, u2, v0, v1, v2, _r0, _r1, _r2 = _rows(qw[l], qx[l], qy[l], qz[l])
        au0, au1, au2 = alpha_times(al, u0, u1, u2)
        av0, av1, av2 = alpha_times(al, v0, v1, v2)
        if diag:
            tx, ty, tz = _body_torque_diag(u0, u1, u2, v0, v1, v2, dc)
        else:
            tx, ty, tz = _torque_of(u0, u1, u2, v0, v1, v2, au0, au1, au2, av0, av1, av2, w2x, w2y)
        g, ax, ay, az = com_acceleration_from(
            rx[l], ry[l], rz[l], u0, u1, u2, v0, v1, v2, au0, au1, au2, av0, av1, av2,
            w2x, w2y, cp,
        )  # fmt: skip
        vx[l] += ax * tk
        vy[l] += ay * tk
        vz[l] += az * tk
        f = g * tk
        px[l] += tx * f
        py[l] += ty * f
        pz[l] += tz * f


# --------------------------------------------------------------------------------------------
# the kernel
# --------------------------------------------------------------------------------------------


@njit(cache=True, fastmath=_FMV, parallel=True)
def rigid_kernel(
    q0, pi0, rng, out_q, out_pi, out_loop, p, noisy, lab, ctl, c0, out_c, com, xdrift, fbk
):
    """Integrate q0 (N, 4), pi0 (N, 3) into out_q (N, S, 4), out_pi (N, S, 3) (sample 0 the
    initial state); rng (N, 4) uint64 xoshiro256+ states, advanced in place (with noise).
    p: :class:`RigidKernelParameters`.

    The measured loop (p.ctl, .loop_step): once per step, at its start, each lane records the
    mode angles with their imprecision, runs each mode's estimator and law, and holds the lab
    torque D T over the step (added to every kick: the kicks are at fixed q, so they add).
    out_loop (N, S, 9) receives per sample the record y, theta_hat and rate_hat of the modes
    (lab x, y, z) measured at the sample's time (the last sample: one more measurement after
    the run, whose draws are undone: the returned streams do not depend on out_loop), when its
    second dimension is S (else it is left alone: pass (N, 0, 9)). The estimator starts from
    zero: a run continued from its last sample restarts the filter.

    Lab feedback, as in the symmetric top's kernel (.kernel): p.det_sigma > 0 adds white noise
    of standard deviation det_sigma (1/s) to the measured q q' = c0 . pi once per step (held
    over the step); p.delay > 0 (in steps, >= the composition's min_delay_steps) makes every
    kick use the measured signal of that long ago, interpolated (4-point Lagrange) from the
    step-start history, so the modulation is constant during each kick (pi += m tau_b tk);
    before the first delayed sample exists the laser is unmodulated.

    p.has_detector: the loop measures the calibrated pbs45/split detector signal
    (nanorotor.feedback.rigid_detector, coefficients p.detector) instead of the ideal one.

    The centre of mass (com, .com_step; issue 25): c0 (N, 6) the initial position (m) and
    velocity (m/s), out_c (N, S, 6) their samples; each kick also accelerates the centre of mass
    by the focus's force at the kick's fixed (r, q) and scales the optical torque by the
    intensity profile g(r) (the feedback modulation's kick with it: its time tk becomes g tk),
    and each drift moves r by v tau. The measured loop's torque is external (not scaled).

    noisy, lab, ctl, com: compile-time gates, None or True, as .kernel's: None removes the code
    of the gas/shot noise (noisy), of the detection noise, delay and detector (lab), of the
    measured loop (ctl) or of the centre of mass (com) before numba types the kernel, so each
    feature set compiles only what it uses; the arithmetic of every path is unchanged. xdrift,
    fbk: the same for the exact free rotation (xdrift None: no free_rotation,
    free_rotation_block and their compiles; needs p.exact == 0) and for the feedback kick (fbk
    None: only the plain kick, which every step takes when no interval has a signal and a
    nonzero chi R_f^2). integrate_rigid_fast sets them None only in runs without noise, lab,
    loop and feedback, where the pruned kernels give bitwise the ungated results (pruning them
    beside feedback changed the feedback path's last bits: docs/performance.md, "Cold compile
    of the general engine")."""
    # parameters as tuples of scalars (loop invariants: no reloads inside the lane loops)
    inv_i = (p.inv_i[0], p.inv_i[1], p.inv_i[2])
    aa = p.alpha
    al = (aa[0], aa[1], aa[2], aa[3], aa[4], aa[5])
    w2x = p.w2x
    w2y = p.w2y
    e1 = (p.e1[0], p.e1[1], p.e1[2])
    e2 = (p.e2[0], p.e2[1], p.e2[2])
    wt = (p.weights[0], p.weights[1], p.weights[2], p.weights[3], p.weights[4])
    diag = aa[1] == 0.0 and aa[2] == 0.0 and aa[4] == 0.0  # alpha diagonal in the body frame
    dc = _torque_coefficients(aa, w2x, w2y)
    has_signal = p.has_signal
    r2 = p.r2
    chi_times = p.chi_times
    chi_values = p.chi_values
    t0 = p.t0
    dt = p.dt
    sps = p.steps_per_sample
    nsamp = p.n_samples
    a = p.drift
    b = p.kick
    inv_iref = p.inv_iref
    rot_axis = p.rot_axis
    rot_coef = p.rot_coef
    rot_len = p.rot_len
    exact = p.exact
    e_lo = p.exact_perm[0]
    e_mid = p.exact_perm[1]
    e_hi = p.exact_perm[2]
    e_sgn = p.exact_sgn
    e_cs = p.exact_cs
    I0 = p.inertia[0]
    I1 = p.inertia[1]
    I2 = p.inertia[2]
    m_lo = p.m_lo
    m_hi = p.m_hi
    noise = p.noise
    ou = p.ou
    ou_half = p.ou_half
    shot = p.shot
    shot_half = p.shot_half
    use_gas = ou[0] < 1.0 or ou[1] < 1.0 or ou[2] < 1.0
    use_shot = shot[0] > 0.0
    det_sigma = p.det_sigma
    delay = p.delay
    use_det = det_sigma > 0.0
    use_delay = delay > 0.0
    dcoef = p.detector
    detq = p.has_detector
    bounded = m_lo > 0.0 or m_hi < math.inf
    use_ctl = p.ctl
    c_r0 = p.ctl_r0
    c_free = p.ctl_free
    c_ang = p.ctl_angle
    c_tq = p.ctl_torque
    c_cf = p.ctl_coef
    c_sig = p.ctl_sigma
    c_tmax = p.ctl_tmax
    c_kal = p.ctl_kalman
    c_par = p.ctl_parametric
    c_H = p.ctl_signal
    c_w = p.ctl_omega
    c_dly = p.ctl_delay
    c_sf = p.ctl_sensor
    c_sg = p.ctl_sensor_gain
    cp = p.com_p
    write_loop = out_loop.shape[1] == p.n_samples
    N = q0.shape[0]
    W = _LANES
    nblk = (N + W - 1) // W
    ns = b.shape[0]
    nchi = chi_times.shape[0]
    sync = noise != 0 or use_det or use_delay or use_ctl  # state needed at every step start
    fsal = a[0] == 0.0 and a[ns] == 0.0
    nhist = history_rows(delay)
    koff = np.empty(ns)  # time offsets (in steps) of the kicks within a step
    acc = 0.0
    for c in range(ns):
        acc += a[c]
        koff[c] = acc
    for blk in prange(nblk):
        i0 = blk * W
        m = min(W, N - i0)
        qw = np.empty(W)
        qx = np.empty(W)
        qy = np.empty(W)
        qz = np.empty(W)
        px = np.empty(W)
        py = np.empty(W)
        pz = np.empty(W)
        S = (qw, qx, qy, qz, px, py, pz)  # the state of the block
        qv = (qx, qy, qz)
        pv = (px, py, pz)
        qa = qv[e_lo]  # the canonical frame of the exact drift
        qb = qv[e_mid]
        qc = qv[e_hi]
        pa = pv[e_lo]
        pb = pv[e_mid]
        pc = pv[e_hi]
        C = (
            np.empty(W),
            np.empty(W),
            np.empty(W),
            np.empty(W),
            np.empty(W),
            np.empty(W),
            np.empty(W),
        )
        cpx, cpy, cpz = C[4], C[5], C[6]  # saved pi before a kick
        fl = np.zeros(W)  # per lane: largest b^2 of a drift, or 1 where a kick is redone
        tbx = np.empty(W)
        tby = np.empty(W)
        tbz = np.empty(W)
        s0a = np.empty(W)
        kap = np.empty(W)
        st = np.empty((W, 4), dtype=np.uint64)
        spare = np.zeros(W)
        has = np.zeros(W, dtype=np.bool_)
        eta = np.zeros(W)  # detection noise of the current step (1/s)
        hist = np.zeros((nhist, W))  # measured q q' at step starts (delay)
        es = np.zeros((6, W))  # the estimators' states (s0, s1) of modes x, y, z
        tl = np.zeros((3, W))  # the loop's lab torque over the current step (N m)
        rec = np.zeros((9, W))  # record, theta_hat, rate_hat of the last measurement
        flip = np.ones((3, W))  # the nearest equilibrium's flip F_e = diag(flip)
        qqe = np.zeros(W)  # the estimate's q q' (parametric feedback on the record)
        tbuf = np.zeros((max(c_dly, 1), 3, W))  # the commanded torques of the delay
        qbuf = np.zeros((max(c_dly, 1), W))  # the estimate's q q' of the delay (parametric)
        cfb = c_cf.copy()  # the block's coefficients (a Kalman mode's follow its Riccati)
        T = (np.empty(W), np.empty(W), np.empty(W), np.empty(W), np.empty(W), np.empty(W))
        gk = np.empty(W)  # per lane: g(r) tk, the optical kick's time at the lane's position
        ric = c_kal[:, 10:13].copy()  # the Kalman modes' predicted covariances
        for l in range(W):
            i = i0 + l if l < m else i0
            qw[l] = q0[i, 0]
            qx[l] = q0[i, 1]
            qy[l] = q0[i, 2]
            qz[l] = q0[i, 3]
            px[l] = pi0[i, 0]
            py[l] = pi0[i, 1]
            pz[l] = pi0[i, 2]
            for c in range(4):
                st[l, c] = rng[i, c]
            if com is not None:
                for c in range(6):
                    T[c][l] = c0[i, c]
        for l in range(m):
            out_q[i0 + l, 0, 0] = qw[l]
            out_q[i0 + l, 0, 1] = qx[l]
            out_q[i0 + l, 0, 2] = qy[l]
            out_q[i0 + l, 0, 3] = qz[l]
            out_pi[i0 + l, 0, 0] = px[l]
            out_pi[i0 + l, 0, 1] = py[l]
            out_pi[i0 + l, 0, 2] = pz[l]
            if com is not None:
                for c in range(6):
                    out_c[i0 + l, 0, c] = T[c][l]
        j = 0
        step = 0
        pend = 0.0
        kpend = 0.0
        for s in range(1, nsamp):
            for _k in range(sps):
                t = t0 + step * dt
                while j + 1 < nchi and chi_times[j + 1] <= t + 1e-6 * dt:
                    j += 1
                chir2 = chi_values[j] * r2
                plain = chir2 == 0.0 or not has_signal
                last = sync or _k == sps - 1
                merge = fsal and not last
                if merge and j + 1 < nchi:
                    merge = chi_times[j + 1] > t + dt + 1e-6 * dt
                if noisy is not None and noise != 0 and _k == 0:
                    _noise_block(S, st, spare, has, use_gas, use_shot, ou_half, shot_half, al)
                if lab is not None and use_det:
                    for l in range(W):
                        eta[l] = det_sigma * normal(st, spare, has, l)
                if lab is not None and use_delay:
                    hrow = step % nhist
                    for l in range(W):
                        u0, u1, u2, v0, v1, v2, r0, r1, r2_ = _rows(qw[l], qx[l], qy[l], qz[l])
                        if detq:
                            h0, h1, h2 = detector_rate_vector(
                                u0, u1, u2, v0, v1, v2, r0, r1, r2_, dcoef
                            )
                            cx, cy, cz = inv_i[0] * h0, inv_i[1] * h1, inv_i[2] * h2
                        else:
                            cx, cy, cz = _feedback_vector(
                                u0, u1, u2, v0, v1, v2, r0, r1, r2_, e1, e2, wt, inv_i
                            )
                        hist[hrow, l] = cx * px[l] + cy * py[l] + cz * pz[l] + eta[l]
                if ctl is not None and use_ctl:
                    _loop_block(S, rec, flip, c_r0, c_free, c_ang, c_sf, c_sg)
                    for k in range(3):
                        if c_kal[k, 9] > 0.0:
                            riccati_step(cfb[k], ric[k], c_kal[k])
                    _loop_laws(
                        st, spare, has, es, tl, rec, flip, cfb, c_sig, c_tmax, c_tq, tbuf,
                        step % max(c_dly, 1), c_dly,
                    )  # fmt: skip
                    if c_par:
                        _loop_signal(rec, c_H, qqe)
                        if c_dly > 0:  # the modulation of the estimate c_dly samples before
                            _delay_signal(qqe, qbuf, step % c_dly)
                        _loop_modulated_prediction(
                            es, rec, qqe, 0.0 if plain else chir2, m_lo, m_hi, c_w, dt
                        )
                    if write_loop and _k == 0:
                        for l in range(m):
                            for c in range(9):
                                out_loop[i0 + l, s - 1, c] = rec[c, l]
                for sub in range(ns + 1):
                    if sub < ns:
                        tau = (a[sub] + pend) * dt
                        pend = 0.0
                    elif last:
                        tau = a[ns] * dt
                    else:
                        pend = a[ns]
                        break
                    if xdrift is not None and tau != 0.0 and exact == 2:
                        for c in range(7):
                            for l in range(W):
                                C[c][l] = S[c][l]
                        free_rotation_block(qw, qa, qb, qc, pa, pb, pc, e_sgn, tau, e_cs, fl)
                        redo = 0.0
                        for l in range(W):
                            redo = max(redo, fl[l])
                        if redo != 0.0:
                            for l in range(W):  # the rare lanes: scalar, from the copy
                                if fl[l] != 0.0:
                                    r = free_rotation(
                                        C[0][l], C[1][l], C[2][l], C[3][l], C[4][l], C[5][l],
                                        C[6][l], tau, I0, I1, I2,
                                    )  # fmt: skip
                                    qw[l], qx[l], qy[l], qz[l], px[l], py[l], pz[l] = r
                    elif xdrift is not None and tau != 0.0 and exact == 1:
                        for l in range(W):  # per lane, no reductions: bitwise per lane
                            qw[l], qx[l], qy[l], qz[l], px[l], py[l], pz[l] = free_rotation(
                                qw[l], qx[l], qy[l], qz[l], px[l], py[l], pz[l], tau, I0, I1, I2
                            )
                    elif tau != 0.0:
                        _drift_block(
                            S,
                            C,
                            fl,
                            tau,
                            inv_iref,
                            rot_axis[sub],
                            rot_coef[sub],
                            rot_len[sub],
                        )
                    if com is not None and tau != 0.0:
                        for c in range(3):
                            for l in range(W):
                                T[c][l] += T[3 + c][l] * tau
                    if sub == ns:
                        break
                    tk = (b[sub] + kpend) * dt if sub == 0 else b[sub] * dt
                    kpend = 0.0
                    if merge and sub == ns - 1:
                        kpend = b[sub]
                        continue
                    if com is not None and (plain or fbk is None):  # fused: one pass
                        _com_plain_kick(S, T, tk, al, w2x, w2y, cp, diag, dc)
                        continue
                    if com is not None:
                        _com_kick(S, T, gk, tk, al, w2x, w2y, cp)
                    if ctl is not None and use_ctl:
                        for l in range(W):  # the loop's torque, constant in the lab frame
                            u0, u1, u2, v0, v1, v2, r0, r1, r2_ = _rows(qw[l], qx[l], qy[l], qz[l])
                            gx, gy, gz = tl[0, l], tl[1, l], tl[2, l]
                            px[l] += tk * (u0 * gx + v0 * gy + r0 * gz)
                            py[l] += tk * (u1 * gx + v1 * gy + r1 * gz)
                            pz[l] += tk * (u2 * gx + v2 * gy + r2_ * gz)
                    if ctl is not None and c_par and not plain:
                        # parametric feedback on the record: m from the estimate, held
                        for l in range(W):
                            u0, u1, u2, v0, v1, v2, _r0, _r1, _r2 = _rows(
                                qw[l], qx[l], qy[l], qz[l]
                            )
                            tx, ty, tz = _body_torque(u0, u1, u2, v0, v1, v2, al, w2x, w2y)
                            tkl = gk[l] if com is not None else tk
                            f = tkl * min(max(1.0 + chir2 * qqe[l], m_lo), m_hi)
                            px[l] += tx * f
                            py[l] += ty * f
                            pz[l] += tz * f
                        continue
                    if lab is not None and use_delay and not plain:
                        # the delayed measured signal: m constant over the kick
                        j0, j1, j2, j3, h0, h1, h2, h3, have = delayed_weights(
                            step + koff[sub] - delay, nhist
                        )
                        for l in range(W):
                            u0, u1, u2, v0, v1, v2, _r0, _r1, _r2 = _rows(
                                qw[l], qx[l], qy[l], qz[l]
                            )
                            tx, ty, tz = _body_torque(u0, u1, u2, v0, v1, v2, al, w2x, w2y)
                            sd = h0 * hist[j0, l] + h1 * hist[j1, l] + h2 * hist[j2, l]
                            sd += h3 * hist[j3, l]
                            mm = 1.0 + chir2 * sd if have else 1.0
                            tkl = gk[l] if com is not None else tk
                            f = tkl * min(max(mm, m_lo), m_hi)
                            px[l] += tx * f
                            py[l] += ty * f
                            pz[l] += tz * f
                        continue
                    if plain or fbk is None:
                        if diag:
                            for l in range(W):
                                u0, u1, u2, v0, v1, v2, _r0, _r1, _r2 = _rows(
                                    qw[l], qx[l], qy[l], qz[l]
                                )
                                tx, ty, tz = _body_torque_diag(u0, u1, u2, v0, v1, v2, dc)
                                tkl = gk[l] if com is not None else tk
                                px[l] += tx * tkl
                                py[l] += ty * tkl
                                pz[l] += tz * tkl
                        else:
                            for l in range(W):
                                u0, u1, u2, v0, v1, v2, _r0, _r1, _r2 = _rows(
                                    qw[l], qx[l], qy[l], qz[l]
                                )
                                tx, ty, tz = _body_torque(u0, u1, u2, v0, v1, v2, al, w2x, w2y)
                                tkl = gk[l] if com is not None else tk
                                px[l] += tx * tkl
                                py[l] += ty * tkl
                                pz[l] += tz * tkl
                        continue
                    wide = False
                    if diag:
                        for l in range(W):
                            u0, u1, u2, v0, v1, v2, r0, r1, r2_ = _rows(qw[l], qx[l], qy[l], qz[l])
                            tx, ty, tz = _body_torque_diag(u0, u1, u2, v0, v1, v2, dc)
                            ax = px[l]
                            ay = py[l]
                            az = pz[l]
                            if lab is not None and detq:
                                h0, h1, h2 = detector_rate_vector(
                                    u0, u1, u2, v0, v1, v2, r0, r1, r2_, dcoef
                                )
                                cx, cy, cz = inv_i[0] * h0, inv_i[1] * h1, inv_i[2] * h2
                            else:
                                cx, cy, cz = _feedback_vector(
                                    u0, u1, u2, v0, v1, v2, r0, r1, r2_, e1, e2, wt, inv_i
                                )
                            f, need, s0, kp = _feedback_kick(
                                cx,
                                cy,
                                cz,
                                tx,
                                ty,
                                tz,
                                ax,
                                ay,
                                az,
                                chir2,
                                gk[l] if com is not None else tk,
                                m_lo,
                                m_hi,
                                bounded,
                                chir2 * eta[l] if lab is not None else 0.0,
                            )
                            fl[l] = 1.0 if need else 0.0
                            wide |= need
                            tbx[l] = tx
                            tby[l] = ty
                            tbz[l] = tz
                            s0a[l] = s0
                            kap[l] = kp
                            cpx[l] = ax
                            cpy[l] = ay
                            cpz[l] = az
                            px[l] = ax + tx * f
                            py[l] = ay + ty * f
                            pz[l] = az + tz * f
                    else:
                        for l in range(W):
                            u0, u1, u2, v0, v1, v2, r0, r1, r2_ = _rows(qw[l], qx[l], qy[l], qz[l])
                            tx, ty, tz = _body_torque(u0, u1, u2, v0, v1, v2, al, w2x, w2y)
                            ax = px[l]
                            ay = py[l]
                            az = pz[l]
                            if lab is not None and detq:
                                h0, h1, h2 = detector_rate_vector(
                                    u0, u1, u2, v0, v1, v2, r0, r1, r2_, dcoef
                                )
                                cx, cy, cz = inv_i[0] * h0, inv_i[1] * h1, inv_i[2] * h2
                            else:
                                cx, cy, cz = _feedback_vector(
                                    u0, u1, u2, v0, v1, v2, r0, r1, r2_, e1, e2, wt, inv_i
                                )
                            f, need, s0, kp = _feedback_kick(
                                cx,
                                cy,
                                cz,
                                tx,
                                ty,
                                tz,
                                ax,
                                ay,
                                az,
                                chir2,
                                gk[l] if com is not None else tk,
                                m_lo,
                                m_hi,
                                bounded,
                                chir2 * eta[l] if lab is not None else 0.0,
                            )
                            fl[l] = 1.0 if need else 0.0
                            wide |= need
                            tbx[l] = tx
                            tby[l] = ty
                            tbz[l] = tz
                            s0a[l] = s0
                            kap[l] = kp
                            cpx[l] = ax
                            cpy[l] = ay
                            cpz[l] = az
                            px[l] = ax + tx * f
                            py[l] = ay + ty * f
                            pz[l] = az + tz * f
                    if wide:
                        for l in range(W):
                            if fl[l] != 0.0:
                                tkl = gk[l] if com is not None else tk
                                F = kick_exact(s0a[l], kap[l], tkl, m_lo, m_hi)
                                px[l] = cpx[l] + tbx[l] * F
                                py[l] = cpy[l] + tby[l] * F
                                pz[l] = cpz[l] + tbz[l] * F
                step += 1
                if noisy is not None and noise != 0:
                    half = _k == sps - 1
                    _noise_block(
                        S,
                        st,
                        spare,
                        has,
                        use_gas,
                        use_shot,
                        ou_half if half else ou,
                        shot_half if half else shot,
                        al,
                    )
            for l in range(W):
                w = qw[l]
                x = qx[l]
                y = qy[l]
                z = qz[l]
                r = 1.5 - 0.5 * (w * w + x * x + y * y + z * z)
                qw[l] = w * r
                qx[l] = x * r
                qy[l] = y * r
                qz[l] = z * r
            for l in range(m):
                out_q[i0 + l, s, 0] = qw[l]
                out_q[i0 + l, s, 1] = qx[l]
                out_q[i0 + l, s, 2] = qy[l]
                out_q[i0 + l, s, 3] = qz[l]
                out_pi[i0 + l, s, 0] = px[l]
                out_pi[i0 + l, s, 1] = py[l]
                out_pi[i0 + l, s, 2] = pz[l]
                if com is not None:
                    for c in range(6):
                        out_c[i0 + l, s, c] = T[c][l]
        if ctl is not None and use_ctl and write_loop:  # the last sample's measurement
            st_run = st.copy()  # its draws leave the returned streams as without loop_out
            spare_run = spare.copy()
            has_run = has.copy()
            _loop_block(S, rec, flip, c_r0, c_free, c_ang, c_sf, c_sg)
            for k in range(3):
                if c_kal[k, 9] > 0.0:
                    riccati_step(cfb[k], ric[k], c_kal[k])
            _loop_laws(
                st, spare, has, es, tl, rec, flip, cfb, c_sig, c_tmax, c_tq, tbuf,
                step % max(c_dly, 1), c_dly,
            )  # fmt: skip
            for l in range(m):
                for c in range(9):
                    out_loop[i0 + l, nsamp - 1, c] = rec[c, l]
            st[:, :] = st_run
            spare[:] = spare_run
            has[:] = has_run
        for l in range(m):
            for c in range(4):
                rng[i0 + l, c] = st[l, c]
