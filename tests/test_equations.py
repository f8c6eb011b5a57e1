"""Equations of motion: Euler form = Lagrangian (sympy) = vector form; conservation laws."""

import math

import numpy as np
import pytest
import sympy as sp

from nanorotor.feedback import Feedback
from nanorotor.integrators.reference import integrate_reference
from nanorotor.models import euler, vector
from nanorotor.state import axis_from_angles, axis_rate_from_angles, energy_vector
from nanorotor.system import System
from nanorotor.thermal import fixed_states, thermal_states
from nanorotor.trap import Trap


def _lagrangian_accelerations():
    """alpha'', beta'' from the Euler-Lagrange equations of K - U, derived symbolically."""
    t = sp.symbols("t")
    Ix, Iz, A, th = sp.symbols("I_x I_z A theta", positive=True)
    a, b, g = (sp.Function(name)(t) for name in ("a", "b", "g"))
    ad, bd, gd = a.diff(t), b.diff(t), g.diff(t)
    w1 = bd * sp.sin(g) - ad * sp.sin(b) * sp.cos(g)
    w2 = bd * sp.cos(g) + ad * sp.sin(b) * sp.sin(g)
    w3 = ad * sp.cos(b) + gd
    K = sp.Rational(1, 2) * Ix * (w1**2 + w2**2) + sp.Rational(1, 2) * Iz * w3**2
    U = -A * sp.sin(b) ** 2 * (sp.cos(th) ** 2 * sp.cos(a) ** 2 + sp.sin(th) ** 2 * sp.sin(a) ** 2)
    Lag = K - U
    eqs = [sp.diff(Lag.diff(q.diff(t)), t) - Lag.diff(q) for q in (a, b, g)]
    acc = sp.symbols("add bdd gdd")
    eqs = [e.subs({a.diff(t, 2): acc[0], b.diff(t, 2): acc[1], g.diff(t, 2): acc[2]}) for e in eqs]
    # Euler-Lagrange equations are linear in the accelerations: M qdd = -rest
    M, rhs = sp.linear_eq_to_matrix(eqs, acc)
    syms = sp.symbols("al be ga ald bed gad")
    reps = {ad: syms[3], bd: syms[4], gd: syms[5]}
    reps2 = {a: syms[0], b: syms[1], g: syms[2]}
    M = M.subs(reps).subs(reps2)
    rhs = rhs.subs(reps).subs(reps2)
    fM = sp.lambdify((*syms, Ix, Iz, A, th), M, "numpy")
    fr = sp.lambdify((*syms, Ix, Iz, A, th), rhs, "numpy")

    def accelerations(*args):
        qdd = np.linalg.solve(np.array(fM(*args), dtype=float), np.array(fr(*args), dtype=float))
        return qdd[0, 0], qdd[1, 0]

    return accelerations


@pytest.fixture(scope="module")
def lagrange_acc():
    return _lagrangian_accelerations()


@pytest.mark.parametrize("theta", [0.0, 3 * math.pi / 32])
def test_euler_form_equals_lagrangian(lagrange_acc, theta, rng):
    s = System(trap=Trap(angular_frequency=2.19e6, ellipticity=theta))
    for _ in range(20):
        al, ga = rng.uniform(-math.pi, math.pi, 2)
        be = rng.uniform(0.3, math.pi - 0.3)
        ald, bed, w3 = rng.normal(0, 3e5, 3)
        gad = w3 - ald * math.cos(be)
        f = euler.make_rhs(s, w3)
        d = f(0.0, np.array([al, be, ga, ald, bed]))
        add, bdd = lagrange_acc(
            al, be, ga, ald, bed, gad, s.inertia_perp, s.inertia_axial, s.depth, theta
        )
        scale = abs(add) + abs(bdd) + s.omega**2
        assert d[3] == pytest.approx(add, abs=1e-12 * scale)
        assert d[4] == pytest.approx(bdd, abs=1e-12 * scale)
        assert d[2] == pytest.approx(gad, rel=1e-12)


def test_vector_form_equals_euler_form_pointwise(rng):
    """L' of the vector form = d/dt (I_x n x n' + I_z w3 n) along the Euler-form flow."""
    s = System(
        trap=Trap(angular_frequency=2.19e6, ellipticity=math.pi / 8),
        feedback=Feedback("xi+eta", 1e9),
    )
    for _ in range(10):
        al = rng.uniform(-0.5, 0.5)
        be = math.pi / 2 + rng.uniform(-0.5, 0.5)
        ald, bed, w3 = rng.normal(0, 3e5, 3)
        y = np.array([al, be, 0.3, ald, bed])
        dy = euler.make_rhs(s, w3)(0.0, y)
        n = axis_from_angles(al, be)
        nd = axis_rate_from_angles(al, be, ald, bed)
        # n'' by differentiating n' = J(a, b) (a', b') with a central difference in the angles
        h = 1e-10  # s; (omega h)^2 ~ 5e-8 truncation, ~1e-8 rounding
        ndd = (
            axis_rate_from_angles(al + h * ald, be + h * bed, ald + h * dy[3], bed + h * dy[4])
            - axis_rate_from_angles(al - h * ald, be - h * bed, ald - h * dy[3], bed - h * dy[4])
        ) / (2 * h)
        Ldot_euler = s.inertia_perp * np.cross(n, ndd) + s.inertia_axial * w3 * nd
        L = s.inertia_perp * np.cross(n, nd) + s.inertia_axial * w3 * n
        dv = vector.make_rhs(s)(0.0, np.concatenate([n, L]))
        np.testing.assert_allclose(dv[:3], nd, rtol=1e-10, atol=1e-10 * np.abs(nd).max())
        # compare on the scale of the optical torque 2A (m may be clipped to 0 here)
        np.testing.assert_allclose(dv[3:], Ldot_euler, atol=1e-6 * 2 * s.depth)


@pytest.mark.parametrize(
    "theta, signal, chi",
    [(0.0, "none", 0.0), (0.0, "py", 1e9), (4 * math.pi / 32, "xi+eta", 1e9)],
)
def test_vector_and_euler_trajectories_agree(theta, signal, chi):
    s = System(
        trap=Trap(angular_frequency=2.19e6, ellipticity=theta), feedback=Feedback(signal, chi)
    )
    st = thermal_states(s, [0, 1], seed=3)
    t = np.linspace(0, 2e-4, 21)
    n1, L1 = integrate_reference(s, st, t, form="euler")
    n2, L2 = integrate_reference(s, st, t, form="vector")
    np.testing.assert_allclose(n1, n2, atol=1e-9)
    e1 = energy_vector(n1, L1, s.inertia_perp, s.depth, theta)
    e2 = energy_vector(n2, L2, s.inertia_perp, s.depth, theta)
    np.testing.assert_allclose(e1, e2, rtol=1e-8)


def test_reference_conserves_energy_and_spin(paper_system):
    s = paper_system
    st = thermal_states(s, [0, 1], seed=7)
    t = np.linspace(0, 1e-3, 11)
    n, L = integrate_reference(s, st, t)
    e = energy_vector(n, L, s.inertia_perp, s.depth, s.ellipticity)
    assert np.all(np.abs(e[:, -1] / e[:, 0] - 1) < 1e-9)  # issue 2, item 9
    w3 = np.sum(L * n, axis=-1) / s.inertia_axial
    np.testing.assert_allclose(w3, np.broadcast_to(st.omega3[:, None], w3.shape), rtol=1e-9)


def test_spin_conserved_and_energy_changes_under_feedback():
    s = System(feedback=Feedback("py", 1e9))
    st = fixed_states(1, 0.1, math.pi / 2 - 0.05, 0.0, 2e5, -1e5, 3e5)
    t = np.linspace(0, 5e-4, 6)
    n, L = integrate_reference(s, st, t, form="vector")
    w3 = np.sum(L * n, axis=-1) / s.inertia_axial
    np.testing.assert_allclose(w3, np.full(w3.shape, 3e5), rtol=1e-9)
    np.testing.assert_allclose(np.linalg.norm(n, axis=-1), np.ones(w3.shape), atol=1e-10)
    e = energy_vector(n, L, s.inertia_perp, s.depth, 0.0)
    assert abs(e[0, -1] / e[0, 0] - 1) > 1e-3  # feedback does change the energy
