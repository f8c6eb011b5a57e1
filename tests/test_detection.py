"""Tests of nanorotor.detection (paper Sec. III, Appendix B; docs/detection.md)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import constants as sc
from scipy.integrate import quad

from nanorotor import detection as det
from nanorotor.particle import Dumbbell, Spheroid
from nanorotor.state import axis_from_angles, dipole_components
from nanorotor.trap import Trap

from .test_noise import _depolarization_by_quadrature

# the numbers below were derived with the equivalent-spheroid polarizability (docs/detection.md)
PARTICLE = Dumbbell(
    radius=85e-9, density=2000.0, refractive_index=1.458, polarizability_model="spheroid"
)
TRAP = Trap(wavelength=1550e-9, power=0.5, numerical_aperture=0.45)
ZR = det.rayleigh_range(TRAP)
K = 2 * math.pi / TRAP.wavelength
OMEGA = sc.c * K
ZD = det.axial_offset_force_balance(PARTICLE, TRAP)


def _dipole_scale(rr: bool) -> float:
    ax, az = det.effective_polarizability(PARTICLE, TRAP.wavelength, rr)
    return TRAP.field_amplitude * abs(az - ax)


# ----------------------------------------------------------------------------- polarizability
def _rot_zyz(a: float, b: float, g: float) -> np.ndarray:
    def rz(t):
        c, s = math.cos(t), math.sin(t)
        return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1.0]])

    def ry(t):
        c, s = math.cos(t), math.sin(t)
        return np.array([[c, 0, s], [0, 1.0, 0], [-s, 0, c]])

    return rz(a) @ ry(b) @ rz(g)  # body -> lab (columns: body axes in the lab)


def test_polarizability_tensor_is_rotated_diagonal_and_eq3():
    ax, az = 1.3 + 0.01j, 2.1 + 0.02j
    for a, b, g in [(0.3, 1.1, 0.7), (-2.0, 0.4, 2.9), (1.0, 2.5, -1.3)]:
        rot = _rot_zyz(a, b, g)
        expected = rot @ np.diag([ax, ax, az]) @ rot.T
        got = det.polarizability_tensor(a, b, ax, az)
        np.testing.assert_allclose(got, expected, atol=1e-14)
    # Eq. (3): (p_y, p_z) = E0 (az - ax) (n_x n_y, n_x n_z) for x polarisation at the focus
    a, b = np.array([0.2, -0.7]), np.array([1.3, 2.0])
    p = det.induced_dipole(a, b, particle=PARTICLE, trap=TRAP, radiation_reaction=False)
    py, pz = dipole_components(axis_from_angles(a, b))
    scale = _dipole_scale(False)
    np.testing.assert_allclose(p[..., 1].real, scale * py, rtol=1e-13)
    np.testing.assert_allclose(p[..., 2].real, scale * pz, rtol=1e-13)


def test_radiation_reaction_gives_optical_theorem_imaginary_part():
    alpha = complex(PARTICLE.polarizability[1])
    a_eff = det.radiation_reaction_polarizability(alpha, TRAP.wavelength)
    assert a_eff.imag == pytest.approx(
        K**3 * abs(a_eff) ** 2 / (6 * math.pi * sc.epsilon_0), rel=1e-12
    )
    assert 0.01 < a_eff.imag / a_eff.real < 0.03  # "two orders of magnitude smaller" (Sec. III)


# ----------------------------------------------------------------------------- energy checks
def test_scattered_power_full_sphere_equals_dipole_formula():
    p = det.induced_dipole(0.4, 1.1, particle=PARTICLE, trap=TRAP, offset=ZD)
    total = det.dipole_scattered_power(p, TRAP.wavelength)
    assert det.scattered_power_in_cone(p, TRAP.wavelength, math.pi) == pytest.approx(
        total, rel=1e-12
    )
    # the |E_sc|^2 term of the total-power detector over a full hemisphere: half (dipole symmetry)
    s = det.detector_signals(0.4, 1.1, particle=PARTICLE, trap=TRAP, offset=ZD, collection_na=1.0)
    assert s["sum_scattered"] == pytest.approx(total / 2, rel=1e-11)
    # and within the NA the collimated-frame integral equals the cone integral (unitary rotation)
    s = det.detector_signals(0.4, 1.1, particle=PARTICLE, trap=TRAP, offset=ZD)
    cone = det.scattered_power_in_cone(p, TRAP.wavelength, math.asin(TRAP.numerical_aperture))
    assert s["sum_scattered"] == pytest.approx(cone, rel=1e-12)


def test_incident_power_through_lens():
    frac = det.incident_power_fraction_in_cone(TRAP, TRAP.numerical_aperture)
    assert frac == pytest.approx(1 - math.exp(-2), rel=1e-12)  # theta0 = NA for w0 = lambda/(pi NA)
    assert det.incident_power_in_cone(TRAP) == pytest.approx(TRAP.power * frac, rel=1e-12)
    full = det.incident_power_in_cone(TRAP, 1.0, n_theta=400)
    assert full == pytest.approx(
        TRAP.power * (1 - math.exp(-2 / det.far_field_divergence(TRAP) ** 2)), rel=1e-6
    )
    s = det.detector_signals(0.0, math.pi / 2, particle=PARTICLE, trap=TRAP)
    assert s["sum_incident"] == pytest.approx(TRAP.power * frac, rel=1e-12)
    assert s["p45_incident"] == 0.0 and abs(s["px_incident"]) < 1e-15 * TRAP.power


@pytest.mark.parametrize("offset", [0.0, 0.1 * ZR, -0.3 * ZR])
def test_optical_theorem_with_consistent_focal_field(offset):
    """Full hemisphere, angular-spectrum focal field: homodyne = -(omega/2) Im(E^* . p)."""
    kw = dict(
        particle=PARTICLE,
        trap=TRAP,
        offset=offset,
        collection_na=1.0,
        focal_field="angular_spectrum",
        n_theta=200,
    )
    s = det.detector_signals(0.3, 1.2, radiation_reaction=True, **kw)
    e = complex(
        det.incident_field_on_axis(offset, TRAP, "angular_spectrum")
    ) * det.polarization_vector(0.0)
    p_ext = 0.5 * OMEGA * np.imag(np.vdot(e, s["p"]))
    assert s["sum_homodyne"] == pytest.approx(-p_ext, rel=1e-6)
    # lossless particle: extinction = scattering (energy conservation)
    assert p_ext == pytest.approx(det.dipole_scattered_power(s["p"], TRAP.wavelength), rel=1e-6)
    # real alpha, any offset: no net interference in the full hemisphere; P45 = -(w/2) Im(E^* p_y)
    s_real = det.detector_signals(0.3, 1.2, radiation_reaction=False, **kw)
    assert abs(s_real["sum_homodyne"]) < 1e-6 * p_ext
    ex = complex(det.incident_field_on_axis(offset, TRAP, "angular_spectrum"))
    assert s["p45_homodyne"] == pytest.approx(
        -0.5 * OMEGA * np.imag(np.conj(ex) * s["p"][1]), rel=1e-6
    )


# ----------------------------------------------------------------------------- proportionality
@pytest.mark.parametrize("rr,offset", [(True, 0.0), (False, ZD), (True, ZD)])
def test_equilibrium_signals_zero(rr, offset):
    s = det.detector_signals(
        0.0, math.pi / 2, particle=PARTICLE, trap=TRAP, offset=offset, radiation_reaction=rr
    )
    for key in ("p45_homodyne", "px_homodyne", "p45_scattered", "px_scattered"):
        assert abs(s[key]) < 1e-20, key  # slopes are ~1e-5 W per unit p_y


def test_homodyne_exactly_proportional_any_orientation():
    rng = np.random.default_rng(1)
    a, b = rng.uniform(-math.pi, math.pi, 50), rng.uniform(0.05, math.pi - 0.05, 50)
    s = det.detector_signals(a, b, particle=PARTICLE, trap=TRAP, offset=ZD)
    py, pz = dipole_components(axis_from_angles(a, b))
    r45, rx = s["p45_homodyne"] / py, s["px_homodyne"] / pz
    np.testing.assert_allclose(r45, r45[0], rtol=1e-10)
    np.testing.assert_allclose(rx, rx[0], rtol=1e-10)


@pytest.mark.parametrize("offset,rr", [(ZD, True), (ZD, False), (0.0, True)])
def test_small_angle_total_signals_proportional(offset, rr):
    xi = np.array([-0.05, -0.02, -0.005, 0.005, 0.02, 0.05])
    a, e = np.meshgrid(xi, xi, indexing="ij")
    a, b = a.ravel(), math.pi / 2 - e.ravel()
    s = det.detector_signals(
        a, b, particle=PARTICLE, trap=TRAP, offset=offset, radiation_reaction=rr
    )
    s0 = det.detector_signals(
        0.0, math.pi / 2, particle=PARTICLE, trap=TRAP, offset=offset, radiation_reaction=rr
    )
    py, pz = dipole_components(axis_from_angles(a, b))
    r45 = (s["p45"] - s0["p45"]) / py
    rx = (s["px"] - s0["px"]) / pz
    np.testing.assert_allclose(r45, np.median(r45), rtol=1e-3)
    np.testing.assert_allclose(rx, np.median(rx), rtol=1e-3)


# ----------------------------------------------------------------------------- Gouy phase physics
THETA_MAX = math.asin(TRAP.numerical_aperture)


def _theta_integral(weight, theta_max=THETA_MAX):
    th0 = det.far_field_divergence(TRAP)
    g = lambda t: math.exp(-(math.sin(t) ** 2) / th0**2) * math.sqrt(math.cos(t))  # noqa: E731
    return quad(lambda t: g(t) * weight(t) * math.sin(t), 0.0, theta_max, epsabs=0, epsrel=1e-13)[0]


def test_zero_offset_real_alpha_no_homodyne():
    a, b = np.array([0.3, -1.0, 2.0]), np.array([1.2, 0.5, 2.2])
    s = det.detector_signals(a, b, particle=PARTICLE, trap=TRAP, radiation_reaction=False)
    ref = det.detector_signals(
        a, b, particle=PARTICLE, trap=TRAP, offset=ZD, radiation_reaction=False
    )
    for key in ("p45_homodyne", "px_homodyne", "sum_homodyne"):
        assert np.all(np.abs(s[key]) < 1e-13 * np.abs(ref[key]).max()), key


def test_zero_offset_only_im_alpha_contributes():
    """P45_hom = -(E0 z_R k^2/(4 eps0 Z0)) Im(p_y) int g (1+cos) sin; Px_hom ~ Im(p_z)."""
    a, b = np.array([0.3, -1.0]), np.array([1.2, 2.2])
    s = det.detector_signals(a, b, particle=PARTICLE, trap=TRAP, radiation_reaction=True)
    pref = TRAP.field_amplitude * ZR * K**2 / (4 * sc.epsilon_0 * det.Z0)
    i45 = _theta_integral(lambda t: 1 + math.cos(t))
    ix = _theta_integral(lambda t: math.sin(t))  # phi integral of |cos phi| = 4, over pi
    np.testing.assert_allclose(s["p45_homodyne"], -pref * i45 * s["p"][:, 1].imag, rtol=1e-10)
    np.testing.assert_allclose(
        s["px_homodyne"], pref * 4 / math.pi * ix * s["p"][:, 2].imag, rtol=1e-10
    )
    # linear in Im(alpha); paraxial estimate -(k c/2) E0^2 (1 - 1/e) Im(dalpha) p_y
    ax, az = det.effective_polarizability(PARTICLE, TRAP.wavelength, True)
    py, _ = dipole_components(axis_from_angles(a, b))
    paraxial = -0.5 * OMEGA * TRAP.field_amplitude**2 * (1 - math.exp(-1)) * (az - ax).imag * py
    np.testing.assert_allclose(s["p45_homodyne"], paraxial, rtol=2e-3)  # measured 4e-4


def test_offset_signal_grows_linearly_with_zd_over_zr():
    kw = dict(particle=PARTICLE, trap=TRAP, radiation_reaction=False)
    a, b = 0.01, math.pi / 2 - 0.02
    u = np.array([1e-4, 2e-3, 4e-3])
    sig = [det.detector_signals(a, b, offset=x * ZR, **kw) for x in u]
    p45 = np.array([q["p45_homodyne"] for q in sig]) / u
    px = np.array([q["px_homodyne"] for q in sig]) / u
    np.testing.assert_allclose(p45, p45[0], rtol=2e-3)
    np.testing.assert_allclose(px, px[0], rtol=2e-3)
    # analytic slope: d/dz Re[i e^{i(kz(1-cos)-psi)}] = k(1-cos) - 1/z_R  (per unit z)
    n = axis_from_angles(a, b)
    py = n[0] * n[1]
    pref = TRAP.field_amplitude * ZR * K**2 / (4 * sc.epsilon_0 * det.Z0) * _dipole_scale(False)
    slope = (
        pref * py * _theta_integral(lambda t: (1 + math.cos(t)) * (1 - K * ZR * (1 - math.cos(t))))
    )
    assert p45[0] == pytest.approx(slope, rel=1e-3)
    # the Gouy term alone would give ~1.7x more: the angular dephasing k z_d (1 - cos) matters
    assert 0.4 < slope / (pref * py * _theta_integral(lambda t: 1 + math.cos(t))) < 0.7


# ----------------------------------------------------------------------------- numerics
def test_grid_convergence():
    a, b = np.array([0.03, 0.3, -1.0]), np.array([1.5, 1.2, 0.7])
    ref = det.detector_signals(a, b, particle=PARTICLE, trap=TRAP, offset=ZD, n_theta=160, n_phi=64)
    s = det.detector_signals(a, b, particle=PARTICLE, trap=TRAP, offset=ZD)  # defaults 64 x 32
    coarse = det.detector_signals(
        a, b, particle=PARTICLE, trap=TRAP, offset=ZD, n_theta=16, n_phi=8
    )
    for key in ("p45", "px", "p45_homodyne", "px_homodyne", "sum"):
        np.testing.assert_allclose(s[key], ref[key], rtol=1e-10)
        np.testing.assert_allclose(coarse[key], ref[key], rtol=1e-8)


def test_vectorised_shapes_and_elliptical():
    a = np.linspace(-0.1, 0.1, 6).reshape(2, 3)
    s = det.detector_signals(a, math.pi / 2 - a, particle=PARTICLE, trap=TRAP, offset=ZD)
    assert s["p45"].shape == (2, 3) and s["p"].shape == (2, 3, 3)
    ell = Trap(ellipticity=math.pi / 8)
    s = det.detector_signals(a, math.pi / 2 - a, particle=PARTICLE, trap=ell, offset=ZD)
    assert s["p45_incident"] == pytest.approx(0.0, abs=1e-15) and np.all(np.isfinite(s["p45"]))


# ----------------------------------------------------------------------------- axial offset
def test_eq19_paper_numbers():
    val = det.axial_offset_formula(0.59, 85e-9, 1550e-9, 0.45)
    assert round(val, 3) == 0.159
    assert val == pytest.approx(0.15892, rel=1e-4)


def test_alpha_bar_and_force_balance_vs_formula():
    """alpha_bar = alpha/(4 pi eps0 R^3) of the equivalent spheroid (2R, R, R): with V = 8 pi R^3/3
    this is (2/3)(n^2 - 1)/(1 + L (n^2 - 1)). L_par of a prolate spheroid of axis ratio 2 is the
    tabulated 0.1736 (Osborn, Phys. Rev. 67, 351 (1945); Stoner, Phil. Mag. 36, 803 (1945)), and
    is recomputed here by quadrature of the general ellipsoid integral (Bohren & Huffman
    Eq. 5.34); L_perp = (1 - L_par)/2 by the sum rule. That gives 0.6278 and 0.5122 (the rounded
    values asserted, 1e-4); the library's numbers must match the quadrature route to 1e-9."""
    l_par = _depolarization_by_quadrature(2.0, 1.0, 1.0)
    assert l_par == pytest.approx(0.1736, abs=5e-5)
    chi_e = PARTICLE.refractive_index**2 - 1
    abar_par, abar_perp = (2 / 3 * chi_e / (1 + lj * chi_e) for lj in (l_par, (1 - l_par) / 2))
    abar = det.alpha_bar(PARTICLE)
    assert abar == pytest.approx(abar_par, rel=1e-9)
    assert det.alpha_bar(PARTICLE, "perp") == pytest.approx(abar_perp, rel=1e-9)
    assert abar_par == pytest.approx(0.6278, rel=1e-4)
    assert abar_perp == pytest.approx(0.5122, rel=1e-4)
    formula = det.axial_offset_formula(
        abar, PARTICLE.radius, TRAP.wavelength, TRAP.numerical_aperture
    )
    # the same physics (sigma I0/c against Re(alpha) E0^2/(2 z_R^2)): identical algebraically;
    # radiation reaction scales |alpha|^2 and Re(alpha) by the same 1/(1 + (k^3 alpha/6 pi eps0)^2)
    for rr in (False, True):
        assert det.axial_offset_force_balance(PARTICLE, TRAP, rr) / ZR == pytest.approx(
            formula, rel=1e-12
        )
    # full dipole force (Gouy-reduced scattering force 1 - 1/(k z_R), anharmonic trap): ~8% lower
    exact = det.axial_offset_dipole_force(PARTICLE, TRAP) / ZR
    assert 0.88 < exact / formula < 0.96
    # a sphere of the same index: alpha_bar = (n^2-1)/(n^2+2) in the near-sphere limit
    sph = Spheroid(85e-9 * (1 + 1e-6), 85e-9, 2000.0, 1.458)
    eps = 1.458**2
    assert det.alpha_bar(sph) == pytest.approx((eps - 1) / (eps + 2), rel=1e-5)


# ----------------------------------------------------------------------------- calibration
def test_calibration_round_trip():
    cal = det.signal_calibration(particle=PARTICLE, trap=TRAP, offset=ZD)
    assert cal["p45_per_py"] > 0 and cal["px_per_pz"] < 0
    xi = np.array([0.01, -0.03, 0.02])
    eta = np.array([-0.02, 0.01, 0.03])
    a, b = xi, math.pi / 2 - eta
    s = det.detector_signals(a, b, particle=PARTICLE, trap=TRAP, offset=ZD)
    py_m, pz_m = det.dipole_from_signals(s["p45"], s["px"], cal)
    py, pz = dipole_components(axis_from_angles(a, b))
    np.testing.assert_allclose(py_m, py, rtol=1e-3)
    np.testing.assert_allclose(pz_m, pz, rtol=1e-3)
