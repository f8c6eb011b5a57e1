"""The physical system: particle + trap + feedback + temperature, and its derived quantities."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from . import constants as sc
from .feedback import Feedback
from .particle import Dumbbell, Particle
from .trap import Trap, eta_frequency, libration_frequency, potential_minimum, xi_frequency

__all__ = ["System", "Environment"]


@dataclass(frozen=True)
class Environment:
    """Gas and laser noise. ``pressure`` in Pa (0: no gas), temperatures in K.

    ``gas_temperature`` None means the system's temperature; ``gas`` is a name known to
    :mod:`nanorotor.noise` ("N2", "air", "He") or a molecular mass in kg.
    """

    pressure: float = 0.0
    gas_temperature: float | None = None
    gas: str | float = "N2"
    shot_noise: bool = False

    def __post_init__(self) -> None:
        if not (math.isfinite(self.pressure) and self.pressure >= 0):
            raise ValueError(f"pressure must be >= 0 Pa, got {self.pressure!r}")
        if self.gas_temperature is not None and not (
            math.isfinite(self.gas_temperature) and self.gas_temperature > 0
        ):
            raise ValueError(f"gas_temperature must be > 0 K, got {self.gas_temperature!r}")
        if self.pressure > 0:
            from .noise import resolve_gas

            resolve_gas(self.gas)  # raises naming the allowed gases

    @property
    def active(self) -> bool:
        """Whether any stochastic force acts."""
        return self.pressure > 0 or self.shot_noise


@dataclass(frozen=True)
class System:
    """Everything that defines the equations of motion (immutable). SI units, T in kelvin."""

    particle: Particle = field(default_factory=lambda: Dumbbell(85e-9, 2000.0, 1.458))
    trap: Trap = field(default_factory=lambda: Trap(angular_frequency=2.19e6))
    feedback: Feedback = field(default_factory=Feedback)
    temperature: float = 300.0
    environment: Environment = field(default_factory=Environment)

    def __post_init__(self) -> None:
        if not (math.isfinite(self.temperature) and self.temperature > 0):
            raise ValueError(f"temperature must be positive (K), got {self.temperature!r}")

    # --- inertia and trap -------------------------------------------------------------------
    @property
    def inertia_perp(self) -> float:
        """I_x = I_y (kg m^2)."""
        return self.particle.moment_of_inertia_perp

    @property
    def inertia_axial(self) -> float:
        """I_z (kg m^2)."""
        return self.particle.moment_of_inertia_axial

    @property
    def feedback_length(self) -> float:
        """R in 1 + chi R^2 q q' (m)."""
        return self.particle.feedback_length

    @property
    def ellipticity(self) -> float:
        """theta (rad)."""
        return self.trap.ellipticity

    @property
    def depth(self) -> float:
        """A = 1/4 (alpha_z - alpha_x) E0^2 = I_x omega^2 / 2 (J)."""
        return self.trap.depth(self.particle.polarizability_anisotropy, self.inertia_perp)

    @property
    def omega(self) -> float:
        """Libration angular frequency omega (rad/s), linear-polarisation value (Eq. 4)."""
        return libration_frequency(self.depth, self.inertia_perp)

    @property
    def omega_xi(self) -> float:
        """omega_xi (rad/s), Eq. (27)."""
        return xi_frequency(self.omega, self.ellipticity)

    @property
    def omega_eta(self) -> float:
        """omega_eta (rad/s), Eq. (28)."""
        return eta_frequency(self.omega, self.ellipticity)

    @property
    def libration_frequencies(self) -> tuple[float, float, float]:
        """(omega_x, omega_y, omega_z) (rad/s) about lab x, y, z at equilibrium (n along lab x):
        (0, omega_eta, omega_xi); the spin about x is free. As
        :attr:`nanorotor.rigid_system.RigidSystem.libration_frequencies` of a general body."""
        return (0.0, self.omega_eta, self.omega_xi)

    @property
    def potential_minimum(self) -> float:
        """U_min = -A cos^2 theta (J)."""
        return potential_minimum(self.depth, self.ellipticity)

    @property
    def period(self) -> float:
        """Libration period 2 pi / omega (s)."""
        return 2.0 * math.pi / self.omega

    @property
    def thermal_omega_c(self) -> float:
        """Typical omega_c = (I_z/I_x) sqrt(k_B T / I_z) = sqrt(k_B T I_z)/I_x (rad/s)."""
        return math.sqrt(sc.k * self.temperature * self.inertia_axial) / self.inertia_perp

    @property
    def quantum_temperature(self) -> float:
        """hbar omega / k_B (K): the energy of one libration quantum."""
        return sc.hbar * self.omega / sc.k

    def omega_c(self, omega3: float) -> float:
        """omega_c = (I_z/I_x) omega3 (rad/s), the pseudo-cyclotron frequency of Eq. (7)."""
        return self.inertia_axial / self.inertia_perp * omega3

    # --- noise ------------------------------------------------------------------------------
    @property
    def gas_temperature(self) -> float:
        """Temperature of the gas (K); defaults to the system's temperature."""
        t = self.environment.gas_temperature
        return self.temperature if t is None else t

    @property
    def gas_damping(self) -> tuple[float, float]:
        """(Gamma_perp, Gamma_par) (1/s): dL/dt = -Gamma I omega (docs/noise.md); 0 without gas."""
        if self.environment.pressure <= 0:
            return 0.0, 0.0
        from .noise import gas_damping_rates

        g = gas_damping_rates(
            self.particle, self.environment.pressure, self.gas_temperature, self.environment.gas
        )
        return float(g[0]), float(g[1])

    @property
    def shot_noise_heating_rate(self) -> float:
        """d<eps>/dt (K/s) from photon recoil at the equilibrium orientation (0 when off)."""
        if not self.environment.shot_noise:
            return 0.0
        from .noise import shot_noise_heating_rate

        return float(shot_noise_heating_rate(self.particle, self.trap))

    def replace(self, **changes) -> System:
        """A copy with some fields replaced."""
        from dataclasses import replace

        return replace(self, **changes)
