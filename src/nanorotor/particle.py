"""Particles: mass, moments of inertia and polarizability tensor (SI units).

Both particles are symmetric tops whose symmetry axis is the body z''' axis of the paper
(Fig. 1). A dumbbell's polarizability has two models (``polarizability_model``):

* ``"cluster"`` (the default): the two touching spheres themselves, solved by converged coupled
  multipoles (:func:`nanorotor.bodies.dumbbell`; docs/bodies.md states its accuracy);
* ``"spheroid"``: the *equivalent prolate spheroid* (2R, R, R) -- the same length, width and
  volume -- which overstates the anisotropy alpha_z - alpha_x of two touching spheres (with the
  paper's laser numbers it gives omega = 2.75e6 rad/s against 2.00e6 for the spheres and the
  paper's 2.19e6; docs/physics.md).

A spheroid's static polarizability in the quasi-static (Rayleigh) limit is (Bohren & Huffman,
*Absorption and Scattering of Light by Small Particles*, Wiley 1983, Eqs. 5.32-5.33)

    alpha_j = eps0 V (eps_r - 1) / (1 + L_j (eps_r - 1)),   eps_r = n^2,

with the depolarization factors L_j of a prolate spheroid (eccentricity e):

    L_z = (1 - e^2)/e^2 * (-1 + ln((1 + e)/(1 - e)) / (2 e)),   L_x = L_y = (1 - L_z)/2.

The inertia of the dumbbell is that of two rigid spheres (paper Sec. II):
I_x = I_y = 14/5 M_s R^2, I_z = 4/5 M_s R^2; that of the spheroid is
I_perp = m (a^2 + b^2)/5, I_par = 2 m b^2 / 5.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache
from typing import Literal

from . import constants as sc

__all__ = [
    "Dumbbell",
    "Spheroid",
    "Particle",
    "POLARIZABILITY_MODELS",
    "depolarization_factors_prolate",
    "spheroid_polarizability",
]


def depolarization_factors_prolate(
    semi_axis_long: float, semi_axis_short: float
) -> tuple[float, float]:
    """Depolarization factors (L_perp, L_par) of a prolate spheroid (dimensionless).

    Bohren & Huffman Eq. 5.33. A sphere (equal axes) gives (1/3, 1/3).
    """
    a, b = float(semi_axis_long), float(semi_axis_short)
    if a < b:
        raise ValueError(f"semi_axis_long={a} must be >= semi_axis_short={b}")
    e2 = 1.0 - (b / a) ** 2
    if e2 < 1e-8:  # series about the sphere: L_par = 1/3 - 2 e^2/15 + O(e^4)
        l_par = 1.0 / 3.0 - 2.0 * e2 / 15.0
    else:
        e = math.sqrt(e2)
        l_par = (1.0 - e2) / e2 * (-1.0 + math.log((1.0 + e) / (1.0 - e)) / (2.0 * e))
    return (1.0 - l_par) / 2.0, l_par


def spheroid_polarizability(
    semi_axis_long: float, semi_axis_short: float, refractive_index: complex
) -> tuple[complex | float, complex | float]:
    """Quasi-static polarizabilities (alpha_perp, alpha_par) in C m^2 / V (p = alpha E).

    Bohren & Huffman Eq. 5.32 in SI form. A complex refractive index gives complex values.
    """
    l_perp, l_par = depolarization_factors_prolate(semi_axis_long, semi_axis_short)
    volume = 4.0 / 3.0 * math.pi * semi_axis_long * semi_axis_short**2
    chi_e = refractive_index**2 - 1.0
    alpha_perp = sc.epsilon_0 * volume * chi_e / (1.0 + l_perp * chi_e)
    alpha_par = sc.epsilon_0 * volume * chi_e / (1.0 + l_par * chi_e)
    return alpha_perp, alpha_par


def _check_positive(name: str, value: float) -> float:
    if not (isinstance(value, int | float) and math.isfinite(value) and value > 0):
        raise ValueError(f"{name} must be a positive finite number, got {value!r}")
    return float(value)


def _check_index(value: complex) -> complex:
    if not (math.isfinite(abs(value)) and value.real >= 1.0 and getattr(value, "imag", 0.0) >= 0):
        raise ValueError(
            f"refractive_index must have real part >= 1 and imaginary part >= 0, got {value!r}"
        )
    return value


@dataclass(frozen=True)
class Spheroid:
    """Prolate spheroid with semi-axes (a, b, b), a along the symmetry axis. SI units."""

    semi_axis_long: float
    semi_axis_short: float
    density: float
    refractive_index: complex = 1.458

    def __post_init__(self) -> None:
        _check_positive("semi_axis_long", self.semi_axis_long)
        _check_positive("semi_axis_short", self.semi_axis_short)
        _check_positive("density", self.density)
        _check_index(self.refractive_index)
        if self.semi_axis_long < self.semi_axis_short:
            raise ValueError(
                f"semi_axis_long={self.semi_axis_long} must be >= semi_axis_short="
                f"{self.semi_axis_short} (prolate spheroid)"
            )

    @property
    def volume(self) -> float:
        """Volume (m^3)."""
        return 4.0 / 3.0 * math.pi * self.semi_axis_long * self.semi_axis_short**2

    @property
    def mass(self) -> float:
        """Total mass (kg)."""
        return self.density * self.volume

    @property
    def moment_of_inertia_perp(self) -> float:
        """I_x = I_y about a short axis (kg m^2)."""
        return self.mass * (self.semi_axis_long**2 + self.semi_axis_short**2) / 5.0

    @property
    def moment_of_inertia_axial(self) -> float:
        """I_z about the symmetry axis (kg m^2)."""
        return 2.0 * self.mass * self.semi_axis_short**2 / 5.0

    @property
    def feedback_length(self) -> float:
        """The length R in the feedback factor 1 + chi R^2 q qdot: the short semi-axis (m)."""
        return self.semi_axis_short

    @property
    def polarizability(self) -> tuple[complex | float, complex | float]:
        """(alpha_x = alpha_y, alpha_z) in C m^2/V, body frame."""
        return spheroid_polarizability(
            self.semi_axis_long, self.semi_axis_short, self.refractive_index
        )

    @property
    def polarizability_anisotropy(self) -> float:
        """Re(alpha_z - alpha_x) in C m^2/V; sets the depth A = (alpha_z - alpha_x) E0^2 / 4."""
        a_perp, a_par = self.polarizability
        return float((a_par - a_perp).real)


#: the polarizability models of a dumbbell (module docstring)
POLARIZABILITY_MODELS = ("cluster", "spheroid")


@dataclass(frozen=True)
class Dumbbell:
    """Two touching spheres of radius R along the body z''' axis (paper Sec. II). SI units.

    ``polarizability_model``: "cluster" (the two spheres, coupled multipoles; needs a real
    refractive index) or "spheroid" (the equivalent (2R, R, R) spheroid); module docstring.
    """

    radius: float
    density: float
    refractive_index: complex = 1.458
    polarizability_model: Literal["cluster", "spheroid"] = "cluster"

    def __post_init__(self) -> None:
        _check_positive("radius", self.radius)
        _check_positive("density", self.density)
        _check_index(self.refractive_index)
        if self.polarizability_model not in POLARIZABILITY_MODELS:
            raise ValueError(
                f"polarizability_model must be one of {POLARIZABILITY_MODELS}, got "
                f"{self.polarizability_model!r}"
            )
        if self.polarizability_model == "cluster" and complex(self.refractive_index).imag != 0:
            raise ValueError(
                f"polarizability_model = 'cluster' needs a real refractive_index, got "
                f"{self.refractive_index!r}; use polarizability_model = 'spheroid'"
            )

    @property
    def sphere_mass(self) -> float:
        """M_s, the mass of one sphere (kg)."""
        return self.density * 4.0 / 3.0 * math.pi * self.radius**3

    @property
    def mass(self) -> float:
        """Total mass 2 M_s (kg)."""
        return 2.0 * self.sphere_mass

    @property
    def volume(self) -> float:
        """Volume of the two spheres (m^3)."""
        return 2.0 * 4.0 / 3.0 * math.pi * self.radius**3

    @property
    def moment_of_inertia_perp(self) -> float:
        """I_x = I_y = 14/5 M_s R^2 (kg m^2), paper Sec. II."""
        return 14.0 / 5.0 * self.sphere_mass * self.radius**2

    @property
    def moment_of_inertia_axial(self) -> float:
        """I_z = 4/5 M_s R^2 (kg m^2), paper Sec. II."""
        return 4.0 / 5.0 * self.sphere_mass * self.radius**2

    @property
    def feedback_length(self) -> float:
        """The length R in the feedback factor 1 + chi R^2 q qdot: the sphere radius (m)."""
        return self.radius

    @property
    def optical_equivalent(self) -> Spheroid:
        """The prolate spheroid (2R, R, R) used for the polarizability."""
        return Spheroid(2.0 * self.radius, self.radius, self.density, self.refractive_index)

    @property
    def polarizability(self) -> tuple[complex | float, complex | float]:
        """(alpha_x = alpha_y, alpha_z) in C m^2/V, body frame, by ``polarizability_model``."""
        if self.polarizability_model == "spheroid":
            return self.optical_equivalent.polarizability
        return _two_sphere_polarizability(
            self.radius, self.density, float(complex(self.refractive_index).real)
        )

    @property
    def polarizability_anisotropy(self) -> float:
        """Re(alpha_z - alpha_x) in C m^2/V."""
        a_perp, a_par = self.polarizability
        return float((a_par - a_perp).real) if isinstance(a_par, complex) else a_par - a_perp


@lru_cache(maxsize=256)
def _two_sphere_polarizability(radius: float, density: float, index: float) -> tuple[float, float]:
    """(alpha_perp, alpha_par) (C m^2/V) of two equal touching spheres (nanorotor.bodies; the
    multipole solution is cached on the dimensionless shape, and this result on the inputs, so
    the properties that read it often -- System.depth -- do not rebuild the cluster)."""
    from .bodies import dumbbell

    a_par, a_perp, _ = dumbbell(radius, density, index).principal_polarizabilities
    return a_perp, a_par


Particle = Dumbbell | Spheroid
