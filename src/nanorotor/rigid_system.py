"""A general rigid body in the trap, as a run sees it: particle, trap, feedback, environment.

The symmetric tops of the paper (``shape = "dumbbell" | "spheroid"``) keep their own system,
:class:`nanorotor.system.System`, and engine. Every other shape -- ``"ellipsoid"``,
``"cluster"`` (spheres, nanorotor.bodies) and ``"rigid"`` (given by its tensors) -- becomes a
:class:`RigidParticle` and, with the trap, a :class:`RigidSystem` whose dynamics are those of
:mod:`nanorotor.models.rigid` (docs/rigid_body.md). SI units; temperatures in K.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .models.rigid import RigidFeedback, RigidRotor
from .system import Environment
from .trap import Trap

__all__ = ["RigidParticle", "RigidSystem", "symmetric_top_trap"]


@dataclass(frozen=True)
class RigidParticle:
    """Mass (kg), principal moments about body x, y, z (kg m^2, any order), the body-frame
    polarizability tensor (C m^2/V, 3x3) and the feedback length R_f (m) of a general body.

    ``shape`` says where it came from; ``rotation`` (3x3, geometry -> body, rows the body axes
    in the geometry frame) is the frame change of a shape given by geometry (identity for a
    ``rigid`` body); ``spheres`` and ``semi_axes`` keep the geometry for the gas models;
    ``polarizability_error`` is the estimated relative accuracy of the polarizability."""

    mass: float
    moments_of_inertia: tuple[float, float, float]
    polarizability: tuple[tuple[float, float, float], ...]
    feedback_length: float
    shape: str = "rigid"
    rotation: tuple[tuple[float, float, float], ...] = ((1.0, 0, 0), (0, 1.0, 0), (0, 0, 1.0))
    polarizability_error: float = 0.0
    density: float | None = None
    spheres: tuple[tuple[tuple[float, float, float], float], ...] | None = None
    semi_axes: tuple[float, float, float] | None = None

    def __post_init__(self) -> None:
        if not (math.isfinite(self.mass) and self.mass > 0):
            raise ValueError(f"mass must be positive and finite (kg), got {self.mass!r}")
        # the checks of the moments, the polarizability table and R_f are RigidRotor's
        RigidRotor(self.moments_of_inertia, self.polarizability, 1.0, 0.0, self.feedback_length)

    # --- construction -------------------------------------------------------------------
    @classmethod
    def from_tensors(
        cls, mass: float, moments_of_inertia, polarizability, feedback_length: float
    ) -> RigidParticle:
        """A body given by its tensors: polarizability three values along body x, y, z or a
        symmetric 3x3 table."""
        from .models.rigid import _polarizability_matrix

        a = _polarizability_matrix(polarizability)  # the one check of the table
        return cls(
            float(mass),
            tuple(float(m) for m in moments_of_inertia),
            tuple(tuple(float(x) for x in row) for row in a),
            float(feedback_length),
        )

    @classmethod
    def from_body(cls, body, feedback_length: float, **geometry) -> RigidParticle:
        """From a :class:`nanorotor.bodies.RigidBody` (real part of its polarizability)."""
        alpha = np.real(np.asarray(body.polarizability_tensor))
        return cls(
            float(body.mass),
            tuple(body.moments_of_inertia),
            tuple(tuple(float(x) for x in row) for row in alpha),
            float(feedback_length),
            shape=body.shape,
            rotation=tuple(tuple(float(x) for x in row) for row in body.rotation_matrix),
            polarizability_error=float(body.polarizability_error),
            **geometry,
        )

    @classmethod
    def from_symmetric_top(cls, particle, shape: str) -> RigidParticle:
        """A symmetric top (:class:`nanorotor.particle.Dumbbell` or ``Spheroid``) as a general
        body: moments (I_perp, I_perp, I_axial) and polarizability diag(a_perp, a_perp, a_par)
        (real parts) with the symmetry axis along body z, its feedback length R. Its gas
        damping is the symmetric top's (the config passes it as the rotational damping)."""
        a_perp, a_par = (float(complex(a).real) for a in particle.polarizability)
        I_perp, I_axial = particle.moment_of_inertia_perp, particle.moment_of_inertia_axial
        return cls(
            float(particle.mass),
            (float(I_perp), float(I_perp), float(I_axial)),
            ((a_perp, 0.0, 0.0), (0.0, a_perp, 0.0), (0.0, 0.0, a_par)),
            float(particle.feedback_length),
            shape=shape,
            density=float(particle.density),
        )

    @classmethod
    def ellipsoid(
        cls, semi_axes, density: float, refractive_index: float, feedback_length=None
    ) -> RigidParticle:
        """A homogeneous ellipsoid (nanorotor.bodies.ellipsoid); R_f defaults to the
        smallest semi-axis (as for the spheroid)."""
        from .bodies import ellipsoid

        body = ellipsoid(semi_axes, density, refractive_index)
        rf = min(semi_axes) if feedback_length is None else feedback_length
        return cls.from_body(
            body, rf, density=float(density), semi_axes=tuple(float(a) for a in semi_axes)
        )

    @classmethod
    def cluster(
        cls, spheres, density: float, refractive_index: float, feedback_length=None
    ) -> RigidParticle:
        """A cluster of spheres ``[(center, radius), ...]`` (nanorotor.bodies.cluster); R_f
        defaults to the largest radius (the dumbbell's R for two equal spheres)."""
        from .bodies import cluster

        body = cluster(spheres, density, refractive_index)
        rf = max(r for _, r in spheres) if feedback_length is None else feedback_length
        frozen = tuple((tuple(float(x) for x in c), float(r)) for c, r in spheres)
        return cls.from_body(body, rf, density=float(density), spheres=frozen)

    # --- derived -------------------------------------------------------------------------
    @property
    def polarizability_tensor(self) -> np.ndarray:
        return np.array(self.polarizability)

    def rotor(self, trap: Trap) -> RigidRotor:
        """The body in the trap's field (E0 from the trap: given, or from power and focus)."""
        return RigidRotor(
            self.moments_of_inertia,
            self.polarizability,
            trap.field_amplitude,
            trap.ellipticity,
            self.feedback_length,
        )


@dataclass(frozen=True)
class RigidSystem:
    """Everything that defines the equations of motion of a general rigid body (immutable).

    ``rotational_damping`` (Gamma_x, Gamma_y, Gamma_z) (1/s), when given, replaces the shape's
    gas model (at the environment's pressure)."""

    particle: RigidParticle
    trap: Trap = field(default_factory=Trap)
    feedback: RigidFeedback = field(default_factory=RigidFeedback)
    temperature: float = 300.0
    environment: Environment = field(default_factory=Environment)
    rotational_damping: tuple[float, float, float] | None = None
    #: the measured feedback loop (nanorotor.control.loop.MeasuredLoop; None: none)
    loop: object | None = None
    #: the centre of mass in the Gaussian focus (nanorotor.focus.FocusMotion; None: fixed)
    focus: object | None = None

    def __post_init__(self) -> None:
        if not (math.isfinite(self.temperature) and self.temperature > 0):
            raise ValueError(f"temperature must be positive (K), got {self.temperature!r}")
        if self.trap.angular_frequency is not None:
            raise ValueError(
                "trap.angular_frequency is the symmetric top's shortcut; a general body's "
                "frequencies follow from its polarizability and E0 (give trap.field_amplitude "
                "or power and numerical_aperture)"
            )

    @property
    def rotor(self) -> RigidRotor:
        return self.particle.rotor(self.trap)

    @property
    def libration_frequencies(self) -> tuple[float, float, float]:
        """(omega_x, omega_y, omega_z) (rad/s) about lab x, y, z at equilibrium (0: free)."""
        from .models.rigid import libration_frequencies

        return libration_frequencies(self.rotor)

    @property
    def omega(self) -> float:
        """The fastest libration frequency (rad/s): it sets the step."""
        return max(self.libration_frequencies)

    @property
    def period(self) -> float:
        """2 pi / omega (s) of the fastest libration."""
        return 2.0 * math.pi / self.omega

    @property
    def gas_temperature(self) -> float:
        t = self.environment.gas_temperature
        return self.temperature if t is None else t

    @property
    def gas_damping(self) -> tuple[float, float, float]:
        """(Gamma_x, Gamma_y, Gamma_z) (1/s): d pi_k/dt = -Gamma_k pi_k along the body axes;
        0 without gas. Given (``rotational_damping``), or from the shape: a cluster sums the
        free-molecular/slip-corrected sphere frictions (nanorotor.bodies.gas; shadowing
        neglected), an ellipsoid integrates the free-molecular kinetic model over its surface
        (nanorotor.bodies.ellipsoid_gas). A ``rigid`` body has no shape: give the rates."""
        env = self.environment
        if env.pressure <= 0:
            return (0.0, 0.0, 0.0)
        if self.rotational_damping is not None:
            return tuple(float(g) for g in self.rotational_damping)
        p = self.particle
        if p.spheres is not None:
            from .bodies import cluster_gas_damping

            G = cluster_gas_damping(
                p.spheres, p.density, env.pressure, self.gas_temperature, env.gas
            )
            return _diagonal_rates(G, p.shape)
        if p.semi_axes is not None:
            from .bodies import ellipsoid_gas_damping

            G = ellipsoid_gas_damping(
                p.semi_axes, p.density, env.pressure, self.gas_temperature, env.gas
            )
            return _diagonal_rates(G, p.shape)
        raise ValueError(
            f"a {p.shape!r} body has no gas model here: give environment.rotational_damping = "
            "[Gamma_x, Gamma_y, Gamma_z] (1/s) at the configured pressure"
        )

    @property
    def noise(self):
        """The run's :class:`~nanorotor.noise.rigid_noise.RigidNoise`: per-axis gas damping at
        the gas temperature, shot noise at the trap's wavelength when switched on."""
        from .noise.rigid_noise import RigidNoise

        shot = self.trap.wavelength if self.environment.shot_noise else None
        return RigidNoise(self.gas_damping, self.gas_temperature, shot)

    @property
    def shot_noise_heating_rate(self) -> float:
        """d<eps>/dt (K/s) from photon recoil at the equilibrium orientation (0 when off)."""
        if not self.environment.shot_noise:
            return 0.0
        from .noise.rigid_noise import rigid_shot_noise_heating_rate

        return float(rigid_shot_noise_heating_rate(self.rotor, self.trap.wavelength))

    def replace(self, **changes) -> RigidSystem:
        from dataclasses import replace

        return replace(self, **changes)


def symmetric_top_trap(particle, trap: Trap) -> Trap:
    """The trap of a symmetric top on the general engine: ``trap.angular_frequency`` (the
    symmetric top's shortcut, omega without a field) becomes the field amplitude E0 that gives
    that depth, A = (a_par - a_perp) E0^2 / 4 = I_perp omega^2 / 2; otherwise the trap as is."""
    if trap.angular_frequency is None:
        return trap
    from dataclasses import replace

    depth = trap.depth(particle.polarizability_anisotropy, particle.moment_of_inertia_perp)
    e0 = math.sqrt(4.0 * depth / particle.polarizability_anisotropy)
    return replace(trap, angular_frequency=None, electric_field=e0)


def _diagonal_rates(G: np.ndarray, shape: str) -> tuple[float, float, float]:
    """The per-axis rates of a body-frame damping matrix; refused if it is far from diagonal
    (the per-axis model would misstate the damping)."""
    G = np.atleast_1d(np.asarray(G, dtype=float))
    if G.ndim == 1:
        return tuple(float(g) for g in G)
    off = np.max(np.abs(G - np.diag(np.diag(G))))
    if off > 1e-6 * np.max(np.abs(np.diag(G))):
        raise ValueError(
            f"the {shape} body's gas damping matrix is not diagonal in its body frame "
            f"(largest off-diagonal {off:.3g} 1/s); give environment.rotational_damping"
        )
    return tuple(float(g) for g in np.diag(G))
