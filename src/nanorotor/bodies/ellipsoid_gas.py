"""Free-molecular gas damping of a rotating triaxial ellipsoid: the rotational friction tensor.

Same kinetic model as the sphere of :func:`nanorotor.noise.sphere_friction_free_molecular`
(docs/noise.md Sec. 1.3): a Maxwellian gas at rest (number density n = p / k_B T, molecular mass
m, mean speed vbar), a fraction sigma (``accommodation``) of the incident molecules re-emitted
diffusely from a Maxwellian co-moving with the wall at the surface temperature (= gas
temperature), the rest reflected specularly; linear in the wall velocity u / vbar.

Element force law. A surface element with outward normal n moving at velocity u feels, per unit
area and to first order in u (the uniform pressure p integrates to zero over a closed surface),

    f(n, u) = -n m vbar [ c_n (u . n) n + c_t (u - (u . n) n) ],
    c_n = 1 - sigma/2 + sigma pi/8,      c_t = sigma / 4.

(Incident molecules, in the wall frame a Maxwellian drifting at -u: normal momentum flux
+(n m vbar/2) u_n, tangential (n m vbar/4) u_t, number flux n vbar/4 + n u_n/2; the specular
fraction doubles the incident normal momentum and returns the tangential; the diffuse fraction
gives back the tangential and recoils with the wall-temperature half-Maxwellian,
Phi m sqrt(pi k_B T / 2 m) = Phi m (pi/4) vbar per molecule. With u = v this integrates over a
sphere to Epstein's drag (4 pi/3) R^2 n m vbar (1 + sigma pi/8); see docs/bodies.md.)

Friction tensor. With u = w x r about the centre, u . n = w . (r x n), and the torque
tau = int r x f dA = -Xi w with

    Xi = n m vbar int [ (c_n - c_t) (r x n)(r x n)^T + c_t (|r|^2 1 - r r^T) ] dA   (kg m^2/s).

For a sphere r x n = 0 and Xi = c_t n m vbar (8 pi R^4 / 3) 1 = (2 pi/3) sigma R^4 n m vbar 1,
the free-molecular f_r of :func:`nanorotor.noise.sphere_friction`. For the ellipsoid
r = (a sin t cos f, b sin t sin f, c cos t), n dA = abc sin t g dt df with
g = (x/a^2, y/b^2, z/c^2); the integral is done by Gauss-Legendre in cos t times the trapezoid
rule in f (exponentially convergent: the integrand is analytic and periodic), doubled until two
successive results agree to 1e-11 (up to 512 x 1024 nodes: aspect ratios up to about 25:1;
more extreme shapes are refused with a ValueError). In the geometry frame Xi is diagonal (the
three symmetry planes); it is returned in the body frame of
:func:`nanorotor.bodies.ellipsoid` (``Xi_body = R Xi_geom R^T``, R = ``ellipsoid(...).rotation``).

Assumptions: convex body, so re-emitted molecules never hit it again (exact for an ellipsoid);
free-molecular regime (no gas-gas collisions near the body: Kn = lambda / a_max >> 1); surface at
the gas temperature; |w| a_max << vbar. Only the free-molecular regime is implemented: unlike
``sphere_friction`` there is no slip-corrected interpolation for the ellipsoid (no continuum or
transition-regime rotational resistance of an ellipsoid is in this package to interpolate to),
so a pressure with Kn < ``min_knudsen`` (default 10) is refused with a ValueError. At Kn = 10 the
sphere model's own interpolation lies 3.3 % (translation) and 0.03 % (rotation) below its
free-molecular value, which bounds the error of this model at the limit for a near-spherical body.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.polynomial.legendre import leggauss

from .. import constants as sc
from ..noise.gas import (
    _check_accommodation,
    _check_pressure,
    _check_temperature,
    mean_free_path,
    resolve_gas,
)
from ._checks import check_positive
from .ellipsoid import _semi_axes, ellipsoid

__all__ = [
    "DEFAULT_MIN_KNUDSEN",
    "element_force_coefficients",
    "ellipsoid_friction_tensor",
    "ellipsoid_gas_damping",
    "ellipsoid_gas_diffusion",
]

#: Smallest Knudsen number lambda / a_max accepted by :func:`ellipsoid_friction_tensor`.
DEFAULT_MIN_KNUDSEN = 10.0

_QUAD_RTOL = 1e-11
_QUAD_START = 16  # Gauss-Legendre nodes in cos(theta); twice as many trapezoid nodes in phi
_QUAD_MAX = 512


def element_force_coefficients(accommodation: float = 1.0) -> tuple[float, float]:
    """(c_n, c_t) of the element force law f = -n m vbar [c_n u_n n + c_t u_t] (dimensionless):
    c_n = 1 - sigma/2 + sigma pi/8, c_t = sigma/4."""
    s = _check_accommodation(accommodation)
    return 1.0 - 0.5 * s + s * math.pi / 8.0, 0.25 * s


def _surface_nodes(axes: tuple[float, float, float], n_t: int):
    """Quadrature nodes on the ellipsoid: points r (N, 3), unit outward normals (N, 3) and area
    weights dA (N,), with sum(dA) -> surface area, for n_t Gauss-Legendre nodes in cos(theta)
    and 2 n_t trapezoid nodes in phi."""
    a, b, c = axes
    t, wt = leggauss(n_t)
    n_f = 2 * n_t
    f = 2.0 * np.pi * np.arange(n_f) / n_f
    s = np.sqrt(1.0 - t * t)
    unit = np.stack(
        [
            np.outer(s, np.cos(f)),
            np.outer(s, np.sin(f)),
            np.outer(t, np.ones(n_f)),
        ],
        axis=-1,
    ).reshape(-1, 3)
    r = unit * np.array([a, b, c])
    g = r / np.array([a * a, b * b, c * c])
    gn = np.linalg.norm(g, axis=1)
    weights = (np.outer(wt, np.full(n_f, 2.0 * np.pi / n_f)).ravel()) * (a * b * c) * gn
    return r, g / gn[:, None], weights


def _tensors_at(axes, c_n: float, c_t: float, n_t: int) -> tuple[np.ndarray, np.ndarray]:
    r, n, w = _surface_nodes(axes, n_t)
    rxn = np.cross(r, n)
    rr = (w[:, None] * r).T @ r
    rot = (c_n - c_t) * ((w[:, None] * rxn).T @ rxn) + c_t * (np.trace(rr) * np.eye(3) - rr)
    nn = (w[:, None] * n).T @ n
    trans = (c_n - c_t) * nn + c_t * w.sum() * np.eye(3)
    return rot, trans


def _reduced_tensors(axes, accommodation: float = 1.0) -> tuple[np.ndarray, np.ndarray]:
    """(Xi / (n m vbar), K / (n m vbar)) in the geometry frame: the rotational friction integral
    (length^4) and the translational one (F = -K v; length^2), converged in the node count."""
    c_n, c_t = element_force_coefficients(accommodation)
    n_t = _QUAD_START
    prev = _tensors_at(axes, c_n, c_t, n_t)
    while True:
        n_t *= 2
        cur = _tensors_at(axes, c_n, c_t, n_t)
        err = max(np.max(np.abs(cur[k] - prev[k])) / np.max(np.abs(cur[k])) for k in range(2))
        if err <= _QUAD_RTOL:
            return cur
        if n_t >= _QUAD_MAX:
            raise ValueError(
                f"semi_axes={tuple(axes)!r}: the surface quadrature did not converge "
                f"(relative change {err:.1e} at {n_t} x {2 * n_t} nodes); the aspect ratio "
                f"{max(axes) / min(axes):.3g} is too extreme"
            )
        prev = cur


def _nmv(pressure: float, temperature: float, molecular_mass: float) -> float:
    """n m vbar = p sqrt(8 m / (pi k_B T)) (kg m^-2 s^-1)."""
    return pressure * math.sqrt(8.0 * molecular_mass / (math.pi * sc.k * temperature))


def _check_regime(axes, p, T, g, viscosity, min_knudsen) -> None:
    min_knudsen = float(min_knudsen)
    if not (math.isfinite(min_knudsen) and min_knudsen >= 0):
        raise ValueError(f"min_knudsen must be a finite number >= 0, got {min_knudsen!r}")
    if min_knudsen == 0.0 or p == 0.0:
        return
    if g.law is None and viscosity is None:
        raise ValueError(
            f"gas {g.name!r} has no viscosity law, so the Knudsen number of the free-molecular "
            f"ellipsoid model cannot be checked: pass viscosity=... (Pa s), or min_knudsen=0 to "
            f"skip the check"
        )
    lam = mean_free_path(p, T, g, viscosity)
    kn = lam / max(axes)
    if kn < min_knudsen:
        raise ValueError(
            f"pressure={p!r} Pa is outside the free-molecular regime of the ellipsoid gas model: "
            f"Knudsen number lambda/a_max = {lam:.3g} m / {max(axes):.3g} m = {kn:.3g} < "
            f"min_knudsen = {min_knudsen:g}; only the free-molecular result is implemented for "
            f"ellipsoids (lower the pressure, or pass a smaller min_knudsen knowingly)"
        )


def ellipsoid_friction_tensor(
    semi_axes,
    pressure: float,
    gas_temperature: float = 300.0,
    gas="N2",
    *,
    accommodation: float = 1.0,
    viscosity: float | None = None,
    min_knudsen: float = DEFAULT_MIN_KNUDSEN,
) -> np.ndarray:
    """Free-molecular rotational friction tensor Xi (kg m^2/s), ``tau = -Xi w``, of an ellipsoid
    with semi-axes (a1, a2, a3) (m) along geometry x, y, z, rotating about its centre; returned
    in the body frame of :func:`nanorotor.bodies.ellipsoid` (axes ordered I_x >= I_y >= I_z),
    where it is diagonal.

    ``pressure`` (Pa), ``gas_temperature`` (K; also the surface temperature), ``gas`` and
    ``accommodation`` (fraction sigma of diffuse re-emission, in (0, 1]) as for
    :func:`nanorotor.noise.sphere_friction`. Raises ValueError when Kn = lambda / max(semi_axes)
    < ``min_knudsen`` (the mean free path lambda needs the gas viscosity: a gas given by its mass
    only needs ``viscosity=`` or ``min_knudsen=0``). For a = b = c it equals f_r 1 with f_r the
    free-molecular rotational friction of ``sphere_friction``.
    """
    axes = _semi_axes(semi_axes)
    p = _check_pressure(pressure)
    T = _check_temperature(gas_temperature)
    g = resolve_gas(gas)
    sigma = _check_accommodation(accommodation)
    if viscosity is not None:
        check_positive("viscosity", viscosity, "Pa s")
    _check_regime(axes, p, T, g, viscosity, min_knudsen)
    scale = max(axes)
    reduced, _ = _reduced_tensors(tuple(x / scale for x in axes), sigma)
    xi_geom = _nmv(p, T, g.molecular_mass) * scale**4 * reduced
    xi_geom = np.diag(np.diag(xi_geom))  # off-diagonals vanish by symmetry (quadrature: ~1e-17)
    rot = np.asarray(ellipsoid(axes, 1.0).rotation, dtype=float)
    return rot @ xi_geom @ rot.T


def ellipsoid_gas_damping(
    semi_axes, density: float, pressure: float, *args, **kwargs
) -> np.ndarray:
    """Body-frame damping matrix G = Xi_body I^-1 (1/s), ``dL/dt = -G L``; it is diagonal, with
    (Gamma_x, Gamma_y, Gamma_z) = Xi_kk / I_k on the diagonal (the convention of
    :func:`nanorotor.bodies.cluster_gas_damping`). ``density`` in kg/m^3; the rest as for
    :func:`ellipsoid_friction_tensor`."""
    moments = np.asarray(ellipsoid(semi_axes, density).moments_of_inertia)
    xi = ellipsoid_friction_tensor(semi_axes, pressure, *args, **kwargs)
    return xi / moments[None, :]


def ellipsoid_gas_diffusion(
    semi_axes, pressure: float, gas_temperature: float = 300.0, *args, **kwargs
) -> np.ndarray:
    """Body-frame torque-noise matrix D = k_B T_gas Xi (kg^2 m^4 s^-3), ``<dL_i dL_j> = 2 D_ij
    dt`` (fluctuation-dissipation, as :func:`nanorotor.bodies.cluster_gas_diffusion`)."""
    T = _check_temperature(gas_temperature)
    xi = ellipsoid_friction_tensor(semi_axes, pressure, T, *args, **kwargs)
    return sc.k * T * xi
