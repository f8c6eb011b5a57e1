"""Bodies from their geometry (nanorotor.bodies): every number checked by a second route.

Routes: closed forms (Clausius-Mossotti, spheroid depolarisation factors, 4 zeta(3) and
3 zeta(3)/2 for touching conductors), numerical quadrature of the depolarisation integral,
coupled point dipoles for separated spheres, Kelvin's image series for touching conductors, an
independent code path (full (n, m) system vs the axisymmetric one), the existing Dumbbell,
Spheroid, trap and noise modules, and a numerical Hessian of the optical potential.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy import constants as sc
from scipy import integrate
from scipy.special import zeta

from nanorotor import trap as trap_mod
from nanorotor.bodies import (
    RigidBody,
    cluster,
    cluster_frame,
    cluster_inertia_tensor,
    depolarization_factors,
    dumbbell,
    ellipsoid,
    ellipsoid_polarizability,
    libration_frequencies,
    validate_spheres,
)
from nanorotor.bodies.dda import dda_polarizability, voxelize
from nanorotor.bodies.gas import cluster_friction_tensor, cluster_gas_damping
from nanorotor.bodies.multipole import (
    polarizability_converged,
    solid_harmonic_basis,
    solve_polarizability,
    translation_matrix,
)
from nanorotor.noise import gas_damping_rates
from nanorotor.particle import Dumbbell, Spheroid, depolarization_factors_prolate

N_SILICA = 1.458
EPS_SILICA = N_SILICA**2
R_PAPER = 85e-9
RHO_PAPER = 2000.0
FOUR_PI_EPS0 = 4.0 * math.pi * sc.epsilon_0


def clausius_mossotti(eps: float) -> float:
    """alpha / (4 pi eps0 a^3) of one sphere."""
    return (eps - 1.0) / (eps + 2.0)


# --------------------------------------------------------------------------------------------
# the translation theorem the solver rests on
# --------------------------------------------------------------------------------------------


def _spherical(v):
    r = np.linalg.norm(v)
    return r, math.acos(v[2] / r), math.atan2(v[1], v[0])


@pytest.mark.parametrize("offset", [(0.3, -0.5, 2.0), (0.0, 0.0, -2.2), (1.1, 0.9, 0.1)])
def test_multipole_to_local_translation_reproduces_the_potential(offset):
    """A random irregular expansion about Q, re-expanded about the origin by
    translation_matrix, gives the same potential at a point near the origin."""
    rng = np.random.default_rng(7)
    lmax_src, lmax_loc = 6, 40
    src = np.array([(n, m) for n in range(1, lmax_src + 1) for m in range(-n, n + 1)])
    loc = np.array([(n, m) for n in range(0, lmax_loc + 1) for m in range(-n, n + 1)])
    a_src, a_tgt = 0.7, 0.9
    u = rng.normal(size=len(src)) + 1j * rng.normal(size=len(src))
    q = np.array(offset)
    point = np.array([0.12, -0.2, 0.15])
    # direct: sum O Y / r^(n+1) with O = u a_src^(n+1)
    r, th, ph = _spherical(point - q)
    n, m = src.T
    direct = np.sum(u * a_src ** (n + 1) * solid_harmonic_basis(n, m, th, ph) / r ** (n + 1))
    v = translation_matrix(q, a_src, a_tgt, loc, src) @ u
    r0, th0, ph0 = _spherical(point)
    j, k = loc.T
    local = np.sum(v / a_tgt**j * solid_harmonic_basis(j, k, th0, ph0) * r0**j)
    assert abs(local - direct) < 1e-10 * abs(direct)


# --------------------------------------------------------------------------------------------
# one sphere, ellipsoids
# --------------------------------------------------------------------------------------------


@pytest.mark.parametrize("eps", [EPS_SILICA, 12.0])
def test_one_sphere_is_clausius_mossotti(eps):
    res = solve_polarizability([[0.0, 0.0, 0.0]], [1.0], eps, 4)
    np.testing.assert_allclose(res.tensor, clausius_mossotti(eps) * np.eye(3), rtol=1e-3)
    np.testing.assert_allclose(res.tensor, clausius_mossotti(eps) * np.eye(3), rtol=1e-12)


def test_one_sphere_cluster_body_is_clausius_mossotti_and_the_ellipsoid_agrees():
    r = 50e-9
    body = cluster([((1e-9, 2e-9, 3e-9), r)], 2200.0, N_SILICA)
    alpha_cm = FOUR_PI_EPS0 * r**3 * clausius_mossotti(EPS_SILICA)
    np.testing.assert_allclose(body.polarizability_tensor, alpha_cm * np.eye(3), rtol=1e-3)
    ell = ellipsoid((r, r, r), 2200.0, N_SILICA)
    np.testing.assert_allclose(ell.polarizability_tensor, alpha_cm * np.eye(3), rtol=1e-12)
    np.testing.assert_allclose(body.moments_of_inertia, ell.moments_of_inertia, rtol=1e-12)
    assert body.mass == pytest.approx(2200.0 * 4.0 / 3.0 * math.pi * r**3, rel=1e-14)


ELLIPSOIDS = [
    (1.0, 1.0, 1.0),
    (2.0, 1.0, 1.0),
    (1.0, 1.0, 5.0),
    (1.0, 3.0, 3.0),
    (150.0, 90.0, 60.0),
    (1.0, 0.2, 0.05),
    (7.0, 2.0, 3.0),
]


def _depolarization_by_quadrature(a):
    """L_i = (a1 a2 a3 / 2) int_0^inf ds / ((s + a_i^2) sqrt(prod (s + a_k^2))), integrated
    with the substitution s = t / (1 - t) on [0, 1)."""
    a = np.asarray(a, dtype=float) / max(a)
    out = []
    for i in range(3):

        def f(t, i=i):
            s = t / (1.0 - t)
            return 1.0 / ((s + a[i] ** 2) * math.sqrt(np.prod(s + a**2))) / (1.0 - t) ** 2

        val, _ = integrate.quad(f, 0.0, 1.0, epsabs=0.0, epsrel=1e-12, limit=400)
        out.append(0.5 * np.prod(a) * val)
    return np.array(out)


@pytest.mark.parametrize("axes", ELLIPSOIDS)
def test_depolarization_factors_sum_to_one_and_match_quadrature(axes):
    L = np.array(depolarization_factors(axes))
    assert L.sum() == pytest.approx(1.0, abs=1e-13)
    np.testing.assert_allclose(L, _depolarization_by_quadrature(axes), rtol=1e-8)


def test_near_sphere_depolarization_factors_follow_the_series():
    """Prolate, e^2 = 2e-6: L_par = 1/3 - 2 e^2/15 - 2 e^4/35 + O(e^6) (the closed form loses
    digits to cancellation here; Carlson's R_D does not)."""
    ratio = 1.0 / math.sqrt(1.0 - 2e-6)
    e2 = 1.0 - 1.0 / ratio**2
    l_par = 1.0 / 3.0 - 2.0 * e2 / 15.0 - 2.0 * e2**2 / 35.0
    L = depolarization_factors((1.0, 1.0, ratio))
    np.testing.assert_allclose(L, ((1 - l_par) / 2, (1 - l_par) / 2, l_par), rtol=1e-13)


@pytest.mark.parametrize("ratio", [1.2, 2.0, 4.0, 10.0])
def test_prolate_and_oblate_spheroid_closed_forms(ratio):
    # prolate (c, a, a), c = ratio * a: Bohren & Huffman Eq. 5.33 as in nanorotor.particle
    l_perp, l_par = depolarization_factors_prolate(ratio, 1.0)
    L = depolarization_factors((1.0, 1.0, ratio))
    np.testing.assert_allclose(L, (l_perp, l_perp, l_par), rtol=1e-9)
    # oblate (a, a, c), c = a / ratio: L_c = (1/e^2)(1 - sqrt(1-e^2) arcsin(e) / e)
    e2 = 1.0 - 1.0 / ratio**2
    e = math.sqrt(e2)
    l_c = (1.0 - math.sqrt(1.0 - e2) * math.asin(e) / e) / e2
    L = depolarization_factors((1.0, 1.0, 1.0 / ratio))
    np.testing.assert_allclose(L, ((1.0 - l_c) / 2, (1.0 - l_c) / 2, l_c), rtol=1e-6)


@pytest.mark.parametrize("axes", ELLIPSOIDS)
def test_ellipsoid_polarizability_is_the_depolarisation_formula(axes):
    a = np.array(axes) * 1e-8
    alpha = np.array(ellipsoid_polarizability(a, N_SILICA))
    L = _depolarization_by_quadrature(a)
    volume = 4.0 / 3.0 * math.pi * np.prod(a)
    chi = EPS_SILICA - 1.0
    expected = sc.epsilon_0 * volume * chi / (1.0 + L * chi)
    np.testing.assert_allclose(alpha, expected, rtol=5e-3)
    np.testing.assert_allclose(alpha, expected, rtol=1e-8)


def test_ellipsoid_body_matches_the_existing_spheroid_and_orders_axes():
    sph = Spheroid(2.0 * R_PAPER, R_PAPER, RHO_PAPER, N_SILICA)
    # long axis given along geometry x: the body z axis must be geometry x
    body = ellipsoid((2.0 * R_PAPER, R_PAPER, R_PAPER), RHO_PAPER, N_SILICA)
    assert body.mass == pytest.approx(sph.mass, rel=1e-14)
    np.testing.assert_allclose(
        body.moments_of_inertia,
        (sph.moment_of_inertia_perp, sph.moment_of_inertia_perp, sph.moment_of_inertia_axial),
        rtol=1e-13,
    )
    a_perp, a_par = sph.polarizability
    np.testing.assert_allclose(
        np.diag(body.polarizability_tensor), (a_perp, a_perp, a_par), rtol=1e-10
    )
    np.testing.assert_allclose(np.abs(body.rotation_matrix[2]), (1.0, 0.0, 0.0), atol=1e-14)


def test_ellipsoid_inertia_by_voxel_quadrature():
    a = np.array([150e-9, 90e-9, 60e-9])
    rho = 2000.0
    body = ellipsoid(a, rho, N_SILICA)
    n = 120
    g = (np.arange(n) + 0.5) / n * 2.0 - 1.0
    x, y, z = np.meshgrid(g * a[0], g * a[1], g * a[2], indexing="ij")
    inside = (x / a[0]) ** 2 + (y / a[1]) ** 2 + (z / a[2]) ** 2 <= 1.0
    dv = np.prod(2.0 * a / n)
    ix = rho * dv * np.sum((y**2 + z**2)[inside])
    iy = rho * dv * np.sum((x**2 + z**2)[inside])
    iz = rho * dv * np.sum((x**2 + y**2)[inside])
    # descending order: about the shortest semi-axis (z, 60 nm) first
    np.testing.assert_allclose(body.moments_of_inertia, (iz, iy, ix), rtol=1e-2)
    assert body.mass == pytest.approx(rho * dv * inside.sum(), rel=1e-2)


# --------------------------------------------------------------------------------------------
# discrete dipoles: an independent solver for ellipsoids and the dumbbell
# --------------------------------------------------------------------------------------------

_DDA_OFFSETS = ((0.0, 0.0, 0.0), (0.5, 0.5, 0.5), (0.25, -0.25, 0.125))


def _dda_extrapolated(inside, lower, upper, volume, cells=(16, 24, 32)):
    """Static DDA, volume-corrected, averaged over three lattice offsets at each resolution and
    extrapolated linearly in the spacing to zero (Draine & Flatau 1994)."""
    size = float(np.max(np.subtract(upper, lower)))
    h, values = [], []
    for n in cells:
        d = size / n
        runs = [
            dda_polarizability(voxelize(inside, lower, upper, d, o), d, EPS_SILICA, volume)
            for o in _DDA_OFFSETS
        ]
        h.append(1.0 / n)
        values.append(np.mean([np.diag(r.tensor) for r in runs], axis=0))
    return np.polyfit(np.array(h), np.array(values), 1)[-1]


@pytest.mark.parametrize("axes", [(2.0, 1.0, 1.0), (1.5, 0.9, 0.6), (1.0, 1.0, 0.4)])
def test_dda_agrees_with_the_ellipsoid_formula_to_half_a_percent(axes):
    a = np.array(axes) * 1e-7
    inside = lambda x, y, z: (x / a[0]) ** 2 + (y / a[1]) ** 2 + (z / a[2]) ** 2 <= 1.0  # noqa: E731
    alpha = _dda_extrapolated(inside, -a, a, 4.0 / 3.0 * math.pi * np.prod(a))
    np.testing.assert_allclose(alpha, ellipsoid_polarizability(a, N_SILICA), rtol=5e-3)


def test_dda_agrees_with_the_multipole_dumbbell():
    """Measured: 0.02 % (across) and 0.12 % (along); the spheroid differs by 3 % and 6 %."""
    r = 1e-7

    def inside(x, y, z):
        return np.minimum(x**2 + y**2 + (z - r) ** 2, x**2 + y**2 + (z + r) ** 2) <= r * r

    alpha = _dda_extrapolated(inside, (-r, -r, -2 * r), (r, r, 2 * r), 8.0 / 3.0 * math.pi * r**3)
    multi = FOUR_PI_EPS0 * r**3 * np.array([0.5285731, 0.5285731, 0.5896887])
    np.testing.assert_allclose(alpha, multi, rtol=3e-3)
    sph = Spheroid(2 * r, r, RHO_PAPER, N_SILICA).polarizability
    assert abs(alpha[2] / sph[1] - 1) > 0.03


# --------------------------------------------------------------------------------------------
# two spheres
# --------------------------------------------------------------------------------------------


def _coupled_point_dipoles(a1, a2, d):
    """(alpha_perp, alpha_par) / (4 pi eps0) of two point dipoles of polarizabilities a1, a2
    (units 4 pi eps0) a distance d apart: p1 = a1 (E + T p2), T = 2/d^3 (along), -1/d^3."""
    out = []
    for t in (-1.0 / d**3, 2.0 / d**3):
        m = np.array([[1.0, -a1 * t], [-a2 * t, 1.0]])
        p = np.linalg.solve(m, np.array([a1, a2]))
        out.append(p.sum())
    return tuple(out)


@pytest.mark.parametrize(("r1", "r2", "d"), [(1.0, 1.0, 10.0), (1.0, 0.6, 12.0), (1.0, 1.0, 30.0)])
def test_well_separated_spheres_are_coupled_point_dipoles(r1, r2, d):
    res = solve_polarizability([[0, 0, 0], [0, 0, d]], [r1, r2], EPS_SILICA, 8)
    cm = clausius_mossotti(EPS_SILICA)
    perp, par = _coupled_point_dipoles(cm * r1**3, cm * r2**3, d)
    np.testing.assert_allclose(np.diag(res.tensor), (perp, perp, par), rtol=1e-6)


def test_coupled_point_dipoles_fail_at_contact_where_multipoles_matter():
    """The point-dipole pair is not exact: at contact it misses the induced multipoles by more
    than 1 % of the anisotropy (so the test above can tell the two apart)."""
    res = polarizability_converged([[0, 0, -1], [0, 0, 1]], [1.0, 1.0], EPS_SILICA)
    cm = clausius_mossotti(EPS_SILICA)
    perp, par = _coupled_point_dipoles(cm, cm, 2.0)
    d_multi = res.tensor[2, 2] - res.tensor[0, 0]
    assert abs((par - perp) - d_multi) > 0.01 * d_multi


def _kelvin_images_touching_grounded(n_terms: int) -> float:
    """Longitudinal dipole of two touching conducting unit spheres (centres -1, +1) in a unit
    field along the axis, by Kelvin's images. By symmetry the connected pair is at the
    potential of the contact plane (0), so each sphere is grounded: the applied potential -z
    about centre c is -c - (z - c), imaged by a charge c.. and a dipole 1 at the centre; the
    image of a charge q at distance r from a sphere's centre is -q/r at 1/r (towards it), of an
    axial dipole p (outward component) a charge p/r^2 and a dipole p/r^3 there."""
    total = 0.0
    chain = [(-1.0, -1.0, 1.0, -1.0), (1.0, 1.0, 1.0, 1.0)]  # (pos, q, p_z, centre it sits in)
    for pos, q, p, _ in chain:
        total += q * pos + p
    for _ in range(n_terms):
        new = []
        for pos, q, p, home in chain:
            c = -home  # image into the other sphere
            r = abs(pos - c)
            out = (pos - c) / r
            p_out = p * out
            ipos = c + out / r
            iq = -q / r + p_out / r**2
            ip = p_out / r**3 * out
            total += iq * ipos + ip
            new.append((ipos, iq, ip, c))
        chain = new
    return total


def test_touching_conductors_match_kelvin_images_and_the_zeta3_closed_forms():
    """Two touching perfectly conducting spheres (one conductor): alpha_par = 4 zeta(3),
    alpha_perp = 3 zeta(3)/2 in units of 4 pi eps0 a^3, the classical contact values (exact
    contact results: J. Sten and K. Nikoskinen, J. Electrostatics 35, 267 (1995); only their
    abstract was readable here, so the closed forms are checked by Kelvin's images): across the
    axis the image series is 2 sum (-1)^(k+1)/k^3 = (3/2) zeta(3); along it the charge-and-dipole
    image chain of _kelvin_images_touching_grounded (error ~ 2/n^2)."""
    res = solve_polarizability(
        [[0, 0, -1], [0, 0, 1]], [1.0, 1.0], math.inf, 40, connected_conductor=True
    )
    par_images = _kelvin_images_touching_grounded(20000)
    perp_images = 2.0 * sum((-1.0) ** (k + 1) / k**3 for k in range(1, 20001))
    assert par_images == pytest.approx(4.0 * zeta(3), rel=1e-8)
    assert perp_images == pytest.approx(1.5 * zeta(3), rel=1e-12)
    np.testing.assert_allclose(
        np.diag(res.tensor), (1.5 * zeta(3), 1.5 * zeta(3), 4.0 * zeta(3)), rtol=1e-7
    )


def test_separate_touching_conductors_are_not_the_connected_limit():
    """Without charge exchange the longitudinal polarizability of touching neutral conductors
    keeps growing with lmax (the gap field is singular): the solver does not pretend."""
    a = [
        solve_polarizability([[0, 0, -1], [0, 0, 1]], [1.0, 1.0], math.inf, lmax).tensor[2, 2]
        for lmax in (25, 50, 100)
    ]
    assert a[0] < a[1] < a[2] < 4.0 * zeta(3)
    assert a[2] - a[1] > 0.05


def test_touching_silica_spheres_converge_and_both_code_paths_agree():
    """The measured accuracy of the dumbbell polarizability at eps = 1.458^2: the converged
    value vs lmax = 400 (the axisymmetric path), and the full (n, m) system for the same dimer
    tilted in space (a different code path: general translations, all m, three fields)."""
    centers = np.array([[0.0, 0.0, -1.0], [0.0, 0.0, 1.0]])
    conv = polarizability_converged(centers, [1.0, 1.0], EPS_SILICA)
    ref = solve_polarizability(centers, [1.0, 1.0], EPS_SILICA, 400).tensor
    assert conv.converged
    scale = np.max(np.abs(ref))
    assert np.max(np.abs(conv.tensor - ref)) / scale < 1e-9
    assert conv.error < 1e-7
    # tilt the dimer: R = Rz(53 deg) Rx(74 deg)
    rz = np.array([[0.6, -0.8, 0.0], [0.8, 0.6, 0.0], [0.0, 0.0, 1.0]])
    rx = np.array([[1.0, 0.0, 0.0], [0.0, 0.28, -0.96], [0.0, 0.96, 0.28]])
    rot = rz @ rx
    full = solve_polarizability(centers @ rot.T, [1.0, 1.0], EPS_SILICA, 20, axisymmetric=False)
    np.testing.assert_allclose(full.tensor, rot @ ref @ rot.T, atol=1e-7 * scale)
    # the answer is neither the spheroid nor the point-dipole pair
    alpha_perp, alpha_par = ref[0, 0], ref[2, 2]
    assert alpha_perp == pytest.approx(0.5285731, rel=1e-6)
    assert alpha_par == pytest.approx(0.5896887, rel=1e-6)


def test_polarizability_is_scale_invariant_in_length_units():
    c = np.array([[0.0, 0.0, 0.0], [1.6, 0.0, 0.0], [0.0, 1.6, 0.0]])
    r = np.array([1.0, 0.6, 0.6])
    a1 = solve_polarizability(c, r, EPS_SILICA, 6).tensor
    a2 = solve_polarizability(1e3 * c, 1e3 * r, EPS_SILICA, 6).tensor
    np.testing.assert_allclose(a2, 1e9 * a1, rtol=1e-12, atol=1e-13 * np.max(np.abs(a2)))


def test_cluster_polarizability_is_cached_on_the_dimensionless_shape():
    """A second cluster of the same shape at another size and place reuses the solution (one
    cache hit, no new solve) and its polarizability scales with size^3."""
    from nanorotor.bodies.cluster import _dimensionless_polarizability

    _dimensionless_polarizability.cache_clear()
    r1, r2 = 85e-9, 60e-9
    small = cluster([((0, 0, 0), r1), ((r1 + r2, 0, 0), r2)], RHO_PAPER, N_SILICA)
    s = 1.7
    shift = np.array([3e-7, -2e-7, 5e-8])
    big = cluster(
        [(tuple(shift), s * r1), (tuple(shift + (s * (r1 + r2), 0, 0)), s * r2)],
        RHO_PAPER,
        N_SILICA,
    )
    info = _dimensionless_polarizability.cache_info()
    assert (info.misses, info.hits) == (1, 1)
    np.testing.assert_allclose(
        big.polarizability_tensor,
        s**3 * small.polarizability_tensor,
        rtol=1e-12,
        atol=1e-12 * np.max(big.polarizability_tensor),
    )
    np.testing.assert_allclose(big.moments_of_inertia, s**5 * np.array(small.moments_of_inertia))


# --------------------------------------------------------------------------------------------
# the paper's dumbbell
# --------------------------------------------------------------------------------------------


def test_paper_dumbbell_mass_and_inertia():
    body = dumbbell(R_PAPER, RHO_PAPER, N_SILICA)
    assert f"{body.mass:.3e}" == "1.029e-17"
    assert f"{body.moments_of_inertia[0]:.3e}" == "1.041e-31"
    assert f"{body.moments_of_inertia[1]:.3e}" == "1.041e-31"
    assert f"{body.moments_of_inertia[2]:.3e}" == "2.974e-32"
    ref = Dumbbell(R_PAPER, RHO_PAPER, N_SILICA)
    np.testing.assert_allclose(
        body.moments_of_inertia,
        (ref.moment_of_inertia_perp, ref.moment_of_inertia_perp, ref.moment_of_inertia_axial),
        rtol=1e-13,
    )
    # the body z axis is the line of centres (geometry z), alpha diagonal there
    np.testing.assert_allclose(np.abs(body.rotation_matrix[2]), (0.0, 0.0, 1.0), atol=1e-14)
    alpha = body.polarizability_tensor
    assert np.max(np.abs(alpha - np.diag(np.diag(alpha)))) < 1e-12 * alpha[2, 2]
    scale = FOUR_PI_EPS0 * R_PAPER**3
    np.testing.assert_allclose(np.diag(alpha) / scale, (0.5285731, 0.5285731, 0.5896887), 1e-6)


def test_dumbbell_along_any_direction_gives_the_same_body():
    r = R_PAPER
    u = np.array([1.0, 2.0, -2.0]) / 3.0
    tilted = cluster([(-r * u, r), (r * u, r)], RHO_PAPER, N_SILICA)
    straight = dumbbell(r, RHO_PAPER, N_SILICA)
    np.testing.assert_allclose(tilted.moments_of_inertia, straight.moments_of_inertia, rtol=1e-12)
    np.testing.assert_allclose(
        tilted.polarizability_tensor,
        straight.polarizability_tensor,
        rtol=1e-9,
        atol=1e-12 * np.max(straight.polarizability_tensor),
    )
    np.testing.assert_allclose(np.abs(tilted.rotation_matrix[2]), np.abs(u), atol=1e-12)


def _cluster_rotation_matrix_check(body: RigidBody, centers, radii, density):
    tensor, _ = cluster_inertia_tensor(centers, radii, density)
    rot = body.rotation_matrix
    np.testing.assert_allclose(rot @ rot.T, np.eye(3), atol=1e-12)
    assert np.linalg.det(rot) == pytest.approx(1.0, abs=1e-12)
    np.testing.assert_allclose(
        rot @ tensor @ rot.T, np.diag(body.moments_of_inertia), atol=1e-12 * tensor.max()
    )


def test_asymmetric_dimer_and_trimer():
    r1, r2 = 85e-9, 60e-9
    dimer = cluster([((0, 0, 0), r1), ((r1 + r2, 0, 0), r2)], RHO_PAPER, N_SILICA)
    # parallel-axis theorem by hand
    m1, m2 = (RHO_PAPER * 4 / 3 * math.pi * r**3 for r in (r1, r2))
    mu = m1 * m2 / (m1 + m2)
    i_perp = 0.4 * (m1 * r1**2 + m2 * r2**2) + mu * (r1 + r2) ** 2
    i_ax = 0.4 * (m1 * r1**2 + m2 * r2**2)
    np.testing.assert_allclose(dimer.moments_of_inertia, (i_perp, i_perp, i_ax), rtol=1e-12)
    _cluster_rotation_matrix_check(dimer, [(0, 0, 0), (r1 + r2, 0, 0)], [r1, r2], RHO_PAPER)
    a = FOUR_PI_EPS0 * clausius_mossotti(EPS_SILICA)
    ap = np.diag(dimer.polarizability_tensor)
    # bounded below by the isolated spheres across the axis? no: above along the axis
    assert ap[2] > a * (r1**3 + r2**3) > ap[0]
    # an L-shaped trimer: a genuinely asymmetric top with three distinct frequencies
    c = [(0.0, 0.0, 0.0), (2 * r1, 0.0, 0.0), (0.0, r1 + r2, 0.0)]
    rr = [r1, r1, r2]
    tri = cluster(list(zip(c, rr, strict=True)), RHO_PAPER, N_SILICA)
    _cluster_rotation_matrix_check(tri, c, rr, RHO_PAPER)
    assert tri.polarizability_error < 1e-5
    assert len(set(np.round(tri.moments_of_inertia, 40))) == 3


# --------------------------------------------------------------------------------------------
# property test: inertia of random clusters
# --------------------------------------------------------------------------------------------


@st.composite
def touching_clusters(draw):
    n = draw(st.integers(min_value=1, max_value=6))
    radii = [draw(st.floats(min_value=20e-9, max_value=200e-9)) for _ in range(n)]
    centers = [np.zeros(3)]
    placed = [radii[0]]
    for r in radii[1:]:
        for _attempt in range(20):
            parent = draw(st.integers(min_value=0, max_value=len(centers) - 1))
            theta = draw(st.floats(min_value=0.0, max_value=math.pi))
            phi = draw(st.floats(min_value=0.0, max_value=2 * math.pi))
            u = np.array(
                [math.sin(theta) * math.cos(phi), math.sin(theta) * math.sin(phi), math.cos(theta)]
            )
            c = centers[parent] + (placed[parent] + r) * u
            if all(
                np.linalg.norm(c - ck) >= (rk + r) * (1 + 1e-9)
                for k, (ck, rk) in enumerate(zip(centers, placed, strict=True))
                if k != parent
            ):
                centers.append(c)
                placed.append(r)
                break
    return [(tuple(c), r) for c, r in zip(centers, placed, strict=True)]


@settings(max_examples=60, deadline=None)
@given(touching_clusters(), st.floats(min_value=500.0, max_value=20000.0))
def test_inertia_triangle_inequality_and_orthonormal_principal_frame(spheres, density):
    mass, moments, rot = cluster_frame(spheres, density)
    centers, radii = validate_spheres(spheres)
    tensor, _ = cluster_inertia_tensor(centers, radii, density)
    ix, iy, iz = moments
    assert ix >= iy >= iz > 0
    assert iy + iz >= ix * (1 - 1e-12)
    np.testing.assert_allclose(rot @ rot.T, np.eye(3), atol=1e-12)
    assert np.linalg.det(rot) == pytest.approx(1.0, abs=1e-12)
    np.testing.assert_allclose(rot @ tensor @ rot.T, np.diag(moments), atol=1e-10 * ix)
    assert mass == pytest.approx(density * 4 / 3 * math.pi * np.sum(np.array(radii) ** 3))


# --------------------------------------------------------------------------------------------
# bad input
# --------------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("spheres", "match"),
    [
        ([], "at least one"),
        ([((0, 0, 0), 0.0)], r"spheres\[0\]\.radius.*0\.0"),
        ([((0, 0, 0), -1e-9)], r"spheres\[0\]\.radius.*-1e-09"),
        ([((0, 0), 1e-9)], r"spheres\[0\]\.center"),
        ([((0, 0, 0), 1e-7), ((1.5e-7, 0, 0), 1e-7)], r"spheres\[0\] and spheres\[1\] overlap"),
        ([((0, 0, 0), 1e-7), ((3e-7, 0, 0), 1e-7)], r"spheres \[1\] do not touch"),
        ([((0, 0, 0), float("nan"))], r"spheres\[0\]\.radius"),
    ],
)
def test_cluster_rejects_bad_spheres(spheres, match):
    with pytest.raises(ValueError, match=match):
        cluster(spheres, 2000.0, N_SILICA)


def test_touching_tolerance_is_relative_1e_6():
    r = 1e-7
    cluster_frame([((0, 0, 0), r), ((2 * r * (1 - 5e-7), 0, 0), r)], 2000.0)  # touching
    cluster_frame([((0, 0, 0), r), ((2 * r * (1 + 5e-7), 0, 0), r)], 2000.0)  # touching
    with pytest.raises(ValueError, match="overlap"):
        cluster_frame([((0, 0, 0), r), ((2 * r * (1 - 2e-6), 0, 0), r)], 2000.0)
    with pytest.raises(ValueError, match="do not touch"):
        cluster_frame([((0, 0, 0), r), ((2 * r * (1 + 2e-6), 0, 0), r)], 2000.0)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"semi_axes": (1e-7, 0.0, 1e-7)}, r"semi_axes\[1\].*0\.0"),
        ({"semi_axes": (1e-7, 1e-7, -2e-7)}, r"semi_axes\[2\].*-2e-07"),
        ({"semi_axes": (1e-7, 1e-7)}, "three lengths"),
        ({"semi_axes": (1e-7, 1e-7, 1e-7), "density": 0.0}, "density"),
        ({"semi_axes": (1e-7, 1e-7, 1e-7), "refractive_index": 0.9}, "refractive_index"),
        ({"semi_axes": (1e-7, 1e-7, 1e-7), "refractive_index": 1.4 + 0.1j}, "refractive_index"),
    ],
)
def test_ellipsoid_rejects_bad_input(kwargs, match):
    args = {"density": 2000.0, "refractive_index": N_SILICA} | kwargs
    with pytest.raises(ValueError, match=match):
        ellipsoid(**args)


# --------------------------------------------------------------------------------------------
# libration frequencies from the paper's laser numbers
# --------------------------------------------------------------------------------------------


def _skew(v):
    return np.array([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]])


def _frequencies_by_hessian(body: RigidBody, e0: float, theta: float) -> np.ndarray:
    """Small-oscillation frequencies from a finite-difference Hessian of
    U(R) = -sum_k w_k e_k^T R alpha R^T e_k at the equilibrium R0 (largest-alpha body axis along
    lab x, middle along y), rotations R = exp([phi]x) R0 about lab axes, kinetic matrix the
    inertia tensor in the lab frame (PHYSICS.md Sec. 10)."""
    from scipy.linalg import eigh, expm

    alpha = body.polarizability_tensor
    vals, vecs = np.linalg.eigh(alpha)
    vecs = vecs[:, np.argsort(vals)[::-1]]
    if np.linalg.det(vecs) < 0:
        vecs[:, 2] *= -1
    r0 = vecs.T  # body -> lab: the a1 axis to x, a2 to y, a3 to z
    w = np.array([e0**2 * math.cos(theta) ** 2 / 4, e0**2 * math.sin(theta) ** 2 / 4, 0.0])

    def u(phi):
        r = expm(_skew(phi)) @ r0
        a_lab = r @ alpha @ r.T
        return -np.sum(w * np.diag(a_lab))

    h = 1e-4
    hess = np.zeros((3, 3))
    eye = np.eye(3)
    for i in range(3):
        for j in range(3):
            hess[i, j] = (
                u(h * eye[i] + h * eye[j])
                - u(h * eye[i] - h * eye[j])
                - u(-h * eye[i] + h * eye[j])
                + u(-h * eye[i] - h * eye[j])
            ) / (4 * h * h)
    inertia_lab = r0 @ body.inertia_tensor @ r0.T
    vals = eigh(hess, inertia_lab, eigvals_only=True)
    return np.sqrt(np.clip(vals, 0.0, None))


@pytest.mark.parametrize("theta", [0.0, math.pi / 8])
def test_libration_frequencies_match_the_hessian_of_the_potential(theta):
    e0 = trap_mod.Trap().field_amplitude
    for body in (
        ellipsoid((150e-9, 90e-9, 60e-9), RHO_PAPER, N_SILICA),
        ellipsoid((2 * R_PAPER, R_PAPER, R_PAPER), RHO_PAPER, N_SILICA),
    ):
        got = np.sort(libration_frequencies(body, e0, theta))
        np.testing.assert_allclose(got, np.sort(_frequencies_by_hessian(body, e0, theta)), 1e-5)


def test_libration_frequencies_of_a_body_whose_polarizability_axes_are_not_inertial():
    """Polarizability axes tilted against the principal axes of inertia: the modes mix; the
    frequencies still match the Hessian route, and differ from the unmixed formula."""
    e0 = trap_mod.Trap().field_amplitude
    c, s_ = math.cos(0.4), math.sin(0.4)
    tilt = np.array([[c, 0.0, s_], [0.0, 1.0, 0.0], [-s_, 0.0, c]])
    alpha = tilt @ np.diag([3.0e-32, 3.3e-32, 3.9e-32]) @ tilt.T
    body = RigidBody(
        mass=1e-17,
        moments_of_inertia=(1.0e-31, 0.8e-31, 0.3e-31),
        rotation=np.eye(3),
        polarizability=alpha,
    )
    for theta in (0.0, math.pi / 8):
        got = np.sort(libration_frequencies(body, e0, theta))
        np.testing.assert_allclose(got, np.sort(_frequencies_by_hessian(body, e0, theta)), 1e-5)
    aligned = RigidBody(
        mass=1e-17,
        moments_of_inertia=(1.0e-31, 0.8e-31, 0.3e-31),
        rotation=np.eye(3),
        polarizability=np.diag([3.0e-32, 3.3e-32, 3.9e-32]),
    )
    assert (
        abs(libration_frequencies(body, e0)[2] / libration_frequencies(aligned, e0)[2] - 1) > 0.01
    )


def test_libration_frequencies_are_in_lab_x_y_z_order_as_the_rigid_model():
    """bodies.libration_frequencies and models.rigid.libration_frequencies (the order of
    ``nanorotor info --json``) both return (omega_x, omega_y, omega_z), also for mixed modes."""
    from nanorotor.models.rigid import RigidRotor
    from nanorotor.models.rigid import libration_frequencies as rigid_frequencies

    e0 = trap_mod.Trap().field_amplitude
    c, s_ = math.cos(0.4), math.sin(0.4)
    tilt = np.array([[c, 0.0, s_], [0.0, 1.0, 0.0], [-s_, 0.0, c]])
    bodies = [
        ellipsoid((150e-9, 90e-9, 60e-9), RHO_PAPER, N_SILICA),
        RigidBody(
            mass=1e-17,
            moments_of_inertia=(1.0e-31, 0.8e-31, 0.3e-31),
            rotation=np.eye(3),
            polarizability=tilt @ np.diag([3.0e-32, 3.3e-32, 3.9e-32]) @ tilt.T,
        ),
    ]
    for body in bodies:
        for theta in (0.0, math.pi / 8):
            got = libration_frequencies(body, e0, theta)
            rotor = RigidRotor(body.moments_of_inertia, body.polarizability_tensor, e0, theta, 1e-7)
            np.testing.assert_allclose(got, rigid_frequencies(rotor), rtol=1e-9, atol=1.0)
            if theta == 0.0:  # linear light: rotation about lab x (the polarisation) is free
                assert got[0] == 0.0 and min(got[1:]) > 1e5


def test_paper_laser_libration_frequency_spheroid_vs_cluster():
    """omega^2 = E0^2 (alpha_par - alpha_perp) / (2 I_x) with E0 from nanorotor.trap's focus
    convention: the (2R, R, R) spheroid gives 2.75e6 rad/s (as nanorotor.trap/particle do), the
    converged two-sphere cluster 2.00e6 rad/s; the paper quotes 2.19e6."""
    trap = trap_mod.Trap(wavelength=1550e-9, power=0.5, numerical_aperture=0.45)
    e0 = trap.field_amplitude
    old = Dumbbell(R_PAPER, RHO_PAPER, N_SILICA, "spheroid")
    w_old = trap_mod.libration_frequency(
        trap.depth(old.polarizability_anisotropy, old.moment_of_inertia_perp),
        old.moment_of_inertia_perp,
    )
    spheroid_body = RigidBody(
        mass=old.mass,
        moments_of_inertia=(
            old.moment_of_inertia_perp,
            old.moment_of_inertia_perp,
            old.moment_of_inertia_axial,
        ),
        rotation=np.eye(3),
        polarizability=np.diag([old.polarizability[0]] * 2 + [old.polarizability[1]]),
    )
    w_sph = libration_frequencies(spheroid_body, e0)  # (x, y, z): x free, y = z = omega
    assert w_sph[2] == pytest.approx(w_old, rel=1e-12)
    assert w_sph[2] == pytest.approx(2.75e6, rel=2e-3)
    body = dumbbell(R_PAPER, RHO_PAPER, N_SILICA)
    wx, wy, wz = libration_frequencies(body, e0)
    alpha = np.diag(body.polarizability_tensor)
    w_trap = trap_mod.libration_frequency(
        trap_mod.potential_depth(alpha[2] - alpha[0], e0), body.moments_of_inertia[0]
    )
    assert wz == pytest.approx(w_trap, rel=1e-12)
    assert wy == pytest.approx(wz, rel=1e-12)
    assert wx == 0.0
    assert wz == pytest.approx(2.0006e6, rel=1e-4)


# --------------------------------------------------------------------------------------------
# gas damping summed over the spheres
# --------------------------------------------------------------------------------------------


@pytest.mark.parametrize("regime", ["free_molecular", "interpolated", "continuum"])
@pytest.mark.parametrize("pressure", [1.333e-5, 0.1333, 1.0e5])
def test_cluster_gas_damping_reproduces_the_dumbbell_model(regime, pressure):
    r = R_PAPER
    spheres = [((0.0, 0.0, -r), r), ((0.0, 0.0, r), r)]
    g = cluster_gas_damping(spheres, RHO_PAPER, pressure, 300.0, "N2", regime=regime)
    g_perp, g_par = gas_damping_rates(
        Dumbbell(r, RHO_PAPER, N_SILICA), pressure, 300.0, "N2", regime=regime
    )
    np.testing.assert_allclose(np.diag(g), (g_perp, g_perp, g_par), rtol=1e-12)
    assert np.max(np.abs(g - np.diag(np.diag(g)))) < 1e-12 * g_perp


def test_cluster_friction_is_symmetric_positive_and_additive():
    r1, r2 = 85e-9, 60e-9
    spheres = [((0, 0, 0), r1), ((2 * r1, 0, 0), r1), ((0, r1 + r2, 0), r2)]
    xi = cluster_friction_tensor(spheres, 1e-3, regime="free_molecular")
    np.testing.assert_allclose(xi, xi.T, rtol=1e-12, atol=1e-14 * np.max(xi))
    assert np.all(np.linalg.eigvalsh(xi) > 0)
    # free-molecular friction is linear in pressure
    xi2 = cluster_friction_tensor(spheres, 2e-3, regime="free_molecular")
    np.testing.assert_allclose(xi2, 2.0 * xi, rtol=1e-12)
