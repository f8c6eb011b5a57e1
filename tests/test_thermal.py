"""Thermal initial states: <eps> against the exact canonical average, seeding."""

import math

import numpy as np
import pytest
from scipy import constants as sc
from scipy.integrate import dblquad, quad

from nanorotor.state import energy_euler
from nanorotor.system import System
from nanorotor.thermal import thermal_states
from nanorotor.trap import Trap


def exact_mean_energy(system: System) -> float:
    """<eps> (K) by quadrature: k_B T (two kinetic DOF) + <U - U_min> over the sphere.

    On the unit sphere dS = dx dphi with x = n_x uniform, n_y = sqrt(1 - x^2) cos(phi).
    """
    kT = sc.k * system.temperature
    A, th = system.depth, system.ellipticity
    c2, s2 = math.cos(th) ** 2, math.sin(th) ** 2

    def du(x, phi):  # (U - U_min)/kT
        ny2 = (1 - x * x) * math.cos(phi) ** 2
        return A * (c2 * (1 - x * x) - s2 * ny2) / kT

    if th == 0:
        Z = quad(lambda x: math.exp(-du(x, 0.0)), 0, 1, epsabs=0, epsrel=1e-12)[0]
        M = quad(lambda x: du(x, 0.0) * math.exp(-du(x, 0.0)), 0, 1, epsabs=0, epsrel=1e-12)[0]
    else:
        Z = dblquad(lambda x, p: math.exp(-du(x, p)), 0, 2 * math.pi, 0, 1, epsrel=1e-10)[0]
        M = dblquad(
            lambda x, p: du(x, p) * math.exp(-du(x, p)), 0, 2 * math.pi, 0, 1, epsrel=1e-10
        )[0]
    return system.temperature * (1.0 + M / Z)


@pytest.mark.parametrize("theta", [0.0, math.pi / 8])
def test_mean_thermal_energy(theta):
    s = System(trap=Trap(angular_frequency=2.19e6, ellipticity=theta))
    st = thermal_states(s, np.arange(4000), seed=11)
    e = energy_euler(st.alpha, st.beta, st.alpha_dot, st.beta_dot, s.inertia_perp, s.depth, theta)
    expected = exact_mean_energy(s)
    # 2 k_B T in the small-angle limit; the anharmonic correction is +k_B T^2/(2A) ~ 2.5 K
    assert expected == pytest.approx(600.0, rel=0.01)
    sem = e.std(ddof=1) / math.sqrt(e.size)
    assert abs(e.mean() - expected) < 4 * sem, (e.mean(), expected, sem)
    # the spin is thermal about the symmetry axis: <I_z w3^2 / 2> = k_B T / 2
    spin = 0.5 * s.inertia_axial * st.omega3**2 / sc.k
    assert abs(spin.mean() - 150.0) < 4 * spin.std(ddof=1) / math.sqrt(spin.size)


def test_paper_value_602K_is_the_anharmonic_mean():
    # the paper's 602 K (Sec. IV A) vs the exact canonical mean at omega = 2.19e6 rad/s
    assert exact_mean_energy(System()) == pytest.approx(602.5, abs=0.5)


def test_state_depends_only_on_seed_and_index(paper_system):
    a = thermal_states(paper_system, np.arange(10), seed=5)
    b = thermal_states(paper_system, [6, 7], seed=5)
    np.testing.assert_array_equal(a.alpha[6:8], b.alpha)
    np.testing.assert_array_equal(a.omega3[6:8], b.omega3)
    c = thermal_states(paper_system, [6, 7], seed=6)
    assert not np.any(c.alpha == b.alpha)
