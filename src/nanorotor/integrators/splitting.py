"""Fast geometric (splitting) integrator for ensembles of nanodumbbell rotors.

State per trajectory: the unit symmetry axis ``n`` and the angular momentum ``L``
(PHYSICS.md Sec. 2, vector form)::

    n' = (L x n) / I_x
    L' = m(t) * (n x F(n)),   F = -grad U = 2A (cos^2 th n_x, sin^2 th n_y, 0)
    m  = max(0, 1 + chi(t) R^2 q q'),   q q' = g(n) . n'    (nanorotor.feedback)

The vector field is split into two exactly solvable flows (see docs/integrator.md):

* **drift** D(h): free symmetric-top motion, L constant, n rotated about L by the angle |L| h / I_x
  (Rodrigues formula written with the even functions sin(p)/p and (1 - cos p)/p^2 of p^2 = |u|^2,
  u = L h / I_x, so that small angles need no sqrt/sin/cos);
* **kick** K(h): n fixed. Every signal of nanorotor.feedback is q q' = g(n).n' = L.(n x g)/I_x,
  so s = 1 + chi R^2 q q' = 1 + c.L is affine in L and ds/dt = (c.tau) s with tau = n x F. Hence
  s(t) = s0 exp(k t), k = c.tau, and L(h) = L0 + tau s0 (exp(k h) - 1)/k, exactly. s keeps its sign
  during the kick, so the clip m = max(0, s) is exact as well: when s0 <= 0 the kick applies no
  torque (the laser is off and stays off for the whole sub-step).

Both flows conserve |n| and L.n exactly. They are composed symmetrically; a step that ends with a
drift has it merged into the leading drift of the next (exact: L is constant during a drift), and
a step that starts and ends with a kick (FSAL) has its last kick merged into the next step's first
(exact: n is fixed during a kick and the kick flow is autonomous). The default, ``bm6k``, is the
6th-order, 10-stage partitioned method of Blanes & Moan (2002) with the kick in the role of A (10
kicks and 10 drifts per step after merging), at 10 steps per period for weak feedback and 13 for
strong (``steps_per_period_for``); the measured accuracy/cost curves that chose it are in
docs/integrator.md and benchmarks/accuracy_vs_steps.py.

chi(t) is piecewise constant and is evaluated at the start time of each step (breakpoints are
expected to lie on the step grid; a breakpoint within 1e-6 dt after a step start counts as at it).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

__all__ = [
    "METHODS",
    "DEFAULT_METHOD",
    "ORDER_METHODS",
    "steps_per_period_for",
    "choose_step",
    "integrate_ensemble",
    "method_coefficients",
]

# --------------------------------------------------------------------------------------------
# Composition coefficients
# --------------------------------------------------------------------------------------------


def _strang_composition(weights: list[float]) -> tuple[np.ndarray, np.ndarray]:
    """DKD coefficients (a: drifts, len s+1; b: kicks, len s) of a composition of Strang steps
    D(w/2) K(w) D(w/2) with the given weights."""
    a = [weights[0] / 2.0]
    for w0, w1 in zip(weights[:-1], weights[1:], strict=True):
        a.append((w0 + w1) / 2.0)
    a.append(weights[-1] / 2.0)
    return np.array(a, dtype=np.float64), np.array(weights, dtype=np.float64)


def _palindrome(half: list[float]) -> list[float]:
    return half + half[-2::-1]


_CBRT2 = 2.0 ** (1.0 / 3.0)
_Y4 = [1.0 / (2.0 - _CBRT2), -_CBRT2 / (2.0 - _CBRT2), 1.0 / (2.0 - _CBRT2)]
_P4 = 1.0 / (4.0 - 4.0 ** (1.0 / 3.0))
_S4 = [_P4, _P4, 1.0 - 4.0 * _P4, _P4, _P4]
# Kahan & Li, Math. Comp. 66, 1089 (1997), method s9odr6a (order 6, 9 stages)
_KL6 = _palindrome(
    [
        0.3921614440073141,
        0.3325991367893594,
        -0.7062461725576393,
        0.0822135962935508,
        0.7985439909348299,
    ]
)
# Kahan & Li (1997), method s15odr8 (order 8, 15 stages); also McLachlan, SIAM J. Sci. Comput.
# 16, 151 (1995)
_KL8 = _palindrome(
    [
        0.7416703643506129,
        -0.4091008258000316,
        0.1907547102962384,
        -0.5738624711160822,
        0.2990641813036559,
        0.3346249182452982,
        0.3152930923967666,
        -0.7968879393529164,
    ]
)
# Blanes & Moan, J. Comput. Appl. Math. 142, 313 (2002), "S6": order 4, 6 stages,
# e^{a1 A} e^{b1 B} e^{a2 A} e^{b2 B} e^{a3 A} e^{b3 B} e^{a4 A} e^{b3 B} ... e^{a1 A}
_BM_A = (0.0792036964311957, 0.353172906049774, -0.0420650803577195)
_BM_B = (0.209515106613362, -0.143851773179818)


def _bm6(drift_is_a: bool) -> tuple[np.ndarray, np.ndarray]:
    a1, a2, a3 = _BM_A
    a4 = 1.0 - 2.0 * (a1 + a2 + a3)
    b1, b2 = _BM_B
    b3 = 0.5 - (b1 + b2)
    if drift_is_a:  # D a1 K b1 D a2 ... : 7 drifts, 6 kicks
        return np.array([a1, a2, a3, a4, a3, a2, a1]), np.array([b1, b2, b3, b3, b2, b1])
    # kicks carry the a's: K a1 D b1 K a2 ... ; as DKD form with a zero leading/trailing drift
    return (
        np.array([0.0, b1, b2, b3, b3, b2, b1, 0.0]),
        np.array([a1, a2, a3, a4, a3, a2, a1]),
    )


# Blanes & Moan (2002), Table 2, PRK order 6, 10 stages ("S10"): a (A flow), b (B flow)
_BM6_A = (
    0.0502627644003922,
    0.413514300428344,
    0.0450798897943977,
    -0.188054853819569,
    0.541960678450780,
)
_BM6_B = (0.148816447901042, -0.132385865767784, 0.067307604692185, 0.432666402578175)
# Blanes & Moan (2002), Table 3, SRKN_11^b, order 6 for RKN problems ([B,[B,[B,A]]] = 0, B the
# potential kick), 11 kick evaluations (first and last kick merged across steps)
_RKN6_B = (
    0.0414649985182624,
    0.198128671918067,
    -0.0400061921041533,
    0.0752539843015807,
    -0.0115113874206879,
)
_RKN6_A = (
    0.123229775946271,
    0.290553797799558,
    -0.127049212625417,
    -0.246331761062075,
    0.357208872795928,
)


def _prk(a_half, b_half, drift_is_a: bool) -> tuple[np.ndarray, np.ndarray]:
    """Symmetric PRK splitting e^{a1 A} e^{b1 B} ... e^{b1 B} e^{a1 A} from its first halves."""
    a_mid = 1.0 - 2.0 * sum(a_half)
    b_last = 0.5 - sum(b_half)
    a = list(a_half) + [a_mid] + list(a_half)[::-1]
    b = list(b_half) + [b_last, b_last] + list(b_half)[::-1]
    if drift_is_a:
        return np.array(a), np.array(b)
    return np.array([0.0] + b + [0.0]), np.array(a)


def _rkn_b() -> tuple[np.ndarray, np.ndarray]:
    """SRKN_11^b: e^{b1 B} e^{a1 A} ... e^{a1 A} e^{b1 B} (B = kick), in DKD form."""
    b_last = 0.5 - sum(_RKN6_B)
    a_mid = 1.0 - 2.0 * sum(_RKN6_A)
    b = list(_RKN6_B) + [b_last, b_last] + list(_RKN6_B)[::-1]
    a = [0.0] + list(_RKN6_A) + [a_mid] + list(_RKN6_A)[::-1] + [0.0]
    return np.array(a), np.array(b)


#: name -> (drift coefficients a (len s+1), kick coefficients b (len s)); a step is
#: D(a0 h) K(b0 h) D(a1 h) ... K(b_{s-1} h) D(a_s h)
METHODS: dict[str, tuple[np.ndarray, np.ndarray]] = {
    "strang": _strang_composition([1.0]),
    "yoshida4": _strang_composition(_Y4),
    "suzuki4": _strang_composition(_S4),
    "bm4": _bm6(True),
    "bm4k": _bm6(False),
    "kl6": _strang_composition(_KL6),
    "kl8": _strang_composition(_KL8),
    "bm6": _prk(_BM6_A, _BM6_B, True),
    "bm6k": _prk(_BM6_A, _BM6_B, False),
    "rkn6": _rkn_b(),
}
#: formal order of each method
METHOD_ORDER: dict[str, int] = {
    "strang": 2,
    "yoshida4": 4,
    "suzuki4": 4,
    "bm4": 4,
    "bm4k": 4,
    "kl6": 6,
    "kl8": 8,
    "bm6": 6,
    "bm6k": 6,
    "rkn6": 6,
}
ORDER_METHODS: dict[int, str] = {2: "strang", 4: "bm4", 6: "bm6k", 8: "kl8"}
DEFAULT_METHOD = "bm6k"

#: Default steps per libration period 2 pi / omega for the default method (bm6k). The energy error
#: has two parts (docs/integrator.md): the splitting error of the near-harmonic libration, the same
#: at any temperature, and a part proportional to the feedback's modulation depth, measured by
#: kappa = chi_max R^2 k_B T / (I_x omega) (about chi R^2 <q q'> for thermal states at T). Below
#: WEAK_FEEDBACK_KAPPA (chi = 1e8 s/m^2 at 300 K for the paper's dumbbell) the first part
#: dominates and 10 steps per period keep the worst relative energy error over 2 ms below
#: ~4e-7; above it 13 steps keep it below 1e-6 (measured on 56 thermal states).
#: Beyond STRONG_FEEDBACK_KAPPA (chi ~ 1.1e9 s/m^2 at 300 K) the modulation itself stiffens the trap
#: (m up to ~1 + kappa eps/k_B T), so the step shrinks as 1/sqrt(kappa), up to MAX_DEFAULT_STEPS:
#: at 760 Torr and chi = 1e11 (kappa = 13) the trapped mean energy converges only from ~50 steps
#: per period (measured: 501, 477, 441, 449, 452 K at 13, 26, 52, 104, 208; SE 8 K).
STEPS_WEAK_FEEDBACK: int = 10
STEPS_STRONG_FEEDBACK: int = 13
WEAK_FEEDBACK_KAPPA: float = 0.015
STRONG_FEEDBACK_KAPPA: float = 0.15
MAX_DEFAULT_STEPS: int = 256


def steps_per_period_for(kappa: float) -> int:
    """Default steps per libration period for the feedback scale kappa (see above)."""
    if not (kappa >= 0.0):
        raise ValueError(f"kappa must be >= 0, got {kappa!r}")
    if kappa <= WEAK_FEEDBACK_KAPPA:
        return STEPS_WEAK_FEEDBACK
    if kappa <= STRONG_FEEDBACK_KAPPA:
        return STEPS_STRONG_FEEDBACK
    scaled = STEPS_STRONG_FEEDBACK * math.sqrt(kappa / STRONG_FEEDBACK_KAPPA)
    return min(MAX_DEFAULT_STEPS, math.ceil(scaled - 1e-9))


def method_coefficients(method: str) -> tuple[np.ndarray, np.ndarray]:
    """(a, b) DKD coefficients of a named method (see ``METHODS``)."""
    if method not in METHODS:
        raise ValueError(f"method must be one of {sorted(METHODS)}; got {method!r}")
    a, b = METHODS[method]
    return a.copy(), b.copy()


def min_delay_steps(method: str = DEFAULT_METHOD) -> float:
    """The shortest feedback delay (in steps) whose interpolation needs no future samples:
    the largest kick time offset within a step plus 2 (4-point Lagrange)."""
    a, _b = method_coefficients(method)
    return float(np.max(np.cumsum(a[:-1])) + 2.0)


def choose_step(
    omega: float, sample_interval: float, steps_per_period: int | float = STEPS_STRONG_FEEDBACK
) -> tuple[float, int]:
    """(dt, steps_per_sample) with dt <= 2 pi/(omega steps_per_period) dividing the sample interval.

    The default is the safe step for unknown or strong feedback; the engine's default for a given
    system is ``integrators.fast.default_steps_per_period(system)``.

    ``steps_per_sample * dt == sample_interval`` up to rounding.
    """
    if not (omega > 0 and sample_interval > 0 and steps_per_period > 0):
        raise ValueError("omega, sample_interval and steps_per_period must be positive")
    target = 2.0 * math.pi / (omega * steps_per_period)
    sps = max(1, math.ceil(sample_interval / target * (1.0 - 1e-12)))
    return sample_interval / sps, sps


# --------------------------------------------------------------------------------------------
# Exact sub-flows
# --------------------------------------------------------------------------------------------

_FM = True  # fastmath: the flows have no cancellation-sensitive code paths


@njit(cache=True, fastmath=_FM, inline="always")
def _drift(nx, ny, nz, Lx, Ly, Lz, c):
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
def _g_ideal(x, y, z, wpy, wpz, wxi, weta):
    """g(n) with q q' = g . n' for the ideal signals of nanorotor.feedback (weights 0 or 1)."""
    qy = wpy * x * y
    qz = wpz * x * z
    return qy * y + qz * z, qy * x + wxi * y, qz * x + weta * z


@njit(cache=True, fastmath=_FM, inline="always")
def _g_detector(x, y, z, det):
    """g = q grad q for the calibrated detector signal q = (a.v + v^T B v - c)/slope, v = n_x n
    (det = (a, B_xx, B_xy, B_xz, B_yy, B_yz, B_zz, c, 1/slope)): grad q = (n_x u + e_x (n.u))
    / slope with u = a + 2 B v."""
    vx = x * x
    vy = x * y
    vz = x * z
    bvx = det[3] * vx + det[4] * vy + det[5] * vz
    bvy = det[4] * vx + det[6] * vy + det[7] * vz
    bvz = det[5] * vx + det[7] * vy + det[8] * vz
    q = (det[0] * vx + det[1] * vy + det[2] * vz + vx * bvx + vy * bvy + vz * bvz - det[9]) * det[
        10
    ]
    ux = det[0] + 2.0 * bvx
    uy = det[1] + 2.0 * bvy
    uz = det[2] + 2.0 * bvz
    nu = x * ux + y * uy + z * uz
    qi = q * det[10]
    return qi * (x * ux + nu), qi * x * uy, qi * x * uz


@njit(cache=True, fastmath=_FM, inline="always")
def _gvec(x, y, z, wpy, wpz, wxi, weta, det):
    """g(n) of the ideal signal, or of the detector signal when det[10] != 0 (scalar paths)."""
    if det[10] != 0.0:
        return _g_detector(x, y, z, det)
    return _g_ideal(x, y, z, wpy, wpz, wxi, weta)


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
def _rotate_series(x, y, z, ux, uy, uz, p2):
    """n rotated about u by |u| = sqrt(p2) < 1/4 (the kernel's common path)."""
    s1, s2 = _rotation_factors_series(p2)
    return _rodrigues(x, y, z, ux, uy, uz, p2, s1, s2)


@njit(cache=True, fastmath=_FM, inline="always")
def _kick_series(x, y, z, lx, ly, lz, gx, gy, gz, a2c2, a2s2, fb, tk, shift, m_lo, m_hi):
    """The kick for |k tk| < 1e-2 ((e^x - 1)/x by its series): (L', x = k tk)."""
    fx = a2c2 * x
    fy = a2s2 * y
    tx = -z * fy
    ty = z * fx
    tz = x * fy - y * fx
    wx = y * gz - z * gy
    wy = z * gx - x * gz
    wz = x * gy - y * gx
    s0 = 1.0 + fb * (wx * lx + wy * ly + wz * lz) + shift
    xx = fb * (wx * tx + wy * ty + wz * tz) * tk
    e = 1.0 + xx * (0.5 + xx * (1.0 / 6.0 + xx * (1.0 / 24.0 + xx * (1.0 / 120.0 + xx / 720.0))))
    f = tk * s0 * e
    f = tk * m_lo if s0 <= m_lo else f
    f = tk * m_hi if s0 >= m_hi else f
    return lx + tx * f, ly + ty * f, lz + tz * f, xx


@njit(cache=True, fastmath=_FM, inline="always")
def _noise_step(nx, ny, nz, Lx, Ly, Lz, st, spare, has, W, use_gas, use_shot, ou, shot):
    """Gas and shot noise over one (sub)step, for the W lanes: both kick L by a Gaussian in the
    plane perpendicular to n (n.D_shot.n = 0), the gas also L.n (exact Ornstein-Uhlenbeck step,
    ou = (e_perp, s_perp, e_par, s_par)). Their in-plane covariance s_perp^2 I + C_shot is drawn
    with a 2 x 2 Cholesky factor, so a call costs 3 normals (docs/integrator.md). Scalar code:
    log/sqrt in the normals."""
    for l in range(W):
        x = nx[l]
        y = ny[l]
        z = nz[l]
        # orthonormal e1, e2 spanning the plane perpendicular to n
        if abs(z) < 0.9:  # e1 = z x n / |z x n|
            e1x, e1y, e1z = -y, x, 0.0
        else:  # e1 = y x n / |y x n|
            e1x, e1y, e1z = z, 0.0, -x
        r = 1.0 / math.sqrt(e1x * e1x + e1y * e1y + e1z * e1z)
        e1x *= r
        e1y *= r
        e1z *= r
        e2x = y * e1z - z * e1y
        e2y = z * e1x - x * e1z
        e2z = x * e1y - y * e1x
        c11 = 0.0
        c12 = 0.0
        c22 = 0.0
        if use_gas:
            c11 = ou[1] * ou[1]
            c22 = c11
        if use_shot:
            # C = sigma^2 [(ar^2 + ai^2) I + (R.e_a)(R.e_b) + (J.e_a)(J.e_b)],
            # R = Re(E x n) = E0 (0, -c n_z, c n_y), J = Im(E x n)
            # = E0 (s n_z, 0, -s n_x), ar = E0 c n_x, ai = E0 s n_y
            ar = shot[1] * x
            ai = shot[2] * y
            # (names re1, re2: r2 is the kernel's R^2 argument)
            re1 = shot[1] * (-z * e1y + y * e1z)
            re2 = shot[1] * (-z * e2y + y * e2z)
            im1 = shot[2] * (z * e1x - x * e1z)
            im2 = shot[2] * (z * e2x - x * e2z)
            sig2 = shot[0] * shot[0]
            aa = ar * ar + ai * ai
            c11 += sig2 * (aa + re1 * re1 + im1 * im1)
            c22 += sig2 * (aa + re2 * re2 + im2 * im2)
            c12 += sig2 * (re1 * re2 + im1 * im2)
        l11 = math.sqrt(c11)
        l21 = c12 / l11 if l11 > 0.0 else 0.0
        l22 = math.sqrt(max(c22 - l21 * l21, 0.0))
        g1, g2 = _normal_pair(st, l)
        d1 = l11 * g1
        d2 = l21 * g1 + l22 * g2
        ln = Lx[l] * x + Ly[l] * y + Lz[l] * z
        if use_gas:
            lpar = ou[2] * ln + ou[3] * _normal(st, spare, has, l)
            Lx[l] = ou[0] * (Lx[l] - ln * x) + lpar * x
            Ly[l] = ou[0] * (Ly[l] - ln * y) + lpar * y
            Lz[l] = ou[0] * (Lz[l] - ln * z) + lpar * z
        Lx[l] += d1 * e1x + d2 * e2x
        Ly[l] += d1 * e1y + d2 * e2y
        Lz[l] += d1 * e1z + d2 * e2z


#: rotation angles p with p^2 below this use the series of _rotate_series (p < 1/4 rad; at
#: 300 K and 10 steps per period p is ~0.03); larger ones are redone with sin/cos (_drift)
SERIES_P2 = 0.0625
_LANES = 32  # trajectories per block: four 512-bit (eight 256-bit) registers per quantity
_FMV = {"contract", "nsz", "arcp"}  # no reassociation: lane results do not depend on neighbours


@njit(cache=True, inline="always")
def _next_u64(st, l):
    """xoshiro256+ (Blackman & Vigna 2018): the next 64-bit output of lane l's state."""
    s0, s1, s2, s3 = st[l, 0], st[l, 1], st[l, 2], st[l, 3]
    result = s0 + s3
    t = s1 << np.uint64(17)
    s2 ^= s0
    s3 ^= s1
    s1 ^= s2
    s0 ^= s3
    s2 ^= t
    s3 = (s3 << np.uint64(45)) | (s3 >> np.uint64(19))
    st[l, 0], st[l, 1], st[l, 2], st[l, 3] = s0, s1, s2, s3
    return result


@njit(cache=True, inline="always")
def _uniform(st, l):
    """A double uniform in (0, 1] from the top 53 bits."""
    return (float(_next_u64(st, l) >> np.uint64(11)) + 1.0) * (1.0 / 9007199254740992.0)


@njit(cache=True, inline="always")
def _normal_pair(st, l):
    """Two independent standard normals: Marsaglia's polar method (no sin/cos; accepts pi/4 of
    the uniform pairs)."""
    while True:
        u = 2.0 * _uniform(st, l) - 1.0
        v = 2.0 * _uniform(st, l) - 1.0
        q = u * u + v * v
        if 0.0 < q < 1.0:
            f = math.sqrt(-2.0 * math.log(q) / q)
            return u * f, v * f


@njit(cache=True, inline="always")
def _normal(st, spare, has, l):
    """One standard normal for lane l, using both halves of each Box-Muller pair."""
    if has[l]:
        has[l] = False
        return spare[l]
    a, b = _normal_pair(st, l)
    spare[l] = b
    has[l] = True
    return a


@njit(cache=True, fastmath=_FMV, parallel=True)
def _splitting_kernel(
    n0,
    L0,
    inv_ix,
    a2c2,
    a2s2,
    r2,
    code,
    chi_times,
    chi_values,
    t0,
    dt,
    sps,
    nsamp,
    a,
    b,
    m_lo,
    m_hi,
    noise,
    ou,
    shot,
    ou_half,
    shot_half,
    rng,
    det_sigma,
    delay,
    det,
    out_n,
    out_L,
):
    """Lane-vectorised splitting kernel (see module docstring).

    Each quantity of a block of _LANES trajectories lives in a short array, and every sub-flow
    is a branch-free loop over the lanes, which LLVM compiles to SIMD instructions. The rare
    cases that the branch-free forms do not cover (rotation angle >= 1/4 in one drift, kick
    exponent |x| >= 1e-2) are redone per lane with the exact scalar flows afterwards, from saved
    copies, so a lane's result never depends on its neighbours (bitwise reproducible whatever
    the chunking).

    noise: 0 none, else an Ornstein-Uhlenbeck step for the gas and/or a shot-noise kick after
    every step (the trailing drift is then not merged). ou = (e_perp, s_perp, e_par, s_par),
    shot = (sigma, E0 cos th, E0 sin th); rng: (N, 4) uint64 xoshiro256+ states, advanced in place.

    Lab feedback: det_sigma > 0 adds white noise of standard deviation det_sigma (1/s) to the
    measured q q' once per step (held over the step); delay > 0 (in steps, >= the largest
    kick offset + 2) makes every kick use the measured signal of that long ago, interpolated
    (4-point Lagrange) from the step-start history; the modulation is then constant during
    each kick. Before the first delayed sample exists the laser is unmodulated.
    """
    N = n0.shape[0]
    W = _LANES
    nblk = (N + W - 1) // W
    ns = b.shape[0]
    nchi = chi_times.shape[0]
    wpy = 1.0 if (code == 1 or code == 3) else 0.0
    wpz = 1.0 if (code == 2 or code == 3) else 0.0
    wxi = 1.0 if (code == 4 or code == 6) else 0.0
    weta = 1.0 if (code == 5 or code == 6) else 0.0
    use_gas = ou[0] < 1.0
    use_shot = shot[0] > 0.0
    use_det = det_sigma > 0.0
    use_delay = delay > 0.0
    use_detq = det[10] != 0.0
    xi_family = wpy == 0.0 and wpz == 0.0  # signals of n_y, n_z only: a cheaper g(n)
    sync = noise != 0 or use_det or use_delay  # state needed at every step start
    nhist = int(delay) + 8 if use_delay else 1
    # time offsets (in steps) of the kicks within a step: cumulative drift coefficients
    fsal = a[0] == 0.0 and a[ns] == 0.0
    koff = np.empty(ns)
    acc = 0.0
    for q in range(ns):
        acc += a[q]
        koff[q] = acc
    for blk in prange(nblk):
        i0 = blk * W
        m = min(W, N - i0)
        nx = np.empty(W)
        ny = np.empty(W)
        nz = np.empty(W)
        Lx = np.empty(W)
        Ly = np.empty(W)
        Lz = np.empty(W)
        ox = np.empty(W)
        oy = np.empty(W)
        oz = np.empty(W)
        p2a = np.empty(W)
        xa = np.empty(W)
        gxa = np.empty(W)
        gya = np.empty(W)
        gza = np.empty(W)
        st = np.empty((W, 4), dtype=np.uint64)
        eta = np.zeros(W)  # detection noise of the current step (1/s)
        spare = np.zeros(W)  # the second normal of a Box-Muller pair, kept for the next draw
        has = np.zeros(W, dtype=np.bool_)
        hist = np.zeros((nhist, W))  # measured q q' at step starts (delay)
        for l in range(W):
            i = i0 + l if l < m else i0
            nx[l] = n0[i, 0]
            ny[l] = n0[i, 1]
            nz[l] = n0[i, 2]
            Lx[l] = L0[i, 0]
            Ly[l] = L0[i, 1]
            Lz[l] = L0[i, 2]
            for q in range(4):
                st[l, q] = rng[i, q]
        for l in range(m):
            out_n[i0 + l, 0, 0] = nx[l]
            out_n[i0 + l, 0, 1] = ny[l]
            out_n[i0 + l, 0, 2] = nz[l]
            out_L[i0 + l, 0, 0] = Lx[l]
            out_L[i0 + l, 0, 1] = Ly[l]
            out_L[i0 + l, 0, 2] = Lz[l]
        j = 0
        step = 0
        pend = 0.0  # trailing drift of the previous step, merged into the next leading drift
        kpend = 0.0  # FSAL methods: last kick of the previous step, merged into the first kick
        for s in range(1, nsamp):
            for _k in range(sps):
                t = t0 + step * dt
                while j + 1 < nchi and chi_times[j + 1] <= t + 1e-6 * dt:
                    j += 1
                fb = chi_values[j] * r2 * inv_ix
                chir2 = chi_values[j] * r2
                plain = chir2 == 0.0 or code == 0  # m = 1 in every kick of this step
                last = sync or _k == sps - 1
                # FSAL (first drift and last drift zero): the last kick of this step can be
                # merged into the first kick of the next (n is fixed between them and the kick
                # flow is autonomous) unless the state is needed at the step end or chi changes
                merge = fsal and not last
                if merge and j + 1 < nchi:
                    merge = chi_times[j + 1] > t + dt + 1e-6 * dt
                if noise != 0 and _k == 0:
                    _noise_step(
                        nx,
                        ny,
                        nz,
                        Lx,
                        Ly,
                        Lz,
                        st,
                        spare,
                        has,
                        W,
                        use_gas,
                        use_shot,
                        ou_half,
                        shot_half,
                    )
                if use_det:
                    for l in range(W):
                        eta[l] = det_sigma * _normal(st, spare, has, l)
                if use_delay:
                    hrow = step % nhist
                    for l in range(W):
                        x = nx[l]
                        y = ny[l]
                        z = nz[l]
                        gx, gy, gz = _gvec(x, y, z, wpy, wpz, wxi, weta, det)
                        hist[hrow, l] = (
                            inv_ix
                            * (
                                Lx[l] * (y * gz - z * gy)
                                + Ly[l] * (z * gx - x * gz)
                                + Lz[l] * (x * gy - y * gx)
                            )
                            + eta[l]
                        )
                for sub in range(ns + 1):
                    if sub < ns:
                        c = (a[sub] + pend) * dt * inv_ix
                        pend = 0.0
                    elif last:
                        c = a[ns] * dt * inv_ix
                    else:
                        pend = a[ns]
                        break
                    if c != 0.0:  # zero drifts (FSAL methods) are skipped
                        # ---- drift alone (Rodrigues, series; large angles redone exactly)
                        big = False
                        for l in range(W):
                            ux = Lx[l] * c
                            uy = Ly[l] * c
                            uz = Lz[l] * c
                            p2 = ux * ux + uy * uy + uz * uz
                            p2a[l] = p2
                            big |= p2 >= SERIES_P2
                            x = nx[l]
                            y = ny[l]
                            z = nz[l]
                            ox[l] = x
                            oy[l] = y
                            oz[l] = z
                            nx[l], ny[l], nz[l] = _rotate_series(x, y, z, ux, uy, uz, p2)
                        if big:
                            for l in range(W):
                                if p2a[l] >= SERIES_P2:
                                    nx[l], ny[l], nz[l] = _drift(
                                        ox[l], oy[l], oz[l], Lx[l], Ly[l], Lz[l], c
                                    )
                    if sub == ns:
                        break
                    tk = (b[sub] + kpend) * dt if sub == 0 else b[sub] * dt
                    kpend = 0.0
                    if merge and sub == ns - 1:
                        kpend = b[sub]
                        continue
                    if use_delay:
                        # ---- kick with the delayed measured signal: m constant over the kick
                        pos = step + koff[sub] - delay
                        i1 = int(math.floor(pos))
                        fr = pos - i1
                        have = i1 - 1 >= 0
                        w0 = -fr * (fr - 1.0) * (fr - 2.0) / 6.0
                        w1 = (fr + 1.0) * (fr - 1.0) * (fr - 2.0) / 2.0
                        w2 = -(fr + 1.0) * fr * (fr - 2.0) / 2.0
                        w3 = (fr + 1.0) * fr * (fr - 1.0) / 6.0
                        r0 = (i1 - 1) % nhist
                        r1 = i1 % nhist
                        r2_ = (i1 + 1) % nhist
                        r3 = (i1 + 2) % nhist
                        for l in range(W):
                            x = nx[l]
                            y = ny[l]
                            z = nz[l]
                            fx = a2c2 * x
                            fy = a2s2 * y
                            sd = (
                                w0 * hist[r0, l]
                                + w1 * hist[r1, l]
                                + w2 * hist[r2_, l]
                                + w3 * hist[r3, l]
                            )
                            mm = 1.0 + chir2 * sd if have else 1.0
                            mm = min(max(mm, m_lo), m_hi)
                            f = tk * mm
                            Lx[l] += -z * fy * f
                            Ly[l] += z * fx * f
                            Lz[l] += (x * fy - y * fx) * f
                        continue
                    # ---- kick: exact flow of L' = m tau(n), m = clip(1 + c.L) in [m_lo, m_hi]
                    wide = False
                    if plain:  # no feedback: m = 1
                        for l in range(W):
                            x = nx[l]
                            y = ny[l]
                            z = nz[l]
                            fx = a2c2 * x
                            fy = a2s2 * y
                            Lx[l] += -z * fy * tk
                            Ly[l] += z * fx * tk
                            Lz[l] += (x * fy - y * fx) * tk
                        continue
                    if not use_detq:  # ideal signal: g(n) inline
                        for l in range(W):
                            lx = Lx[l]
                            ly = Ly[l]
                            lz = Lz[l]
                            ox[l] = lx
                            oy[l] = ly
                            oz[l] = lz
                            x = nx[l]
                            y = ny[l]
                            z = nz[l]
                            if xi_family:  # g = (0, w_xi n_y, w_eta n_z)
                                gx, gy, gz = 0.0, wxi * y, weta * z
                            else:
                                gx, gy, gz = _g_ideal(x, y, z, wpy, wpz, wxi, weta)
                            Lx[l], Ly[l], Lz[l], xx = _kick_series(
                                x,
                                y,
                                z,
                                lx,
                                ly,
                                lz,
                                gx,
                                gy,
                                gz,
                                a2c2,
                                a2s2,
                                fb,
                                tk,
                                chir2 * eta[l],
                                m_lo,
                                m_hi,
                            )
                            xa[l] = xx
                            wide |= abs(xx) >= 1e-2
                    else:  # detector signal: g(n) first, in its own loop (vectorises)
                        for l in range(W):
                            gxa[l], gya[l], gza[l] = _g_detector(nx[l], ny[l], nz[l], det)
                        for l in range(W):
                            lx = Lx[l]
                            ly = Ly[l]
                            lz = Lz[l]
                            ox[l] = lx
                            oy[l] = ly
                            oz[l] = lz
                            Lx[l], Ly[l], Lz[l], xx = _kick_series(
                                nx[l],
                                ny[l],
                                nz[l],
                                lx,
                                ly,
                                lz,
                                gxa[l],
                                gya[l],
                                gza[l],
                                a2c2,
                                a2s2,
                                fb,
                                tk,
                                chir2 * eta[l],
                                m_lo,
                                m_hi,
                            )
                            xa[l] = xx
                            wide |= abs(xx) >= 1e-2
                    if wide:
                        for l in range(W):
                            if abs(xa[l]) >= 1e-2:
                                Lx[l], Ly[l], Lz[l] = _kick_exact(
                                    nx[l],
                                    ny[l],
                                    nz[l],
                                    ox[l],
                                    oy[l],
                                    oz[l],
                                    tk,
                                    a2c2,
                                    a2s2,
                                    fb,
                                    code,
                                    m_lo,
                                    m_hi,
                                    chir2 * eta[l],
                                    det,
                                )
                step += 1
                if noise != 0:
                    # symmetric (Strang) placement: half a noise step before the first and after
                    # the last deterministic step of each sample, a full one (two merged halves,
                    # exact: n is fixed between them) between steps
                    half = _k == sps - 1
                    _noise_step(
                        nx,
                        ny,
                        nz,
                        Lx,
                        Ly,
                        Lz,
                        st,
                        spare,
                        has,
                        W,
                        use_gas,
                        use_shot,
                        ou_half if half else ou,
                        shot_half if half else shot,
                    )
            for l in range(W):
                x = nx[l]
                y = ny[l]
                z = nz[l]
                # cheap renormalisation once per sample (|n| is conserved up to rounding)
                r = 1.5 - 0.5 * (x * x + y * y + z * z)
                nx[l] = x * r
                ny[l] = y * r
                nz[l] = z * r
            for l in range(m):
                out_n[i0 + l, s, 0] = nx[l]
                out_n[i0 + l, s, 1] = ny[l]
                out_n[i0 + l, s, 2] = nz[l]
                out_L[i0 + l, s, 0] = Lx[l]
                out_L[i0 + l, s, 1] = Ly[l]
                out_L[i0 + l, s, 2] = Lz[l]
        for l in range(m):
            for q in range(4):
                rng[i0 + l, q] = st[l, q]


@njit(cache=True, fastmath=_FM)
def _kick_exact(nx, ny, nz, Lx, Ly, Lz, tk, a2c2, a2s2, fb, code, m_lo, m_hi, shift, det):
    """Exact flow of L' = m tau(n) for time tk with n fixed (scalar; the kernel's rare cases).

    s = 1 + shift + c.L with c.L = chi R^2 q q' (q q' = g(n).n' is affine in L) obeys
    ds/dt = k s, k = c.tau, so s = s0 exp(k t) and L(tk) = L0 + tau s0 (exp(k tk) - 1)/k. s keeps
    its sign, so the clip at 0 is exact; with a modulation limit the kick's mean modulation
    s0 (exp(k tk) - 1)/(k tk) is clipped to [m_lo, m_hi] (crossings within a kick are not
    resolved). ``shift`` is the
    detection noise times chi R^2, constant over the kick; det selects a detector signal."""
    fx = a2c2 * nx
    fy = a2s2 * ny
    tx = -nz * fy
    ty = nz * fx
    tz = nx * fy - ny * fx
    wpy = 1.0 if (code == 1 or code == 3) else 0.0
    wpz = 1.0 if (code == 2 or code == 3) else 0.0
    wxi = 1.0 if (code == 4 or code == 6) else 0.0
    weta = 1.0 if (code == 5 or code == 6) else 0.0
    gx, gy, gz = _gvec(nx, ny, nz, wpy, wpz, wxi, weta, det)
    wx = ny * gz - nz * gy
    wy = nz * gx - nx * gz
    wz = nx * gy - ny * gx
    s0 = 1.0 + shift + fb * (wx * Lx + wy * Ly + wz * Lz)
    mean = 0.0  # laser off: s keeps its sign during the kick
    if s0 > 0.0:
        x = fb * (wx * tx + wy * ty + wz * tz) * tk
        mean = s0 * (math.expm1(x) / x if abs(x) > 1e-12 else 1.0 + 0.5 * x)
    f = tk * min(max(mean, m_lo), m_hi)  # the mean modulation over the kick, clipped
    return Lx + tx * f, Ly + ty * f, Lz + tz * f


# --------------------------------------------------------------------------------------------
# Classic RK4 on the vector form (comparison only: not geometric)
# --------------------------------------------------------------------------------------------


@njit(cache=True, fastmath=_FM, inline="always")
def _rhs(nx, ny, nz, Lx, Ly, Lz, inv_ix, a2c2, a2s2, fb, code):
    dx = (Ly * nz - Lz * ny) * inv_ix
    dy = (Lz * nx - Lx * nz) * inv_ix
    dz = (Lx * ny - Ly * nx) * inv_ix
    qq = 0.0
    if code == 1 or code == 3:
        q = nx * ny
        qq += q * (dx * ny + nx * dy)
    if code == 2 or code == 3:
        q = nx * nz
        qq += q * (dx * nz + nx * dz)
    if code == 4 or code == 6:
        qq += ny * dy
    if code == 5 or code == 6:
        qq += nz * dz
    mm = 1.0 + fb * qq
    if mm < 0.0:
        mm = 0.0
    fx = a2c2 * nx
    fy = a2s2 * ny
    return dx, dy, dz, -nz * fy * mm, nz * fx * mm, (nx * fy - ny * fx) * mm


@njit(cache=True, fastmath=_FM, parallel=True)
def _rk4_kernel(
    n0, L0, inv_ix, a2c2, a2s2, r2, code, chi_times, chi_values, t0, dt, sps, nsamp, out_n, out_L
):
    N = n0.shape[0]
    nchi = chi_times.shape[0]
    for i in prange(N):
        y = np.empty(6)
        for c in range(3):
            y[c] = n0[i, c]
            y[3 + c] = L0[i, c]
            out_n[i, 0, c] = y[c]
            out_L[i, 0, c] = y[3 + c]
        j = 0
        step = 0
        h = dt
        for s in range(1, nsamp):
            for _k in range(sps):
                t = t0 + step * dt
                while j + 1 < nchi and chi_times[j + 1] <= t + 1e-6 * dt:
                    j += 1
                fb = chi_values[j] * r2
                k1 = _rhs(y[0], y[1], y[2], y[3], y[4], y[5], inv_ix, a2c2, a2s2, fb, code)
                k2 = _rhs(
                    y[0] + 0.5 * h * k1[0],
                    y[1] + 0.5 * h * k1[1],
                    y[2] + 0.5 * h * k1[2],
                    y[3] + 0.5 * h * k1[3],
                    y[4] + 0.5 * h * k1[4],
                    y[5] + 0.5 * h * k1[5],
                    inv_ix,
                    a2c2,
                    a2s2,
                    fb,
                    code,
                )
                k3 = _rhs(
                    y[0] + 0.5 * h * k2[0],
                    y[1] + 0.5 * h * k2[1],
                    y[2] + 0.5 * h * k2[2],
                    y[3] + 0.5 * h * k2[3],
                    y[4] + 0.5 * h * k2[4],
                    y[5] + 0.5 * h * k2[5],
                    inv_ix,
                    a2c2,
                    a2s2,
                    fb,
                    code,
                )
                k4 = _rhs(
                    y[0] + h * k3[0],
                    y[1] + h * k3[1],
                    y[2] + h * k3[2],
                    y[3] + h * k3[3],
                    y[4] + h * k3[4],
                    y[5] + h * k3[5],
                    inv_ix,
                    a2c2,
                    a2s2,
                    fb,
                    code,
                )
                for c in range(6):
                    y[c] += h / 6.0 * (k1[c] + 2.0 * k2[c] + 2.0 * k3[c] + k4[c])
                step += 1
            for c in range(3):
                out_n[i, s, c] = y[c]
                out_L[i, s, c] = y[3 + c]


# --------------------------------------------------------------------------------------------
# Public entry point
# --------------------------------------------------------------------------------------------


def integrate_ensemble(
    n0: np.ndarray,
    L0: np.ndarray,
    *,
    inertia_perp: float,
    inertia_axial: float,
    depth: float,
    ellipticity: float,
    feedback_length: float,
    signal_code: int,
    chi_times: np.ndarray,
    chi_values: np.ndarray,
    dt: float,
    steps_per_sample: int,
    n_samples: int,
    order: int | None = None,
    method: str | None = None,
    t0: float = 0.0,
    modulation_bounds: tuple[float, float] = (0.0, math.inf),
    gas_damping: tuple[float, float] = (0.0, 0.0),
    gas_kT: float = 0.0,
    shot_noise: tuple[float, float, float] = (0.0, 0.0, 0.0),
    rng_state: np.ndarray | None = None,
    detection_noise: float = 0.0,
    delay: float = 0.0,
    detector_form: tuple[float, ...] | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Integrate N rotors; returns (n, L) samples, each (N, n_samples, 3).

    Sample 0 is the initial state (at time ``t0``); sample j is at t0 + j steps_per_sample dt.
    ``method`` (default ``DEFAULT_METHOD`` = bm6k) or ``order`` (2: strang, 4: bm4, 6: bm6k,
    8: kl8) picks the composition; ``method``
    (a key of ``METHODS``, or ``"rk4"`` for the non-geometric comparison) overrides it. ``t0`` is
    the time of the initial state, so a run can be continued in chunks: chi(t) is looked up at
    t0 + k dt. ``inertia_axial`` is not needed by the equations of motion in vector form (L.n is
    conserved and carries the spin); it is used by the gas noise.

    Noise (docs/noise.md): ``gas_damping`` = (Gamma_perp, Gamma_par) (1/s) with the gas at
    ``gas_kT`` (J) adds exact Ornstein-Uhlenbeck steps of L (n fixed), placed symmetrically (half
    before the first and after the last step of each sample, full ones between steps);
    ``shot_noise`` = (sqrt(2 K) (alpha_z - alpha_x), E0 cos th, E0 sin th), K = hbar k^3/(24 pi
    eps0), adds the photon-recoil kick. ``rng_state`` (N, 4) uint64 xoshiro256+ states (one
    stream per trajectory) is required with noise and advanced in place.
    ``modulation_bounds`` = (m_min, m_max) clips the feedback modulation.
    ``detection_noise``: one-sided PSD (s^-2/Hz) of white noise on the measured q q' (held
    for a step, variance PSD / (2 dt)); ``delay`` (s): the modulation uses the signal measured
    that long before (0, or at least ``min_delay_steps`` steps).
    ``detector_form`` (detection.detector_quadratic_form) replaces the ideal signal by the
    calibrated detector output (signal_code must then be 1 or 2).
    """
    n0 = np.ascontiguousarray(n0, dtype=np.float64)
    L0 = np.ascontiguousarray(L0, dtype=np.float64)
    if n0.ndim != 2 or n0.shape[1] != 3 or L0.shape != n0.shape:
        raise ValueError(f"n0 and L0 must both be (N, 3); got {n0.shape} and {L0.shape}")
    if not (inertia_perp > 0 and inertia_axial > 0 and depth >= 0 and feedback_length >= 0):
        raise ValueError("inertias must be positive, depth and feedback_length non-negative")
    if not (0.0 <= ellipticity < math.pi / 4):
        raise ValueError(f"ellipticity must be in [0, pi/4), got {ellipticity!r}")
    if not (dt > 0 and math.isfinite(dt)):
        raise ValueError(f"dt must be positive, got {dt!r}")
    steps_per_sample = int(steps_per_sample)
    n_samples = int(n_samples)
    if steps_per_sample < 1 or n_samples < 1:
        raise ValueError("steps_per_sample and n_samples must be >= 1")
    signal_code = int(signal_code)
    if not (0 <= signal_code <= 6):
        raise ValueError(f"signal_code must be in 0..6, got {signal_code}")
    chi_times = np.ascontiguousarray(chi_times, dtype=np.float64).ravel()
    chi_values = np.ascontiguousarray(chi_values, dtype=np.float64).ravel()
    if chi_times.size == 0:
        chi_times, chi_values = np.zeros(1), np.zeros(1)
    if chi_times.shape != chi_values.shape:
        raise ValueError("chi_times and chi_values must have the same length")
    if chi_times[0] != 0.0 or np.any(np.diff(chi_times) <= 0):
        raise ValueError("chi_times must start at 0 and increase strictly")
    if np.any(chi_values < 0) or not np.all(np.isfinite(chi_values)):
        raise ValueError("chi_values must be finite and >= 0")
    if method is None and order is None:
        method = DEFAULT_METHOD
    if method is None:
        if order not in ORDER_METHODS:
            raise ValueError(f"order must be one of {sorted(ORDER_METHODS)}; got {order!r}")
        method = ORDER_METHODS[order]
    c2 = math.cos(ellipticity) ** 2
    s2 = math.sin(ellipticity) ** 2
    N = n0.shape[0]
    out_n = np.empty((N, n_samples, 3))
    out_L = np.empty((N, n_samples, 3))
    if N == 0:
        return out_n, out_L
    args = (
        n0,
        L0,
        1.0 / inertia_perp,
        2.0 * depth * c2,
        2.0 * depth * s2,
        float(feedback_length) ** 2,
        signal_code,
        chi_times,
        chi_values,
        float(t0),
        float(dt),
        steps_per_sample,
        n_samples,
    )
    m_lo, m_hi = (float(v) for v in modulation_bounds)
    if not (0.0 <= m_lo <= 1.0 <= m_hi):
        raise ValueError(
            f"modulation_bounds must satisfy 0 <= min <= 1 <= max, got {modulation_bounds}"
        )
    g_perp, g_par = (float(v) for v in gas_damping)
    if g_perp < 0 or g_par < 0 or gas_kT < 0:
        raise ValueError("gas damping rates and gas_kT must be >= 0")

    def ou_params(h: float) -> np.ndarray:
        """(e_perp, s_perp, e_par, s_par) of the exact OU step of length h."""
        if not (g_perp > 0 or g_par > 0):
            return np.array([1.0, 0.0, 1.0, 0.0])
        return np.array(
            [
                math.exp(-g_perp * h),
                math.sqrt(inertia_perp * gas_kT * -math.expm1(-2 * g_perp * h)),
                math.exp(-g_par * h),
                math.sqrt(inertia_axial * gas_kT * -math.expm1(-2 * g_par * h)),
            ]
        )

    def shot_params(h: float) -> np.ndarray:
        return np.array(
            [float(shot_noise[0]) * math.sqrt(h), float(shot_noise[1]), float(shot_noise[2])]
        )

    ou, shot = ou_params(dt), shot_params(dt)
    ou_half, shot_half = ou_params(0.5 * dt), shot_params(0.5 * dt)
    noise = int(ou[0] < 1.0 or shot[0] > 0.0)
    det = np.zeros(11)
    if detector_form is not None:
        if method == "rk4":
            raise ValueError("detector-based feedback needs a splitting method")
        det = np.asarray(detector_form, dtype=np.float64)
        if det.shape != (11,) or det[10] == 0.0:
            raise ValueError("detector_form must be the 11 numbers of detector_quadratic_form")
    if detection_noise < 0 or delay < 0:
        raise ValueError("detection_noise and delay must be >= 0")
    det_sigma = math.sqrt(detection_noise / (2.0 * dt)) if detection_noise > 0 else 0.0
    delay_steps = delay / dt
    if delay > 0 and method != "rk4":
        need = min_delay_steps(method)
        if delay_steps < need:
            raise ValueError(
                f"feedback delay {delay:.3g} s is shorter than {need:.2f} integration steps "
                f"({need * dt:.3g} s), the least the delayed-signal interpolation supports; "
                "use 0 or a longer delay"
            )
    if noise or det_sigma > 0:
        if method == "rk4":
            raise ValueError("noise needs a splitting method")
        if rng_state is None or rng_state.shape != (N, 4) or rng_state.dtype != np.uint64:
            raise ValueError("noise needs rng_state, an (N, 4) uint64 array")
    else:
        rng_state = np.zeros((N, 4), dtype=np.uint64)
    if method == "rk4":
        _rk4_kernel(*args, out_n, out_L)
    else:
        a, b = method_coefficients(method)
        _splitting_kernel(
            *args,
            a,
            b,
            m_lo,
            m_hi,
            noise,
            ou,
            shot,
            ou_half,
            shot_half,
            rng_state,
            det_sigma,
            delay_steps,
            det,
            out_n,
            out_L,
        )
    return out_n, out_L
