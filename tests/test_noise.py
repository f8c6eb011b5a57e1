"""Gas damping and shot-noise diffusion (nanorotor.noise), each checked by a second route."""

import math
from dataclasses import dataclass

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy import constants as sc

from nanorotor import noise
from nanorotor.particle import Dumbbell, Spheroid
from nanorotor.trap import Trap

# the paper dumbbell with the equivalent-spheroid polarizability the noise.md numbers use
PAPER = Dumbbell(85e-9, 2000.0, 1.458, "spheroid")
N2 = noise.GASES["N2"]


# ------------------------------------------------------------------------------------------
# gases, mean free path
# ------------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "gas, mu_300",
    # CRC Handbook of Chemistry and Physics, "Viscosity of gases", 300 K (micro Pa s)
    [("N2", 17.9e-6), ("air", 18.6e-6), ("He", 19.9e-6)],
)
def test_viscosity_against_tabulated_values(gas, mu_300):
    assert noise.gas_viscosity(gas, 300.0) == pytest.approx(mu_300, rel=0.015)


def test_viscosity_grows_with_temperature():
    for gas in noise.GASES:
        assert noise.gas_viscosity(gas, 400.0) > noise.gas_viscosity(gas, 300.0)


def test_mean_free_path_numbers():
    # Allen & Raabe (1985) use lambda = 67.3 nm for air at 296.15 K, 101.325 kPa
    assert noise.mean_free_path(101325.0, 296.15, "air") == pytest.approx(67.3e-9, rel=0.03)
    # scales as 1/p
    lam = noise.mean_free_path("1e-3 Torr", 300.0, "N2")
    assert noise.mean_free_path("1e-7 Torr", 300.0, "N2") == pytest.approx(1e4 * lam, rel=1e-12)
    assert noise.mean_free_path(0.0, 300.0, "N2") == math.inf


def test_gas_given_as_mass():
    g = noise.resolve_gas("28.0134 u")
    assert g.molecular_mass == pytest.approx(N2.molecular_mass, rel=1e-12)
    fm = noise.gas_damping_rates(
        PAPER, 1e-5, 300.0, 28.0134 * sc.atomic_mass, regime="free_molecular"
    )
    ref = noise.gas_damping_rates(PAPER, 1e-5, 300.0, "N2", regime="free_molecular")
    assert fm == pytest.approx(ref, rel=1e-9)
    # a bare mass has no viscosity: the interpolation needs one
    with pytest.raises(ValueError, match="viscosity"):
        noise.gas_damping_rates(PAPER, 1e-5, 300.0, "28 u")
    out = noise.gas_damping_rates(
        PAPER, 1e-5, 300.0, "28.0134 u", viscosity=noise.gas_viscosity("N2", 300.0)
    )
    assert out == pytest.approx(noise.gas_damping_rates(PAPER, 1e-5, 300.0, "N2"), rel=1e-9)


# ------------------------------------------------------------------------------------------
# limits of the interpolation
# ------------------------------------------------------------------------------------------


@pytest.mark.parametrize("torr", [1e-2, 1e-4, 1e-7, 1e-9])
def test_interpolation_reduces_to_free_molecular(torr):
    p = torr * sc.torr
    kn = noise.knudsen_number(PAPER, p, 300.0, "N2")
    interp = np.array(noise.gas_damping_rates(PAPER, p, 300.0, "N2"))
    fm = np.array(noise.gas_damping_rates(PAPER, p, 300.0, "N2", regime="free_molecular"))
    # leading correction is (1 - A2 A3)/((A1 + A2) Kn) ~ 0.33/Kn
    assert np.all(np.abs(interp / fm - 1.0) < 0.5 / kn)


def test_free_molecular_is_linear_in_pressure():
    g1 = np.array(noise.gas_damping_rates(PAPER, "1e-7 Torr", 300.0, "N2"))
    g2 = np.array(noise.gas_damping_rates(PAPER, "1e-5 Torr", 300.0, "N2"))
    assert g2 / g1 == pytest.approx([100.0, 100.0], rel=1e-6)


@pytest.mark.parametrize("atm", [1e2, 1e3, 1e4])
def test_interpolation_reduces_to_continuum(atm):
    p = atm * 101325.0
    kn = noise.knudsen_number(PAPER, p, 300.0, "N2")
    interp = np.array(noise.gas_damping_rates(PAPER, p, 300.0, "N2"))
    cont = np.array(noise.gas_damping_rates(PAPER, p, 300.0, "N2", regime="continuum"))
    # leading slip corrections: A1 Kn (translation), 3 A1 Kn (rotation)
    assert np.all(np.abs(interp / cont - 1.0) < 3.5 * kn)
    # and the continuum value does not depend on pressure
    assert noise.gas_damping_rates(PAPER, 10 * p, 300.0, "N2", regime="continuum") == pytest.approx(
        tuple(cont), rel=1e-14
    )


def test_continuum_closed_form():
    mu = noise.gas_viscosity("N2", 300.0)
    R = PAPER.radius
    g_perp, g_par = noise.gas_damping_rates(PAPER, 1e5, 300.0, "N2", regime="continuum")
    assert g_perp == pytest.approx(28 * math.pi * mu * R**3 / PAPER.moment_of_inertia_perp)
    assert g_par == pytest.approx(16 * math.pi * mu * R**3 / PAPER.moment_of_inertia_axial)


def test_slip_corrections_limits():
    for f, slope in (
        (noise.slip_correction_translation, 9 / (4 * (1 + math.pi / 8))),
        (noise.slip_correction_rotation, 6.0),
    ):
        assert f(0.0) == 1.0
        assert f(1e-6) == pytest.approx(1.0, abs=1e-5)
        assert f(1e7) / 1e7 == pytest.approx(slope, rel=1e-6)


@settings(max_examples=60, deadline=None)
@given(
    st.floats(-9.0, 6.0),
    st.floats(1.001, 100.0),
    st.floats(0.3, 1.0),
    st.sampled_from(["N2", "air", "He"]),
)
def test_monotonic_in_pressure_and_bounded_by_both_limits(log_p, factor, sigma, gas):
    p = 10.0**log_p
    kw = dict(accommodation=sigma)
    lo = noise.gas_damping_rates(PAPER, p, 300.0, gas, **kw)
    hi = noise.gas_damping_rates(PAPER, p * factor, 300.0, gas, **kw)
    assert hi[0] > lo[0] and hi[1] > lo[1]
    fm = noise.gas_damping_rates(PAPER, p, 300.0, gas, regime="free_molecular", **kw)
    cont = noise.gas_damping_rates(PAPER, p, 300.0, gas, regime="continuum", **kw)
    for i in range(2):
        assert lo[i] <= min(fm[i], cont[i]) * (1 + 1e-12)


def test_free_molecular_closed_forms():
    # the spinning-rotor-gauge rate of a solid sphere, Gamma = 10 p / (pi rho R vbar)
    # (Fremerey 1985), is Gamma_par of the dumbbell (two spheres spinning about their centres)
    p, T = 1e-4, 300.0
    vbar = noise.mean_thermal_speed(N2.molecular_mass, T)
    x = p / (PAPER.density * PAPER.radius * vbar)
    g_perp, g_par = noise.gas_damping_rates(PAPER, p, T, "N2", regime="free_molecular")
    assert g_par == pytest.approx(10 / math.pi * x, rel=1e-12)
    assert g_perp == pytest.approx(5 / 14 * (3 + math.pi / 4) * 8 / math.pi * x, rel=1e-12)


# ------------------------------------------------------------------------------------------
# free-molecular drag by direct integration over the Maxwellian and the surface
# ------------------------------------------------------------------------------------------


def _surface_force_density(normals, wall_velocity, n_gas, m, kT, sigma, n_vel=24, n_norm=160):
    """Force per area (N/m^2) on surface elements (outward normals (K,3)) moving with
    wall_velocity (K,3) through a Maxwellian gas at rest: incident momentum flux integrated
    numerically over velocity space (Gauss-Hermite tangentially, Gauss-Legendre over the
    incoming half-range normally), plus the recoil of re-emitted molecules: a fraction sigma
    diffusely (wall-frame Maxwellian, same T), the rest specularly."""
    s = math.sqrt(kT / m)
    xh, wh = np.polynomial.hermite_e.hermegauss(n_vel)  # weight exp(-x^2/2)
    wh = wh / math.sqrt(2 * math.pi)
    xl, wl = np.polynomial.legendre.leggauss(n_norm)
    L = 12.0
    cn = -L * s * (xl + 1) / 2  # c.N in (-L s, 0): incoming, wall frame
    wn = wl * L * s / 2
    out = np.zeros_like(normals)
    for kk, (N, u) in enumerate(zip(normals, wall_velocity, strict=True)):
        t1 = np.cross(N, [0.0, 0.0, 1.0] if abs(N[2]) < 0.9 else [1.0, 0.0, 0.0])
        t1 /= np.linalg.norm(t1)
        t2 = np.cross(N, t1)
        un, u1, u2 = N @ u, t1 @ u, t2 @ u
        # wall-frame gas velocity has mean -u; tangential nodes c = -u_t + s x
        c1 = -u1 + s * xh
        c2 = -u2 + s * xh
        gn = np.exp(-((cn + un) ** 2) / (2 * s * s)) / (math.sqrt(2 * math.pi) * s)
        w3 = wn[:, None, None] * gn[:, None, None] * wh[None, :, None] * wh[None, None, :]
        CN, C1, C2 = np.meshgrid(cn, c1, c2, indexing="ij")
        flux = n_gas * w3 * np.abs(CN)  # number flux density per node
        phi = flux.sum()
        mom = m * np.array([(flux * CN).sum(), (flux * C1).sum(), (flux * C2).sum()])
        # incident molecules deliver their momentum; re-emission recoils the wall
        p_in = mom[0] * N + mom[1] * t1 + mom[2] * t2
        diffuse = p_in - phi * m * math.sqrt(math.pi * kT / (2 * m)) * N
        specular = 2 * mom[0] * N  # c -> c - 2 (c.N) N: only normal momentum, twice
        out[kk] = sigma * diffuse + (1 - sigma) * specular
    return out


def _sphere_grid(radius, n_u=16, n_phi=24):
    xu, wu = np.polynomial.legendre.leggauss(n_u)
    phi = 2 * np.pi * np.arange(n_phi) / n_phi
    U, P = np.meshgrid(xu, phi, indexing="ij")
    S = np.sqrt(1 - U**2)
    N = np.stack([S * np.cos(P), S * np.sin(P), U], axis=-1).reshape(-1, 3)
    dA = (radius**2 * wu[:, None] * (2 * np.pi / n_phi) * np.ones_like(P)).reshape(-1)
    return N, dA


def _rigid_body_load(centres, radius, velocity, omega, pressure, T, sigma):
    """Total force and torque (about the origin) on spheres at ``centres`` of a rigid body
    moving with (velocity, omega) -- spheres treated independently (no shadowing)."""
    m = N2.molecular_mass
    kT = sc.k * T
    n_gas = pressure / kT
    N, dA = _sphere_grid(radius)
    F = np.zeros(3)
    tau = np.zeros(3)
    for c in centres:
        r = np.asarray(c) + radius * N
        u = velocity + np.cross(omega, r)
        f = _surface_force_density(N, u, n_gas, m, kT, sigma) * dA[:, None]
        F += f.sum(0)
        tau += np.cross(r, f).sum(0)
    return F, tau


P_TEST, T_TEST = 1e-3, 300.0
V_TH = math.sqrt(sc.k * T_TEST / N2.molecular_mass)


@pytest.mark.parametrize("sigma", [1.0, 0.5])
def test_sphere_translation_epstein_by_integration(sigma):
    R = PAPER.radius
    v = np.array([0.3, -0.2, 0.5]) * 1e-3 * V_TH
    F, tau = _rigid_body_load([np.zeros(3)], R, v, np.zeros(3), P_TEST, T_TEST, sigma)
    f_t, _ = noise.sphere_friction_free_molecular(R, P_TEST, T_TEST, "N2", sigma)
    np.testing.assert_allclose(F, -f_t * v, rtol=1e-6)
    assert np.linalg.norm(tau) < 1e-9 * f_t * np.linalg.norm(v) * R


def test_sphere_rotation_by_integration():
    R = PAPER.radius
    w = np.array([0.2, 0.7, -0.4]) * 1e-3 * V_TH / R
    F, tau = _rigid_body_load([np.zeros(3)], R, np.zeros(3), w, P_TEST, T_TEST, 1.0)
    _, f_r = noise.sphere_friction_free_molecular(R, P_TEST, T_TEST, "N2", 1.0)
    np.testing.assert_allclose(tau, -f_r * w, rtol=1e-6)
    assert np.linalg.norm(F) < 1e-9 * f_r * np.linalg.norm(w) / R


def test_dumbbell_damping_by_integration():
    R = PAPER.radius
    centres = [np.array([0, 0, R]), np.array([0, 0, -R])]
    wmag = 1e-3 * V_TH / R
    _, tau_tumble = _rigid_body_load(
        centres, R, np.zeros(3), np.array([wmag, 0, 0]), P_TEST, T_TEST, 1.0
    )
    _, tau_spin = _rigid_body_load(
        centres, R, np.zeros(3), np.array([0, 0, wmag]), P_TEST, T_TEST, 1.0
    )
    g_perp, g_par = noise.gas_damping_rates(PAPER, P_TEST, T_TEST, "N2", regime="free_molecular")
    assert -tau_tumble[0] / (PAPER.moment_of_inertia_perp * wmag) == pytest.approx(g_perp, rel=1e-6)
    assert -tau_spin[2] / (PAPER.moment_of_inertia_axial * wmag) == pytest.approx(g_par, rel=1e-6)


# ------------------------------------------------------------------------------------------
# diffusion (fluctuation-dissipation) and lab-frame matrices
# ------------------------------------------------------------------------------------------


def test_gas_diffusion_and_matrices():
    p, T = "1e-3 Torr", 300.0
    g_perp, g_par = noise.gas_damping_rates(PAPER, p, T, "N2")
    d_perp, d_par = noise.gas_diffusion(PAPER, p, T, "N2")
    assert d_perp == pytest.approx(g_perp * PAPER.moment_of_inertia_perp * sc.k * T)
    assert d_par == pytest.approx(g_par * PAPER.moment_of_inertia_axial * sc.k * T)
    n = np.array([1.0, 2.0, -0.5]) / math.sqrt(5.25)
    G = noise.gas_damping_matrix(PAPER, n, p, T, "N2")
    D = noise.gas_diffusion_matrix(PAPER, n, p, T, "N2")
    np.testing.assert_allclose(G @ n, g_par * n, rtol=1e-12)
    perp = np.cross(n, [0, 0, 1.0])
    np.testing.assert_allclose(G @ perp, g_perp * perp, rtol=1e-12, atol=1e-15 * g_perp)
    np.testing.assert_allclose(D @ n, d_par * n, rtol=1e-12)


def _fm_rates_closed_form(pressure_pa, T=300.0, rho=2000.0, R=85e-9, m=28.0134 * sc.atomic_mass):
    """Free-molecular (Gamma_perp, Gamma_par) of the touching-sphere dumbbell, sigma = 1, written
    from scratch: v = sqrt(8 k T / (pi m)), n m v = 8 p / (pi v), f_t = (4 pi/3) R^2 n m v
    (1 + pi/8) (Epstein 1924), f_r = (2 pi/3) R^4 n m v, I_x = 14/5 M_s R^2, I_z = 4/5 M_s R^2:
    Gamma_perp = (5/14)(3 + pi/4)(8/pi) p/(rho R v), and Gamma_par = 10 p/(pi rho R v), the
    spinning-rotor-gauge rate of one sphere (Fremerey, J. Vac. Sci. Technol. A 3, 1715 (1985)),
    since each sphere spins about its own centre."""
    v = math.sqrt(8 * sc.k * T / (math.pi * m))
    scale = pressure_pa / (rho * R * v)
    return (5 / 14) * (3 + math.pi / 4) * (8 / math.pi) * scale, 10 / math.pi * scale


def test_paper_pressure_numbers():
    """Gamma at the paper's pressures against the closed forms above (the interpolation departs
    from them by ~0.33/Kn: 6e-11 at 1e-7 Torr, 6e-7 at 1e-3 Torr); the rounded values are those
    of docs/noise.md. PHYSICS.md estimates Gamma(1e-7 Torr) ~ 0.028/50 (the RK4 drift rate over
    50)."""
    for torr, rel in ((1e-7, 1e-9), (1e-3, 2e-6)):
        p = torr * sc.torr
        expected = _fm_rates_closed_form(p)
        got = noise.gas_damping_rates(PAPER, p, 300.0, "N2")
        np.testing.assert_allclose(got, expected, rtol=rel)
    g7 = noise.gas_damping_rates(PAPER, "1e-7 Torr", 300.0, "N2")
    np.testing.assert_allclose(g7, [5.67e-4, 5.24e-4], rtol=0.01)  # docs/noise.md table
    assert 0.028 / g7[0] == pytest.approx(50, rel=0.1)


def test_atmospheric_pressure_numbers():
    """760 Torr. Kn = lambda/R with the viscosity-based mean free path and the CRC Handbook's
    tabulated mu(N2, 300 K) = 17.9 uPa s (not the library's Sutherland law): 0.777 within the
    table's 3 digits. The translational slip factor C_t = 1.99 (docs/noise.md) against Allen &
    Raabe's published fit (J. Aerosol Sci. 16, 57 (1985): 1.142, 0.558, 0.999), whose A2 is 5 %
    lower than the sigma = 1 Epstein limit the library imposes: agreement within 1.5 %. Gamma is
    the documented interpolation, f_t = 6 pi mu R/C_t and f_r = 8 pi mu R^3/C_r with C_r from
    docs/noise.md 1.5 (rewritten here from the docs: a second implementation), 3.09e6 /s: heavily
    damped (Q = omega/Gamma_perp = 0.71) but underdamped (Gamma_perp < 2 omega, 2 omega =
    4.38e6 /s). The model itself (rotational slip) is uncertain by ~10-20 % near Kn = 1 (docs)."""
    p = 760 * sc.torr
    m = 28.0134 * sc.atomic_mass
    R = PAPER.radius
    lam_crc = 17.9e-6 / p * math.sqrt(math.pi * sc.k * 300.0 / (2 * m))
    kn = noise.knudsen_number(PAPER, p, 300.0, "N2")
    assert kn == pytest.approx(lam_crc / R, rel=0.005)
    assert kn == pytest.approx(0.777, rel=0.001)
    ct_allen_raabe = 1 + kn * (1.142 + 0.558 * math.exp(-0.999 / kn))
    # docs/noise.md 1.5, sigma = 1
    delta = 1 + math.pi / 8
    a1, a3 = 1.142, 0.999
    a2 = 9 / (4 * delta) - a1
    b1 = 3 * a1
    b2 = 6 - b1
    b3 = min(a3, 1 / b2)
    ct = 1 + kn * (a1 + a2 * math.exp(-a3 / kn))
    cr = 1 + kn * (b1 + b2 * math.exp(-b3 / kn))
    assert ct == pytest.approx(1.99, abs=0.005) and cr == pytest.approx(4.87, abs=0.005)
    assert ct == pytest.approx(ct_allen_raabe, rel=0.015)
    mu = noise.gas_viscosity("N2", 300.0)
    f_t, f_r = 6 * math.pi * mu * R / ct, 8 * math.pi * mu * R**3 / cr
    g_perp = 2 * (f_t * R**2 + f_r) / PAPER.moment_of_inertia_perp
    g_par = 2 * f_r / PAPER.moment_of_inertia_axial
    g760 = noise.gas_damping_rates(PAPER, p, 300.0, "N2")
    np.testing.assert_allclose(g760, [g_perp, g_par], rtol=1e-9)
    assert g760[0] == pytest.approx(3.09e6, rel=0.005)
    assert 2.19e6 / g760[0] == pytest.approx(0.71, abs=0.01)
    assert g760[0] < 2 * 2.19e6


# ------------------------------------------------------------------------------------------
# shot noise
# ------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class _Toy:
    """Duck-typed particle with a chosen polarizability (alpha_x, alpha_z)."""

    polarizability: tuple
    moment_of_inertia_perp: float = 1e-31
    moment_of_inertia_axial: float = 3e-32

    @property
    def polarizability_anisotropy(self):
        return float((self.polarizability[1] - self.polarizability[0]).real)


def _rot(axis, angle):
    a = np.asarray(axis, float)
    K = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
    return np.eye(3) + math.sin(angle) * K + (1 - math.cos(angle)) * K @ K


def _far_field(khat, q):
    """Transverse far-field amplitude of a dipole q in directions khat (M,3)."""
    return q[None, :] - khat * (khat @ q)[:, None]


def _diffusion_by_angular_momentum_flux(particle, trap, n, e0, n_u=48, n_phi=96, h=1e-5):
    """Second route: angular momentum carried off by the scattered field (total J, orbital +
    spin, by rotating the far-field pattern on a direction grid) minus that brought in by the
    incident photon (its polarisation rotated), weighted with the dipole emission pattern."""
    k = 2 * math.pi / trap.wavelength
    xu, wu = np.polynomial.legendre.leggauss(n_u)
    phi = 2 * np.pi * np.arange(n_phi) / n_phi
    U, P = np.meshgrid(xu, phi, indexing="ij")
    S = np.sqrt(1 - U**2)
    khat = np.stack([S * np.cos(P), S * np.sin(P), U], -1).reshape(-1, 3)
    w = (wu[:, None] * (2 * np.pi / n_phi) * np.ones_like(P)).reshape(-1)
    E = e0 * np.array([math.cos(trap.ellipticity), 1j * math.sin(trap.ellipticity), 0])
    a_x, a_z = particle.polarizability
    n = np.asarray(n) / np.linalg.norm(n)
    alpha = a_x * np.eye(3) + (a_z - a_x) * np.outer(n, n)
    p = alpha @ E
    delta = []
    for e in np.eye(3):
        out = 0
        for sgn in (1, -1):
            R = _rot(e, sgn * h)
            rotated_pattern = _far_field(khat @ R, p) @ R.T  # R a(R^T k)
            rotated_input = _far_field(khat, alpha @ (R.T @ E))  # incident field rotated back
            out = out + sgn * (rotated_pattern + rotated_input)
        delta.append(out / (2 * h))
    rate_per_p2 = k**3 / (12 * math.pi * sc.epsilon_0 * sc.hbar)
    D = np.zeros((3, 3))
    for i in range(3):
        for j in range(3):
            integrand = np.sum(np.conj(delta[i]) * delta[j], axis=1).real
            D[i, j] = 0.5 * sc.hbar**2 * rate_per_p2 * 3 / (8 * math.pi) * (w @ integrand)
    return D


@pytest.mark.parametrize(
    "theta, n",
    [
        (0.0, (1, 0, 0)),
        (0.0, (0.8, 0.5, 0.33)),
        (math.pi / 8, (1, 0, 0)),
        (math.pi / 8, (0.3, -0.7, 0.64)),
        (0.7, (0.0, 0.2, 1.0)),
    ],
)
def test_shot_noise_diffusion_second_route(theta, n):
    trap = Trap(ellipticity=theta)
    e0 = trap.field_amplitude
    D = noise.shot_noise_diffusion(PAPER, trap, n)
    D2 = _diffusion_by_angular_momentum_flux(PAPER, trap, n, e0)
    np.testing.assert_allclose(D, D2, rtol=1e-7, atol=1e-9 * np.abs(D).max())


def test_shot_noise_needle_limit_is_photon_angular_momentum():
    # alpha_x = 0: the incident photon's spin does not couple; each scattered photon (a j = 1
    # dipole photon polarised along x) carries <J_y^2> = <J_z^2> = hbar^2, <J_x^2> = 0
    toy = _Toy((0.0, 3e-32))
    trap = Trap()
    D = noise.shot_noise_diffusion(toy, trap, (1, 0, 0))
    g = noise.photon_scattering_rate(toy, trap, (1, 0, 0))
    np.testing.assert_allclose(
        np.diag(D), [0, 0.5 * sc.hbar**2 * g, 0.5 * sc.hbar**2 * g], rtol=1e-12, atol=1e-70
    )


def test_shot_noise_vanishes_for_isotropic_polarizability():
    sphere = Spheroid(80e-9, 80e-9, 2000.0, 1.458)
    for n in [(1, 0, 0), (0.3, 0.4, 0.5), (0, 0, 1)]:
        D = noise.shot_noise_diffusion(sphere, Trap(ellipticity=0.5), n)
        assert np.abs(D).max() < 1e-12 * noise.shot_noise_diffusion(PAPER, Trap())[1, 1]
    toy = _Toy((3e-32 + 1e-34j, 3e-32 + 1e-34j))
    assert np.abs(noise.shot_noise_diffusion(toy, Trap(), (0.6, 0, 0.8))).max() == 0.0


def test_shot_noise_closed_forms_at_equilibrium():
    for theta in (0.0, 0.3, math.pi / 8):
        trap = Trap(ellipticity=theta)
        e0 = trap.field_amplitude
        a_x, a_z = PAPER.polarizability
        k = 2 * math.pi / trap.wavelength
        K = sc.hbar * k**3 / (24 * math.pi * sc.epsilon_0) * abs(a_z - a_x) ** 2 * e0**2
        D = noise.shot_noise_diffusion(PAPER, trap)
        np.testing.assert_allclose(
            D, np.diag([0, K * math.cos(theta) ** 2, K]), rtol=1e-12, atol=1e-12 * K
        )
        rate = noise.shot_noise_heating_rate(PAPER, trap)
        assert rate == pytest.approx(
            K * (1 + math.cos(theta) ** 2) / (PAPER.moment_of_inertia_perp * sc.k), rel=1e-12
        )
    # linear polarisation: (hbar^2/2) Gamma_sc (da/alpha_z)^2 per short axis
    g = noise.photon_scattering_rate(PAPER, Trap())
    D = noise.shot_noise_diffusion(PAPER, Trap())
    assert D[1, 1] == pytest.approx(0.5 * sc.hbar**2 * g * ((a_z - a_x) / a_z) ** 2, rel=1e-12)


@settings(max_examples=50, deadline=None)
@given(st.floats(-1, 1), st.floats(0, 2 * math.pi), st.floats(0.0, 0.78))
def test_shot_noise_matrix_properties(u, phi, theta):
    s = math.sqrt(1 - u * u)
    n = np.array([s * math.cos(phi), s * math.sin(phi), u])
    D = noise.shot_noise_diffusion(PAPER, Trap(ellipticity=theta), n)
    scale = noise.shot_noise_diffusion(PAPER, Trap())[1, 1]
    np.testing.assert_allclose(D, D.T, atol=1e-14 * scale)
    assert np.linalg.eigvalsh(D).min() > -1e-12 * scale
    assert abs(n @ D @ n) < 1e-12 * scale  # no spin diffusion for a symmetric top


def test_scattering_torque_closed_form():
    assert np.abs(noise.scattering_torque(PAPER, Trap(), (0.6, 0.0, 0.8))[:]).max() == 0.0
    th = math.pi / 8
    trap = Trap(ellipticity=th)
    a_x, a_z = PAPER.polarizability
    k = 2 * math.pi / trap.wavelength
    tau = noise.scattering_torque(PAPER, trap)
    ref = k**3 * (a_z - a_x) ** 2 * trap.field_amplitude**2 / (12 * math.pi * sc.epsilon_0)
    np.testing.assert_allclose(
        tau, [0, 0, ref * math.sin(th) * math.cos(th)], rtol=1e-12, atol=1e-12 * ref
    )


def test_effective_field_amplitude():
    assert noise.effective_field_amplitude(PAPER, Trap()) == Trap().field_amplitude
    t = Trap(angular_frequency=2.19e6)
    e0 = noise.effective_field_amplitude(PAPER, t)
    A = 0.25 * PAPER.polarizability_anisotropy * e0**2
    assert math.sqrt(2 * A / PAPER.moment_of_inertia_perp) == pytest.approx(2.19e6, rel=1e-12)


def test_heating_rate_by_langevin_simulation(rng):
    """Kicks <dL_i dL_j> = 2 D_ij dt on a small-angle librator raise <eps> at (D_yy+D_zz)/(I k_B):
    checks the factor-2 convention end to end (dimensionless units, I = omega = 1)."""
    trap = Trap(ellipticity=math.pi / 8)
    D = noise.shot_noise_diffusion(PAPER, trap)
    rate = noise.shot_noise_heating_rate(PAPER, trap)
    d = np.array([D[2, 2], D[1, 1]]) / D[2, 2]  # kicks about z drive n_y, about y drive n_z
    w2 = np.array([math.cos(2 * trap.ellipticity), math.cos(trap.ellipticity) ** 2])
    M, steps, dt = 20000, 400, 0.01
    q = np.zeros((M, 2))
    v = np.zeros((M, 2))
    for _ in range(steps):
        v += -w2 * q * dt + np.sqrt(2 * d * dt) * rng.standard_normal((M, 2))
        q += v * dt
    E = 0.5 * (v**2 + w2 * q**2).sum(1).mean()
    expected = d.sum() * steps * dt  # d<E>/dt = sum D_ii / I
    assert E == pytest.approx(expected, rel=0.03)
    # and the library's K/s number is the same statement in SI
    assert rate * PAPER.moment_of_inertia_perp * sc.k / D[2, 2] == pytest.approx(d.sum(), rel=1e-12)


def _depolarization_by_quadrature(a1, a2, a3):
    """L_1 of an ellipsoid with semi-axes (a1, a2, a3) from the general integral (Bohren &
    Huffman Eq. 5.34), L_j = (a1 a2 a3 / 2) int_0^inf dq / ((a_j^2 + q) f(q)),
    f = sqrt((q + a1^2)(q + a2^2)(q + a3^2)) -- not the prolate closed form the library uses."""
    from scipy.integrate import quad

    def f(q):
        return math.sqrt((q + a1**2) * (q + a2**2) * (q + a3**2))

    val, _ = quad(lambda q: 1 / ((a1**2 + q) * f(q)), 0, math.inf, epsrel=1e-12, limit=200)
    return a1 * a2 * a3 / 2 * val


def test_paper_shot_noise_numbers():
    """0.182 K/s (laser E0) and 0.1155 K/s (E0 consistent with omega = 2.19e6), by a second
    route from textbook pieces: the equivalent spheroid (2R, R, R) with depolarization factors by
    quadrature of the general ellipsoid integral, alpha_j = eps0 V (n^2 - 1)/(1 + L_j (n^2 - 1));
    the Rayleigh cross-section sigma = k^4 alpha_z^2/(6 pi eps0^2) (Jackson Eq. 9.24 per unit
    incident intensity) and the photon rate Gamma_sc = sigma I0/(hbar c k), with
    I0 = 2 P/(pi w0^2), w0 = lambda/(pi NA), E0^2 = 2 I0/(c eps0); each photon gives a
    mean-square kick hbar^2 (Delta alpha/alpha_z)^2 about each short axis (the j = 1 photon's
    hbar^2, reduced by the incident photon's share: docs/noise.md 2.1, checked there against the
    angular-momentum flux), so d<eps>/dt = hbar^2 Gamma_sc (Delta alpha/alpha_z)^2/(I_x k_B).
    With E0^2 = 4 A/Delta alpha, A = I_x omega^2/2, the I_x drops out of the second number."""
    R, n_idx = PAPER.radius, PAPER.refractive_index
    lam, P, NA = 1550e-9, 0.5, 0.45
    l_par = _depolarization_by_quadrature(2.0, 1.0, 1.0)  # L is scale-free: axes in units of R
    l_perp = _depolarization_by_quadrature(1.0, 2.0, 1.0)
    assert l_par + 2 * l_perp == pytest.approx(1.0, rel=1e-9)  # the sum rule
    V, chi_e = 4 / 3 * math.pi * 2 * R * R**2, n_idx**2 - 1
    a_perp = sc.epsilon_0 * V * chi_e / (1 + l_perp * chi_e)
    a_par = sc.epsilon_0 * V * chi_e / (1 + l_par * chi_e)
    np.testing.assert_allclose(PAPER.polarizability, [a_perp, a_par], rtol=1e-9)
    np.testing.assert_allclose([a_perp, a_par], [3.500e-32, 4.290e-32], rtol=1e-4)  # the docs
    k = 2 * math.pi / lam
    w0 = lam / (math.pi * NA)
    i0 = 2 * P / (math.pi * w0**2)
    sigma = k**4 * a_par**2 / (6 * math.pi * sc.epsilon_0**2)
    d_alpha = a_par - a_perp
    I_x = PAPER.moment_of_inertia_perp

    def rate(intensity):
        gamma_sc = sigma * intensity / (sc.hbar * sc.c * k)
        return sc.hbar**2 * gamma_sc * (d_alpha / a_par) ** 2 / (I_x * sc.k)

    e0_laser_sq = 2 * i0 / (sc.c * sc.epsilon_0)
    omega_laser = math.sqrt(2 * (d_alpha * e0_laser_sq / 4) / I_x)
    e0_omega_sq = 4 * (I_x * 2.19e6**2 / 2) / d_alpha
    r_laser = noise.shot_noise_heating_rate(PAPER, Trap())
    r_omega = noise.shot_noise_heating_rate(PAPER, Trap(angular_frequency=2.19e6))
    assert r_laser == pytest.approx(rate(i0), rel=1e-9)
    assert r_omega == pytest.approx(rate(sc.c * sc.epsilon_0 * e0_omega_sq / 2), rel=1e-9)
    assert r_omega / r_laser == pytest.approx((2.19e6 / omega_laser) ** 2, rel=1e-6)
    assert omega_laser == pytest.approx(2.75e6, rel=0.002)  # PHYSICS.md section 1
    assert r_laser == pytest.approx(0.182, rel=0.005)  # docs/noise.md table
    assert r_omega == pytest.approx(0.1155, rel=0.005)


# ------------------------------------------------------------------------------------------
# bad inputs
# ------------------------------------------------------------------------------------------


def test_bad_inputs():
    with pytest.raises(ValueError, match="pressure"):
        noise.gas_damping_rates(PAPER, -1.0, 300.0, "N2")
    with pytest.raises(ValueError, match="pressure"):
        noise.gas_damping_rates(PAPER, "3 m", 300.0, "N2")
    with pytest.raises(ValueError, match=r"gas='Xe'.*N2, air, He"):
        noise.gas_damping_rates(PAPER, 1.0, 300.0, "Xe")
    with pytest.raises(ValueError, match="gas"):
        noise.resolve_gas(-3.0)
    with pytest.raises(ValueError, match="gas"):
        noise.resolve_gas(None)
    with pytest.raises(ValueError, match="gas_temperature"):
        noise.gas_damping_rates(PAPER, 1.0, -5.0, "N2")
    with pytest.raises(ValueError, match="regime"):
        noise.gas_damping_rates(PAPER, 1.0, 300.0, "N2", regime="slip")
    with pytest.raises(ValueError, match="accommodation"):
        noise.gas_damping_rates(PAPER, 1.0, 300.0, "N2", accommodation=1.5)
    with pytest.raises(ValueError, match="viscosity"):
        noise.resolve_gas("N2", viscosity=-1.0)
    with pytest.raises(ValueError, match="n must"):
        noise.shot_noise_diffusion(PAPER, Trap(), (0, 0, 0))
    with pytest.raises(NotImplementedError, match="Dumbbell and Spheroid"):
        noise.gas_damping_rates(object(), 1.0, 300.0, "N2")


def test_zero_pressure_gives_zero_damping():
    assert noise.gas_damping_rates(PAPER, 0.0, 300.0, "N2") == (0.0, 0.0)
