"""The general rigid body (issue 13, physics and reference route): every claim by a second route.

Second routes used: sympy (the Hessian of U in small rotation angles, the closed-form libration
frequencies), finite differences (torque = -dU/dphi, q q' along the flow, the Hessian), the
existing symmetric-top code (trap.py frequencies, small_angle.normal_mode_frequencies, the
Euler- and vector-form reference routes, state.energy_vector, feedback.signals), the body
description of nanorotor.bodies, quadrature over SO(3) against Monte Carlo sampling, and the
spectrum of a simulated trajectory against the small-angle theory.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import sympy as sp
from scipy import constants as sc
from scipy.spatial.transform import Rotation

from nanorotor.bodies.body import RigidBody
from nanorotor.bodies.body import libration_frequencies as body_libration_frequencies
from nanorotor.feedback import Feedback
from nanorotor.feedback.signals import Signal
from nanorotor.integrators.reference import integrate_reference
from nanorotor.integrators.reference_rigid import integrate_rigid, make_rhs
from nanorotor.models import rigid as rg
from nanorotor.models.small_angle import normal_mode_frequencies as sym_normal_modes
from nanorotor.state import energy_vector
from nanorotor.system import System
from nanorotor.thermal import thermal_states as sym_thermal_states
from nanorotor.trap import Trap, eta_frequency, libration_frequency, xi_frequency

# the standard asymmetric example of issue 13 (long axis = body z, middle = body y)
EXAMPLE = rg.EXAMPLE_BODY


@pytest.fixture(scope="module")
def example() -> rg.RigidRotor:
    return rg.RigidRotor(**EXAMPLE)


def _tilted(rotor: rg.RigidRotor, rotvec) -> rg.RigidRotor:
    """The same body with its polarizability axes rotated away from the inertia axes."""
    Q = Rotation.from_rotvec(rotvec).as_matrix()
    alpha = Q @ rotor.polarizability_tensor @ Q.T
    return rg.RigidRotor(
        rotor.moments_of_inertia,
        alpha,
        rotor.field_amplitude,
        rotor.ellipticity,
        rotor.feedback_length,
    )


def _random_rotations(rng, n):
    return Rotation.random(n, random_state=rng.integers(1 << 31)).as_matrix()


# --------------------------------------------------------------------------------------------
# Quaternions and validation
# --------------------------------------------------------------------------------------------


def test_quaternion_algebra_matches_scipy(rng):
    q = rg.normalize_quaternion(rng.standard_normal((50, 4)))
    # scipy's quaternions are scalar-last; as_matrix is the body -> lab matrix of q v q*
    ref = Rotation.from_quat(np.roll(q, -1, axis=-1)).as_matrix()
    R = rg.rotation_matrix(q)
    assert np.max(np.abs(R - ref)) < 1e-14
    p = rg.normalize_quaternion(rng.standard_normal((50, 4)))
    Rpq = rg.rotation_matrix(rg.quaternion_multiply(p, q))
    assert np.max(np.abs(Rpq - rg.rotation_matrix(p) @ R)) < 1e-14
    back = rg.quaternion_from_matrix(R)
    assert np.max(np.abs(rg.rotation_matrix(back) - R)) < 1e-14
    assert np.allclose(np.abs(np.sum(back * q, axis=1)), 1.0, atol=1e-14)  # q or -q
    # q' = 1/2 q (x) (0, Omega) is R' = R [Omega]_x: central difference of R along the flow
    Om = rng.standard_normal(3)
    h = 1e-6
    qd = rg.quaternion_rate(q[0], Om)
    dR = (rg.rotation_matrix(q[0] + h * qd) - rg.rotation_matrix(q[0] - h * qd)) / (2 * h)
    Omx = np.array([[0, -Om[2], Om[1]], [Om[2], 0, -Om[0]], [-Om[1], Om[0], 0]])
    assert np.max(np.abs(dR - R[0] @ Omx)) < 1e-8


def test_zero_quaternion_raises():
    with pytest.raises(ValueError, match="non-zero"):
        rg.rotation_matrix(np.zeros(4))
    with pytest.raises(ValueError, match="non-zero"):
        rg.normalize_quaternion([[1.0, 0, 0, 0], [0, 0, 0, 0]])


@pytest.mark.parametrize(
    ("changes", "match"),
    [
        (dict(moments_of_inertia=(1e-31, -1e-31, 1e-31)), r"I_y must be positive.*-1e-31"),
        (dict(moments_of_inertia=(1e-31, 0.3e-31, 0.3e-31)), r"I_y \+ I_z >= I_x"),
        (dict(moments_of_inertia=(0.2e-31, 1e-31, 0.3e-31)), r"I_x \+ I_z >= I_y"),
        (dict(polarizability=[[1e-32, 2e-33, 0], [0, 1e-32, 0], [0, 0, 2e-32]]), "symmetric"),
        (dict(ellipticity=math.pi / 4), r"ellipticity.*0.785"),
        (dict(ellipticity=1.0), r"ellipticity.*\[0, pi/4\)"),
        (dict(field_amplitude=-1.0), "field_amplitude"),
        (dict(feedback_length=0.0), "feedback_length"),
    ],
)
def test_validation_names_parameter_and_value(changes, match):
    with pytest.raises(ValueError, match=match):
        rg.RigidRotor(**{**EXAMPLE, **changes})


def test_signal_names():
    assert rg.parse_rigid_signal("zeta+xi+eta") == ("xi", "eta", "zeta")
    assert rg.parse_rigid_signal("none") == ()
    for bad in ("xi+xi", "theta", "xi+", ""):
        with pytest.raises(ValueError, match="feedback signal"):
            rg.parse_rigid_signal(bad)
    for name in rg.RIGID_SIGNALS:
        rg.RigidFeedback(name, 1.0)


def test_derived_axes_of_the_example(example):
    # long axis = largest alpha = body z, middle = body y
    assert np.allclose(np.abs(example.long_axis), [0, 0, 1])
    assert np.allclose(np.abs(example.middle_axis), [0, 1, 0])
    assert example.symmetry_axis is None
    sym = rg.RigidRotor.from_symmetric_top(1.0e-31, 0.3e-31, 1e-19)
    assert sym.symmetry_axis == 2
    sphere = rg.RigidRotor((1e-31,) * 3, (1e-32, 1e-32, 2e-32), 1e7)
    assert sphere.symmetry_axis is None


# --------------------------------------------------------------------------------------------
# Potential, torque, signals
# --------------------------------------------------------------------------------------------


@pytest.mark.parametrize("tilt", [(0, 0, 0), (0.3, -0.2, 0.5)])
def test_torque_is_minus_gradient_and_excess_is_cancellation_free(example, tilt, rng):
    rotor = _tilted(example, tilt)
    Rs = _random_rotations(rng, 20)
    h = 1e-6
    for R in Rs:
        tau = rg.lab_torque(rotor, R)
        fd = np.empty(3)
        for i in range(3):
            dphi = np.zeros(3)
            dphi[i] = h
            Up = rg.potential(rotor, Rotation.from_rotvec(dphi).as_matrix() @ R)
            Um = rg.potential(rotor, Rotation.from_rotvec(-dphi).as_matrix() @ R)
            fd[i] = -(Up - Um) / (2 * h)
        assert np.max(np.abs(tau - fd)) < 1e-8 * np.max(np.abs(tau))
        assert np.allclose(rg.body_torque(rotor, R), R.T @ tau, rtol=0, atol=1e-12 * abs(tau).max())
    # U - U_min: the cancellation-free form equals the direct difference, and is >= 0
    direct = rg.potential(rotor, Rs) - rotor.potential_minimum
    excess = rg.potential_excess(rotor, Rs)
    assert np.allclose(excess, direct, rtol=1e-12, atol=1e-15 * abs(rotor.potential_minimum))
    assert np.all(excess >= 0)
    # and it stays accurate at a tiny angle, where the difference has lost every digit
    R0 = rg.equilibrium_rotations(rotor)[0]
    phi = np.array([1e-9, -2e-9, 3e-9])
    small = rg.potential_excess(rotor, Rotation.from_rotvec(phi).as_matrix() @ R0)
    K = rg.potential_hessian(rotor)
    assert small == pytest.approx(0.5 * phi @ K @ phi, rel=1e-6)


def test_equilibria_are_minima(example):
    for R0 in rg.equilibrium_rotations(example):
        assert abs(rg.potential(example, R0) - example.potential_minimum) < 1e-15 * abs(
            example.potential_minimum
        )
        assert np.max(np.abs(rg.lab_torque(example, R0))) < 1e-35
        assert np.all(np.linalg.eigvalsh(rg.potential_hessian(example, R0)) > 0)
        n, m = rg.axes(example, R0)
        assert np.allclose(np.abs(n), [1, 0, 0]) and np.allclose(np.abs(m), [0, 1, 0])


@pytest.mark.parametrize("signal", ["xi", "eta", "zeta", "py", "pz", "py+pz", "xi+eta+zeta"])
def test_feedback_vector_is_q_qdot_along_the_flow(example, signal, rng):
    """q q' = c0 . pi (Eq. R6) vs a central difference of 1/2 sum q_i^2 along the flow."""
    rotor = _tilted(example, (0.2, 0.1, -0.3))
    terms = rg.parse_rigid_signal(signal)
    for _ in range(10):
        q = rg.normalize_quaternion(rng.standard_normal(4))
        pi = rng.standard_normal(3) * 1e-25
        c0 = rg.product_vector(rotor, rg.rotation_matrix(q), signal)
        qd = rg.quaternion_rate(q, pi / rotor.inertia)
        h = 1e-3 / np.linalg.norm(pi / rotor.inertia)

        def half_q2(qq, _terms=terms):
            vals = rg.signal_values(rotor, rg.rotation_matrix(qq), "+".join(_terms))
            return 0.5 * float(np.sum(vals**2))

        # fourth-order central difference along the exact tangent q' (q + h q' stays near S^3)
        fd = (
            -half_q2(q + 2 * h * qd)
            + 8 * half_q2(q + h * qd)
            - 8 * half_q2(q - h * qd)
            + half_q2(q - 2 * h * qd)
        ) / (12 * h)
        direct = rg.signal_product(rotor, rg.rotation_matrix(q), pi, signal)
        assert c0 @ pi == pytest.approx(fd, rel=1e-7, abs=1e-12 * abs(c0 @ pi) + 1e-300)
        assert c0 @ pi == pytest.approx(float(direct), rel=1e-12)
        chi = 3e8
        c = rg.feedback_vector(rotor, rg.rotation_matrix(q), signal, chi)
        assert c @ pi == pytest.approx(chi * rotor.feedback_length**2 * fd, rel=1e-7)


def test_symmetric_top_signals_are_todays(rng):
    """For a symmetric top, xi/eta/py/pz and their products are nanorotor.feedback.signals'."""
    sym = rg.RigidRotor.from_symmetric_top(1.041e-31, 2.974e-32, 2.5e-19, 0.2)
    q = rg.normalize_quaternion(rng.standard_normal((30, 4)))
    pi = rng.standard_normal((30, 3)) * 1e-25
    R = rg.rotation_matrix(q)
    n = R[..., :, 2]  # body z is the symmetry axis
    L = np.einsum("nij,nj->ni", R, pi)
    ndot = np.cross(L, n) / 1.041e-31  # the vector form's n' = L x n / I_x
    for signal in ("xi", "eta", "py", "pz", "py+pz", "xi+eta"):
        ref = Signal(rg.parse_rigid_signal(signal))
        assert np.allclose(rg.signal_values(sym, R, signal), ref.q(n), rtol=0, atol=1e-15)
        mine = np.einsum("ni,ni->n", rg.product_vector(sym, R, signal), pi)
        assert np.allclose(mine, ref.product(n, ndot), rtol=1e-12, atol=0)


def test_scalar_rhs_matches_numpy_rhs(example, rng):
    rotor = _tilted(example, (0.3, -0.1, 0.2))
    for signal in ("none", "xi+eta+zeta", "py+pz"):
        fb = rg.RigidFeedback(signal, 2e9, ((1e-4, 5e9),), max_modulation=0.05)
        f = make_rhs(rotor, fb)
        for t in (0.0, 2e-4):
            y = np.concatenate([rng.standard_normal(4) * 0.7, rng.standard_normal(3) * 3e-25])
            a, b = f(t, y), rg.rhs(t, y, rotor, fb)
            assert np.allclose(a[:4], b[:4], rtol=1e-13, atol=1e-13 * np.abs(b[:4]).max())
            assert np.allclose(a[4:], b[4:], rtol=1e-12, atol=1e-12 * np.abs(b[4:]).max())


# --------------------------------------------------------------------------------------------
# Small-angle theory
# --------------------------------------------------------------------------------------------


def test_symbolic_hessian_and_closed_form_frequencies():
    """Expand U to second order in small lab rotations (sympy, exact rotation matrices) about
    e1 || x, e2 || y: the Hessian is diag((a2-a3) s^2, (a1-a3) c^2, (a1-a2) cos 2th) E0^2/2."""
    px, py, pz = sp.symbols("phi_x phi_y phi_z", real=True)
    a1, a2, a3, E0, th = sp.symbols("alpha_1 alpha_2 alpha_3 E_0 theta", positive=True)
    c, s = sp.cos, sp.sin
    Rx = sp.Matrix([[1, 0, 0], [0, c(px), -s(px)], [0, s(px), c(px)]])
    Ry = sp.Matrix([[c(py), 0, s(py)], [0, 1, 0], [-s(py), 0, c(py)]])
    Rz = sp.Matrix([[c(pz), -s(pz), 0], [s(pz), c(pz), 0], [0, 0, 1]])
    R = Rz * Ry * Rx
    A = R * sp.diag(a1, a2, a3) * R.T
    U = -(E0**2 / 4) * (c(th) ** 2 * A[0, 0] + s(th) ** 2 * A[1, 1])
    at0 = {px: 0, py: 0, pz: 0}
    phis = (px, py, pz)
    grad = [sp.simplify(sp.diff(U, v).subs(at0)) for v in phis]
    assert grad == [0, 0, 0]
    H = sp.Matrix(3, 3, lambda i, j: sp.diff(U, phis[i], phis[j]).subs(at0))
    expected = (E0**2 / 2) * sp.diag(
        (a2 - a3) * s(th) ** 2, (a1 - a3) * c(th) ** 2, (a1 - a2) * c(2 * th)
    )
    assert sp.simplify(H - expected) == sp.zeros(3, 3)
    # numbers: the module's Hessian and frequencies for the example body (axes coincide)
    rotor = rg.RigidRotor(**EXAMPLE)
    vals = {a1: 4.3e-32, a2: 3.3e-32, a3: 3.0e-32, E0: 1.4e7, th: 0.39}
    Kn = np.array(expected.subs(vals).evalf(), dtype=float)
    assert np.allclose(rg.potential_hessian(rotor), Kn, rtol=1e-13, atol=0)
    # lab x is along body z (I = 0.3e-31), lab y along body y, lab z along body x
    moments = np.array([0.3e-31, 0.8e-31, 1.0e-31])
    w_sym = np.sqrt(np.diag(Kn) / moments)
    assert np.allclose(rg.libration_frequencies(rotor), w_sym, rtol=1e-13)
    assert np.allclose(rg.closed_form_libration_frequencies(rotor), w_sym, rtol=1e-13)


def test_hessian_by_finite_differences(example, rng):
    rotor = _tilted(example, (0.4, 0.2, -0.1))
    for R in [rg.equilibrium_rotations(rotor)[2], *_random_rotations(rng, 3)]:
        h = 1e-4
        fd = np.empty((3, 3))
        for i in range(3):
            for j in range(3):
                ei, ej = np.eye(3)[i] * h, np.eye(3)[j] * h

                def U(v, _R=R):
                    return rg.potential(rotor, Rotation.from_rotvec(v).as_matrix() @ _R)

                fd[i, j] = (U(ei + ej) - U(ei - ej) - U(ej - ei) + U(-ei - ej)) / (4 * h * h)
        # exp-coordinates: the second derivative along phi is symmetric; at non-equilibria the
        # rotvec chart agrees with exp([phi]) R to second order (same chart)
        K = rg.potential_hessian(rotor, R)
        assert np.allclose(K, fd, rtol=0, atol=1e-6 * np.abs(K).max())


def test_example_frequencies_three_routes(example):
    """The example body: generalised eigenproblem = closed form = nanorotor.bodies (a second
    engineer's formula) = the 6x6 linearisation at zero spin; all ~1e6 rad/s."""
    wx, wy, wz = rg.libration_frequencies(example)
    assert np.allclose((wx, wy, wz), rg.closed_form_libration_frequencies(example), rtol=1e-13)
    body = RigidBody(
        mass=2.06e-17,
        moments_of_inertia=EXAMPLE["moments_of_inertia"],
        rotation=np.eye(3),
        polarizability=np.diag(EXAMPLE["polarizability"]),
    )
    bx, by, bz = body_libration_frequencies(body, 1.4e7, 0.39)
    assert np.allclose((wx, wy, wz), (bx, by, bz), rtol=1e-12)
    nm = rg.normal_mode_frequencies(example, 0.0)
    assert np.allclose(nm, sorted((wx, wy, wz), reverse=True), rtol=1e-10)
    # the numbers quoted in docs/rigid_body.md
    assert wx == pytest.approx(1.1902e6, rel=1e-4)
    assert wy == pytest.approx(3.6910e6, rel=1e-4)
    assert wz == pytest.approx(2.6395e6, rel=1e-4)


def test_tilted_body_frequencies_two_routes(example):
    """Axes that do not coincide: sqrt(eig(I_lab^-1 K)) = the 6x6 linearisation at zero spin,
    and the closed form refuses."""
    rotor = _tilted(example, (0.25, -0.4, 0.3))
    w = np.array(rg.libration_frequencies(rotor))
    nm = rg.normal_mode_frequencies(rotor, 0.0)
    assert np.allclose(np.sort(w)[::-1], nm, rtol=1e-10)
    K, J = rg.potential_hessian(rotor), rg.lab_inertia(rotor)
    w2 = np.sort(np.linalg.eigvals(np.linalg.solve(J, K)).real)
    assert np.allclose(np.sort(w**2), w2, rtol=1e-10)
    with pytest.raises(ValueError, match="diagonal"):
        rg.closed_form_libration_frequencies(rotor)


@pytest.mark.parametrize("theta", [0.0, 0.2, 4 * math.pi / 32])
def test_symmetric_top_reduces_to_trap_frequencies(theta):
    I_x, I_z, omega = 1.041e-31, 2.974e-32, 2.19e6
    depth = 0.5 * I_x * omega**2
    sym = rg.RigidRotor.from_symmetric_top(I_x, I_z, depth, theta)
    wx, wy, wz = rg.libration_frequencies(sym)
    w = libration_frequency(depth, I_x)
    assert wz == pytest.approx(xi_frequency(w, theta), rel=1e-12)
    assert wy == pytest.approx(eta_frequency(w, theta), rel=1e-12)
    assert wx == 0.0
    assert np.allclose(rg.closed_form_libration_frequencies(sym), (wx, wy, wz), rtol=1e-12)


@pytest.mark.parametrize(("theta", "spin"), [(0.0, 3e6), (0.2, 1.5e6), (0.35, -8e5)])
def test_spinning_symmetric_top_normal_modes(theta, spin):
    """The 6x6 linearisation about a top spinning about its axis gives omega_+- of Eqs. 8-9 /
    Appendix C (nanorotor.models.small_angle), omega_c = (I_z/I_x) omega_3."""
    I_x, I_z, omega = 1.041e-31, 2.974e-32, 2.19e6
    depth = 0.5 * I_x * omega**2
    sym = rg.RigidRotor.from_symmetric_top(I_x, I_z, depth, theta)
    wp, wm, w0 = rg.normal_mode_frequencies(sym, spin)
    w_xi, w_eta = xi_frequency(omega, theta), eta_frequency(omega, theta)
    ref_p, ref_m = sym_normal_modes(w_xi, w_eta, I_z / I_x * spin)
    assert wp == pytest.approx(float(ref_p), rel=1e-10)
    assert wm == pytest.approx(float(ref_m), rel=1e-10)
    assert w0 == pytest.approx(0.0, abs=1e-6 * omega)
    if theta == 0.0:  # Eqs. 8-9: (Omega +- omega_c)/2, Omega = sqrt(4 omega^2 + omega_c^2)
        oc = I_z / I_x * spin
        big = math.sqrt(4 * omega**2 + oc**2)
        assert (wp, wm) == pytest.approx(((big + abs(oc)) / 2, (big - abs(oc)) / 2), rel=1e-10)
    with pytest.raises(ValueError, match="steady spin"):
        rg.normal_mode_frequencies(rg.RigidRotor(**EXAMPLE), spin)


# --------------------------------------------------------------------------------------------
# Thermal states
# --------------------------------------------------------------------------------------------


def test_quadrature_small_angle_limit(example):
    """<U - U_min>/k_B T -> 3/2 (three confined librations) and 1 (a symmetric top, two) as
    T -> 0: linear (Richardson) extrapolation from two temperatures removes the O(T)
    anharmonic correction; the quadrature is converged in its nodes."""
    sym = rg.RigidRotor.from_symmetric_top(1.041e-31, 2.974e-32, 0.5 * 1.041e-31 * 2.19e6**2, 0.3)

    def ratio(rotor, T, n_polar, n_az):
        return rg.canonical_mean_potential(rotor, T, n_polar, n_az) / (sc.k * T)

    r1, r2 = ratio(example, 25.0, 400, 384), ratio(example, 50.0, 300, 256)
    assert 2 * r1 - r2 == pytest.approx(1.5, abs=1e-3)
    assert ratio(example, 50.0, 240, 200) == pytest.approx(r2, rel=1e-9)  # converged
    s1, s2 = ratio(sym, 50.0, 300, 256), ratio(sym, 100.0, 300, 192)
    assert 2 * s1 - s2 == pytest.approx(1.0, abs=1e-3)


@pytest.mark.parametrize(
    ("body", "temperature", "count"),
    [("example", 300.0, 1500), ("example", 1e4, 1500), ("symmetric", 300.0, 1500)],
)
def test_thermal_mean_energy(example, body, temperature, count):
    """<eps> = <U - U_min> + (3/2) k_B T (k_B T for a symmetric top whose spin is left out),
    <U - U_min> by quadrature over SO(3); the sample mean is within 4 standard errors. At 1e4 K
    the orientation is far from harmonic (<U - U_min> = 1.20 k_B T, not 1.5)."""
    rotor = (
        example
        if body == "example"
        else rg.RigidRotor.from_symmetric_top(
            1.041e-31, 2.974e-32, 0.5 * 1.041e-31 * 2.19e6**2, 0.3
        )
    )
    kT = sc.k * temperature
    q, pi = rg.thermal_states(rotor, np.arange(count), 2026, temperature)
    eps = rg.energy(rotor, q, pi) * sc.k / kT
    kinetic = 1.0 if body == "symmetric" else 1.5
    expected = rg.canonical_mean_potential(rotor, temperature) / kT + kinetic
    se = eps.std(ddof=1) / math.sqrt(count)
    assert abs(eps.mean() - expected) < 4 * se, (eps.mean(), expected, se)
    # the two parts separately: orientation by quadrature, momentum by equipartition
    du = rg.potential_excess(rotor, rg.rotation_matrix(q)) / kT
    assert abs(du.mean() - (expected - kinetic)) < 4 * du.std(ddof=1) / math.sqrt(count)
    per_axis = np.mean(pi**2 / (2 * rotor.inertia), axis=0) / kT
    assert np.all(np.abs(per_axis - 0.5) < 4 * math.sqrt(0.5 / count))


def test_thermal_states_depend_only_on_seed_and_index(example):
    qa, pa = rg.thermal_states(example, [3, 7, 11], 5, 300.0)
    qb, pb = rg.thermal_states(example, [11, 3], 5, 300.0)
    assert np.array_equal(qa[[2, 0]], qb) and np.array_equal(pa[[2, 0]], pb)
    qc, _ = rg.thermal_states(example, [3], 6, 300.0)
    assert not np.array_equal(qa[0], qc[0])


# --------------------------------------------------------------------------------------------
# The reference integrator
# --------------------------------------------------------------------------------------------


def _euler_quaternion(alpha, beta, gamma):
    """q of R = Rz(alpha) Ry(beta) Rz(gamma), the paper's z-y'-z'' angles."""

    def axis_q(axis, angle):
        q = np.zeros(4)
        q[0] = math.cos(angle / 2)
        q[1 + axis] = math.sin(angle / 2)
        return q

    q = rg.quaternion_multiply(axis_q(2, alpha), axis_q(1, beta))
    return rg.quaternion_multiply(q, axis_q(2, gamma))


@pytest.mark.parametrize(
    "feedback",
    [Feedback(), Feedback("xi+eta", 1e9, ((3e-4, 3e9), (6e-4, 1e10)))],
    ids=["no-feedback", "xi+eta-schedule"],
)
def test_symmetric_body_matches_symmetric_top_route(feedback):
    """(a) I_x = I_y != I_z and uniaxial alpha: the long axis and eps follow the existing
    symmetric-top reference route (its vector form; tests/test_equations.py ties that to the
    Euler form) to <= 1e-9 over 1 ms. (py/pz feedback: test_symmetric_top_signals_are_todays.)"""
    theta = 3 * math.pi / 32
    system = System(trap=Trap(angular_frequency=2.19e6, ellipticity=theta), feedback=feedback)
    I_x, I_z = system.inertia_perp, system.inertia_axial
    rotor = rg.RigidRotor.from_symmetric_top(
        I_x, I_z, system.depth, theta, system.feedback_length, field_amplitude=1.3e7
    )
    fb = rg.RigidFeedback(feedback.signal, feedback.strength, feedback.schedule)
    states = sym_thermal_states(system, [0], 99)
    a, b, g = (float(getattr(states, k)[0]) for k in ("alpha", "beta", "gamma"))
    q0 = _euler_quaternion(a, b, g)
    n0, L0 = states.to_vector(system)
    R0 = rg.rotation_matrix(q0)
    assert np.allclose(R0[:, 2], n0[0], atol=1e-15)
    pi0 = R0.T @ L0[0]
    # conventions: pi = (I_x omega1, I_x omega2, I_z omega3) with the paper's body rates (A7-A9)
    ad, bd, w3 = (float(getattr(states, k)[0]) for k in ("alpha_dot", "beta_dot", "omega3"))
    w1 = bd * math.sin(g) - ad * math.sin(b) * math.cos(g)
    w2 = bd * math.cos(g) + ad * math.sin(b) * math.sin(g)
    assert np.allclose(pi0, [I_x * w1, I_x * w2, I_z * w3], rtol=1e-12)
    times = np.linspace(0.0, 1e-3, 41)
    q, pi = integrate_rigid(rotor, q0, pi0, times, fb)
    R = rg.rotation_matrix(q[0])
    n = R[:, :, 2]
    eps = rg.energy(rotor, q[0], pi[0])
    n_ref, L_ref = integrate_reference(system, states, times, form="vector")
    assert np.max(np.abs(n - n_ref[0])) < 1e-9
    eps_ref = energy_vector(n_ref[0], L_ref[0], I_x, system.depth, theta)
    assert np.max(np.abs(eps - eps_ref) / eps_ref[0]) < 1e-9
    if not feedback.active:
        assert np.max(np.abs(eps / eps[0] - 1)) < 1e-10
    else:
        assert eps[-1] < eps[0]  # it cools


@pytest.fixture(scope="module")
def example_run(example):
    """One thermal trajectory of the example body over 1 ms at the default rtol and at 1e-12."""
    q0, pi0 = rg.thermal_states(example, [0], 13, 300.0)
    times = np.linspace(0.0, 1e-3, 21)
    fine = integrate_rigid(example, q0, pi0, times)
    coarse = integrate_rigid(example, q0, pi0, times, rtol=1e-12)
    return times, fine, coarse


def test_energy_conservation_asymmetric(example, example_run):
    """(b) No feedback: eps is conserved to <= 1e-10 relative over 1 ms (default rtol 1e-13)."""
    _, (q, pi), _ = example_run
    eps = rg.energy(example, q[0], pi[0])
    assert np.max(np.abs(eps / eps[0] - 1)) < 1e-10


def test_self_convergence(example, example_run):
    """(c) rtol 1e-12 vs 1e-13 agree to 1e-9 in eps (relative) and in R over 1 ms."""
    _, (qf, pf), (qc, pc) = example_run
    ef, ec = rg.energy(example, qf[0], pf[0]), rg.energy(example, qc[0], pc[0])
    assert np.max(np.abs(ef - ec)) / ef[0] < 1e-9
    assert np.max(np.abs(rg.rotation_matrix(qf) - rg.rotation_matrix(qc))) < 1e-9


def test_free_asymmetric_top_conserves_pi_L_and_energy(rng):
    """(b) E0 = 0: |pi|, T and the lab angular momentum R pi (which checks q) are conserved."""
    free = rg.RigidRotor(EXAMPLE["moments_of_inertia"], EXAMPLE["polarizability"], 0.0)
    q0 = rg.normalize_quaternion(rng.standard_normal(4))
    pi0 = np.sqrt(sc.k * 300.0 * free.inertia) * np.array([1.0, 0.3, -0.8])  # tumbling
    times = np.linspace(0.0, 1e-3, 51)
    q, pi = integrate_rigid(free, q0, pi0, times)
    norm = np.linalg.norm(pi[0], axis=1)
    T = rg.kinetic_energy(free, pi[0])
    L = np.einsum("sij,sj->si", rg.rotation_matrix(q[0]), pi[0])
    assert np.max(np.abs(norm / norm[0] - 1)) < 1e-10
    assert np.max(np.abs(T / T[0] - 1)) < 1e-10
    assert np.max(np.abs(L - L[0])) < 1e-10 * norm[0]
    assert np.ptp(pi[0][:, 1]) > 0.1 * norm[0]  # it does tumble


def _peak_frequency(t, x):
    """Peak angular frequency (rad/s) of a Hann-windowed FFT, Gaussian (log-parabola)
    interpolation between bins."""
    x = (x - x.mean()) * np.hanning(x.size)
    spec = np.abs(np.fft.rfft(x)) ** 2
    k = int(np.argmax(spec[1:-1])) + 1
    a, b, c = np.log(spec[k - 1 : k + 2])
    delta = 0.5 * (a - c) / (a - 2 * b + c)
    return 2 * math.pi * (k + delta) / (t[-1] - t[0] + (t[1] - t[0]))


def _crossing_frequency(t, x):
    """Angular frequency (rad/s) from the mean spacing of interpolated zero crossings."""
    x = x - x.mean()
    idx = np.flatnonzero(np.sign(x[:-1]) != np.sign(x[1:]))
    tc = t[idx] - x[idx] * (t[idx + 1] - t[idx]) / (x[idx + 1] - x[idx])
    return math.pi * (len(tc) - 1) / (tc[-1] - tc[0])


def test_small_amplitude_librations_at_small_angle_frequencies(example):
    """(d) A small-amplitude example body librates at omega_x, omega_y, omega_z: zeta = m_z
    (rotation about lab x), eta = n_z (about y), xi = n_y (about z); FFT peak and zero
    crossings both within 0.5 % of the theory."""
    R0 = rg.equilibrium_rotations(example)[0]
    phi = np.array([2e-3, -1.5e-3, 1e-3])
    q0 = rg.quaternion_from_matrix(Rotation.from_rotvec(phi).as_matrix() @ R0)
    times = np.linspace(0.0, 1e-3, 8001)
    q, _ = integrate_rigid(example, q0, np.zeros(3), times, rtol=1e-10)
    R = rg.rotation_matrix(q[0])
    n, m = rg.axes(example, R)
    theory = rg.libration_frequencies(example)
    for x, w in ((m[:, 2], theory[0]), (n[:, 2], theory[1]), (n[:, 1], theory[2])):
        assert _peak_frequency(times, x) == pytest.approx(w, rel=5e-3)
        assert _crossing_frequency(times, x) == pytest.approx(w, rel=5e-3)


def test_feedback_cooling_and_the_zeta_mode(example):
    """(e) Elliptical light, 30 K thermal states, chi = 1e9 s/m^2, 0.3 ms: ``xi+eta+zeta`` lowers
    eps well below the uncooled run and cools the lab-x libration (the zeta mode); ``xi+eta``
    leaves that mode alone: its mean energy stays within the statistical band of its initial
    mean (2 k_B T / sqrt(N)), and paired with the uncooled run it loses < 15 % of what
    ``xi+eta+zeta`` removes. (At 300 K the near-resonance omega_y ~ omega_x + omega_z of this
    body lets xi+eta drain the x mode through the anharmonic coupling: docs/rigid_body.md.)"""
    T, count = 30.0, 3
    q0, pi0 = rg.thermal_states(example, np.arange(count), 7, T)
    times = np.linspace(0.0, 3e-4, 301)
    eps, modes = {}, {}
    for signal in ("none", "xi+eta", "xi+eta+zeta"):
        fb = rg.RigidFeedback(signal, 1e9)
        q, pi = integrate_rigid(example, q0, pi0, times, fb, rtol=1e-10)
        eps[signal] = rg.energy(example, q, pi)
        # mode energies averaged over the last 20 us (about four periods of the slowest mode)
        modes[signal] = rg.mode_energies(example, q, pi)[:, -20:, :].mean(axis=1)
    initial = rg.mode_energies(example, q0, pi0)
    assert np.allclose(eps["none"][:, -1], eps["none"][:, 0], rtol=1e-8)
    assert np.all(eps["xi+eta+zeta"][:, -1] < 0.5 * eps["none"][:, -1])
    x_none, x_two, x_all = (modes[s][:, 0] for s in ("none", "xi+eta", "xi+eta+zeta"))
    assert np.all(x_all < 0.3 * x_none)  # zeta cools the lab-x libration
    assert abs(x_two.mean() - initial[:, 0].mean()) < 2 * T / math.sqrt(count)
    removed_by_two = np.sum(x_none - x_two)
    removed_by_all = np.sum(x_none - x_all)
    assert removed_by_two < 0.15 * removed_by_all, (x_none, x_two, x_all)


@pytest.mark.parametrize(
    ("s0", "kappa_sign", "bounds"),
    [
        (1.02, 1.0, (0.0, math.inf)),  # free, growing
        (0.97, -1.0, (0.0, math.inf)),  # free, decaying (never reaches 0)
        (-0.1, -1.0, (0.0, math.inf)),  # clipped at 0: the torque is off
        (0.85, 1.0, (0.9, 1.1)),  # low -> free -> high
        (1.15, -1.0, (0.9, 1.1)),  # high -> free -> low
        (1.05, 1.0, (0.9, 1.1)),  # free -> high
    ],
)
def test_feedback_kick_is_exact(example, s0, kappa_sign, bounds, rng):
    """The torque sub-flow at fixed R, pi' = clip(1 + c.pi) tau_b (Eq. R6'), in closed form
    vs adaptive DOP853 on the same equation (its step control resolves the kinks)."""
    from scipy.integrate import solve_ivp

    R = _random_rotations(rng, 1)[0]
    tau = rg.body_torque(example, R)
    c = rg.feedback_vector(example, R, "xi+eta+zeta", 1e9)
    # a state with the requested s0 = 1 + c.pi, and c scaled so that kappa = c.tau has a rate
    # of ~3 switching times per kick
    c = c * kappa_sign * np.sign(c @ tau) * 3e5 / abs(c @ tau)
    pi0 = rng.standard_normal(3) * 1e-25
    pi0 += c * ((s0 - 1.0 - c @ pi0) / (c @ c))
    dt = 2e-6
    mine = rg.feedback_kick(pi0, tau, c, dt, bounds)

    def f(t, p):
        return np.clip(1.0 + c @ p, *bounds) * tau

    ref = solve_ivp(f, (0, dt), pi0, method="DOP853", rtol=1e-13, atol=1e-40)
    scale = np.linalg.norm(tau) * dt
    assert np.max(np.abs(mine - ref.y[:, -1])) < 1e-9 * scale
    moved = np.linalg.norm(mine - pi0) / scale
    assert moved > 0.5 if s0 > 0 else moved == 0.0


def test_tilted_body_librates_at_generalised_eigenfrequencies(example):
    """(d') alpha axes tilted against the inertia axes: the modes mix the lab axes, and the three
    strongest peaks of the summed spectra of xi, eta, zeta sit at sqrt(eig(I_lab^-1 K)) (0.5 %)."""
    rotor = _tilted(example, (0.25, -0.4, 0.3))
    R0 = rg.equilibrium_rotations(rotor)[0]
    phi = np.array([2e-3, -1.5e-3, 1e-3])
    q0 = rg.quaternion_from_matrix(Rotation.from_rotvec(phi).as_matrix() @ R0)
    times = np.linspace(0.0, 1e-3, 8001)
    q, _ = integrate_rigid(rotor, q0, np.zeros(3), times, rtol=1e-10)
    n, m = rg.axes(rotor, rg.rotation_matrix(q[0]))
    total = 0.0
    for x in (n[:, 1], n[:, 2], m[:, 2]):
        spec = np.abs(np.fft.rfft((x - x.mean()) * np.hanning(x.size))) ** 2
        total = total + spec / spec.max()
    inner = total[1:-1]
    peaks = np.flatnonzero((inner > total[:-2]) & (inner > total[2:])) + 1
    top = np.sort(peaks[np.argsort(total[peaks])[-3:]])
    span = times[-1] - times[0] + (times[1] - times[0])
    found = []
    for k in top:
        a, b, c = np.log(total[k - 1 : k + 2])
        found.append(2 * math.pi * (k + 0.5 * (a - c) / (a - 2 * b + c)) / span)
    theory = np.sort(rg.libration_frequencies(rotor))
    assert np.allclose(found, theory, rtol=5e-3), (found, theory)
    # the tilt matters: these are not the untilted body's frequencies
    assert not np.allclose(theory, np.sort(rg.libration_frequencies(example)), rtol=0.05)


@pytest.mark.parametrize("tilt", [(0, 0, 0), (0.25, -0.4, 0.3)])
def test_mode_energies_sum_to_eps_at_small_angles(example, tilt, rng):
    """The three small-angle mode energies add up to eps (a second route: the modal
    decomposition vs T + U - U_min) up to the anharmonic part of U, ~k_B T / K_xx = 1e-4 for
    states of 0.3 K scale (measured <= 4.4e-4 over 200 states; it grows ~linearly with T,
    ~2e-3 at 3 K), near all four equilibria. (States built directly: rejection sampling from
    the Haar measure accepts ~T^1.5 and is impractically slow at 0.3 K.)"""
    rotor = _tilted(example, tilt)
    kT = sc.k * 0.3
    eq = rg.equilibrium_rotations(rotor)
    width = np.sqrt(kT / np.diag(rg.potential_hessian(rotor)))
    phi = rng.standard_normal((20, 3)) * width
    R = np.array([Rotation.from_rotvec(p).as_matrix() @ eq[k % 4] for k, p in enumerate(phi)])
    q = rg.quaternion_from_matrix(R)
    pi = rng.standard_normal((20, 3)) * np.sqrt(kT * rotor.inertia)
    modes = rg.mode_energies(rotor, q, pi)
    eps = rg.energy(rotor, q, pi)
    assert np.all(modes >= 0)
    assert np.allclose(modes.sum(axis=-1), eps, rtol=1e-3)
    # the nearest equilibrium and the rotation from it are found back
    assert np.allclose(rg.small_rotation(rotor, R), phi, rtol=1e-9, atol=1e-15)
