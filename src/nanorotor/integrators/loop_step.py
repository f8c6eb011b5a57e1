"""The measured feedback loop of the general kernel, one sample: angles, record, estimate, torque.

Compiled helpers of .rigid_kernel for ``[measurement]`` with a linear law (issue 23;
docs/feedback.md). Once per step, at its start t_n, each lane

1. measures the mode angles theta (:func:`mode_angles`): the small lab rotation phi that carries
   the nearest equilibrium orientation F_e R0 to R (F_e a rotation by pi about a lab axis, the
   potential's symmetry; for a body with a free axis k, the swing of axis k alone), in its sine
   form vee(Q - Q^T)/2 (Q = R R0_e^T; equal to the rotation vector to first order, O(phi^3)
   apart), mapped onto R0 (phi -> F_e phi) and into mode angles theta = M phi
   (M = diag|V_k| V^-1: theta_k is the rotation about lab axis k for a body whose modes are the
   lab axes, the mode coordinate scaled to an angle otherwise);
2. records y_k = theta_k + v_k (v_k: the imprecision, standard deviation ``sigma_k`` per sample);
3. runs the mode's linear estimator and law (:func:`loop_estimate`, :func:`loop_update`: the
   one form of nanorotor.control.linear, est = P s + k y, T = clip(-L est), s <- F s + G y +
   Bu U with U the applied torque: T, or with a delay of d samples the T of d samples before); a
   Kalman filter's coefficients follow its Riccati recursion (:func:`riccati_step`) from the
   prior of the initial states, so that it converges from a hot start as a lab's filter does;
4. holds the lab torque tau = F_e D T (D's column k: the torque direction of mode k about the
   principal equilibrium, F_e carrying it to the equilibrium the body is at) over the step.
"""

from __future__ import annotations

from numba import njit

from . import compile_target  # noqa: F401  (numba's CPU target, before any compile)

__all__ = ["COEFFICIENTS", "KALMAN", "loop_estimate", "loop_update", "mode_angles", "riccati_step"]

#: the columns of a mode's coefficient row: P (2x2, row-major), k, F (2x2), G, Bu, L
COEFFICIENTS = 16


@njit(cache=True, inline="always")
def mode_angles(u0, u1, u2, v0, v1, v2, r0, r1, r2, e, free, M):
    """(theta_x, theta_y, theta_z, fx, fy, fz): the mode angles (rad) of the orientation with
    rows (u, v, r) of R, and the nearest equilibrium's flip F_e = diag(fx, fy, fz), which maps
    the loop's lab torque back from the principal equilibrium (tau -> F_e tau). ``e`` (9,) R0
    row-major, ``free`` the free lab axis (-1: none), ``M`` (9,) row-major (module
    docstring)."""
    # Q = R R0^T: Q[a, b] = R[a, :] . R0[b, :]
    q00 = u0 * e[0] + u1 * e[1] + u2 * e[2]
    q01 = u0 * e[3] + u1 * e[4] + u2 * e[5]
    q02 = u0 * e[6] + u1 * e[7] + u2 * e[8]
    q10 = v0 * e[0] + v1 * e[1] + v2 * e[2]
    q11 = v0 * e[3] + v1 * e[4] + v2 * e[5]
    q12 = v0 * e[6] + v1 * e[7] + v2 * e[8]
    q20 = r0 * e[0] + r1 * e[1] + r2 * e[2]
    q21 = r0 * e[3] + r1 * e[4] + r2 * e[5]
    q22 = r0 * e[6] + r1 * e[7] + r2 * e[8]
    # the nearest equilibrium F_e R0, F_e = diag(fx, fy, fz) (Q_e = Q F_e)
    fx, fy, fz = 1.0, 1.0, 1.0
    if free < 0:
        best = q00 + q11 + q22
        cand = q00 - q11 - q22
        if cand > best:
            best, fx, fy, fz = cand, 1.0, -1.0, -1.0
        cand = -q00 + q11 - q22
        if cand > best:
            best, fx, fy, fz = cand, -1.0, 1.0, -1.0
        cand = -q00 - q11 + q22
        if cand > best:
            fx, fy, fz = -1.0, -1.0, 1.0
        p0 = 0.5 * (q21 * fy - q12 * fz)
        p1 = 0.5 * (q02 * fz - q20 * fx)
        p2 = 0.5 * (q10 * fx - q01 * fy)
    else:
        # axis k is free: the swing e_k x (Q_e e_k), the flip whose axis k is nearest
        qkk = q00 if free == 0 else (q11 if free == 1 else q22)
        if qkk < 0.0:  # flip axis k: the two flips with f_k = -1 give the same swing
            if free == 0:
                fx, fy, fz = -1.0, 1.0, -1.0
            elif free == 1:
                fx, fy, fz = 1.0, -1.0, -1.0
            else:
                fx, fy, fz = 1.0, -1.0, -1.0
        if free == 0:
            c0, c1, c2 = q00 * fx, q10 * fx, q20 * fx
            p0, p1, p2 = 0.0, -c2, c1
        elif free == 1:
            c0, c1, c2 = q01 * fy, q11 * fy, q21 * fy
            p0, p1, p2 = c2, 0.0, -c0
        else:
            c0, c1, c2 = q02 * fz, q12 * fz, q22 * fz
            p0, p1, p2 = -c1, c0, 0.0
    p0 *= fx
    p1 *= fy
    p2 *= fz
    return (
        M[0] * p0 + M[1] * p1 + M[2] * p2,
        M[3] * p0 + M[4] * p1 + M[5] * p2,
        M[6] * p0 + M[7] * p1 + M[8] * p2,
        fx,
        fy,
        fz,
    )


@njit(cache=True, inline="always")
def loop_estimate(y, s0, s1, c, tmax):
    """One sample of a mode's estimator and law: (theta_hat, rate_hat, T) from the record y
    (rad), the estimator state (s0, s1) and the coefficient row ``c`` (:data:`COEFFICIENTS`: P,
    k, F, G, Bu, L); the commanded torque T = -L est (N m) is clipped to +-tmax."""
    e0 = c[0] * s0 + c[1] * s1 + c[4] * y
    e1 = c[2] * s0 + c[3] * s1 + c[5] * y
    T = -(c[14] * e0 + c[15] * e1)
    T = min(max(T, -tmax), tmax)
    return e0, e1, T


@njit(cache=True, inline="always")
def loop_update(y, s0, s1, c, U):
    """The estimator's next state s' = F s + G y + Bu U, U the torque applied over this sample
    (the command, or with a delay the command of d samples before)."""
    n0 = c[6] * s0 + c[7] * s1 + c[10] * y + c[12] * U
    n1 = c[8] * s0 + c[9] * s1 + c[11] * y + c[13] * U
    return n0, n1


#: the columns of a mode's Kalman row: A_d (2x2, row-major), B_d, Q_d (q00, q01, q11), R, and
#: the prior covariance of the initial state (s00, s01, s11)
KALMAN = 13


@njit(cache=True)
def riccati_step(c, s, kal):
    """One step of the Kalman filter's Riccati recursion for one mode: from the predicted
    covariance s = (s00, s01, s11) (updated in place to the next one) the gain K of this sample
    and the estimator's coefficients P = I - K C, k = K, F = A_d P, G = A_d K, Bu = B_d written
    into the coefficient row ``c`` (:data:`COEFFICIENTS`; L untouched). ``kal``: the mode's
    Kalman row (:data:`KALMAN`). The recursion does not depend on the data, so every lane of a
    block shares it; from the prior of the initial states it converges to the stationary filter
    of nanorotor.control.linear.kalman (docs/feedback.md)."""
    a00, a01, a10, a11 = kal[0], kal[1], kal[2], kal[3]
    s00, s01, s11 = s[0], s[1], s[2]
    den = s00 + kal[9]
    k0 = s00 / den
    k1 = s01 / den
    # filtered covariance (I - K C) S^-
    f00 = (1.0 - k0) * s00
    f01 = (1.0 - k0) * s01
    f11 = s11 - k1 * s01
    # predicted: A f A^T + Q
    t00 = a00 * f00 + a01 * f01
    t01 = a00 * f01 + a01 * f11
    t10 = a10 * f00 + a11 * f01
    t11 = a10 * f01 + a11 * f11
    s[0] = t00 * a00 + t01 * a01 + kal[6]
    s[1] = t00 * a10 + t01 * a11 + kal[7]
    s[2] = t10 * a10 + t11 * a11 + kal[8]
    p00, p01, p10, p11 = 1.0 - k0, 0.0, -k1, 1.0
    c[0] = p00
    c[1] = p01
    c[2] = p10
    c[3] = p11
    c[4] = k0
    c[5] = k1
    c[6] = a00 * p00 + a01 * p10
    c[7] = a00 * p01 + a01 * p11
    c[8] = a10 * p00 + a11 * p10
    c[9] = a10 * p01 + a11 * p11
    c[10] = a00 * k0 + a01 * k1
    c[11] = a10 * k0 + a11 * k1
    c[12] = kal[4]
    c[13] = kal[5]
