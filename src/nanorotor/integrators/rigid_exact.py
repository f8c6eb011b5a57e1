"""The exact free rotation of a rigid body (asymmetric top) over a time h (numba).

State (SI): a unit quaternion q = (w, x, y, z) (body -> lab) and the body angular momentum
pi (kg m^2/s); moments of inertia I = (I_x, I_y, I_z) (kg m^2), any order; h (s), any sign.
The free motion (docs/rigid_body.md Eq. R3 without torque)::

    pi' = pi x Omega,   q' = 1/2 q (x) (0, Omega),   Omega = I^-1 pi,

keeps L^2 = |pi|^2 and 2T = sum_n pi_n^2 / I_n. With i, j, k a relabelling of the axes (j the
middle moment, k the axis that pi circles: the largest moment when L^2 > 2T I_j, the smallest
when L^2 < 2T I_j; the middle-axis separatrix is L^2 = 2T I_j), the classical Jacobi solution
(Landau & Lifshitz, Mechanics, Sec. 37) is

    pi_i = A_i cn(w | m),   pi_j = A_j sn(w | m),   pi_k = sigma_k A_k dn(w | m),
    w = w0 + sigma_j omega t,
    A_i^2 = I_i (L^2 - 2T I_k) / (I_i - I_k),   A_j^2 = I_j (L^2 - 2T I_k) / (I_j - I_k),
    A_k^2 = I_k (L^2 - 2T I_i) / (I_k - I_i),
    omega^2 = (I_k - I_j)(L^2 - 2T I_i) / (I_i I_j I_k),
    m = (I_j - I_i)(2T I_k - L^2) / ((I_k - I_j)(L^2 - 2T I_i)),
    1 - m = (I_k - I_i)(L^2 - 2T I_j) / ((I_k - I_j)(L^2 - 2T I_i)),

sigma_k = sign(pi_k) (constant), sigma_j = -eps_ijk sigma_k sign(I_j - I_k). The step never needs
w0: the addition theorem of sn, cn, dn (Abramowitz & Stegun 16.17) advances (pi_i, pi_j, pi_k)
from their own values with (sn, cn, dn)(omega h | m) alone, written so that no amplitude is
divided by (near a pure rotation about k, A_i, A_j -> 0 and m -> 0; only A_i/A_j and m/A_j^2,
both finite, appear). Each L^2 - 2T I_n is a sum of terms of one sign (the n term drops out),
except L^2 - 2T I_j, the distance from the separatrix.

Orientation (Celledoni, Fasso, Safstrom & Zanna, SIAM J. Sci. Comput. 30 (2008), "An efficient
and exact method for the free rigid body", in this notation): the lab angular momentum R pi is
fixed. With e = sigma_k e_k and A(pi) the smallest rotation taking pi/|pi| to e, write
R(t) = R(0) A(0)^T Z_e(psi(t)) A(t), Z_e a rotation about e; then R' = R [Omega]x gives

    psi' = L / I_k + (2T I_k - L^2) / (I_k L) / (1 + |pi_k| / L)

(the twist of the smallest rotation is (u x u').e / (1 + u.e), u = pi/L, and
sum_{n != k} u_n^2 (1/I_n - 1/I_k) = 2T/L^2 - 1/I_k is constant), i.e.
q(h) = q(0) (x) a(0)* (x) (cos psi/2, sin psi/2 e) (x) a(h), a(pi) = (L + |pi_k|, pi x e) / norm.
1 + |pi_k|/L >= 1: no singularity on the whole orbit, the separatrix included.
int_0^h dt / (1 + |pi_k(t)| / L) is an incomplete elliptic integral of the third kind (in the
amplitude of w). It is evaluated here by Gauss-Legendre quadrature of the rate over the interval,
not by Carlson's R_J: the integrand is bounded (in [1/2, 1]), analytic and periodic in w with
period 2K(m), so over a short interval a few nodes reach rounding (the node counts below are
checked numerically, not derived from a bound on the singularities off the real axis); the
nodes reuse the addition theorem (one sn, cn, dn per node), and no unwrapping of the amplitude
over periods or branch choices (needed for Pi(n; phi | m) from R_F and R_J) arise. Rules: for
|omega h| <= ``GL3_U`` three nodes, up to ``SERIES_U`` four (at most 7e-16 and 5e-16 relative,
the rounding floor, over random bodies and momenta near and away from the separatrix against a
20-node rule), with the Maclaurin series of sn, cn, dn; otherwise panels of length <= ``PANEL``
in w with eight nodes each (at most 7e-16 relative against 20-node panels of length 0.1, and
1e-12 against scipy's quad of the scipy.special route in tests/test_rigid_exact.py, quad's own
tolerance), with the descending Landen transformation (AGM) for sn, cn, dn.

Two equal moments: the exact free symmetric top (the Casimir rotation |pi|^2 / (2 I_r) and one
rotation about the distinct axis, nanorotor.integrators.rigid_flows); three: the Casimir part only.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from . import compile_target  # noqa: F401  (numba's CPU target, before any compile)
from .rigid_flows import cos_sinc, cos_sinc_series, rotate_about_axis, rotate_about_pi

__all__ = [
    "SERIES_U",
    "PANEL",
    "ellipj",
    "ellipj_series",
    "ellipj_landen",
    "free_rotation",
    "free_rotation_rate_integral",
]

#: |u| up to which sn, cn, dn use their Maclaurin series (truncation < 1e-19)
SERIES_U = 0.05
#: |omega h| up to which three nodes are used (four up to SERIES_U)
GL3_U = 0.02
#: panel length in the elliptic argument w of the general quadrature rule
PANEL = 0.5

_X3, _W3 = np.polynomial.legendre.leggauss(3)
_X4, _W4 = np.polynomial.legendre.leggauss(4)
_X8, _W8 = np.polynomial.legendre.leggauss(8)
GL3_X = tuple(float(v) for v in _X3)
GL3_W = tuple(float(v) for v in _W3)
GL4_X = tuple(float(v) for v in _X4)
GL4_W = tuple(float(v) for v in _W4)
GL8_X = tuple(float(v) for v in _X8)
GL8_W = tuple(float(v) for v in _W8)


# --------------------------------------------------------------------------------------------
# Jacobi elliptic functions
# --------------------------------------------------------------------------------------------


@njit(cache=True, inline="always")
def series_coefficients(m):
    """The Maclaurin coefficients of sn, cn, dn in u (Abramowitz & Stegun 16.22), as
    (s3, s5, s7, s9, s11, c4, c6, c8, c10, d2, d4, d6, d8, d10): sn = u - s3 u^3 + s5 u^5 - ...,
    cn = 1 - u^2/2 + c4 u^4 - ..., dn = 1 - d2 u^2 + d4 u^4 - ..."""
    m2 = m * m
    m3 = m2 * m
    m4 = m3 * m
    return (
        (1.0 + m) / 6.0,
        (1.0 + 14.0 * m + m2) / 120.0,
        (1.0 + 135.0 * m + 135.0 * m2 + m3) / 5040.0,
        (1.0 + 1228.0 * m + 5478.0 * m2 + 1228.0 * m3 + m4) / 362880.0,
        (1.0 + 11069.0 * m + 165826.0 * m2 + 165826.0 * m3 + 11069.0 * m4 + m4 * m) / 39916800.0,
        (1.0 + 4.0 * m) / 24.0,
        (1.0 + 44.0 * m + 16.0 * m2) / 720.0,
        (1.0 + 408.0 * m + 912.0 * m2 + 64.0 * m3) / 40320.0,
        (1.0 + 3688.0 * m + 30768.0 * m2 + 15808.0 * m3 + 256.0 * m4) / 3628800.0,
        0.5 * m,
        m * (4.0 + m) / 24.0,
        m * (16.0 + 44.0 * m + m2) / 720.0,
        m * (64.0 + 912.0 * m + 408.0 * m2 + m3) / 40320.0,
        m * (256.0 + 15808.0 * m + 30768.0 * m2 + 3688.0 * m3 + m4) / 3628800.0,
    )


@njit(cache=True, inline="always")
def series_eval(u, cf):
    """(sn, cn, dn)(u | m) from :func:`series_coefficients` (m)."""
    u2 = u * u
    s3, s5, s7, s9, s11, c4, c6, c8, c10, d2, d4, d6, d8, d10 = cf
    sn = u * (1.0 - u2 * (s3 - u2 * (s5 - u2 * (s7 - u2 * (s9 - u2 * s11)))))
    cn = 1.0 - u2 * (0.5 - u2 * (c4 - u2 * (c6 - u2 * (c8 - u2 * c10))))
    dn = 1.0 - u2 * (d2 - u2 * (d4 - u2 * (d6 - u2 * (d8 - u2 * d10))))
    return sn, cn, dn


@njit(cache=True)
def ellipj_series(u, m):
    """(sn, cn, dn)(u | m) by their Maclaurin series through u^11 (sn) and u^10 (cn, dn)
    (Abramowitz & Stegun 16.22; the next terms are < 1e-19 for |u| <= SERIES_U, 0 <= m <= 1)."""
    return series_eval(u, series_coefficients(m))


@njit(cache=True)
def ellipj_landen(u, m, mc):
    """(sn, cn, dn)(u | m) for 0 <= m <= 1, mc = 1 - m (given separately: accurate near m = 1),
    any real u: the descending Landen transformation / arithmetic-geometric mean (Abramowitz &
    Stegun 16.4): a0 = 1, b0 = sqrt(mc), c0 = sqrt(m); a_n = (a + b)/2, b_n = sqrt(a b),
    c_n = c_{n-1}^2 / (4 a_n) (no cancellation), until c_N / a_N < 1e-9 (the neglected parameter
    (c_N/a_N)^2 < 1e-18); phi_N = 2^N a_N u, phi_{n-1} = (phi_n + asin(c_n/a_n sin phi_n)) / 2;
    sn = sin phi_0, cn = cos phi_0, dn = sqrt(mc + m cn^2) (= sqrt(1 - m sn^2) without the
    cancellation near sn = 1; A&S's cos phi_0 / cos(phi_1 - phi_0) is a ratio of two small numbers
    there). m = 1 (mc = 0): tanh, sech, sech."""
    if mc <= 0.0:
        t = math.tanh(u)
        s = 1.0 / math.cosh(u)
        return t, s, s
    a = 1.0
    b = math.sqrt(mc)
    c = math.sqrt(m)
    ratio = np.empty(48)
    n = 0
    while c > 1e-9 * a and n < 47:
        an = 0.5 * (a + b)
        b = math.sqrt(a * b)
        c = c * c / (4.0 * an)
        a = an
        n += 1
        ratio[n] = c / a
    phi = u * a * 2.0**n
    for r in range(n, 0, -1):
        phi = 0.5 * (phi + math.asin(ratio[r] * math.sin(phi)))
    cn = math.cos(phi)
    return math.sin(phi), cn, math.sqrt(mc + m * cn * cn)


@njit(cache=True)
def ellipj(u, m, mc):
    """(sn, cn, dn)(u | m), 0 <= m <= 1, mc = 1 - m: the series for |u| <= SERIES_U, else the
    Landen transformation (:func:`ellipj_landen`)."""
    if abs(u) <= SERIES_U:
        return ellipj_series(u, m)
    return ellipj_landen(u, m, mc)


# --------------------------------------------------------------------------------------------
# the free asymmetric top
# --------------------------------------------------------------------------------------------


@njit(cache=True)
def _jacobi(p0, p1, p2, I0, I1, I2):
    """The Jacobi parameters of the orbit through pi = (p0, p1, p2): (i, j, k, sigma_j, sigma_k,
    omega, m, mc, A_k, m / A_j^2, A_i / A_j, X = L^2 - 2T I_k). Needs three distinct moments."""
    I = (I0, I1, I2)
    p = (p0, p1, p2)
    lo = 0
    hi = 0
    for n in range(1, 3):
        if I[n] < I[lo]:
            lo = n
        if I[n] > I[hi]:
            hi = n
    j = 3 - lo - hi
    Ij = I[j]
    plo = p[lo]
    phi = p[hi]
    # L^2 - 2T I_j; every 1 - I_a/I_b as (I_b - I_a)/I_b (the difference exact for close moments)
    Z = plo * plo * ((I[lo] - Ij) / I[lo]) + phi * phi * ((I[hi] - Ij) / I[hi])
    if Z >= 0.0:
        k = hi
        i = lo
    else:
        k = lo
        i = hi
    Ii = I[i]
    Ik = I[k]
    pi_ = p[i]
    pj = p[j]
    pk = p[k]
    X = pi_ * pi_ * ((Ii - Ik) / Ii) + pj * pj * ((Ij - Ik) / Ij)  # L^2 - 2T I_k
    Y = pj * pj * ((Ij - Ii) / Ij) + pk * pk * ((Ik - Ii) / Ik)  # L^2 - 2T I_i
    den = (Ik - Ij) * Y
    m = min(max((Ij - Ii) * (-X) / den, 0.0), 1.0)
    mc = min(max((Ik - Ii) * Z / den, 0.0), 1.0)
    Ak = math.sqrt(Ik * Y / (Ik - Ii))
    om = math.sqrt((Ik - Ij) * Y / (Ii * Ij * Ik))
    mA2 = (Ij - Ii) / (Ij * Y)
    rho = math.sqrt(Ii * (Ij - Ik) / (Ij * (Ii - Ik)))
    sk = 1.0 if pk >= 0.0 else -1.0
    eps = 1.0 if j == (i + 1) % 3 else -1.0
    sj = -eps * sk * (1.0 if Ij > Ik else -1.0)
    return i, j, k, sj, sk, om, m, mc, Ak, mA2, rho, X


@njit(cache=True)
def _den(S, C, m, mc, q, sh2, ch2):
    """1 - m sn0^2 S^2, the denominator of the addition theorem (sn0 = pi_j / A_j, S = sn(v),
    C = cn(v); q = m sn0^2, sh2 = sn0^2, ch2 = cn0^2): for m >= 1/2 as cn0^2 + sn0^2 (C^2 +
    mc S^2), a sum of nonnegative terms (near the middle-axis equilibrium 1 - m sn0^2 S^2 is a
    difference of nearly equal numbers); for m < 1/2 directly (cn0, sn0 are then not needed:
    near a pure rotation about k they are 0/0)."""
    if m < 0.5:
        return 1.0 - q * S * S
    return ch2 + sh2 * (C * C + mc * S * S)


@njit(cache=True)
def _series_rule(nodes, weights, v, h, L, apk, g, sj, m, mc, q, sh2, ch2, cf):
    """The Gauss-Legendre rule (nodes, weights on [-1, 1]) of _rate_integral with the series
    sn, cn, dn (|omega h| <= SERIES_U)."""
    total = 0.0
    for n in range(len(nodes)):
        sn, cn, dn = series_eval(0.5 * v * (1.0 + nodes[n]), cf)
        S = sj * sn
        d = _den(S, cn, m, mc, q, sh2, ch2)
        total += weights[n] * (L * d / (L * d + apk * dn - g * S * cn))
    return 0.5 * h * total


@njit(cache=True)
def _rate_integral(pi_, pj, apk, L, h, om, m, mc, Ak, mA2, rho, sj, sh2, ch2, cf):
    """int_0^h dt / (1 + |pi_k(t)| / L) by Gauss-Legendre quadrature (module docstring; cf: the
    series coefficients of m, used for |omega h| <= SERIES_U)."""
    v = om * h
    g = Ak * mA2 / rho * pj * pi_
    q = mA2 * pj * pj
    if abs(v) <= GL3_U:
        return _series_rule(GL3_X, GL3_W, v, h, L, apk, g, sj, m, mc, q, sh2, ch2, cf)
    if abs(v) <= SERIES_U:
        return _series_rule(GL4_X, GL4_W, v, h, L, apk, g, sj, m, mc, q, sh2, ch2, cf)
    total = 0.0
    panels = int(math.ceil(abs(v) / PANEL))
    hp = h / panels
    for pnl in range(panels):
        sub = 0.0
        for n in range(8):
            t = hp * (pnl + 0.5 * (1.0 + GL8_X[n]))
            sn, cn, dn = ellipj(om * t, m, mc)
            S = sj * sn
            d = _den(S, cn, m, mc, q, sh2, ch2)
            sub += GL8_W[n] * (L * d / (L * d + apk * dn - g * S * cn))
        total += sub
    return 0.5 * hp * total


@njit(cache=True)
def _sn_cn_squared(pi_, pj, m, Ii, Ij, Ik, X):
    """(sn0^2, cn0^2) = (pi_j^2 / A_j^2, pi_i^2 / A_i^2) as the two terms of
    X = L^2 - 2T I_k = pi_i^2 (1 - I_k/I_i) + pi_j^2 (1 - I_k/I_j) over X (they add up to 1 to
    rounding); used only for m >= 1/2, where X is not small."""
    if m < 0.5:
        return 0.0, 0.0
    a = pj * pj * ((Ij - Ik) / Ij)
    b = pi_ * pi_ * ((Ii - Ik) / Ii)
    return a / (a + b), b / (a + b)


@njit(cache=True)
def free_rotation_rate_integral(p0, p1, p2, h, I0, I1, I2):
    """(k, sigma_k, J): the reference axis k, sign(pi_k) and J = int_0^h dt / (1 + |pi_k(t)|/L)
    (s) of the orbit through pi (three distinct moments; for tests)."""
    i, j, k, sj, sk, om, m, mc, Ak, mA2, rho, X = _jacobi(p0, p1, p2, I0, I1, I2)
    p = (p0, p1, p2)
    L = math.sqrt(p0 * p0 + p1 * p1 + p2 * p2)
    sh2, ch2 = _sn_cn_squared(
        p[i],
        p[j],
        m,
        I0 if i == 0 else (I1 if i == 1 else I2),
        I0 if j == 0 else (I1 if j == 1 else I2),
        I0 if k == 0 else (I1 if k == 1 else I2),
        X,
    )
    cf = series_coefficients(m)
    J = _rate_integral(p[i], p[j], abs(p[k]), L, h, om, m, mc, Ak, mA2, rho, sj, sh2, ch2, cf)
    return k, sk, J


@njit(cache=True)
def _qmul(a0, a1, a2, a3, b0, b1, b2, b3):
    """Hamilton product a (x) b."""
    return (
        a0 * b0 - a1 * b1 - a2 * b2 - a3 * b3,
        a0 * b1 + a1 * b0 + a2 * b3 - a3 * b2,
        a0 * b2 - a1 * b3 + a2 * b0 + a3 * b1,
        a0 * b3 + a1 * b2 - a2 * b1 + a3 * b0,
    )


@njit(cache=True)
def _align(p0, p1, p2, k, sk):
    """The unit quaternion of the smallest rotation taking pi/|pi| to sigma_k e_k:
    (L + |pi_k|, pi x sigma_k e_k) normalised."""
    L = math.sqrt(p0 * p0 + p1 * p1 + p2 * p2)
    if k == 0:
        c0, c1, c2, pk = 0.0, sk * p2, -sk * p1, p0
    elif k == 1:
        c0, c1, c2, pk = -sk * p2, 0.0, sk * p0, p1
    else:
        c0, c1, c2, pk = sk * p1, -sk * p0, 0.0, p2
    a = L + abs(pk)
    nrm = math.sqrt(a * a + c0 * c0 + c1 * c1 + c2 * c2)
    return a / nrm, c0 / nrm, c1 / nrm, c2 / nrm


@njit(cache=True)
def _symmetric(w, x, y, z, p0, p1, p2, h, I0, I1, I2):
    """The exact free rotation with two or three equal moments: q -> q (x) exp(pi h / (2 I_r))
    (x) (cos b, sin b e_k), pi rotated by -2b about e_k, b = (1/I_k - 1/I_r) pi_k h / 2 (the two
    parts commute; I_r the repeated moment, k the other axis)."""
    if I0 == I1:
        k = 2
        Ir = I0
    elif I1 == I2:
        k = 0
        Ir = I1
    else:
        k = 1
        Ir = I0
    hr = 0.5 * h / Ir
    ux = p0 * hr
    uy = p1 * hr
    uz = p2 * hr
    c, s = cos_sinc(ux * ux + uy * uy + uz * uz)
    w, x, y, z = rotate_about_pi(w, x, y, z, ux, uy, uz, c, s)
    I = (I0, I1, I2)
    p = (p0, p1, p2)
    b = 0.5 * (1.0 / I[k] - 1.0 / Ir) * p[k] * h
    if b == 0.0:
        return w, x, y, z, p0, p1, p2
    c, sn = cos_sinc(b * b)
    s = sn * b
    if k == 0:  # (i, j, k) = (y, z, x)
        w, y, z, x, p1, p2 = rotate_about_axis(w, y, z, x, p1, p2, c, s)
    elif k == 1:  # (z, x, y)
        w, z, x, y, p2, p0 = rotate_about_axis(w, z, x, y, p2, p0, c, s)
    else:  # (x, y, z)
        w, x, y, z, p0, p1 = rotate_about_axis(w, x, y, z, p0, p1, c, s)
    return w, x, y, z, p0, p1, p2


@njit(cache=True)
def free_rotation(w, x, y, z, p0, p1, p2, h, I0, I1, I2):
    """The exact flow of the free rigid body over h (s, any sign): (w, x, y, z, pi_x, pi_y, pi_z)
    at t + h from the unit quaternion q = (w, x, y, z) (body -> lab) and the body angular
    momentum pi (kg m^2/s) at t, moments I0, I1, I2 (kg m^2) along the body axes (module
    docstring: pi by sn, cn, dn and the addition theorem, q by the rotation about the fixed lab
    angular momentum). Two or three equal moments: the exact symmetric top (:func:`_symmetric`).
    """
    if I0 == I1 or I1 == I2 or I0 == I2:
        return _symmetric(w, x, y, z, p0, p1, p2, h, I0, I1, I2)
    L2 = p0 * p0 + p1 * p1 + p2 * p2
    if L2 == 0.0 or h == 0.0:
        return w, x, y, z, p0, p1, p2
    i, j, k, sj, sk, om, m, mc, Ak, mA2, rho, X = _jacobi(p0, p1, p2, I0, I1, I2)
    p = (p0, p1, p2)
    I = (I0, I1, I2)
    pi_ = p[i]
    pj = p[j]
    apk = abs(p[k])
    Ik = I[k]
    L = math.sqrt(L2)
    # pi(h): the addition theorem with (sn, cn, dn)(omega h | m)
    cf = series_coefficients(m)
    v = om * h
    if abs(v) <= SERIES_U:
        sn, cn, dn = series_eval(v, cf)
    else:
        sn, cn, dn = ellipj_landen(v, m, mc)
    S = sj * sn
    sh2, ch2 = _sn_cn_squared(pi_, pj, m, I[i], I[j], Ik, X)
    d = _den(S, cn, m, mc, mA2 * pj * pj, sh2, ch2)
    if d <= 0.0:  # only on the middle-axis equilibrium, cn(omega h) underflowing to 0: pi kept,
        hr = 0.5 * h / I[j]  # q turned about it by |pi| h / I_j
        c, s = cos_sinc(hr * hr * L2)
        w, x, y, z = rotate_about_pi(w, x, y, z, p0 * hr, p1 * hr, p2 * hr, c, s)
        return w, x, y, z, p0, p1, p2
    ni = (pi_ * cn - rho * pj * S * (apk / Ak) * dn) / d
    nj = (pj * cn * dn + pi_ * S * (apk / Ak) / rho) / d
    nk = sk * (apk * dn - Ak * mA2 / rho * pj * pi_ * S * cn) / d
    n0 = ni if i == 0 else (nj if j == 0 else nk)
    n1 = ni if i == 1 else (nj if j == 1 else nk)
    n2 = ni if i == 2 else (nj if j == 2 else nk)
    # q(h) = q (x) a(0)* (x) (cos psi/2, sin psi/2 sigma_k e_k) (x) a(h)
    J = _rate_integral(pi_, pj, apk, L, h, om, m, mc, Ak, mA2, rho, sj, sh2, ch2, cf)
    psi = L * h / Ik - X / (Ik * L) * J
    hp = 0.5 * psi
    c, s = cos_sinc(hp * hp)
    s *= hp * sk
    z0 = c
    z1 = s if k == 0 else 0.0
    z2 = s if k == 1 else 0.0
    z3 = s if k == 2 else 0.0
    a0, a1, a2, a3 = _align(p0, p1, p2, k, sk)
    b0, b1, b2, b3 = _align(n0, n1, n2, k, sk)
    r0, r1, r2, r3 = _qmul(a0, -a1, -a2, -a3, z0, z1, z2, z3)
    r0, r1, r2, r3 = _qmul(r0, r1, r2, r3, b0, b1, b2, b3)
    w, x, y, z = _qmul(w, x, y, z, r0, r1, r2, r3)
    return w, x, y, z, n0, n1, n2


# --------------------------------------------------------------------------------------------
# the lane-blocked form (the kernel's drift): the same equations, branch-free per lane
# --------------------------------------------------------------------------------------------


def canonical_frame(inertia) -> tuple[int, int, int, float, np.ndarray] | None:
    """(lo, mid, hi, sgn, constants) for :func:`free_rotation_block`, or None when two moments
    are equal (the scalar :func:`free_rotation` is used then). The canonical body frame has the
    axes (e_lo, e_mid, sgn e_hi) (sgn = -1 for an odd permutation: a proper rotation, so the free
    flow is the same there, with the quaternion's vector part and pi mapped alike) and moments
    I0 < I1 < I2; constants: the two regimes' coefficients (k = 2, i = 0 when L^2 >= 2T I1;
    k = 0, i = 2 otherwise), each (I_i - I_k)/I_i, (I_j - I_k)/I_j, (I_j - I_i)/I_j,
    (I_k - I_i)/I_k, (I_j - I_i)/(I_k - I_j), (I_k - I_i)/(I_k - I_j), I_k/(I_k - I_i),
    (I_k - I_j)/(I_i I_j I_k), (I_j - I_i)/I_j, A_i/A_j, A_j/A_i, 1/I_k; then (I0 - I1)/I0,
    (I2 - I1)/I2. sigma_j = sigma_k in both regimes of this frame."""
    I = [float(v) for v in inertia]
    lo, mid, hi = (int(v) for v in np.argsort(I, kind="stable"))
    if not I[lo] < I[mid] < I[hi]:
        return None
    sgn = 1.0 if (lo, mid, hi) in ((0, 1, 2), (1, 2, 0), (2, 0, 1)) else -1.0
    c = (I[lo], I[mid], I[hi])
    out = []
    for i, j, k in ((0, 1, 2), (2, 1, 0)):
        Ii, Ij, Ik = c[i], c[j], c[k]
        rho = math.sqrt(Ii * (Ij - Ik) / (Ij * (Ii - Ik)))
        out += [
            (Ii - Ik) / Ii,
            (Ij - Ik) / Ij,
            (Ij - Ii) / Ij,
            (Ik - Ii) / Ik,
            (Ij - Ii) / (Ik - Ij),
            (Ik - Ii) / (Ik - Ij),
            Ik / (Ik - Ii),
            (Ik - Ij) / (Ii * Ij * Ik),
            (Ij - Ii) / Ij,
            rho,
            1.0 / rho,
            1.0 / Ik,
        ]
    out += [(c[0] - c[1]) / c[0], (c[2] - c[1]) / c[2]]
    return lo, mid, hi, sgn, np.array(out)


_FMV = {"contract", "nsz", "arcp"}  # as the kernel: no reassociation


@njit(cache=True, fastmath=_FMV, inline="always")
def _sel(a, x, y):
    return x if a else y


@njit(cache=True, fastmath=_FMV, inline="always")
def _node(u, cf, sk, big, ch2, sh2, mc, q, L, apk, g):
    """The rate 1 / (1 + |pi_k|/L) at elliptic argument offset u (free_rotation_block)."""
    sn, cn, dn = series_eval(u, cf)
    S = sk * sn
    d = _sel(big, ch2 + sh2 * (cn * cn + mc * S * S), 1.0 - q * S * S)
    return L * d / (L * d + apk * dn - g * S * cn)


# error_model="numpy": a division by zero gives inf/nan (flagged, redone) instead of a raise, whose
# checks would keep the loop from vectorising
@njit(cache=True, fastmath=_FMV, error_model="numpy")
def free_rotation_block(qw, qa, qb, qc, pa, pb, pc, sgn, tau, cs, fl):
    """:func:`free_rotation` over tau for every lane of the arrays (the state in the body axes
    lo, mid, hi of :func:`canonical_frame`, the hi components multiplied by sgn on the way in and
    out), series path only, 4 quadrature nodes; fl[l] = 1 where the lane must be redone by
    :func:`free_rotation` from a saved copy (|omega tau| > SERIES_U, |psi|/2 >= 1/4, pi = 0, a
    non-positive denominator, or anything not finite), else 0. Branch-free per lane (selects):
    the loop vectorises (AVX-512 here: 17 ns per lane and drift against 70-80 for the scalar
    function, measured on 32 lanes of thermal states of the example body)."""
    x0, x1, x2, x3 = GL4_X
    w0, w1, w2, w3 = GL4_W
    cz0 = cs[24]
    cz2 = cs[25]
    A0, A1, A2, A3, A4, A5, A6, A7, A8, A9, A10, A11 = (
        cs[0], cs[1], cs[2], cs[3], cs[4], cs[5], cs[6], cs[7], cs[8], cs[9], cs[10], cs[11],
    )  # fmt: skip
    B0, B1, B2, B3, B4, B5, B6, B7, B8, B9, B10, B11 = (
        cs[12], cs[13], cs[14], cs[15], cs[16], cs[17], cs[18], cs[19], cs[20], cs[21], cs[22],
        cs[23],
    )  # fmt: skip
    for l in range(qw.shape[0]):
        w = qw[l]
        v0 = qa[l]
        v1 = qb[l]
        v2 = sgn * qc[l]
        p0 = pa[l]
        p1 = pb[l]
        p2 = sgn * pc[l]
        Z = p0 * p0 * cz0 + p2 * p2 * cz2
        A = Z >= 0.0
        cXi = _sel(A, A0, B0)
        cXj = _sel(A, A1, B1)
        cYj = _sel(A, A2, B2)
        cYk = _sel(A, A3, B3)
        mf = _sel(A, A4, B4)
        mcf = _sel(A, A5, B5)
        akf = _sel(A, A6, B6)
        omf = _sel(A, A7, B7)
        mAf = _sel(A, A8, B8)
        rho = _sel(A, A9, B9)
        irho = _sel(A, A10, B10)
        iIk = _sel(A, A11, B11)
        pi_ = _sel(A, p0, p2)
        pk = _sel(A, p2, p0)
        pj = p1
        a2 = pj * pj * cXj
        b2 = pi_ * pi_ * cXi
        X = b2 + a2
        Y = pj * pj * cYj + pk * pk * cYk
        iY = 1.0 / Y
        m = min(max(-mf * X * iY, 0.0), 1.0)
        mc = min(max(mcf * Z * iY, 0.0), 1.0)
        Ak = math.sqrt(akf * Y)
        om = math.sqrt(omf * Y)
        mA2 = mAf * iY
        sk = _sel(pk >= 0.0, 1.0, -1.0)
        apk = abs(pk)
        L2 = p0 * p0 + p1 * p1 + p2 * p2
        L = math.sqrt(L2)
        v = om * tau
        cf = series_coefficients(m)
        big = m >= 0.5
        iX = 1.0 / X
        sh2 = a2 * iX
        ch2 = b2 * iX
        q = mA2 * pj * pj
        g = Ak * mA2 * irho * pj * pi_
        sn, cn, dn = series_eval(v, cf)
        S = sk * sn
        d = _sel(big, ch2 + sh2 * (cn * cn + mc * S * S), 1.0 - q * S * S)
        dh = apk / Ak
        idd = 1.0 / d
        ni = (pi_ * cn - rho * pj * S * dh * dn) * idd
        nj = (pj * cn * dn + pi_ * S * dh * irho) * idd
        nk = sk * (apk * dn - g * S * cn) * idd
        J = w0 * _node(0.5 * v * (1.0 + x0), cf, sk, big, ch2, sh2, mc, q, L, apk, g)
        J += w1 * _node(0.5 * v * (1.0 + x1), cf, sk, big, ch2, sh2, mc, q, L, apk, g)
        J += w2 * _node(0.5 * v * (1.0 + x2), cf, sk, big, ch2, sh2, mc, q, L, apk, g)
        J += w3 * _node(0.5 * v * (1.0 + x3), cf, sk, big, ch2, sh2, mc, q, L, apk, g)
        J *= 0.5 * tau
        psi = L * tau * iIk - X * iIk / L * J
        hp = 0.5 * psi
        hp2 = hp * hp
        c, s = cos_sinc_series(hp2)
        s *= hp * sk
        n0 = _sel(A, ni, nk)
        n2 = _sel(A, nk, ni)
        n1 = nj
        # a(pi): (L + |pi_k|, pi x sigma_k e_k) / norm; k = 2 (A) or 0
        a0 = L + apk
        a1 = _sel(A, sk * p1, 0.0)
        a2_ = _sel(A, -sk * p0, sk * p2)
        a3 = _sel(A, 0.0, -sk * p1)
        ia = 1.0 / math.sqrt(a0 * a0 + a1 * a1 + a2_ * a2_ + a3 * a3)
        b0 = L + abs(nk)
        b1 = _sel(A, sk * n1, 0.0)
        b2_ = _sel(A, -sk * n0, sk * n2)
        b3 = _sel(A, 0.0, -sk * n1)
        ib = 1.0 / math.sqrt(b0 * b0 + b1 * b1 + b2_ * b2_ + b3 * b3)
        a0 *= ia
        a1 *= -ia
        a2_ *= -ia
        a3 *= -ia
        b0 *= ib
        b1 *= ib
        b2_ *= ib
        b3 *= ib
        z1 = _sel(A, 0.0, s)
        z3 = _sel(A, s, 0.0)
        # r = a* (x) z, z = (c, z1, 0, z3)
        r0 = a0 * c - a1 * z1 - a3 * z3
        r1 = a0 * z1 + a1 * c - a3 * 0.0 + a2_ * z3
        r2 = a2_ * c - a1 * z3 + a3 * z1
        r3 = a0 * z3 + a3 * c + a1 * 0.0 - a2_ * z1
        # r (x) b
        t0 = r0 * b0 - r1 * b1 - r2 * b2_ - r3 * b3
        t1 = r0 * b1 + r1 * b0 + r2 * b3 - r3 * b2_
        t2 = r0 * b2_ - r1 * b3 + r2 * b0 + r3 * b1
        t3 = r0 * b3 + r1 * b2_ - r2 * b1 + r3 * b0
        # q (x) t
        qw[l] = w * t0 - v0 * t1 - v1 * t2 - v2 * t3
        qa[l] = w * t1 + v0 * t0 + v1 * t3 - v2 * t2
        qb[l] = w * t2 - v0 * t3 + v1 * t0 + v2 * t1
        qc[l] = sgn * (w * t3 + v0 * t2 - v1 * t1 + v2 * t0)
        pa[l] = n0
        pb[l] = n1
        pc[l] = sgn * n2
        tot = t0 + t1 + t2 + t3 + n0 + n1 + n2
        ok = (abs(v) <= SERIES_U) & (hp2 < 0.0625) & (d > 0.0) & (L2 > 0.0) & (tot - tot == 0.0)
        fl[l] = _sel(ok, 0.0, 1.0)
