"""Gas damping and diffusion of the rotation (docs/noise.md, Sec. 1).

Conventions (damping rates, diffusion coefficients): see :mod:`nanorotor.noise`.

Gas model of the dumbbell: two spheres of radius R at +-R on the symmetry axis, each with its own
translational friction f_t (kg/s) and rotational friction f_r (kg m^2/s); no shadowing between the
spheres (free-molecular regime) and no hydrodynamic interaction (continuum regime). Then

    Gamma_perp = 2 (f_t R^2 + f_r) / I_x,      Gamma_par = 2 f_r / I_z.

Free-molecular (Kn >> 1, diffuse re-emission with accommodation sigma at T_surface = T_gas):
    f_t = (4 pi / 3) R^2 n m vbar (1 + sigma pi / 8)       (Epstein 1924)
    f_r = (2 pi / 3) R^4 n m vbar sigma                    (e.g. Fremerey 1982; Cavalleri 2010)
with n m vbar = p sqrt(8 m / (pi k_B T)).
Continuum (Kn << 1): f_t = 6 pi mu R (Stokes), f_r = 8 pi mu R^3 (Kirchhoff/Lamb).
Transition: f_t = 6 pi mu R / C_t(Kn), f_r = 8 pi mu R^3 / C_r(Kn),
    C(Kn) = 1 + Kn (A1 + A2 exp(-A3 / Kn)),   Kn = lambda / R,
with A1, A3 of Allen & Raabe (1985) and A2 fixed so that Kn -> inf reproduces the free-molecular
values above exactly (translation: A1 + A2 = 9 / (4 delta); rotation: B1 = 3 A1 from Basset's
first-order slip theory, B1 + B2 = 6 / sigma).

Gas model of the spheroid (semi-axes a, b, b): the free-molecular rotational friction of an
ellipsoid with two equal semi-axes, integrated over its surface
(:func:`nanorotor.bodies.ellipsoid_friction_tensor`, the same kinetic model as the sphere's
free-molecular f_t, f_r above); Gamma_perp = Xi_perp / I_x, Gamma_par = Xi_par / I_z. No
continuum or transition-regime resistance of a spheroid is implemented, so a pressure with
lambda / a < 10 (the ellipsoid model's ``min_knudsen``) is refused, as is ``regime="continuum"``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .. import constants as sc
from ..particle import Dumbbell, Spheroid
from ..units import to_si

# --------------------------------------------------------------------------------------------
# gases
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Gas:
    """A gas: molecular mass (kg) and an optional viscosity law mu(T) (Pa s).

    ``law`` is "sutherland" (mu = mu_ref (T/T_ref)^{3/2} (T_ref + S)/(T + S)), "power"
    (mu = mu_ref (T/T_ref)^omega, with ``exponent`` = omega), "constant" (mu = mu_ref), or None
    (viscosity unknown: only free-molecular quantities can be computed).
    """

    name: str
    molecular_mass: float
    law: str | None = None
    mu_ref: float | None = None
    t_ref: float | None = None
    sutherland: float | None = None
    exponent: float | None = None
    source: str = ""

    def viscosity(self, temperature: float) -> float:
        """Dynamic viscosity mu(T) (Pa s)."""
        T = _check_temperature(temperature)
        if self.law is None:
            raise ValueError(
                f"viscosity of gas {self.name!r} is unknown: pass viscosity=... (Pa s) or use a "
                f"named gas ({', '.join(GASES)})"
            )
        if self.law == "constant":
            return float(self.mu_ref)
        if self.law == "sutherland":
            tr, s = self.t_ref, self.sutherland
            return self.mu_ref * (T / tr) ** 1.5 * (tr + s) / (T + s)
        if self.law == "power":
            return self.mu_ref * (T / self.t_ref) ** self.exponent
        raise ValueError(f"unknown viscosity law {self.law!r}")


_U = sc.atomic_mass

#: Named gases. Sutherland constants: F. M. White, *Viscous Fluid Flow*, 3rd ed. (McGraw-Hill
#: 2006), Table 1-2 (fits within ~2 % over ~170-1900 K for air, ~100-1500 K for N2). Helium: the
#: power law of G. A. Bird, *Molecular Gas Dynamics and the Direct Simulation of Gas Flows*
#: (Oxford 1994), Appendix A (mu_ref at 273 K, viscosity index omega = 0.66). Masses: IUPAC
#: atomic weights (N2 = 2 x 14.0067, He = 4.002602); dry air 28.9644 g/mol (U.S. Standard
#: Atmosphere 1976).
GASES: dict[str, Gas] = {
    "N2": Gas(
        "N2", 28.0134 * _U, "sutherland", 1.663e-5, 273.0, 107.0, source="White (2006) Table 1-2"
    ),
    "air": Gas(
        "air", 28.9644 * _U, "sutherland", 1.716e-5, 273.0, 111.0, source="White (2006) Table 1-2"
    ),
    "He": Gas(
        "He", 4.002602 * _U, "power", 1.865e-5, 273.0, exponent=0.66, source="Bird (1994) App. A"
    ),
}

#: Cunningham slip-correction constants of Allen & Raabe, J. Aerosol Sci. 16, 57 (1985)
#: (C = 1 + Kn (A1 + A2 exp(-A3/Kn)), Kn = lambda/radius): A1 = 1.142, A2 = 0.558, A3 = 0.999.
#: We use A1 and A3; A2 is refitted so that the Kn -> inf limit is exactly Epstein's
#: (see :func:`slip_correction_translation`).
ALLEN_RAABE = (1.142, 0.558, 0.999)


def _allowed_gases() -> str:
    return (
        f"a named gas ({', '.join(GASES)}), a molecular mass in kg, or a mass string such as '28 u'"
    )


def resolve_gas(gas: str | float | Gas = "N2", viscosity: float | None = None) -> Gas:
    """A :class:`Gas` from a name ("N2", "air", "He"; case-insensitive), a molecular mass in kg
    (float) or a mass string ("28 u", "4.65e-26 kg"). ``viscosity`` (Pa s), if given, overrides
    the viscosity law with a constant. Raises ``ValueError`` naming ``gas`` and the allowed values.
    """
    if isinstance(gas, Gas):
        out = gas
    elif isinstance(gas, str):
        key = {k.lower(): k for k in GASES}.get(gas.strip().lower())
        if key is not None:
            out = GASES[key]
        else:
            try:
                mass = to_si(gas, "kg")
            except ValueError:
                raise ValueError(f"gas={gas!r} is not known; expected {_allowed_gases()}") from None
            out = Gas(gas.strip(), _check_mass(mass, gas))
    elif isinstance(gas, int | float) and not isinstance(gas, bool):
        out = Gas(f"{float(gas):.4g} kg", _check_mass(float(gas), gas))
    else:
        raise ValueError(f"gas={gas!r} is not known; expected {_allowed_gases()}")
    if viscosity is not None:
        mu = to_si(viscosity, "Pa*s")
        if not (math.isfinite(mu) and mu > 0):
            raise ValueError(f"viscosity must be positive (Pa s), got {viscosity!r}")
        out = Gas(out.name, out.molecular_mass, "constant", mu, source="user")
    return out


def _check_mass(mass: float, given: object) -> float:
    if not (math.isfinite(mass) and 1e-28 < mass < 1e-22):
        raise ValueError(
            f"gas={given!r}: molecular mass {mass!r} kg is outside (1e-28, 1e-22) kg; expected "
            f"{_allowed_gases()}"
        )
    return float(mass)


def _check_temperature(temperature: object, name: str = "gas_temperature") -> float:
    T = to_si(temperature, "K")
    if not (math.isfinite(T) and T > 0):
        raise ValueError(f"{name} must be a positive temperature in K, got {temperature!r}")
    return T


def _check_pressure(pressure: object) -> float:
    try:
        p = to_si(pressure, "Pa")
    except ValueError as exc:
        raise ValueError(f"pressure: {exc}") from None
    if not (math.isfinite(p) and p >= 0):
        raise ValueError(f"pressure must be a finite number >= 0 (Pa), got {pressure!r}")
    return p


def _check_accommodation(sigma: float) -> float:
    if not (isinstance(sigma, int | float) and 0.0 < sigma <= 1.0):
        raise ValueError(
            f"accommodation (fraction of diffusely re-emitted molecules) must be in (0, 1], "
            f"got {sigma!r}"
        )
    return float(sigma)


def gas_viscosity(gas: str | float | Gas, temperature: float = 300.0) -> float:
    """Dynamic viscosity mu (Pa s) of a named gas at ``temperature`` (K) (see :data:`GASES`)."""
    return resolve_gas(gas).viscosity(temperature)


def mean_thermal_speed(molecular_mass: float, temperature: float) -> float:
    """vbar = sqrt(8 k_B T / (pi m)) (m/s), the mean speed of a Maxwellian gas."""
    return math.sqrt(8.0 * sc.k * temperature / (math.pi * molecular_mass))


def mean_free_path(
    pressure: float,
    gas_temperature: float = 300.0,
    gas: str | float | Gas = "N2",
    viscosity: float | None = None,
) -> float:
    """lambda = (mu / p) sqrt(pi k_B T / (2 m)) (m): the viscosity-based mean free path.

    This is the standard definition used with slip corrections (e.g. Allen & Raabe 1985;
    Hinds, *Aerosol Technology*, 2nd ed. 1999, Eq. 2.26-type; for hard spheres it equals
    1/(sqrt(2) n pi d^2) to within the Chapman-Enskog factor). N2 at 300 K and 760 Torr: 66 nm.
    Returns inf at zero pressure.
    """
    p = _check_pressure(pressure)
    T = _check_temperature(gas_temperature)
    g = resolve_gas(gas, viscosity)
    if p == 0.0:
        return math.inf
    return g.viscosity(T) / p * math.sqrt(math.pi * sc.k * T / (2.0 * g.molecular_mass))


def _sphere_radius(particle) -> float:
    """The length of the Knudsen number: a dumbbell's sphere radius R, a spheroid's long
    semi-axis a (the length of the ellipsoid model's free-molecular check)."""
    if isinstance(particle, Spheroid):
        return particle.semi_axis_long
    if not isinstance(particle, Dumbbell):
        raise NotImplementedError(
            "gas damping is implemented for Dumbbell and Spheroid particles (general bodies: "
            f"nanorotor.bodies), got {type(particle).__name__}"
        )
    return particle.radius


def knudsen_number(
    particle,
    pressure: float,
    gas_temperature: float = 300.0,
    gas: str | float | Gas = "N2",
    viscosity: float | None = None,
) -> float:
    """Kn = lambda / R (dimensionless), R the radius of one sphere of the dumbbell (the long
    semi-axis of a spheroid)."""
    return mean_free_path(pressure, gas_temperature, gas, viscosity) / _sphere_radius(particle)


# --------------------------------------------------------------------------------------------
# single-sphere friction coefficients
# --------------------------------------------------------------------------------------------


def epstein_coefficient(accommodation: float = 1.0) -> float:
    """delta = 1 + sigma pi / 8: Epstein's factor for a fraction sigma of diffuse re-emission at
    the gas temperature (1 - sigma specular). P. S. Epstein, Phys. Rev. 23, 710 (1924)."""
    return 1.0 + _check_accommodation(accommodation) * math.pi / 8.0


def slip_correction_translation(kn: float, accommodation: float = 1.0) -> float:
    """C_t(Kn) = 1 + Kn (A1 + A2 exp(-A3/Kn)) (dimensionless; drag = 6 pi mu R v / C_t).

    A1 = 1.142, A3 = 0.999 (Allen & Raabe 1985); A2 = 9/(4 delta) - A1 (= 0.4735 for full
    accommodation instead of Allen & Raabe's 0.558), which makes 6 pi mu R / C_t -> Epstein's
    drag as Kn -> inf. (Allen & Raabe's own A2 gives a free-molecular drag 5 % below Epstein's
    diffuse value, i.e. their oil drops behave as sigma ~ 0.87.) C_t(0) = 1; C_t(inf) = inf.
    """
    a1, _, a3 = ALLEN_RAABE
    a2 = 9.0 / (4.0 * epstein_coefficient(accommodation)) - a1
    return _cunningham(kn, a1, a2, a3)


def slip_correction_rotation(kn: float, accommodation: float = 1.0) -> float:
    """C_r(Kn) = 1 + Kn (B1 + B2 exp(-B3/Kn)) (dimensionless; torque = 8 pi mu R^3 w / C_r).

    Documented model (no standard fit exists): B1 = 3 A1 = 3.426 is the first-order slip slope
    of Basset's rotating sphere, torque = 8 pi mu R^3 w / (1 + 3 zeta/R) with the same slip
    length zeta = A1 lambda that gives the translational A1 (Basset 1888; Lamb, Hydrodynamics
    Sec. 334); B2 = 6/sigma - B1 makes the Kn -> inf limit equal the free-molecular torque
    (2 pi/3) R^4 n m vbar sigma; B3 = min(A3, 1/B2) (= 0.3885 for sigma = 1). The cap keeps
    C_r(Kn) >= 6 Kn/sigma for all Kn, i.e. the torque never exceeds the free-molecular value
    (as for translation, where A2 A3 < 1 guarantees the same); with B3 = A3 the interpolated
    torque would overshoot it by up to ~12 % near Kn ~ 1.
    """
    a1, _, a3 = ALLEN_RAABE
    b1 = 3.0 * a1
    b2 = 6.0 / _check_accommodation(accommodation) - b1
    return _cunningham(kn, b1, b2, min(a3, 1.0 / b2))


def _cunningham(kn: float, c1: float, c2: float, c3: float) -> float:
    kn = float(kn)
    if not kn >= 0:
        raise ValueError(f"Knudsen number must be >= 0, got {kn!r}")
    if kn == 0.0:
        return 1.0
    if math.isinf(kn):
        return math.inf
    return 1.0 + kn * (c1 + c2 * math.exp(-c3 / kn))


def sphere_friction_free_molecular(
    radius: float,
    pressure: float,
    gas_temperature: float = 300.0,
    gas: str | float | Gas = "N2",
    accommodation: float = 1.0,
) -> tuple[float, float]:
    """(f_t, f_r): free-molecular friction of a sphere, f_t in kg/s (F = -f_t v), f_r in
    kg m^2/s (tau = -f_r w).

    Kinetic theory with a Maxwellian gas at rest, a fraction sigma of molecules re-emitted
    diffusely with a Maxwellian at the surface temperature (taken = gas temperature; full thermal
    accommodation), the rest reflected specularly, linear in v and w:
        f_t = (4 pi / 3) R^2 n m vbar (1 + sigma pi/8)      (Epstein 1924),
        f_r = (2 pi / 3) R^4 n m vbar sigma,
    n m vbar = p sqrt(8 m/(pi k_B T)). f_r: each surface element receives the incident flux
    n vbar / 4 with zero mean tangential velocity and re-emits it with the wall velocity w x r,
    a shear stress -(n m vbar / 4) w x r; integrating r x (...) over the sphere gives
    (n m vbar / 4)(8 pi R^4 / 3). For a solid sphere this is the spinning-rotor-gauge rate
    Gamma = f_r / (2/5 M R^2) = 10 sigma p / (pi rho R vbar) (J. K. Fremerey, J. Vac. Sci.
    Technol. A 3, 1715 (1985); see also Cavalleri et al., Class. Quantum Grav. 27 (2010) for the
    rotating sphere and Martinetz et al., Phys. Rev. E 97, 052112 (2018) for rigid rotors).
    """
    p = _check_pressure(pressure)
    T = _check_temperature(gas_temperature)
    g = resolve_gas(gas)
    sigma = _check_accommodation(accommodation)
    nmv = p * math.sqrt(8.0 * g.molecular_mass / (math.pi * sc.k * T))
    f_t = 4.0 * math.pi / 3.0 * radius**2 * nmv * epstein_coefficient(sigma)
    f_r = 2.0 * math.pi / 3.0 * radius**4 * nmv * sigma
    return f_t, f_r


def sphere_friction_continuum(radius: float, viscosity: float) -> tuple[float, float]:
    """(f_t, f_r) = (6 pi mu R, 8 pi mu R^3): Stokes drag and the rotational (Kirchhoff) drag of a
    no-slip sphere in creeping flow (Lamb, *Hydrodynamics*, 6th ed., Secs. 337, 334; Happel &
    Brenner, *Low Reynolds Number Hydrodynamics*, 1965). Independent of pressure."""
    return 6.0 * math.pi * viscosity * radius, 8.0 * math.pi * viscosity * radius**3


_REGIMES = ("interpolated", "free_molecular", "continuum")


def sphere_friction(
    radius: float,
    pressure: float,
    gas_temperature: float = 300.0,
    gas: str | float | Gas = "N2",
    *,
    regime: str = "interpolated",
    accommodation: float = 1.0,
    viscosity: float | None = None,
) -> tuple[float, float]:
    """(f_t, f_r) of one sphere (kg/s, kg m^2/s) in the chosen ``regime``:
    "interpolated" (default; slip-corrected Stokes, exact in both limits), "free_molecular"
    or "continuum"."""
    if regime not in _REGIMES:
        raise ValueError(f"regime must be one of {_REGIMES}, got {regime!r}")
    p = _check_pressure(pressure)
    T = _check_temperature(gas_temperature)
    g = resolve_gas(gas, viscosity)
    sigma = _check_accommodation(accommodation)
    if regime == "free_molecular":
        return sphere_friction_free_molecular(radius, p, T, g, sigma)
    mu = g.viscosity(T)
    f_t0, f_r0 = sphere_friction_continuum(radius, mu)
    if regime == "continuum":
        return f_t0, f_r0
    kn = mean_free_path(p, T, g) / radius
    return f_t0 / slip_correction_translation(kn, sigma), f_r0 / slip_correction_rotation(kn, sigma)


# --------------------------------------------------------------------------------------------
# dumbbell damping and diffusion
# --------------------------------------------------------------------------------------------


def gas_damping_rates(
    particle,
    pressure: float,
    gas_temperature: float = 300.0,
    gas: str | float | Gas = "N2",
    *,
    regime: str = "interpolated",
    accommodation: float = 1.0,
    viscosity: float | None = None,
) -> tuple[float, float]:
    """(Gamma_perp, Gamma_par) (1/s), dL/dt = -Gamma I omega, for a :class:`Dumbbell` or a
    :class:`Spheroid`.

    Dumbbell: Gamma_perp = 2 (f_t R^2 + f_r) / I_x (tumbling: each sphere translates at lever
    arm R and rotates about its own centre), Gamma_par = 2 f_r / I_z (spin). Assumes: no
    shadowing or multiple scattering between the spheres (free-molecular), no hydrodynamic
    interaction (continuum; this overestimates the continuum drag, see docs/noise.md), surface
    temperature = gas temperature. Free-molecular closed forms (sigma = 1):
        Gamma_par = (10/pi) p / (rho R vbar),   Gamma_perp = (5/14)(3 + pi/4)(8/pi) p/(rho R vbar).

    Spheroid: the free-molecular ellipsoid model with semi-axes (a, b, b) (module docstring);
    ``regime="interpolated"`` refuses (ValueError) a pressure outside the free-molecular regime
    (lambda / a < 10), ``"free_molecular"`` applies the model at any pressure, ``"continuum"`` is
    refused.
    """
    if isinstance(particle, Spheroid):
        return _spheroid_damping_rates(
            particle, pressure, gas_temperature, gas, regime, accommodation, viscosity
        )
    R = _sphere_radius(particle)
    f_t, f_r = sphere_friction(
        R,
        pressure,
        gas_temperature,
        gas,
        regime=regime,
        accommodation=accommodation,
        viscosity=viscosity,
    )
    g_perp = 2.0 * (f_t * R**2 + f_r) / particle.moment_of_inertia_perp
    g_par = 2.0 * f_r / particle.moment_of_inertia_axial
    return g_perp, g_par


def _spheroid_damping_rates(
    particle: Spheroid, pressure, gas_temperature, gas, regime, accommodation, viscosity
) -> tuple[float, float]:
    """(Gamma_perp, Gamma_par) of a spheroid from the free-molecular ellipsoid friction tensor."""
    from ..bodies.ellipsoid_gas import DEFAULT_MIN_KNUDSEN, ellipsoid_friction_tensor

    if regime not in _REGIMES:
        raise ValueError(f"regime must be one of {_REGIMES}, got {regime!r}")
    a, b = particle.semi_axis_long, particle.semi_axis_short
    if regime == "continuum":
        raise ValueError(
            f"regime='continuum': the spheroid's gas damping (semi-axes {a:.3g}, {b:.3g}, "
            f"{b:.3g} m) is implemented only in the free-molecular regime (the ellipsoid "
            "model, nanorotor.bodies.ellipsoid_gas); no continuum rotational resistance of a "
            "spheroid is in this package"
        )
    p = _check_pressure(pressure)
    if p == 0.0:
        return 0.0, 0.0
    try:
        xi = ellipsoid_friction_tensor(
            (a, b, b),
            p,
            gas_temperature,
            gas,
            accommodation=accommodation,
            viscosity=viscosity,
            min_knudsen=0.0 if regime == "free_molecular" else DEFAULT_MIN_KNUDSEN,
        )
    except ValueError as exc:
        raise ValueError(
            f"spheroid (semi_axis_long = {a:.3g} m, semi_axis_short = {b:.3g} m): its gas "
            f"damping is the free-molecular ellipsoid model; {exc}"
        ) from None
    # body frame of bodies.ellipsoid: I_x >= I_y >= I_z, so z is the symmetry (long) axis
    xi_perp = 0.5 * (float(xi[0, 0]) + float(xi[1, 1]))
    return xi_perp / particle.moment_of_inertia_perp, float(xi[2, 2]) / (
        particle.moment_of_inertia_axial
    )


def gas_diffusion(
    particle,
    pressure: float,
    gas_temperature: float = 300.0,
    gas: str | float | Gas = "N2",
    **kwargs,
) -> tuple[float, float]:
    """(D_perp, D_par) = (Gamma_perp I_x, Gamma_par I_z) k_B T_gas (kg^2 m^4 s^-3).

    Fluctuation-dissipation (Einstein relation for the Langevin equation
    dL_i = -Gamma_i L_i dt + sqrt(2 D_i) dW_i): <tau_i(t) tau_j(t')> = 2 D_i delta_ij
    delta(t - t') per body axis, so that <L_i^2> -> I_i k_B T_gas. ``kwargs`` as for
    :func:`gas_damping_rates`.
    """
    T = _check_temperature(gas_temperature)
    g_perp, g_par = gas_damping_rates(particle, pressure, T, gas, **kwargs)
    return (
        g_perp * particle.moment_of_inertia_perp * sc.k * T,
        g_par * particle.moment_of_inertia_axial * sc.k * T,
    )


def _unit_axis(n) -> np.ndarray:
    n = np.asarray(n, dtype=float)
    if n.shape != (3,) or not np.all(np.isfinite(n)) or np.linalg.norm(n) == 0:
        raise ValueError(f"n must be a non-zero finite 3-vector, got {n!r}")
    return n / np.linalg.norm(n)


def gas_damping_matrix(
    particle,
    n,
    pressure: float,
    gas_temperature: float = 300.0,
    gas: str | float | Gas = "N2",
    **kwargs,
) -> np.ndarray:
    """Lab-frame 3x3 matrix G (1/s) with dL/dt = -G L for symmetry axis n:
    G = Gamma_perp (1 - n n) + Gamma_par n n (L = I_x w_perp + I_z w_par)."""
    n = _unit_axis(n)
    g_perp, g_par = gas_damping_rates(particle, pressure, gas_temperature, gas, **kwargs)
    nn = np.outer(n, n)
    return g_perp * (np.eye(3) - nn) + g_par * nn


def gas_diffusion_matrix(
    particle,
    n,
    pressure: float,
    gas_temperature: float = 300.0,
    gas: str | float | Gas = "N2",
    **kwargs,
) -> np.ndarray:
    """Lab-frame 3x3 torque-noise matrix D (kg^2 m^4 s^-3), <dL_i dL_j> = 2 D_ij dt:
    D = D_perp (1 - n n) + D_par n n."""
    n = _unit_axis(n)
    d_perp, d_par = gas_diffusion(particle, pressure, gas_temperature, gas, **kwargs)
    nn = np.outer(n, n)
    return d_perp * (np.eye(3) - nn) + d_par * nn
