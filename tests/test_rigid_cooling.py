"""Parametric cooling per libration mode of a general body (models.rigid_modes.
mode_cooling_coefficients, docs/rigid_body.md Eq. R13): <dE_k/dt> = -chi R_f^2 c_k E_k^2 for a
mode oscillating alone, checked against the symmetric top's small-angle theory (its special case)
and against the general engine's trajectories (second route)."""

from __future__ import annotations

import numpy as np
import pytest

from nanorotor.config import parse_config
from nanorotor.integrators.fast_rigid import integrate_rigid_fast
from nanorotor.models import small_angle
from nanorotor.models.rigid import RigidFeedback, mode_cooling_coefficients, mode_energies
from tests.test_rigid_lab import OMEGA, ROTOR, mode_states


def test_the_symmetric_top_theory_is_its_special_case():
    """A dumbbell in elliptical light (theta = 0.3, omega_xi != omega_eta), its spin omega_c ->
    0 (1e-6 omega): the paper's mode powers (small_angle.mode_cooling_powers) of the (-) mode
    (pure xi, about lab z) under the xi signal and of the (+) mode (pure eta, about lab y; its
    eta amplitude B = kappa1 A+) under the eta signal equal -chi R^2 c_k E_k^2 of the dumbbell as
    a general body, E_k = I_perp omega_k^2 A^2 / 2, to 1e-5."""
    data = {"trap": {"ellipticity": 0.3}, "run": {"engine": "general"}}
    gen = parse_config(data).system()
    sym = parse_config({"trap": {"ellipticity": 0.3}}).system()
    I, chi, R = sym.inertia_perp, 1e7, sym.feedback_length
    a, b = sym.omega_xi, sym.omega_eta
    wc = 1e-6 * sym.omega
    A = 1e-3
    _, pm = small_angle.mode_cooling_powers("xi", I, a, b, wc, chi, R, 0.0, A)
    c = mode_cooling_coefficients(gen.rotor, "xi")
    E = I * a**2 * A**2 / 2
    assert c[0] == c[1] == 0.0
    assert float(pm) == pytest.approx(-chi * R**2 * c[2] * E**2, rel=1e-5)
    kappa1, _ = small_angle.kappas(a, b, wc)
    pp, _ = small_angle.mode_cooling_powers("eta", I, a, b, wc, chi, R, A / kappa1, 0.0)
    c = mode_cooling_coefficients(gen.rotor, "eta")
    E = I * b**2 * A**2 / 2
    assert float(pp) == pytest.approx(-chi * R**2 * c[1] * E**2, rel=1e-5)


def test_each_mode_cools_at_its_coefficient_in_the_general_engine():
    """The asymmetric example body, each confined mode alone (24 phases of 20 K), signal
    xi+eta+zeta (which sees all three modes): the ensemble-mean mode energy after 0.3 ms against
    E0 / (1 + chi R_f^2 c_k E0 t), the same for every phase; chi chosen per mode so that the
    prediction falls to 2/3 of E0. Measured: 1.0018, 1.00007, 1.0001 of the prediction for the
    modes about x, y, z (the cycle average and the anharmonic terms, O(chi R^2 c E / omega) and
    O(k_B T / U_0)); tolerance 1 %. The unexcited modes stay at rest (below 1e-3 E0: the
    modulation is multiplicative)."""
    from scipy import constants as sc

    window = 0.3e-3
    c = mode_cooling_coefficients(ROTOR, "xi+eta+zeta")
    phases = np.linspace(0, 2 * np.pi, 24, endpoint=False)
    E0 = 20.0
    for k in range(3):
        chi = 0.5 / (ROTOR.feedback_length**2 * c[k] * E0 * sc.k * window)
        q0, pi0 = mode_states(k, phases, kelvin=E0)
        fb = RigidFeedback("xi+eta+zeta", chi)
        q, pi = integrate_rigid_fast(ROTOR, fb, q0, pi0, np.array([0.0, window]))
        E = mode_energies(ROTOR, q[:, -1], pi[:, -1])
        predicted = E0 / (1 + chi * ROTOR.feedback_length**2 * c[k] * E0 * sc.k * window)
        assert predicted == pytest.approx(E0 / 1.5)
        assert float(np.mean(E[:, k])) == pytest.approx(predicted, rel=0.01), (k, OMEGA[k])
        others = [j for j in range(3) if j != k]
        assert np.all(np.abs(E[:, others]) < 1e-3 * E0)
