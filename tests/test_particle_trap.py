"""Particle and trap numbers, each against the paper or an independent formula."""

import math

import numpy as np
import pytest
from scipy import constants as sc

from nanorotor.particle import Dumbbell, Spheroid, depolarization_factors_prolate
from nanorotor.trap import Trap, eta_frequency, xi_frequency


def test_paper_dumbbell_numbers():
    d = Dumbbell(85e-9, 2000.0, 1.458)
    # paper Sec. II quotes three digits
    assert f"{d.mass:.3e}" == "1.029e-17"
    assert f"{d.moment_of_inertia_perp:.3e}" == "1.041e-31"
    assert f"{d.moment_of_inertia_axial:.3e}" == "2.974e-32"


def test_dumbbell_inertia_by_parallel_axis_theorem():
    # second route: two spheres (2/5 M R^2 each) displaced by R from the centre
    R, rho = 85e-9, 2000.0
    Ms = rho * 4 / 3 * math.pi * R**3
    d = Dumbbell(R, rho)
    assert d.moment_of_inertia_perp == pytest.approx(2 * (0.4 * Ms * R**2 + Ms * R**2), rel=1e-12)
    assert d.moment_of_inertia_axial == pytest.approx(2 * 0.4 * Ms * R**2, rel=1e-12)


def test_sphere_limit_is_clausius_mossotti():
    R, n = 50e-9, 1.45
    a_perp, a_par = Spheroid(R, R, 2000.0, n).polarizability
    cm = 4 * math.pi * sc.epsilon_0 * R**3 * (n**2 - 1) / (n**2 + 2)
    assert a_perp == pytest.approx(cm, rel=1e-7)
    assert a_par == pytest.approx(cm, rel=1e-7)


@pytest.mark.parametrize("ratio", [1.0001, 1.5, 2.0, 5.0, 50.0])
def test_depolarization_factors(ratio):
    l_perp, l_par = depolarization_factors_prolate(ratio, 1.0)
    assert 2 * l_perp + l_par == pytest.approx(1.0, abs=1e-14)
    # second route: the integral form L_j = abc/2 int_0^inf ds / ((s + a_j^2) f(s))
    from scipy.integrate import quad

    a, b = ratio, 1.0

    def f(s):
        return math.sqrt((s + a * a) * (s + b * b) ** 2)

    lz = a * b * b / 2 * quad(lambda s: 1 / ((s + a * a) * f(s)), 0, np.inf)[0]
    assert l_par == pytest.approx(lz, rel=1e-7)


def test_needle_limit_and_anisotropy_sign():
    l_perp, l_par = depolarization_factors_prolate(1e4, 1.0)
    assert l_par < 1e-6 and l_perp == pytest.approx(0.5, abs=1e-6)
    d = Dumbbell(85e-9, 2000.0)
    assert d.polarizability_anisotropy > 0  # long axis aligns with the field


def test_laser_frequency_matches_documented_convention():
    # PHYSICS.md Sec. 1: spheroid (2R,R,R), w0 = lambda/(pi NA), I0 = 2P/(pi w0^2) -> 2.75e6 rad/s
    d = Dumbbell(85e-9, 2000.0, 1.458, "spheroid")
    t = Trap(1550e-9, 0.5, 0.45, 0.0)
    A = t.depth(d.polarizability_anisotropy, d.moment_of_inertia_perp)
    w = math.sqrt(2 * A / d.moment_of_inertia_perp)
    assert w == pytest.approx(2.75e6, rel=2e-3)
    # second route: E0^2 = 2 I0 / (c eps0) written out by hand
    w0 = 1550e-9 / (math.pi * 0.45)
    E0sq = 2 * (2 * 0.5 / (math.pi * w0**2)) / (sc.c * sc.epsilon_0)
    assert A == pytest.approx(0.25 * d.polarizability_anisotropy * E0sq, rel=1e-12)


def test_default_dumbbell_polarizability_is_the_two_sphere_cluster():
    # the default model is the two touching spheres (nanorotor.bodies), not the spheroid:
    # omega from the laser numbers 2.00e6 rad/s (docs/physics.md), and the spheroid's larger
    # anisotropy gives 2.75e6; the cluster's alpha_par - alpha_perp is about half the spheroid's
    from nanorotor.bodies import dumbbell

    t = Trap(1550e-9, 0.5, 0.45, 0.0)
    d = Dumbbell(85e-9, 2000.0, 1.458)
    assert d.polarizability_model == "cluster"
    a_par, a_perp, a_perp2 = dumbbell(85e-9, 2000.0, 1.458).principal_polarizabilities
    assert d.polarizability == (a_perp, a_par) and a_perp2 == pytest.approx(a_perp, rel=1e-12)
    w = math.sqrt(2 * t.depth(d.polarizability_anisotropy, d.moment_of_inertia_perp) / 1.041e-31)
    assert w == pytest.approx(2.00e6, rel=3e-3)
    s = Dumbbell(85e-9, 2000.0, 1.458, "spheroid")
    ratio = d.polarizability_anisotropy / s.polarizability_anisotropy
    assert 0.4 < ratio < 0.6
    with pytest.raises(ValueError, match="polarizability_model"):
        Dumbbell(85e-9, 2000.0, 1.458, "sphere")
    with pytest.raises(ValueError, match="real refractive_index"):
        Dumbbell(85e-9, 2000.0, 1.45 + 0.01j)


def test_direct_frequency_and_elliptical_frequencies():
    t = Trap(angular_frequency=2.19e6, ellipticity=math.pi / 8)
    A = t.depth(1.0, 1.041e-31)
    assert math.sqrt(2 * A / 1.041e-31) == pytest.approx(2.19e6, rel=1e-12)
    th = math.pi / 8
    assert xi_frequency(2.19e6, th) ** 2 == pytest.approx(
        2.19e6**2 * (math.cos(th) ** 2 - math.sin(th) ** 2), rel=1e-12
    )
    assert eta_frequency(2.19e6, th) == pytest.approx(2.19e6 * math.cos(th), rel=1e-12)


@pytest.mark.parametrize(
    "kwargs, key",
    [
        (dict(numerical_aperture=0.0), "numerical_aperture"),
        (dict(numerical_aperture=1.2), "numerical_aperture"),
        (dict(ellipticity=math.pi / 4), "ellipticity"),
        (dict(power=-1.0), "power"),
        (dict(angular_frequency=0.0), "angular_frequency"),
    ],
)
def test_bad_trap_refused(kwargs, key):
    with pytest.raises(ValueError, match=key):
        Trap(**kwargs)


def test_bad_particle_refused():
    with pytest.raises(ValueError, match="radius"):
        Dumbbell(-1e-9, 2000.0)
    with pytest.raises(ValueError, match="semi_axis_long"):
        Spheroid(1e-9, 2e-9, 2000.0)
