"""The optical trap: beam, polarisation, trap depth and libration frequencies (SI units).

Focus convention (documented choice, the paper does not state one): the focused beam is a
Gaussian of waist w0 = lambda / (pi NA), peak intensity I0 = 2 P / (pi w0^2), and field amplitude
E0 = sqrt(2 I0 / (c eps0)). The field at the particle is E = E0 (cos theta, i sin theta, 0)
(paper Sec. IV B; theta = 0 is linear polarisation along x).

The time-averaged potential (Appendix A, constant dropped) in terms of the symmetry axis
n = (sin b cos a, sin b sin a, cos b) is

    U(n) = -A (cos^2 theta n_x^2 + sin^2 theta n_y^2),   A = 1/4 (alpha_z - alpha_x) E0^2,

and the libration frequency of Eqs. (4)-(5) is omega^2 = 2 A / I_x. With elliptical polarisation
(Eqs. 27-28) omega_xi^2 = omega^2 (cos^2 theta - sin^2 theta), omega_eta^2 = omega^2 cos^2 theta.
A trap may instead be given by omega directly (then A = I_x omega^2 / 2), which is how the paper's
omega = 2.19e6 rad/s is reproduced.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from . import constants as sc

__all__ = [
    "Trap",
    "beam_waist",
    "field_amplitude",
    "potential_depth",
    "libration_frequency",
    "xi_frequency",
    "eta_frequency",
    "potential",
    "potential_minimum",
]


def beam_waist(wavelength: float, numerical_aperture: float) -> float:
    """Focal waist w0 = lambda / (pi NA) (m)."""
    return wavelength / (math.pi * numerical_aperture)


def field_amplitude(power: float, waist: float) -> float:
    """Peak field amplitude E0 (V/m) of a Gaussian beam of power P (W) and waist w0 (m)."""
    intensity = 2.0 * power / (math.pi * waist**2)
    return math.sqrt(2.0 * intensity / (sc.c * sc.epsilon_0))


def potential_depth(polarizability_anisotropy: float, field: float) -> float:
    """A = 1/4 (alpha_z - alpha_x) E0^2 (J), Eq. (2)."""
    return 0.25 * polarizability_anisotropy * field**2


def libration_frequency(depth: float, moment_of_inertia_perp: float) -> float:
    """omega = sqrt(2 A / I_x) (rad/s), the small-angle libration frequency of Eqs. (4)-(5)."""
    return math.sqrt(2.0 * depth / moment_of_inertia_perp)


def xi_frequency(omega: float, ellipticity: float) -> float:
    """omega_xi = omega sqrt(cos^2 theta - sin^2 theta) (rad/s), Eq. (27)."""
    return omega * math.sqrt(math.cos(2.0 * ellipticity))


def eta_frequency(omega: float, ellipticity: float) -> float:
    """omega_eta = omega cos theta (rad/s), Eq. (28)."""
    return omega * math.cos(ellipticity)


def potential(n: np.ndarray, depth: float, ellipticity: float) -> np.ndarray:
    """U(n) = -A (cos^2 theta n_x^2 + sin^2 theta n_y^2) (J) for axis vectors n (..., 3)."""
    n = np.asarray(n)
    c2, s2 = math.cos(ellipticity) ** 2, math.sin(ellipticity) ** 2
    return -depth * (c2 * n[..., 0] ** 2 + s2 * n[..., 1] ** 2)


def potential_minimum(depth: float, ellipticity: float) -> float:
    """U_min = U(alpha=0, beta=pi/2) = -A cos^2 theta (J), for 0 <= theta < pi/4."""
    return -depth * math.cos(ellipticity) ** 2


@dataclass(frozen=True)
class Trap:
    """Laser trap. SI units; ``angular_frequency`` (rad/s), when given, sets omega directly;
    ``electric_field`` (V/m), when given, sets E0 directly (instead of power and focus)."""

    wavelength: float = 1550e-9
    power: float = 0.5
    numerical_aperture: float = 0.45
    ellipticity: float = 0.0
    angular_frequency: float | None = None
    electric_field: float | None = None

    def __post_init__(self) -> None:
        for name in ("wavelength", "power"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0):
                raise ValueError(f"{name} must be positive and finite, got {v!r}")
        if not (0.0 < self.numerical_aperture <= 1.0):
            raise ValueError(
                f"numerical_aperture must be in (0, 1], got {self.numerical_aperture!r}"
            )
        if not (0.0 <= self.ellipticity < math.pi / 4):
            raise ValueError(f"ellipticity (theta) must be in [0, pi/4), got {self.ellipticity!r}")
        if self.angular_frequency is not None and not (
            math.isfinite(self.angular_frequency) and self.angular_frequency > 0
        ):
            raise ValueError(
                f"angular_frequency must be positive and finite, got {self.angular_frequency!r}"
            )
        if self.electric_field is not None and not (
            math.isfinite(self.electric_field) and self.electric_field > 0
        ):
            raise ValueError(
                f"field_amplitude must be positive and finite (V/m), got {self.electric_field!r}"
            )

    @property
    def waist(self) -> float:
        """w0 (m)."""
        return beam_waist(self.wavelength, self.numerical_aperture)

    @property
    def field_amplitude(self) -> float:
        """E0 (V/m): as given, else from power and focus (even when omega is set directly)."""
        if self.electric_field is not None:
            return self.electric_field
        return field_amplitude(self.power, self.waist)

    def depth(self, polarizability_anisotropy: float, moment_of_inertia_perp: float) -> float:
        """A (J): from omega if given, else from the laser and the polarizability."""
        if self.angular_frequency is not None:
            return 0.5 * moment_of_inertia_perp * self.angular_frequency**2
        return potential_depth(polarizability_anisotropy, self.field_amplitude)
