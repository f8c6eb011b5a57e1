"""Thermal states of a cold ensemble (models.rigid_modes.thermal_states below the Haar floor):
the harmonic proposal with its exact acceptance gives the canonical distribution. Second routes:
the same temperature sampled both ways (the floor forced), the quadrature of <U - U_min> over
SO(3), and equipartition of the mode energies."""

from __future__ import annotations

import numpy as np
import pytest

from nanorotor import constants as sc
from nanorotor.models import rigid as rg
from nanorotor.models import rigid_modes as rm


@pytest.fixture(scope="module")
def example():
    return rg.RigidRotor(**rg.EXAMPLE_BODY)


@pytest.fixture(scope="module")
def dumbbell():
    return rg.RigidRotor.from_symmetric_top(1.041e-31, 2.974e-32, 0.5 * 1.041e-31 * 2.19e6**2, 0.3)


def _potential_ratio(rotor, q, kT):
    R = rg.rotation_matrix(q)
    du = rg.potential_excess(rotor, R) / kT
    return du.mean(), du.std(ddof=1) / np.sqrt(du.size)


@pytest.mark.parametrize("body", ["example", "dumbbell"])
def test_both_samplers_agree_at_a_shared_temperature(body, example, dumbbell, monkeypatch):
    """At 30 K (anharmonic corrections ~1e-3, both samplers fast) the harmonic proposal forced on
    gives the same <U - U_min>/k_B T as the Haar proposal, within 4 combined standard errors, and
    both match the SO(3) quadrature (Eq. R14) within 4 SE."""
    rotor = example if body == "example" else dumbbell
    T, n = 30.0, 3000
    kT = sc.k * T
    q_haar, _ = rg.thermal_states(rotor, np.arange(n), 7, T)
    monkeypatch.setattr(rm, "HAAR_ACCEPTANCE_FLOOR", 2.0)  # every ensemble counts as cold
    q_cold, _ = rg.thermal_states(rotor, np.arange(n), 7, T)
    m1, s1 = _potential_ratio(rotor, q_haar, kT)
    m2, s2 = _potential_ratio(rotor, q_cold, kT)
    assert abs(m1 - m2) < 4.0 * np.hypot(s1, s2)
    exact = rg.canonical_mean_potential(rotor, T, 300, 256) / kT
    assert abs(m2 - exact) < 4.0 * s2


@pytest.mark.parametrize("body", ["example", "dumbbell"])
def test_cold_ensemble_is_harmonic(body, example, dumbbell):
    """At 1e-6 K (the Haar proposal's acceptance ~1e-12) the states come at once, and each
    confined mode holds k_B T on average (equipartition of E_k, within 4 SE), the free axis of
    the dumbbell holding only its kinetic k_B T / 2."""
    rotor = example if body == "example" else dumbbell
    T, n = 1e-6, 2000
    assert rm._haar_acceptance(rotor, sc.k * T) < rm.HAAR_ACCEPTANCE_FLOOR
    q, pi = rg.thermal_states(rotor, np.arange(n), 11, T)
    E = rg.mode_energies(rotor, q, pi) / T  # in units of k_B T
    w, _ = rg.libration_modes(rotor)
    conf = w > rg.FREE_AXIS_RATIO * w.max()
    mean = E.mean(axis=0)
    se = E.std(axis=0, ddof=1) / np.sqrt(n)
    assert np.all(np.abs(mean[conf] - 1.0) < 4.0 * se[conf])
    assert np.all(np.abs(mean[~conf] - 0.5) < 4.0 * se[~conf])


def test_cold_states_depend_on_seed_and_index_only(example):
    """Trajectory k's cold state depends on (seed, k) alone, as the Haar route's."""
    a = rg.thermal_states(example, [3, 4, 5], 1, 1e-6)
    b = rg.thermal_states(example, [5], 1, 1e-6)
    assert np.array_equal(a[0][2], b[0][0]) and np.array_equal(a[1][2], b[1][0])
