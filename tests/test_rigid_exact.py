"""The exact free rotation of an asymmetric top (nanorotor.integrators.rigid_exact) by second
routes: sn, cn, dn against scipy and mpmath; pi(t) and the rate integral against Jacobi's
solution built from scipy.special (ellipj, ellipkinc) and scipy's quad; the whole flow (q and pi)
against DOP853 of the Euler equations and quaternion kinematics; conservation, the group property,
time reversal, the equilibria and equal moments."""

from __future__ import annotations

import math

import mpmath
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import quad, solve_ivp
from scipy.special import ellipj as sp_ellipj
from scipy.special import ellipk, ellipkinc

from nanorotor.integrators.rigid_exact import (
    SERIES_U,
    canonical_frame,
    ellipj,
    ellipj_landen,
    ellipj_series,
    free_rotation,
    free_rotation_block,
    free_rotation_rate_integral,
)


def _flow(q, p, h, I):
    return np.array(free_rotation(*q, *p, h, *I))


def _rhs(t, s, I):
    """Free Euler equations pi' = pi x I^-1 pi and q' = 1/2 q (x) (0, Omega)."""
    w, x, y, z = s[:4]
    p = s[4:]
    ox, oy, oz = p / I
    dq = 0.5 * np.array(
        [
            -x * ox - y * oy - z * oz,
            w * ox + y * oz - z * oy,
            w * oy + z * ox - x * oz,
            w * oz + x * oy - y * ox,
        ]
    )
    return np.concatenate([dq, np.cross(p, p / I)])


def _dop853(q, p, h, I):
    y0 = np.concatenate([q, p])
    I = np.asarray(I)
    sol = solve_ivp(_rhs, (0.0, h), y0, args=(I,), method="DOP853", rtol=1e-12, atol=1e-15)
    return sol.y[:, -1]


def _separatrix_momentum(I, p, rel):
    """p with its largest-moment component set so that L^2 - 2T I_mid = rel-perturbed zero."""
    I = np.asarray(I)
    lo, j, hi = np.argsort(I)
    p = np.array(p, dtype=float)
    a = p[lo] ** 2 * (1 - I[j] / I[lo])
    p[hi] = math.copysign(math.sqrt(-a / (1 - I[j] / I[hi])) * (1 + rel), p[hi])
    return p


def _regime(I, p):
    I = np.asarray(I)
    j = np.argsort(I)[1]
    return float(np.sum(p**2) - np.sum(p**2 / I) * I[j])  # > 0: circles the largest moment


# --------------------------------------------------------------------------------------------
# sn, cn, dn
# --------------------------------------------------------------------------------------------


def test_ellipj_matches_mpmath_and_scipy():
    """Series (|u| <= SERIES_U) and Landen paths against mpmath (30 digits) to 1e-15 for |u| <= 3
    and any 0 <= m <= 1 (also m within 1e-12 of 0 and 1), for |u| up to 100 to 3e-15 (1 + |u|)
    (the argument's own rounding sets the scale); against scipy.special.ellipj (itself good to
    ~2e-15 here) to 3e-15; both paths agree at the switch."""
    rng = np.random.default_rng(1)
    mpmath.mp.dps = 30
    ms = np.concatenate([rng.uniform(0, 1, 60), [0.0, 1e-12, 0.5, 1 - 1e-12, 1.0]])
    for m in ms:
        for u in (*rng.uniform(-SERIES_U, SERIES_U, 2), *rng.uniform(-3, 3, 2), 2.9):
            got = np.array(ellipj(u, m, 1.0 - m))
            ref = np.array([float(mpmath.ellipfun(f, u, m=m)) for f in ("sn", "cn", "dn")])
            assert np.max(np.abs(got - ref)) < 1e-15, (u, m, got - ref)
            assert np.max(np.abs(got - np.array(sp_ellipj(u, m)[:3]))) < 3e-15, (u, m)
    for _ in range(60):
        m = rng.uniform(0, 1) ** rng.choice([0.1, 1.0, 4.0])
        u = rng.uniform(-100, 100)
        got = np.array(ellipj_landen(u, m, 1.0 - m))
        ref = np.array([float(mpmath.ellipfun(f, u, m=m)) for f in ("sn", "cn", "dn")])
        assert np.max(np.abs(got - ref)) < 3e-15 * (1 + abs(u)), (u, m, got - ref)
    for m in (0.0, 0.3, 0.99, 1.0):
        a = np.array(ellipj_series(SERIES_U, m))
        b = np.array(ellipj_landen(SERIES_U, m, 1.0 - m))
        assert np.max(np.abs(a - b)) < 3e-16


# --------------------------------------------------------------------------------------------
# pi(t) and the rate integral against Jacobi's solution from scipy.special
# --------------------------------------------------------------------------------------------


def _scipy_m(I, p):
    """The parameter m of the orbit through p."""
    I = np.asarray(I, dtype=float)
    L2, T2 = p @ p, p @ (p / I)
    lo, j, hi = np.argsort(I)
    k, i = (hi, lo) if L2 - T2 * I[j] >= 0 else (lo, hi)
    return (I[j] - I[i]) * (T2 * I[k] - L2) / ((I[k] - I[j]) * (L2 - T2 * I[i]))


def _scipy_jacobi(I, p):
    """pi(t) by Jacobi's solution with scipy.special.ellipj, the initial argument by
    ellipkinc (an independent route: no addition theorem), and the reference axis k."""
    I = np.asarray(I, dtype=float)
    L2 = p @ p
    T2 = p @ (p / I)
    lo, j, hi = np.argsort(I)
    k, i = (hi, lo) if L2 - T2 * I[j] >= 0 else (lo, hi)
    X, Y = L2 - T2 * I[k], L2 - T2 * I[i]
    Ai = math.sqrt(I[i] * X / (I[i] - I[k]))
    Aj = math.sqrt(I[j] * X / (I[j] - I[k]))
    Ak = math.sqrt(I[k] * Y / (I[k] - I[i]))
    om = math.sqrt((I[k] - I[j]) * Y / (I[i] * I[j] * I[k]))
    m = (I[j] - I[i]) * (-X) / ((I[k] - I[j]) * Y)
    w0 = ellipkinc(math.atan2(p[j] / Aj, p[i] / Ai), m)
    # the direction of w from pi_j' = (pi x Omega)_j at t = 0 (pi_j' = sign * Aj om cn dn)
    dpj = np.cross(p, p / I)[j]
    sign = math.copysign(1.0, dpj * (p[i] / Ai))
    sk = math.copysign(1.0, p[k])

    def at(t):
        sn, cn, dn, _ = sp_ellipj(w0 + sign * om * t, m)
        out = np.empty(3)
        out[i], out[j], out[k] = Ai * cn, Aj * sn, sk * Ak * dn
        return out

    return at, k, 4 * ellipk(m) / om


def test_momentum_and_rate_integral_match_scipy_route():
    """pi(h) and J = int_0^h dt / (1 + |pi_k|/L) against Jacobi's solution from scipy.special
    (initial argument by ellipkinc, J by quad) for random bodies in both regimes, h up to two
    periods of pi: pi to 1e-12 |pi|, J to 1e-12 relative."""
    rng = np.random.default_rng(7)
    regimes = set()
    for n in range(40):
        I = rng.uniform(0.3, 1.0, 3)
        p = rng.normal(size=3)
        at, k, period = _scipy_jacobi(I, p)
        h = rng.uniform(0.05, 2.0) * period * rng.choice([-1.0, 1.0])
        L = float(np.linalg.norm(p))
        got = _flow([1.0, 0.0, 0.0, 0.0], p, h, I)[4:]
        assert np.max(np.abs(got - at(h))) < 1e-12 * L, (n, got - at(h))
        kk, _, J = free_rotation_rate_integral(*p, h, *I)
        assert kk == k
        rate = lambda t, at=at, k=k, L=L: 1.0 / (1.0 + abs(at(t)[k]) / L)  # noqa: E731
        ref, _ = quad(rate, 0.0, h, epsabs=0, epsrel=1e-13, limit=400)
        assert abs(J - ref) < 1e-12 * abs(ref), (n, J, ref)
        regimes.add(_regime(I, p) > 0)
    assert regimes == {True, False}


def test_rate_integral_rules_reach_rounding():
    """The three quadrature rules of J (3 nodes for |omega h| <= 0.02, 4 up to 0.05, 8-node panels
    beyond) against 20-node Gauss-Legendre panels of length 0.1 in omega t of the same integrand,
    pi_k(t) from free_rotation itself (checked above and against DOP853): within 2e-15 relative,
    near the separatrix too."""
    rng = np.random.default_rng(13)
    x, w = np.polynomial.legendre.leggauss(20)
    for n in range(30):
        I = rng.uniform(0.3, 1.0, 3)
        p = rng.normal(size=3)
        if n % 2:
            p = _separatrix_momentum(I, p, rng.choice([1e-2, 1e-6, -1e-6]))
        _, k, period = _scipy_jacobi(I, p)
        om = 4 * ellipk(_scipy_m(I, p)) / period
        L = float(np.linalg.norm(p))
        q0 = [1.0, 0.0, 0.0, 0.0]
        for v in (0.015, 0.04, rng.uniform(0.06, 8.0)):
            h = v / om
            M = int(np.ceil(v / 0.1))
            t = (np.arange(M)[:, None] + 0.5 * (1 + x)) * h / M
            f = np.array(
                [[1.0 / (1.0 + abs(_flow(q0, p, tt, I)[4 + k]) / L) for tt in row] for row in t]
            )
            ref = 0.5 * h / M * np.sum(f * w)
            J = free_rotation_rate_integral(*p, h, *I)[2]
            assert abs(J - ref) < 2e-15 * ref, (n, v, J, ref)


# --------------------------------------------------------------------------------------------
# the whole flow against DOP853
# --------------------------------------------------------------------------------------------


def _cases():
    rng = np.random.default_rng(11)
    out = []
    for n in range(24):
        I = rng.permutation(rng.uniform(0.3, 1.0, 3))
        p = rng.normal(size=3)
        if n % 4 == 3:  # near the separatrix, on either side
            p = _separatrix_momentum(I, p, (-1) ** n * 10.0 ** -rng.uniform(4, 8))
        q = rng.normal(size=4)
        out.append((I, p, q / np.linalg.norm(q), rng.uniform(0.2, 6.0) * rng.choice([-1, 1])))
    return out


def test_flow_matches_dop853():
    """q and pi after h (up to a few rotation periods, either sign) against DOP853 (rtol 1e-12)
    for 24 random bodies (moments in random order) and momenta in both regimes, 6 of them within
    1e-4 .. 1e-8 of the middle-axis separatrix: within 1e-10 (|q| = 1, pi relative to |pi|)."""
    seen = set()
    for I, p, q, h in _cases():
        got = _flow(q, p, h, I)
        ref = _dop853(q, p, h, I)
        L = np.linalg.norm(p)
        assert np.max(np.abs(got[:4] - ref[:4])) < 1e-10, (I, p, h, got - ref)
        assert np.max(np.abs(got[4:] - ref[4:])) < 1e-10 * L, (I, p, h, got - ref)
        seen.add(_regime(I, p) > 0)
    assert seen == {True, False}


def test_flow_in_si_units_is_the_scaled_flow():
    """The issue's example body in SI (I ~ 1e-31 kg m^2, thermal pi ~ 2e-26 kg m^2/s, h ~ 10 us)
    agrees with DOP853 of the same equations to 1e-10: nothing assumes O(1) numbers."""
    I = np.array([1.0e-31, 0.8e-31, 0.3e-31])
    rng = np.random.default_rng(3)
    for _ in range(4):
        p = rng.normal(size=3) * 2e-26
        q = rng.normal(size=4)
        q /= np.linalg.norm(q)
        h = 2e-5
        got = _flow(q, p, h, I)
        # DOP853 in scaled units (I / 1e-31, pi / 1e-26, t / 1e-5)
        ref = _dop853(q, p / 1e-26, h / 1e-5, I / 1e-31)
        assert np.max(np.abs(got[:4] - ref[:4])) < 1e-10
        assert np.max(np.abs(got[4:] / 1e-26 - ref[4:])) < 1e-10 * np.linalg.norm(p / 1e-26)


# --------------------------------------------------------------------------------------------
# structure
# --------------------------------------------------------------------------------------------


def _invariants(I, p):
    return p @ p, p @ (p / I)


@settings(max_examples=200, deadline=None)
@given(
    st.lists(st.floats(0.2, 1.0), min_size=3, max_size=3, unique=True),
    st.lists(st.floats(-2.0, 2.0), min_size=3, max_size=3).filter(
        lambda v: np.linalg.norm(v) > 0.1
    ),
    st.floats(-30.0, 30.0),
)
def test_conserves_energy_and_momentum(I, p, h):
    """|pi|^2 and 2T = pi.I^-1 pi are kept to rounding (8 eps relative) and |q| = 1 to 4 eps, for
    any h up to tens of periods."""
    I = np.array(I)
    p = np.array(p)
    out = _flow([0.5, 0.5, 0.5, 0.5], p, h, I)
    L2, T2 = _invariants(I, p)
    L2n, T2n = _invariants(I, out[4:])
    eps = np.finfo(float).eps
    assert abs(L2n / L2 - 1) < 8 * eps and abs(T2n / T2 - 1) < 8 * eps
    assert abs(np.linalg.norm(out[:4]) - 1) < 4 * eps


def test_group_property_and_time_reversal():
    """flow(h2) after flow(h1) is flow(h1 + h2), and flow(-h) undoes flow(h), to 1e-13 (bodies
    and momenta away from the separatrix, up to a few periods)."""
    rng = np.random.default_rng(5)
    for _ in range(40):
        I = rng.permutation(rng.uniform(0.3, 1.0, 3))
        p = rng.normal(size=3)
        if abs(_regime(I, p)) < 0.05 * (p @ p):
            continue
        q = rng.normal(size=4)
        q /= np.linalg.norm(q)
        h1, h2 = rng.uniform(-4, 4, 2)
        a = _flow(q, p, h1, I)
        b = _flow(a[:4], a[4:], h2, I)
        c = _flow(q, p, h1 + h2, I)
        assert np.max(np.abs(b - c) / np.r_[1, 1, 1, 1, [np.linalg.norm(p)] * 3]) < 1e-13
        back = _flow(a[:4], a[4:], -h1, I)
        assert (
            np.max(np.abs(back - np.r_[q, p]) / np.r_[1, 1, 1, 1, [np.linalg.norm(p)] * 3]) < 1e-13
        )


@pytest.mark.parametrize("axis", [0, 1, 2])
def test_rotation_about_a_principal_axis(axis):
    """pi along a principal axis (the middle one included, the unstable equilibrium): pi is kept
    and q turns about that axis by |pi| h / I_axis (to 1e-14)."""
    I = np.array([0.9, 0.5, 0.7])
    p = np.zeros(3)
    p[axis] = -1.3
    q = np.array([0.3, -0.5, 0.1, 0.8])
    q /= np.linalg.norm(q)
    h = 2.7
    out = _flow(q, p, h, I)
    ang = p[axis] * h / I[axis]
    e = np.zeros(3)
    e[axis] = math.sin(0.5 * ang)
    r = np.r_[math.cos(0.5 * ang), e]
    w, v = q[0], q[1:]
    expect = np.r_[w * r[0] - v @ r[1:], w * r[1:] + r[0] * v + np.cross(v, r[1:])]
    assert np.max(np.abs(out[4:] - p)) < 1e-15
    assert np.max(np.abs(out[:4] - expect)) < 1e-14


def test_equal_and_nearly_equal_moments():
    """Two equal moments (each pair) and three: the exact symmetric top, against DOP853 to
    1e-10; moments equal to 1e-7 relative go the asymmetric way and agree with DOP853 too."""
    rng = np.random.default_rng(9)
    bodies = [(0.6, 0.6, 0.9), (0.9, 0.4, 0.4), (0.5, 0.8, 0.5), (0.7, 0.7, 0.7)]
    bodies += [(0.6, 0.6 * (1 + 1e-7), 0.9), (0.9, 0.4, 0.4 * (1 - 1e-7))]
    for I in bodies:
        for _ in range(3):
            p = rng.normal(size=3)
            q = rng.normal(size=4)
            q /= np.linalg.norm(q)
            got = _flow(q, p, 3.0, I)
            ref = _dop853(q, p, 3.0, I)
            assert np.max(np.abs(got - ref) / np.r_[1, 1, 1, 1, [np.linalg.norm(p)] * 3]) < 1e-10


def test_lane_block_is_the_scalar_flow():
    """free_rotation_block (the kernel's lane-blocked form, in the canonical frame of each of the
    6 orderings of the moments) equals free_rotation to 2e-15 on every lane it does not flag, and
    flags exactly the lanes outside its series range (|omega tau| > 0.05) or with pi = 0."""
    rng = np.random.default_rng(17)
    for order in [(0, 1, 2), (0, 2, 1), (1, 0, 2), (1, 2, 0), (2, 0, 1), (2, 1, 0)]:
        I = np.array([1.0, 0.8, 0.3])[list(order)]
        lo, mid, hi, sgn, cs = canonical_frame(I)
        W = 64
        q = rng.normal(size=(W, 4))
        q /= np.linalg.norm(q, axis=1)[:, None]
        p = rng.normal(size=(W, 3))
        p[::5] *= 20.0  # out of the series range
        p[3] = 0.0
        p[7] = [0.0, 1.0, 0.0]  # pure rotations, the middle axis included
        p[8] = [0.0, 0.0, -1.0]
        tau = 0.02
        Q = [q[:, 0].copy()] + [q[:, 1 + a].copy() for a in (lo, mid, hi)]
        P = [p[:, a].copy() for a in (lo, mid, hi)]
        fl = np.zeros(W)
        free_rotation_block(*Q, *P, sgn, tau, cs, fl)
        got = np.empty((W, 7))
        got[:, 0] = Q[0]
        for n, a in enumerate((lo, mid, hi)):
            got[:, 1 + a] = Q[1 + n]
            got[:, 4 + a] = P[n]
        assert fl[3] == 1.0 and np.all(fl[::5] == 1.0)
        assert np.sum(fl == 0.0) > W // 2
        for n in np.flatnonzero(fl == 0.0):
            ref = _flow(q[n], p[n], tau, I)
            scale = np.r_[1, 1, 1, 1, [np.linalg.norm(p[n])] * 3]
            assert np.max(np.abs(got[n] - ref) / scale) < 2e-15, (order, n, got[n] - ref)
