"""Free-molecular gas damping of an ellipsoid (nanorotor.bodies.ellipsoid_gas), by second routes.

Routes: the sphere's own formulas in nanorotor.noise (rotation: sphere_friction's f_r; translation:
Epstein's drag from the same element force law), elementary closed forms for spheroids (1-D
integrals done analytically), Carlson's closed form of the surface area, and an independent
test-particle Monte-Carlo simulation of molecules hitting the rotating ellipsoid (exact collision
kinematics, no linearisation of the element law).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import constants as sc
from scipy.special import elliprg

from nanorotor.bodies import (
    ellipsoid,
    ellipsoid_friction_tensor,
    ellipsoid_gas_damping,
    ellipsoid_gas_diffusion,
)
from nanorotor.bodies import ellipsoid_gas as eg
from nanorotor.noise import mean_free_path, sphere_friction
from nanorotor.noise.gas import sphere_friction_free_molecular

NMV_REDUCED = math.sqrt(8.0 / math.pi)  # n m vbar with n = m = k_B T / m = 1


def _nmv(p, T, gas="N2"):
    from nanorotor.noise.gas import resolve_gas

    m = resolve_gas(gas).molecular_mass
    return p * math.sqrt(8.0 * m / (math.pi * sc.k * T))


# ------------------------------------------------------------------------------------------
# (1) a = b = c: sphere_friction's free-molecular rotational friction
# ------------------------------------------------------------------------------------------


@pytest.mark.parametrize("sigma", [1.0, 0.5, 0.2])
@pytest.mark.parametrize(
    ("radius", "pressure", "temperature", "gas"),
    [(85e-9, 1e-3, 300.0, "N2"), (50e-9, 10.0, 77.0, "He"), (200e-9, 1.0, 450.0, "air")],
)
def test_sphere_is_sphere_friction(sigma, radius, pressure, temperature, gas):
    xi = ellipsoid_friction_tensor((radius,) * 3, pressure, temperature, gas, accommodation=sigma)
    _, f_r = sphere_friction(
        radius, pressure, temperature, gas, regime="free_molecular", accommodation=sigma
    )
    assert np.allclose(np.diag(xi), f_r, rtol=1e-12, atol=0)
    assert np.max(np.abs(xi - np.diag(np.diag(xi)))) <= 1e-14 * f_r


def test_sphere_quadrature_off_diagonals_vanish():
    # the geometry-frame integral itself, before the diagonal is taken
    rot, trans = eg._reduced_tensors((1.0, 1.0, 1.0), 0.7)
    assert np.allclose(rot, rot[0, 0] * np.eye(3), rtol=0, atol=1e-13 * rot[0, 0])
    assert np.allclose(trans, trans[0, 0] * np.eye(3), rtol=0, atol=1e-13 * trans[0, 0])


# ------------------------------------------------------------------------------------------
# (2) the element force law integrated for translation: Epstein's drag
# ------------------------------------------------------------------------------------------


@pytest.mark.parametrize("sigma", [1.0, 0.5, 0.1])
def test_element_law_gives_epstein_drag(sigma):
    R, p, T = 85e-9, 0.1, 300.0
    _, trans = eg._reduced_tensors((1.0, 1.0, 1.0), sigma)
    f_t, _ = sphere_friction_free_molecular(R, p, T, "N2", sigma)
    assert np.allclose(np.diag(trans) * _nmv(p, T) * R**2, f_t, rtol=1e-12, atol=0)


def test_element_force_coefficients():
    c_n, c_t = eg.element_force_coefficients(1.0)
    assert c_n == pytest.approx(0.5 + math.pi / 8, rel=1e-15)
    assert c_t == 0.25
    # Epstein's delta from the element law: c_n / 3 + 2 c_t / 3 = (1 + sigma pi/8) / 3
    for s in (1.0, 0.3):
        c_n, c_t = eg.element_force_coefficients(s)
        assert (c_n + 2 * c_t) == pytest.approx(1 + s * math.pi / 8, rel=1e-15)
    with pytest.raises(ValueError, match="accommodation"):
        eg.element_force_coefficients(0.0)


# ------------------------------------------------------------------------------------------
# spheroids: elementary closed forms
# ------------------------------------------------------------------------------------------


def _spheroid_j(k):
    """J1 = int (1-t^2) sqrt(1-k t^2), J2 = int t^2 sqrt(1-k t^2), J3 = int (1-t^2) t^2 /
    sqrt(1-k t^2), all over t in [-1, 1]; k = 1 - a^2/c^2 (prolate k > 0, oblate k < 0)."""
    if k > 0:
        e, s = math.sqrt(k), math.sqrt(1 - k)
        A = math.asin(e)
        j1 = (e * s * (2 * k + 1) + (4 * k - 1) * A) / (4 * e**3)
        j2 = s + A / e - j1
        j3 = (-2 * e**3 * s + 4 * k * A + 3 * e * s - 3 * A) / (4 * e**5)
    else:
        q = math.sqrt(-k)
        s, A = math.sqrt(1 + q * q), math.asinh(q)
        j1 = (q * s * (2 * q * q - 1) + (4 * q * q + 1) * A) / (4 * q**3)
        j2 = (2 * q**3 * s + q * s - A) / (4 * q**3)
        j3 = (2 * q**3 * s - 4 * q * q * A + 3 * q * s - 3 * A) / (4 * q**5)
    return j1, j2, j3


def _spheroid_closed_form(a, c, sigma):
    """(Xi_xx = Xi_yy, Xi_zz) / (n m vbar) of the spheroid (a, a, c), symmetry axis z:
    Xi_zz = c_t int rho^2 dA = c_t 2 pi a^3 c J1,
    Xi_xx = (c_n - c_t) pi a^5 c^3 (1/c^2 - 1/a^2)^2 J3 + c_t (pi a^3 c J1 + 2 pi a c^3 J2)
    (dA = 2 pi a c sqrt(1 - k t^2) dt, z = c t; (r x n)_x = y z (1/c^2 - 1/a^2) / |g|)."""
    c_n, c_t = eg.element_force_coefficients(sigma)
    j1, j2, j3 = _spheroid_j(1.0 - a * a / (c * c))
    xzz = c_t * 2 * math.pi * a**3 * c * j1
    xxx = (c_n - c_t) * math.pi * a**5 * c**3 * (1 / c**2 - 1 / a**2) ** 2 * j3 + c_t * (
        math.pi * a**3 * c * j1 + 2 * math.pi * a * c**3 * j2
    )
    return xxx, xzz


@pytest.mark.parametrize("sigma", [1.0, 0.4])
@pytest.mark.parametrize(("a", "c"), [(0.5, 1.0), (0.2, 1.0), (1.0, 0.4), (1.0, 0.1), (1.0, 0.95)])
def test_spheroid_closed_form(a, c, sigma):
    rot, _ = eg._reduced_tensors((a, a, c), sigma)
    xxx, xzz = _spheroid_closed_form(a, c, sigma)
    assert np.allclose(np.diag(rot), [xxx, xxx, xzz], rtol=1e-12, atol=0)


def test_spheroid_body_frame():
    """Public API, SI: the prolate (a, a, c > a) has its symmetry axis along body z (smallest
    moment), the oblate (a, a, c < a) along body x (largest moment)."""
    p, T = 1e-2, 300.0
    nmv = _nmv(p, T)
    for a, c, k in ((60e-9, 150e-9, 2), (150e-9, 60e-9, 0)):
        xi = ellipsoid_friction_tensor((a, a, c), p, T)
        xxx, xzz = _spheroid_closed_form(a / 150e-9, c / 150e-9, 1.0)
        want = np.full(3, xxx)
        want[k] = xzz
        assert np.allclose(np.diag(xi), want * nmv * 150e-9**4, rtol=1e-12, atol=0)
        assert np.count_nonzero(xi - np.diag(np.diag(xi))) == 0


# ------------------------------------------------------------------------------------------
# triaxial: geometry, frame, quadrature convergence
# ------------------------------------------------------------------------------------------


@pytest.mark.parametrize("axes", [(1.0, 0.7, 0.4), (1.0, 0.2, 0.1), (0.3, 1.0, 0.6)])
def test_quadrature_area_is_carlson(axes):
    _, n, w = eg._surface_nodes(axes, 256)
    a = np.array(axes)
    area = 4 * math.pi * a.prod() * float(elliprg(*(1 / a**2)))
    assert w.sum() == pytest.approx(area, rel=1e-12)
    # the translational tensor's trace is (c_n + 2 c_t) * area
    _, trans = eg._reduced_tensors(axes, 1.0)
    c_n, c_t = eg.element_force_coefficients(1.0)
    assert np.trace(trans) == pytest.approx((c_n + 2 * c_t) * area, rel=1e-12)


def test_quadrature_converged():
    axes = (1.0, 0.6, 0.3)
    rot, _ = eg._reduced_tensors(axes, 1.0)
    c_n, c_t = eg.element_force_coefficients(1.0)
    finer, _ = eg._tensors_at(axes, c_n, c_t, 512)
    assert np.allclose(rot, finer, rtol=0, atol=1e-12 * np.max(rot))


def test_triaxial_body_frame_and_damping():
    axes = (90e-9, 150e-9, 60e-9)  # unsorted: longest along geometry y
    p, T, rho = 1e-3, 300.0, 2200.0
    xi = ellipsoid_friction_tensor(axes, p, T)
    body = ellipsoid(axes, rho)
    rot_geom, _ = eg._reduced_tensors(tuple(x / 150e-9 for x in axes), 1.0)
    r = np.asarray(body.rotation)
    want = r @ (rot_geom * _nmv(p, T) * 150e-9**4) @ r.T
    assert np.allclose(xi, want, rtol=0, atol=1e-12 * np.max(xi))
    # body z is the long axis (geometry y), body x the geometry z axis (largest moment)
    assert np.allclose(np.abs(np.asarray(body.rotation)), [[0, 0, 1], [1, 0, 0], [0, 1, 0]])
    assert xi[2, 2] == pytest.approx(rot_geom[1, 1] * _nmv(p, T) * 150e-9**4, rel=1e-12)
    g = ellipsoid_gas_damping(axes, rho, p, T)
    assert np.allclose(np.diag(g), np.diag(xi) / np.array(body.moments_of_inertia), rtol=1e-14)
    assert np.count_nonzero(g - np.diag(np.diag(g))) == 0
    d = ellipsoid_gas_diffusion(axes, p, T)
    assert np.allclose(d, sc.k * T * xi, rtol=1e-14, atol=0)


def test_sphere_damping_is_spinning_rotor_gauge():
    """Gamma = 10 sigma p / (pi rho R vbar) (Fremerey 1985) for a solid sphere."""
    R, rho, p, T = 85e-9, 1850.0, 1e-2, 300.0
    vbar = math.sqrt(8 * sc.k * T / (math.pi * 28.0134 * sc.atomic_mass))
    g = ellipsoid_gas_damping((R, R, R), rho, p, T, accommodation=0.8)
    assert np.allclose(np.diag(g), 10 * 0.8 * p / (math.pi * rho * R * vbar), rtol=1e-12)


# ------------------------------------------------------------------------------------------
# (3) independent route: test-particle Monte Carlo of the rotating ellipsoid
# ------------------------------------------------------------------------------------------


def _mc_friction(axes, sigma, n_samples, seed, eps=0.02, chunk=100_000):
    """Xi / (n m vbar) and its standard error by direct simulation, units n = m = k_B T/m = 1.

    Surface points uniform in area (rejection from the isotropic map, acceptance |g| / max|g|),
    total area from Carlson's R_G; gas velocities c from the Maxwellian at rest; the wall at r
    moves at u = w x r (|u| <= eps sqrt(k_B T/m)); a molecule hits if (c - u) . n < 0, at rate
    |(c - u) . n| per unit area; with probability sigma it is re-emitted from the half-range flux
    Maxwellian of the wall (normal speed sqrt(-2 ln U), Gaussian tangential components, relative
    to the wall), else reflected specularly. The torque is r x (c_in - c_out) x rate; the
    friction column k is -(tau(+w e_k) - tau(-w e_k)) / (2 w) with common random numbers, which
    cancels the zero-order thermal noise and all even orders in w.
    """
    a = np.asarray(axes, float)
    rng = np.random.default_rng(seed)
    area = 4 * math.pi * a.prod() * float(elliprg(*(1 / a**2)))
    g_max = 1.0 / a.min()
    w_mag = eps / a.max()
    total = np.zeros((3, 3))
    total_sq = np.zeros((3, 3))
    done = 0
    while done < n_samples:
        m = min(chunk, n_samples - done)
        pts, got = [], 0
        while got < m:
            s = rng.standard_normal((2 * m, 3))
            s /= np.linalg.norm(s, axis=1)[:, None]
            keep = rng.random(2 * m) < np.linalg.norm(s / a, axis=1) / g_max
            pts.append(s[keep] * a)
            got += int(keep.sum())
        r = np.concatenate(pts)[:m]
        nrm = r / a**2
        nrm /= np.linalg.norm(nrm, axis=1)[:, None]
        c = rng.standard_normal((m, 3))
        diffuse = rng.random(m) < sigma
        emit = rng.standard_normal((m, 3))
        emit -= np.sum(emit * nrm, axis=1)[:, None] * nrm
        emit += np.sqrt(-2 * np.log1p(-rng.random(m)))[:, None] * nrm
        for k in range(3):
            w = np.zeros(3)
            w[k] = w_mag
            torques = []
            for sign in (1.0, -1.0):
                cp = c - np.cross(sign * w, r)
                cn = np.sum(cp * nrm, axis=1)
                out = np.where(diffuse[:, None], emit, cp - 2 * cn[:, None] * nrm)
                rate = np.where(cn < 0, -cn, 0.0)
                torques.append(np.cross(r, (cp - out) * rate[:, None]))
            col = -(torques[0] - torques[1]) / (2 * w_mag)
            total[:, k] += col.sum(axis=0)
            total_sq[:, k] += (col**2).sum(axis=0)
        done += m
    mean = total / n_samples
    se = np.sqrt((total_sq / n_samples - mean**2) / n_samples)
    return area * mean / NMV_REDUCED, area * se / NMV_REDUCED


@pytest.mark.parametrize(("sigma", "seed"), [(1.0, 11), (0.5, 12)])
def test_monte_carlo_triaxial(sigma, seed):
    axes = (1.0, 0.7, 0.4)
    mc, se = _mc_friction(axes, sigma, 300_000, seed)
    quad, _ = eg._reduced_tensors(axes, sigma)
    rel_se = np.diag(se) / np.diag(mc)
    assert np.all(rel_se < 0.006)  # the run resolves Xi to better than 0.6 %
    z = (np.diag(mc) - np.diag(quad)) / np.diag(se)
    assert np.all(np.abs(z) < 4.0), (np.diag(mc), np.diag(quad), z)
    off = ~np.eye(3, dtype=bool)
    assert np.all(np.abs(mc[off]) < 4.0 * se[off])
    # the anisotropy itself is resolved: Xi_yy / Xi_xx differs from 1 by far more than the noise
    assert abs(mc[1, 1] / mc[0, 0] - 1) > 50 * rel_se.max()


# ------------------------------------------------------------------------------------------
# regime and bad input
# ------------------------------------------------------------------------------------------


def test_regime_limit():
    axes = (150e-9, 90e-9, 60e-9)
    p_limit = mean_free_path(1.0, 300.0, "N2") / (10.0 * 150e-9)  # Kn = 10 at this pressure
    ellipsoid_friction_tensor(axes, 0.99 * p_limit)
    with pytest.raises(ValueError, match=r"pressure=.*Knudsen number.*min_knudsen = 10"):
        ellipsoid_friction_tensor(axes, 1.01 * p_limit)
    with pytest.raises(ValueError, match="Knudsen"):
        ellipsoid_friction_tensor(axes, 1e5)
    # a smaller limit, knowingly: linear in p
    x1 = ellipsoid_friction_tensor(axes, 1e5, min_knudsen=0.1)
    x0 = ellipsoid_friction_tensor(axes, 1.0)
    assert np.allclose(x1, 1e5 * x0, rtol=1e-12, atol=0)
    assert np.all(ellipsoid_friction_tensor(axes, 0.0) == 0.0)


def test_gas_by_mass_needs_viscosity_for_the_regime_check():
    axes = (150e-9, 90e-9, 60e-9)
    with pytest.raises(ValueError, match="viscosity"):
        ellipsoid_friction_tensor(axes, 1e-3, 300.0, "28.0134 u")
    by_mass = ellipsoid_friction_tensor(axes, 1e-3, 300.0, "28.0134 u", min_knudsen=0)
    with_mu = ellipsoid_friction_tensor(axes, 1e-3, 300.0, "28.0134 u", viscosity=1.79e-5)
    named = ellipsoid_friction_tensor(axes, 1e-3, 300.0, "N2")
    assert np.allclose(by_mass, named, rtol=1e-12, atol=0)
    assert np.allclose(with_mu, named, rtol=1e-12, atol=0)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"semi_axes": (1e-7, 0.0, 1e-7)}, "semi_axes"),
        ({"semi_axes": (1e-7, 1e-7)}, "semi_axes"),
        ({"pressure": -1.0}, "pressure"),
        ({"gas_temperature": 0.0}, "gas_temperature"),
        ({"accommodation": 1.5}, "accommodation"),
        ({"gas": "Xe?"}, "gas"),
        ({"min_knudsen": -1.0}, "min_knudsen"),
    ],
)
def test_bad_input(kwargs, match):
    args = {"semi_axes": (1.5e-7, 9e-8, 6e-8), "pressure": 1e-3} | kwargs
    with pytest.raises(ValueError, match=match):
        ellipsoid_friction_tensor(**args)


def test_extreme_aspect_ratio_refused():
    with pytest.raises(ValueError, match="did not converge"):
        eg._reduced_tensors((1.0, 1.0, 0.004), 1.0)


# --------------------------------------------------------------------------------------------
# the symmetric-top spheroid (shape = "spheroid") uses this model
# --------------------------------------------------------------------------------------------


def test_spheroid_gas_damping_is_the_ellipsoid_model():
    """nanorotor.noise.gas_damping_rates of a Spheroid (a, b, b) = the ellipsoid model's body-
    frame rates (Gamma_x = Gamma_y = Gamma_perp, Gamma_z = Gamma_par), diffusion included."""
    from nanorotor.noise import gas_damping_rates, gas_diffusion
    from nanorotor.particle import Spheroid

    p = 0.133  # Pa (1e-3 Torr)
    for a, b in ((170e-9, 85e-9), (300e-9, 60e-9), (90e-9, 90e-9)):
        sph = Spheroid(a, b, 2000.0)
        g_perp, g_par = gas_damping_rates(sph, p, 300.0, "N2")
        G = ellipsoid_gas_damping((a, b, b), 2000.0, p, 300.0, "N2")
        assert g_perp == pytest.approx(G[0, 0], rel=1e-12)
        assert g_perp == pytest.approx(G[1, 1], rel=1e-10)
        assert g_par == pytest.approx(G[2, 2], rel=1e-12)
        d_perp, d_par = gas_diffusion(sph, p, 300.0, "N2")
        assert d_perp == pytest.approx(g_perp * sph.moment_of_inertia_perp * sc.k * 300.0)
        assert d_par == pytest.approx(g_par * sph.moment_of_inertia_axial * sc.k * 300.0)
    assert gas_damping_rates(Spheroid(170e-9, 85e-9, 2000.0), 0.0) == (0.0, 0.0)


def test_spheroid_gas_damping_refused_outside_the_free_molecular_regime():
    from nanorotor.config import ConfigError, parse_config
    from nanorotor.noise import gas_damping_rates
    from nanorotor.particle import Spheroid

    sph = Spheroid(170e-9, 85e-9, 2000.0)
    with pytest.raises(ValueError, match="free-molecular.*Knudsen"):
        gas_damping_rates(sph, 101325.0, 300.0, "N2")
    with pytest.raises(ValueError, match="free-molecular regime"):
        gas_damping_rates(sph, 1.0, 300.0, "N2", regime="continuum")
    # asked for knowingly: the free-molecular model at any pressure
    g = gas_damping_rates(sph, 101325.0, 300.0, "N2", regime="free_molecular")
    assert g[0] == pytest.approx(gas_damping_rates(sph, 1.0)[0] * 101325.0, rel=1e-9)
    data = {
        "particle": {"shape": "spheroid", "semi_axis_long": 170e-9, "semi_axis_short": 85e-9},
        "trap": {"angular_frequency": 2.19e6},
        "environment": {"pressure": "760 Torr"},
    }
    with pytest.raises(ConfigError, match=r"environment\.pressure.*free-molecular"):
        parse_config(data)


def test_spheroid_run_at_pressure_completes(tmp_path):
    """shape = "spheroid" at a nonzero pressure runs (it ended in NotImplementedError)."""
    import xarray as xr

    from nanorotor.config import parse_config
    from nanorotor.ensemble import run_ensemble

    cfg = parse_config(
        {
            "particle": {"shape": "spheroid", "semi_axis_long": 170e-9, "semi_axis_short": 85e-9},
            "trap": {"angular_frequency": 2.19e6},
            "environment": {"pressure": "1e-3 Torr"},
            "run": {"trajectories": 4, "duration": "20 us"},
        }
    )
    out = run_ensemble(cfg, tmp_path / "r.nc", workers=1)
    with xr.open_dataset(out, engine="h5netcdf") as ds:
        assert np.all(np.isfinite(ds["energy"].values))
        assert ds["energy"].shape[0] == 4
    g_perp, g_par = cfg.system().gas_damping
    assert g_perp > 0 and g_par > 0
