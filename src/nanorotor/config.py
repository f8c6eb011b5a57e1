"""TOML configuration -> validated objects (pydantic), with unit strings (pint).

Every key is checked before any computation: unknown keys, missing values, wrong units and
non-physical values raise :class:`ConfigError`, whose message names the key, the value and what
is allowed. A bare number is SI; a string carries its unit ("85 nm", "500 mW", "1e7 s/m^2").
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any, Literal

from pydantic import (
    BaseModel,
    BeforeValidator,
    ConfigDict,
    Field,
    StrictBool,
    ValidationError,
    model_validator,
)

from .feedback import SIGNALS, Feedback
from .integrators.compositions import COMPOSITIONS, DEFAULT_COMPOSITION
from .particle import POLARIZABILITY_MODELS, Dumbbell, Spheroid
from .system import Environment, System

if TYPE_CHECKING:
    from .rigid_system import RigidSystem
from .trap import Trap
from .units import to_si
from .variables import REDUCIBLE_COMPONENT_VARIABLES, SERIES_VARIABLES, SYMMETRIC_TOP_VARIABLES

__all__ = [
    "Config",
    "ConfigError",
    "KEY_UNITS",
    "Unit",
    "load_config",
    "parse_config",
    "DEFAULT_CONFIG_TOML",
]


class ConfigError(ValueError):
    """A configuration that cannot be run; the message says which key and why."""


@dataclass(frozen=True)
class Unit:
    """The SI unit of a config value: a string value is converted to it, a bare number is taken
    as given in it (pint, nanorotor.units.to_si)."""

    si: str


def _quantity(unit: str) -> Any:
    def parse(v: Any) -> float:
        return to_si(v, unit)

    return Annotated[float, Unit(unit), BeforeValidator(parse)]


Length = _quantity("m")
Power = _quantity("W")
Density = _quantity("kg/m^3")
Time = _quantity("s")
Strength = _quantity("s/m^2")
AngularFrequency = _quantity("rad/s")
Temperature = _quantity("K")
Angle = _quantity("rad")
Pressure = _quantity("Pa")
NoisePSD = _quantity("1/s^2/Hz")
ElectricField = _quantity("V/m")
Rate = _quantity("1/s")
AnglePSD = _quantity("1/Hz")  # rad^2/Hz (two-sided; radians are dimensionless)
Torque = _quantity("N*m")
Acceleration = _quantity("m/s^2")


class _Section(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class SphereConfig(_Section):
    """One sphere of a cluster: its centre (three lengths, geometry frame) and radius."""

    center: Annotated[list[Length], Field(min_length=3, max_length=3)]
    radius: Length = Field(gt=0)


#: the shapes a particle may have: the symmetric tops of the paper, and general rigid bodies
SYMMETRIC_SHAPES = ("dumbbell", "spheroid")
RIGID_SHAPES = ("ellipsoid", "cluster", "rigid")
_SHAPE_KEYS = {
    "dumbbell": {"radius", "polarizability_model"},
    "spheroid": {"semi_axis_long", "semi_axis_short"},
    "ellipsoid": {"semi_axes", "feedback_length"},
    "cluster": {"spheres", "feedback_length"},
    "rigid": {"mass", "moments_of_inertia", "polarizability", "feedback_length"},
}
_GEOMETRY_KEYS = set().union(*_SHAPE_KEYS.values())
_MATERIAL = {"density", "refractive_index"}

InertiaMoment = _quantity("kg*m^2")
Polarizability = _quantity("C*m^2/V")
Mass = _quantity("kg")
PositiveLength = Annotated[Length, Field(gt=0)]


class ParticleConfig(_Section):
    shape: Literal[SYMMETRIC_SHAPES + RIGID_SHAPES] = "dumbbell"  # type: ignore[valid-type]
    radius: Length | None = Field(default=None, gt=0)
    polarizability_model: Literal[POLARIZABILITY_MODELS] | None = None  # type: ignore[valid-type]
    semi_axis_long: Length | None = Field(default=None, gt=0)
    semi_axis_short: Length | None = Field(default=None, gt=0)
    semi_axes: Annotated[list[PositiveLength], Field(min_length=3, max_length=3)] | None = None
    spheres: Annotated[list[SphereConfig], Field(min_length=1)] | None = None
    mass: Mass | None = Field(default=None, gt=0)
    moments_of_inertia: (
        Annotated[list[Annotated[InertiaMoment, Field(gt=0)]], Field(min_length=3, max_length=3)]
        | None
    ) = None
    polarizability: list[Polarizability] | list[list[Polarizability]] | None = None
    feedback_length: Length | None = Field(default=None, gt=0)
    density: Density = Field(default=2000.0, gt=0)
    refractive_index: float = Field(default=1.458, ge=1.0)

    @model_validator(mode="after")
    def _shape_keys(self) -> ParticleConfig:
        given = {k for k in self.model_fields_set if getattr(self, k) is not None}
        allowed = _SHAPE_KEYS[self.shape]
        stray = sorted((given & _GEOMETRY_KEYS) - allowed)
        if stray:
            owners = {k: [s for s, keys in _SHAPE_KEYS.items() if k in keys] for k in stray}
            said = "; ".join(
                f"{k} is for shape = {' or '.join(map(repr, v))}" for k, v in owners.items()
            )
            raise ValueError(f"shape = {self.shape!r} does not take {', '.join(stray)} ({said})")
        if self.shape == "rigid" and given & _MATERIAL:
            raise ValueError(
                "shape = 'rigid' is given by its tensors: density and refractive_index do not "
                "apply (give mass, moments_of_inertia, polarizability)"
            )
        if self.shape == "spheroid":
            if self.semi_axis_long is None or self.semi_axis_short is None:
                raise ValueError("a spheroid needs semi_axis_long and semi_axis_short")
            if self.semi_axis_long < self.semi_axis_short:
                raise ValueError("semi_axis_long must be >= semi_axis_short (prolate spheroid)")
        required = {
            "ellipsoid": ("semi_axes",),
            "cluster": ("spheres",),
            "rigid": ("mass", "moments_of_inertia", "polarizability", "feedback_length"),
        }.get(self.shape, ())
        missing = [k for k in required if getattr(self, k) is None]
        if missing:
            raise ValueError(f"shape = {self.shape!r} needs {', '.join(missing)}")
        if self.shape == "rigid":
            from .rigid_system import RigidParticle

            # RigidRotor's checks: moments positive, triangle inequality, a symmetric table
            RigidParticle.from_tensors(
                self.mass, self.moments_of_inertia, self.polarizability, self.feedback_length
            )
        if self.shape == "cluster":
            from .bodies import validate_spheres

            validate_spheres([(s.center, s.radius) for s in self.spheres])
        return self

    @property
    def symmetric(self) -> bool:
        """Whether the particle is one of the paper's symmetric tops (their own fast engine)."""
        return self.shape in SYMMETRIC_SHAPES

    def build(self):
        """The particle: a Dumbbell or Spheroid (symmetric tops) or a
        :class:`nanorotor.rigid_system.RigidParticle` (ellipsoid, cluster, rigid)."""
        if self.shape == "dumbbell":
            return Dumbbell(
                self.radius if self.radius is not None else 85e-9,
                self.density,
                self.refractive_index,
                self.polarizability_model or "cluster",
            )
        if self.shape == "spheroid":
            return Spheroid(
                self.semi_axis_long, self.semi_axis_short, self.density, self.refractive_index
            )
        from .rigid_system import RigidParticle

        if self.shape == "ellipsoid":
            return RigidParticle.ellipsoid(
                self.semi_axes, self.density, self.refractive_index, self.feedback_length
            )
        if self.shape == "cluster":
            spheres = [(tuple(s.center), s.radius) for s in self.spheres]
            return RigidParticle.cluster(
                spheres, self.density, self.refractive_index, self.feedback_length
            )
        return RigidParticle.from_tensors(
            self.mass, self.moments_of_inertia, self.polarizability, self.feedback_length
        )


def _isotropic(p: ParticleConfig) -> bool:
    """Whether a general body's polarizability is isotropic (by its inputs, before any solve):
    one sphere, equal semi-axes, or a tensor with three equal eigenvalues."""
    import numpy as np

    if p.shape == "cluster":
        return len(p.spheres) == 1
    if p.shape == "ellipsoid":
        return max(p.semi_axes) - min(p.semi_axes) <= 1e-12 * max(p.semi_axes)
    if p.shape == "rigid":
        a = np.array(p.polarizability, dtype=float)
        w = np.linalg.eigvalsh(np.diag(a) if a.ndim == 1 else 0.5 * (a + a.T))
        return float(w[-1] - w[0]) <= 1e-12 * float(np.max(np.abs(w)))
    return False


class TrapConfig(_Section):
    wavelength: Length = Field(default=1550e-9, gt=0)
    power: Power = Field(default=0.5, gt=0)
    numerical_aperture: float = Field(default=0.45, gt=0, le=1)
    ellipticity: Angle = Field(default=0.0, ge=0, lt=math.pi / 4)
    angular_frequency: AngularFrequency | None = Field(default=None, gt=0)
    #: sets E0 directly (instead of power and numerical_aperture)
    field_amplitude: ElectricField | None = Field(default=None, gt=0)
    #: "plane": the field of the focus without spatial dependence, the centre of mass fixed (the
    #: paper's); "gaussian": the paraxial Gaussian focus, the centre of mass moving in it (six
    #: degrees of freedom, nanorotor.focus, issue 25)
    beam: Literal["plane", "gaussian"] = "plane"
    #: gravity's acceleration (three components, lab frame) on the centre of mass (gaussian)
    gravity: Annotated[list[Acceleration], Field(min_length=3, max_length=3)] | None = None

    @model_validator(mode="after")
    def _beam(self) -> TrapConfig:
        if self.beam == "gaussian" and self.angular_frequency is not None:
            raise ValueError(
                "trap.beam = 'gaussian' needs the laser's field (the focus's depth and "
                "gradients): give power and numerical_aperture, or field_amplitude, not "
                "angular_frequency (the rotation-only shortcut)"
            )
        if self.gravity is not None and self.beam != "gaussian":
            raise ValueError(
                "trap.gravity acts on the centre of mass, which moves only with trap.beam = "
                "'gaussian'"
            )
        return self

    @model_validator(mode="after")
    def _one_field(self) -> TrapConfig:
        if self.field_amplitude is not None and self.angular_frequency is not None:
            raise ValueError(
                "give either field_amplitude (E0) or angular_frequency (omega), not both"
            )
        clash = sorted({"power", "numerical_aperture"} & self.model_fields_set)
        if self.field_amplitude is not None and clash:
            raise ValueError(
                f"field_amplitude sets E0 directly: leave out {', '.join(clash)} "
                "(the wavelength still sets the shot noise)"
            )
        return self

    def build(self) -> Trap:
        return Trap(
            self.wavelength,
            self.power,
            self.numerical_aperture,
            self.ellipticity,
            self.angular_frequency,
            self.field_amplitude,
        )


class ScheduleEntry(_Section):
    time: Time = Field(ge=0)
    strength: Strength = Field(ge=0)


def _signal(v: Any) -> str:
    """A signal name: the symmetric top's (SIGNALS) or any ``+`` sum of the rigid-body terms
    (zeta, the libration about lab x, is for general bodies; checked against the shape)."""
    if not isinstance(v, str):
        raise ValueError(f"signal must be a name, got {v!r}")
    if v in SIGNALS:
        return v
    from .models.rigid import RIGID_TERMS, parse_rigid_signal  # (here: the rigid-body model)

    try:
        parse_rigid_signal(v)
    except ValueError:
        raise ValueError(
            f"unknown signal {v!r}; allowed: {', '.join(SIGNALS)}, or for a general body any "
            f"'+' sum of {', '.join(RIGID_TERMS)}"
        ) from None
    return v


class FeedbackConfig(_Section):
    signal: Annotated[str, BeforeValidator(_signal)] = "none"
    strength: Strength = Field(default=0.0, ge=0)
    schedule: list[ScheduleEntry] = Field(default_factory=list)
    max_modulation: float | None = Field(default=None, ge=0)
    detection_noise: NoisePSD = Field(default=0.0, ge=0)
    delay: Time = Field(default=0.0, ge=0)
    detector: Literal["ideal", "pbs45", "split"] = "ideal"
    clip_modulation: bool = True
    # the measured loop's laws ([measurement]; nanorotor.control, docs/feedback.md)
    law: Literal["parametric", "cold-damping", "lqg"] | None = None
    estimator: Literal["none", "kalman", "bandpass"] | None = None
    #: cold damping's gamma_fb (1/s): one value, one per mode x, y, z, or "optimal"
    damping: Rate | Literal["optimal"] | list[Rate | Literal["optimal"]] | None = None
    #: LQG's control cost rho (dimensionless, > 0), one per mode, or "optimal"
    control_cost: float | Literal["optimal"] | list[float | Literal["optimal"]] | None = None
    actuator: Literal["torque", "polarization"] | None = None
    max_torque: Torque | None = Field(default=None, gt=0)
    #: the modes (lab axes) the law acts on (default: every confined one the actuator reaches)
    modes: list[Literal["x", "y", "z"]] | None = None
    #: the band-pass estimator's centre omega_c (rad/s; default each mode's omega_k) and width
    #: Delta (1/s; default omega_k / 10)
    bandpass_center: AngularFrequency | None = Field(default=None, gt=0)
    bandpass_width: Rate | None = Field(default=None, gt=0)

    @property
    def linear(self) -> bool:
        """Whether the law is a linear one of the measured loop (cold damping, LQG)."""
        return self.law in ("cold-damping", "lqg")

    @model_validator(mode="after")
    def _linear_law(self) -> FeedbackConfig:
        law = self.law or "parametric"
        loop_keys = ("damping", "control_cost", "actuator", "max_torque", "modes")
        if self.estimator != "bandpass":
            given = [k for k in ("bandpass_center", "bandpass_width") if getattr(self, k)]
            if given:
                raise ValueError(
                    f"feedback.{given[0]} belongs to the band-pass estimator: set "
                    f"feedback.estimator = 'bandpass' (got {self.estimator!r})"
                )
        if not self.linear:
            given = [k for k in loop_keys if getattr(self, k) is not None]
            if given:
                raise ValueError(
                    f"feedback.{given[0]} belongs to a linear law: set feedback.law = "
                    f"'cold-damping' or 'lqg' (got law = {law!r})"
                )
            return self  # an estimator: parametric feedback on the record (Config checks)
        if self.estimator in (None, "none"):
            raise ValueError(
                f"feedback.law = {law!r} acts on an estimate of the modes: set "
                "feedback.estimator = 'kalman' (or 'bandpass' for cold damping)"
            )
        if law == "lqg" and self.estimator != "kalman":
            raise ValueError(
                f"feedback.law = 'lqg' is the LQR gain on the Kalman estimate: set "
                f"feedback.estimator = 'kalman' (got {self.estimator!r})"
            )
        if law == "lqg" and self.damping is not None:
            raise ValueError("feedback.damping is cold damping's gain; LQG takes control_cost")
        if law == "cold-damping" and self.control_cost is not None:
            raise ValueError("feedback.control_cost is LQG's; cold damping takes damping")
        for key in ("damping", "control_cost"):
            v = getattr(self, key)
            vals = v if isinstance(v, list) else [v]
            if isinstance(v, list) and len(v) != 3:
                raise ValueError(
                    f"feedback.{key} takes one value, 'optimal', or three (modes x, y, z); "
                    f"got {len(v)}"
                )
            for x in vals:
                if isinstance(x, float | int) and not (math.isfinite(x) and x > 0):
                    raise ValueError(f"feedback.{key} must be > 0 or 'optimal', got {v!r}")
        if self.signal != "none" or self.strength > 0 or self.schedule:
            raise ValueError(
                f"feedback.law = {law!r} replaces parametric feedback: remove feedback.signal, "
                "strength and schedule"
            )
        if self.detection_noise > 0:
            raise ValueError(
                f"feedback.law = {law!r}: detection_noise belongs to parametric feedback on an "
                "ideal signal (the measured loop's noise is [measurement]: the imprecision, or "
                "a detector's shot noise at measurement.efficiency)"
            )
        return self

    def gain(self) -> float | tuple[float | None, ...] | None:
        """The law's gain for nanorotor.control.loop.measured_loop (None: the optimum)."""
        v = self.damping if self.law == "cold-damping" else self.control_cost
        if v is None or v == "optimal":
            return None
        if isinstance(v, list):
            return tuple(None if x == "optimal" else float(x) for x in v)
        return float(v)

    @model_validator(mode="after")
    def _detector_signal(self) -> FeedbackConfig:
        need = {"pbs45": "py", "split": "pz"}.get(self.detector)
        if need is not None and self.signal not in (need, "none"):
            raise ValueError(
                f"detector = {self.detector!r} measures {need}: use signal = {need!r} "
                f"(got {self.signal!r})"
            )
        return self

    @model_validator(mode="after")
    def _increasing(self) -> FeedbackConfig:
        times = [e.time for e in self.schedule]
        if any(b <= a for a, b in zip(times, times[1:], strict=False)):
            raise ValueError(f"schedule times must increase strictly, got {times}")
        return self

    def build(self) -> Feedback:
        return Feedback(
            self.signal,
            self.strength,
            tuple((e.time, e.strength) for e in self.schedule),
            self.max_modulation,
            self.detection_noise,
            self.delay,
            self.detector,
            clip_modulation=self.clip_modulation,
        )


def _gas(v: Any) -> str | float:
    """A gas name ("N2", "air", "He"), a molecular mass in kg, or a mass string ("28 u")."""
    from .noise import resolve_gas

    if isinstance(v, bool) or not isinstance(v, str | int | float):
        raise ValueError(f"gas must be a name or a molecular mass, got {v!r}")
    try:
        resolve_gas(v)
        return v
    except ValueError as exc:
        first = str(exc)
    if isinstance(v, str):
        try:
            mass = to_si(v, "kg")
        except ValueError:
            raise ValueError(first) from None
        resolve_gas(mass)
        return mass
    raise ValueError(first)


class EnvironmentConfig(_Section):
    temperature: Temperature = Field(default=300.0, gt=0)
    pressure: Pressure = Field(default=0.0, ge=0)
    gas_temperature: Temperature | None = Field(default=None, gt=0)
    gas: Annotated[str | float, BeforeValidator(_gas)] = "N2"
    #: per-body-axis gas damping rates (Gamma_x, Gamma_y, Gamma_z) at the configured pressure
    #: (general rigid bodies; instead of the shape's gas model)
    rotational_damping: Annotated[list[Rate], Field(min_length=3, max_length=3)] | None = None

    @model_validator(mode="after")
    def _damping(self) -> EnvironmentConfig:
        if self.rotational_damping is not None:
            bad = [g for g in self.rotational_damping if not (math.isfinite(g) and g >= 0)]
            if bad:
                raise ValueError(
                    f"rotational_damping rates must be >= 0 (1/s), got {self.rotational_damping}"
                )
            if self.pressure <= 0 and any(g > 0 for g in self.rotational_damping):
                raise ValueError(
                    "rotational_damping is the gas damping at the configured pressure: set "
                    "environment.pressure > 0 (the rates set the temperature of the noise too)"
                )
        return self


class NoiseConfig(_Section):
    shot_noise: StrictBool = False


class MeasurementConfig(_Section):
    """``[measurement]``: the record of the librations y_k = theta_k + imprecision (issue 23,
    docs/feedback.md), at the quantum limit of ``efficiency`` eta (0 < eta <= 1), or with the
    two-sided ``imprecision`` S_imp (rad^2/Hz; one value or one per mode x, y, z). Its
    backaction, the photon recoil, is on with it (noise.shot_noise)."""

    efficiency: float | None = None
    imprecision: AnglePSD | list[AnglePSD] | None = None

    @model_validator(mode="after")
    def _one(self) -> MeasurementConfig:
        e, imp = self.efficiency, self.imprecision
        if e is not None and imp is not None:
            raise ValueError(
                f"[measurement] takes efficiency or imprecision, not both (got efficiency = "
                f"{e!r} and imprecision = {imp!r})"
            )
        if e is None and imp is None:
            raise ValueError(
                "[measurement] takes efficiency (the quantum limit at that detection "
                "efficiency) or imprecision (S_imp in rad^2/Hz): one of the two"
            )
        if e is not None and not (math.isfinite(e) and 0 < e <= 1):
            raise ValueError(
                "measurement.efficiency must be in (0, 1] (the fraction of the scattered "
                f"light's information recorded; 1: the quantum limit), got {e!r}"
            )
        imp = self.imprecision
        vals = imp if isinstance(imp, list) else [] if imp is None else [imp]
        if isinstance(imp, list) and len(imp) != 3:
            raise ValueError(
                f"measurement.imprecision takes one value or three (modes x, y, z), got {len(imp)}"
            )
        for v in vals:
            if not (math.isfinite(v) and v > 0):
                raise ValueError(f"measurement.imprecision must be > 0 (rad^2/Hz), got {imp!r}")
        return self


class InitialConfig(_Section):
    """A fixed initial state: Euler angles and rates (the symmetric top, paper Appendix A), or a
    unit quaternion (w, x, y, z) body -> lab and the body angular velocity (any body)."""

    alpha: Angle | None = None
    beta: Angle | None = Field(default=None, gt=0, lt=math.pi)
    gamma: Angle | None = None
    alpha_dot: AngularFrequency | None = None
    beta_dot: AngularFrequency | None = None
    omega3: AngularFrequency | None = None
    quaternion: Annotated[list[float], Field(min_length=4, max_length=4)] | None = None
    body_angular_velocity: (
        Annotated[list[AngularFrequency], Field(min_length=3, max_length=3)] | None
    ) = None

    @model_validator(mode="after")
    def _one_kind(self) -> InitialConfig:
        euler = sorted(k for k in _EULER_KEYS if getattr(self, k) is not None)
        if self.quaternion is not None or self.body_angular_velocity is not None:
            if euler:
                raise ValueError(
                    f"give the state by quaternion and body_angular_velocity or by Euler angles, "
                    f"not both (got {', '.join(euler)} too)"
                )
            if self.quaternion is None:
                raise ValueError("body_angular_velocity needs a quaternion")
            norm = math.sqrt(sum(float(c) ** 2 for c in self.quaternion))
            if not (math.isfinite(norm) and norm > 1e-12):
                raise ValueError(
                    f"quaternion must be a nonzero (w, x, y, z), got {self.quaternion}"
                )
        elif self.alpha is None or self.beta is None:
            missing = " and ".join(
                f"initial.{k}" for k in ("alpha", "beta") if getattr(self, k) is None
            )
            raise ValueError(
                f"{missing} missing: an initial state needs alpha and beta (Euler angles) or a "
                "quaternion"
            )
        return self

    @property
    def by_quaternion(self) -> bool:
        return self.quaternion is not None

    def unit_quaternion(self) -> tuple[float, float, float, float]:
        """The quaternion normalised to 1 (w, x, y, z)."""
        norm = math.sqrt(sum(float(c) ** 2 for c in self.quaternion))
        return tuple(float(c) / norm for c in self.quaternion)

    def body_rates(self) -> tuple[float, float, float]:
        """Body angular velocity (rad/s), 0 if not given."""
        w = self.body_angular_velocity
        return (0.0, 0.0, 0.0) if w is None else tuple(float(x) for x in w)

    def orientation_and_rates(self) -> tuple[tuple[float, ...], tuple[float, float, float]]:
        """(unit quaternion body -> lab (w, x, y, z), body angular velocity (rad/s)) of this
        state, for any body: as given, or from the z-y'-z'' Euler angles, R = Rz(alpha)
        Ry(beta) Rz(gamma), with the body rates of paper Eqs. (A7)-(A9): omega1 = beta_dot
        sin(gamma) - alpha_dot sin(beta) cos(gamma), omega2 = beta_dot cos(gamma) + alpha_dot
        sin(beta) sin(gamma), omega3 as given."""
        if self.by_quaternion:
            return self.unit_quaternion(), self.body_rates()
        import numpy as np

        from .models.rigid import quaternion_multiply

        a, b, g, a_dot, b_dot, w3 = self.euler()

        def about(axis: int, angle: float) -> np.ndarray:  # rotation by angle about body axis
            q = np.zeros(4)
            q[0], q[1 + axis] = math.cos(0.5 * angle), math.sin(0.5 * angle)
            return q

        q = quaternion_multiply(quaternion_multiply(about(2, a), about(1, b)), about(2, g))
        w1 = b_dot * math.sin(g) - a_dot * math.sin(b) * math.cos(g)
        w2 = b_dot * math.cos(g) + a_dot * math.sin(b) * math.sin(g)
        return tuple(float(c) for c in q), (w1, w2, w3)

    def euler(self) -> tuple[float, ...]:
        """(alpha, beta, gamma, alpha_dot, beta_dot, omega3), missing rates 0."""
        return tuple(
            0.0 if getattr(self, k) is None else float(getattr(self, k))
            for k in ("alpha", "beta", "gamma", "alpha_dot", "beta_dot", "omega3")
        )


_EULER_KEYS = ("alpha", "beta", "gamma", "alpha_dot", "beta_dot", "omega3")


METHODS = ("fast", "reference")
#: run.kinetic: how the general-body engine solves the free rotation between kicks
KINETIC_CHOICES = ("split", "exact")


class RunConfig(_Section):
    trajectories: int = Field(default=100, ge=1)
    duration: Time = Field(default=1e-3, gt=0)
    seed: int = Field(default=1, ge=0)
    method: Literal[METHODS] = "fast"  # type: ignore[valid-type]
    #: the fast engine's composition method (nanorotor.integrators.compositions)
    integrator: Literal[tuple(COMPOSITIONS)] = DEFAULT_COMPOSITION.name  # type: ignore[valid-type]
    steps_per_period: float | None = Field(default=None, gt=0)
    chunk_size: int = Field(default=256, ge=1)
    #: which engine runs the body (nanorotor.engines); absent: "auto"
    engine: Literal["auto", "symmetric", "general"] | None = None
    #: the general engine's step rule: "libration" (absent: the libration frequencies and the
    #: feedback depth) or "any-state" (also at most a fixed rotation per step at the ensemble's
    #: rotation-rate bound; rotation error <= 1e-6 over 0.5 ms for any state, at 3-15x the
    #: steps; docs/integrator.md "The rate rule")
    step_rule: Literal["libration", "any-state"] | None = None
    #: the fast engine's free rotation between kicks (general bodies): "split" (the default,
    #: unset: the symmetric top plus a split remainder) or "exact" (Jacobi elliptic functions);
    #: docs/integrator.md says when each wins. Unset stays out of the resolved config.
    kinetic: Literal[KINETIC_CHOICES] | None = None  # type: ignore[valid-type]


OUTPUT_VARIABLES = SERIES_VARIABLES


#: what ``variables`` may name: the series of the results contract and the detector traces
#: (nanorotor.outputs.detector.DETECTOR_SIGNALS); ``statistics``, ``final`` and ``psd`` take
#: the series of one value per sample (not quaternion, mode_energy), occupation (per mode) and
#: the traces
WRITABLE_VARIABLES = (*OUTPUT_VARIABLES, "p45", "px")
REDUCIBLE_VARIABLES = (
    *SYMMETRIC_TOP_VARIABLES,
    *REDUCIBLE_COMPONENT_VARIABLES,
    "com_energy",
    "p45",
    "px",
)
PRECISIONS = ("float64", "float32")


class OutputConfig(_Section):
    """``[output]``: per-trajectory series (``variables``) and, optional (docs/outputs.md),
    reductions computed while the trajectories run: ``statistics`` (mean, std, quantiles over
    trajectories at every sample), ``final`` (value at the last sample), ``psd`` (ensemble
    mean Welch PSD with segments of ``psd_window``); ``precision`` of the written series.
    Unset keys stay out of the resolved config (a config without them is today's)."""

    sample_interval: Time = Field(default=1e-6, gt=0)
    variables: list[Literal[WRITABLE_VARIABLES]] = Field(  # type: ignore[valid-type]
        default_factory=lambda: list(SYMMETRIC_TOP_VARIABLES)
    )
    statistics: list[Literal[REDUCIBLE_VARIABLES]] | None = None  # type: ignore[valid-type]
    final: list[Literal[REDUCIBLE_VARIABLES]] | None = None  # type: ignore[valid-type]
    psd: list[Literal[REDUCIBLE_VARIABLES]] | None = None  # type: ignore[valid-type]
    psd_window: Time | None = Field(default=None, gt=0)
    #: optional [start, stop) (s) of the samples the PSD takes (default: the whole run)
    psd_span: (
        Annotated[list[Annotated[Time, Field(ge=0)]], Field(min_length=2, max_length=2)] | None
    ) = None
    precision: Literal[PRECISIONS] | None = None  # type: ignore[valid-type]

    @model_validator(mode="after")
    def _unique(self) -> OutputConfig:
        for key in ("variables", "statistics", "final", "psd"):
            names = getattr(self, key) or []
            twice = sorted({v for v in names if names.count(v) > 1})
            if twice:
                raise ValueError(f"output.{key} names {', '.join(twice)} more than once")
        if self.psd and self.psd_window is None:
            raise ValueError(
                "output.psd needs output.psd_window, the Welch segment length (e.g. '4 ms')"
            )
        if self.psd_span is not None:
            if not self.psd:
                raise ValueError("output.psd_span is the time span of output.psd: set psd too")
            start, stop = self.psd_span
            if not stop > start:
                raise ValueError(
                    f"output.psd_span = [{start:g}, {stop:g}] s must have start < stop"
                )
        return self

    def psd_sample_range(self, n_samples: int) -> tuple[int, int]:
        """[i0, i1) of the samples the PSD takes (t_i = i sample_interval)."""
        if self.psd_span is None:
            return 0, n_samples
        dt = self.sample_interval
        bounds = []
        for label, t in zip(("start", "stop"), self.psd_span, strict=True):
            ratio = t / dt
            i = int(round(ratio))
            if abs(ratio - i) > 1e-6 * max(1.0, ratio):
                raise ValueError(
                    f"output.psd_span {label} = {t:g} s must be a whole number of "
                    f"output.sample_interval = {dt:g} s"
                )
            bounds.append(i)
        i0, i1 = bounds
        if i1 > n_samples - 1:
            raise ValueError(
                f"output.psd_span stop = {self.psd_span[1]:g} s is after the end of the run"
            )
        return i0, i1

    @property
    def series_dtype(self) -> str:
        """dtype of the per-trajectory series written: "float64" unless precision says."""
        return self.precision or "float64"

    @property
    def reduces(self) -> bool:
        """Whether any reduction (statistics, final, psd) is asked for."""
        return bool(self.statistics or self.final or self.psd)


class Config(_Section):
    """The whole run description. ``Config()`` is the paper's defaults."""

    particle: ParticleConfig = Field(default_factory=ParticleConfig)
    trap: TrapConfig = Field(default_factory=TrapConfig)
    feedback: FeedbackConfig = Field(default_factory=FeedbackConfig)
    environment: EnvironmentConfig = Field(default_factory=EnvironmentConfig)
    noise: NoiseConfig = Field(default_factory=NoiseConfig)
    measurement: MeasurementConfig | None = None
    initial: InitialConfig | None = None
    run: RunConfig = Field(default_factory=RunConfig)
    output: OutputConfig = Field(default_factory=OutputConfig)

    @model_validator(mode="after")
    def _shape_fits(self) -> Config:
        """The engine that runs this config (nanorotor.engines: one table of what each engine
        has), then what the physics of the body needs."""
        from .engines import choose_engine

        choose_engine(self)
        p = self.particle
        if p.symmetric:
            env = self.environment
            if p.shape == "spheroid" and env.pressure > 0:
                from .noise import gas_damping_rates

                try:
                    gas_damping_rates(
                        p.build(), env.pressure, env.gas_temperature or env.temperature, env.gas
                    )
                except ValueError as exc:
                    raise ValueError(f"environment.pressure = {env.pressure:g} Pa: {exc}") from None
            return self
        if _isotropic(p):
            raise ValueError(
                f"particle: this {p.shape} has an isotropic polarizability (a sphere): the light "
                "exerts no torque, so there is no libration to simulate"
            )
        env = self.environment
        if env.pressure > 0 and env.rotational_damping is None:
            if p.shape == "rigid":
                raise ValueError(
                    "environment.pressure > 0 with shape = 'rigid': a body given by its tensors "
                    "has no gas model; give environment.rotational_damping = [Gamma_x, Gamma_y, "
                    "Gamma_z] (1/s) at that pressure"
                )
            if p.shape == "ellipsoid":
                from .bodies import ellipsoid_gas_damping

                t_gas = env.gas_temperature or env.temperature
                try:
                    ellipsoid_gas_damping(p.semi_axes, p.density, env.pressure, t_gas, env.gas)
                except ValueError as exc:
                    raise ValueError(
                        f"environment.pressure = {env.pressure:g} Pa: {exc}; or give "
                        "environment.rotational_damping"
                    ) from None
        if self.trap.angular_frequency is not None:
            raise ValueError(
                "trap.angular_frequency is the symmetric top's shortcut; a general body's "
                "frequencies follow from its polarizability and E0: give trap.field_amplitude "
                "(or power and numerical_aperture)"
            )
        return self

    @property
    def engine(self) -> str:
        """The engine that runs this config: "symmetric" (the symmetric top's fast path) or
        "general" (any rigid body), by ``run.engine`` and :data:`nanorotor.engines.FEATURES`."""
        from .engines import choose_engine

        return choose_engine(self)

    @model_validator(mode="after")
    def _measured_loop(self) -> Config:
        fb = self.feedback
        if fb.linear and self.measurement is None:
            raise ValueError(
                f"feedback.law = {fb.law!r} acts on a measurement: add [measurement] with "
                "efficiency (0 < eta <= 1) or imprecision"
            )
        on_record = self.measurement is not None and not fb.linear
        if fb.estimator not in (None, "none") and self.measurement is None:
            raise ValueError(
                f"feedback.estimator = {fb.estimator!r} estimates the modes from a record: add "
                "[measurement] with efficiency (0 < eta <= 1) or imprecision, for a linear "
                "feedback.law or parametric feedback on the record"
            )
        if on_record:
            if fb.estimator != "kalman":
                raise ValueError(
                    "[measurement] with parametric feedback: the modulation's q q' comes from "
                    "the Kalman estimate of the record (feedback.estimator = 'kalman'; the "
                    "band-pass's phase at the loop's sample rate heats a modulated mode, "
                    f"measured; got {fb.estimator!r}), or set a linear feedback.law"
                )
            if fb.signal == "none" or not (fb.strength > 0 or fb.schedule):
                raise ValueError(
                    "[measurement] with parametric feedback needs feedback.signal and "
                    "strength (or a schedule), or a linear feedback.law"
                )
            if fb.detection_noise > 0:
                raise ValueError(
                    "[measurement]: the record's imprecision replaces feedback.detection_noise"
                )
        wanted = {"record", "estimate", "estimate_rate"} & set(self.output.variables)
        if wanted and self.measurement is None:
            raise ValueError(
                f"output.variables {', '.join(sorted(wanted))} "
                f"{'is' if len(wanted) == 1 else 'are'} the measured loop's: add [measurement] "
                "(efficiency or imprecision) and feedback.law = 'cold-damping' or 'lqg' (or "
                "parametric feedback with estimator = 'kalman')"
            )
        if self.measurement is not None and self.run.method == "reference":
            raise ValueError(
                "[measurement] needs run.method = 'fast' (the reference routes have no "
                "measured loop)"
            )
        if self.measurement is not None:
            self._rigid_system()  # the loop's own checks (modes, actuator), as ValueErrors
        return self

    @model_validator(mode="after")
    def _detector_needs_linear(self) -> Config:
        if self.feedback.detector != "ideal" and self.trap.ellipticity != 0:
            raise ValueError(
                "feedback.detector is implemented for linear polarisation (trap.ellipticity = 0)"
            )
        return self

    @model_validator(mode="after")
    def _gaussian_beam(self) -> Config:
        from .variables import COM_VARIABLES

        wanted = sorted(set(COM_VARIABLES) & set(self.output.variables))
        if self.trap.beam != "gaussian":
            if wanted:
                raise ValueError(
                    f"output.variables {', '.join(wanted)}: the centre of mass moves only with "
                    "trap.beam = 'gaussian' (the plane beam holds it fixed)"
                )
            return self
        fb, env = self.feedback, self.environment
        noisy = env.pressure > 0 or self.noise.shot_noise or self.measurement is not None
        if noisy:
            raise ValueError(
                "trap.beam = 'gaussian' runs without noise so far: the centre of mass's gas "
                "damping and photon recoil are not implemented yet (set environment.pressure "
                "= 0, noise.shot_noise = false, and no [measurement])"
            )
        if fb.delay > 0 or fb.detection_noise > 0 or fb.detector != "ideal":
            raise ValueError(
                "trap.beam = 'gaussian' with feedback.delay, detection_noise or a detector is "
                "not implemented yet (the detector's response to the position is not modelled)"
            )
        if self.run.method == "reference":
            raise ValueError("trap.beam = 'gaussian' needs run.method = 'fast'")
        if self.run.engine != "symmetric":  # (the engine table refuses the symmetric one)
            self._rigid_system()  # the focus's own checks (can it trap the body?)
        return self

    @model_validator(mode="after")
    def _lab_feedback_needs_fast(self) -> Config:
        fb = self.feedback
        if self.run.method == "reference" and (fb.delay > 0 or fb.detection_noise > 0):
            raise ValueError(
                "feedback.delay and feedback.detection_noise need run.method = 'fast' "
                "(the reference routes model an ideal detector)"
            )
        return self

    @model_validator(mode="after")
    def _sampling(self) -> Config:
        dt, T = self.output.sample_interval, self.run.duration
        if dt > T:
            raise ValueError(
                f"output.sample_interval = {dt:g} s is longer than run.duration = {T:g} s"
            )
        ratio = T / dt
        if abs(ratio - round(ratio)) > 1e-6 * max(1.0, ratio):
            raise ValueError(
                f"run.duration = {T:g} s must be a whole number of output.sample_interval "
                f"= {dt:g} s (ratio {ratio:.6g})"
            )
        w = self.output.psd_window
        if self.output.psd and w is not None:
            r = w / dt
            if round(r) < 2 or abs(r - round(r)) > 1e-6 * r:
                raise ValueError(
                    f"output.psd_window = {w:g} s must be a whole number (>= 2) of "
                    f"output.sample_interval = {dt:g} s (ratio {r:.6g})"
                )
            if round(r) > self.n_samples:
                raise ValueError(
                    f"output.psd_window = {w:g} s is longer than run.duration = {T:g} s"
                )
            i0, i1 = self.output.psd_sample_range(self.n_samples)
            if i1 - i0 < round(r):
                raise ValueError(
                    f"output.psd_window = {w:g} s is longer than output.psd_span "
                    f"({(i1 - i0) * dt:g} s of samples)"
                )
        out = self.output
        traces = {"p45", "px"} & {*out.variables, *(out.statistics or ()), *(out.final or ())}
        traces |= {"p45", "px"} & set(out.psd or ())
        if traces and self.feedback.detection_noise > 0 and self.trap.ellipticity != 0:
            raise ValueError(
                f"output {', '.join(sorted(traces))} with feedback.detection_noise needs linear "
                "polarisation (trap.ellipticity = 0): the noise is mapped through the "
                "detector's calibration slope (docs/outputs.md)"
            )
        return self

    # --- derived -------------------------------------------------------------------------
    def system(self) -> System | RigidSystem:
        """The physical system this config describes: a :class:`~nanorotor.system.System` for
        the symmetric tops, a :class:`~nanorotor.rigid_system.RigidSystem` for other shapes."""
        env = self.environment
        if self.engine == "general":
            return self._rigid_system()
        particle, trap, feedback = self.particle.build(), self.trap.build(), self.feedback.build()
        if feedback.detector != "ideal":
            from dataclasses import replace

            from .detection import axial_offset_force_balance, detector_quadratic_form

            form = detector_quadratic_form(
                feedback.detector,
                particle=particle,
                trap=trap,
                offset=axial_offset_force_balance(particle, trap),
            )
            feedback = replace(feedback, detector_form=form)
        return System(particle, trap, feedback, env.temperature, self._environment())

    def _environment(self) -> Environment:
        env = self.environment
        shot = self.noise.shot_noise or self.measurement is not None  # the record's backaction
        return Environment(env.pressure, env.gas_temperature, env.gas, shot)

    def _rigid_system(self) -> RigidSystem:
        from .models.rigid import RigidFeedback
        from .rigid_system import RigidSystem

        env, fb = self.environment, self.feedback
        damping = env.rotational_damping
        particle, trap = self.particle.build(), self.trap.build()
        if self.particle.symmetric:  # a symmetric top on the general engine
            from .rigid_system import RigidParticle, symmetric_top_trap

            top = System(
                particle, trap, temperature=env.temperature, environment=self._environment()
            )
            gamma_perp, gamma_axial = top.gas_damping
            damping = (gamma_perp, gamma_perp, gamma_axial)
            trap = symmetric_top_trap(particle, trap)
            particle = RigidParticle.from_symmetric_top(particle, self.particle.shape)
        form = None
        # with a [measurement] the detector is the measured loop's sensor, not the modulation's
        detector = fb.detector if self.measurement is None else "ideal"
        if detector != "ideal":
            from .feedback.rigid_detector import rigid_detector_form

            form = rigid_detector_form(detector, particle=particle, trap=trap)
        system = RigidSystem(
            particle,
            trap,
            RigidFeedback(
                fb.signal,
                fb.strength,
                tuple((e.time, e.strength) for e in fb.schedule),
                fb.max_modulation,
                fb.detection_noise,
                # a measured loop's delay is the loop's (its torque or its modulation)
                0.0 if (fb.linear or self.measurement is not None) else fb.delay,
                fb.clip_modulation,
                detector,
                None if form is None else tuple(float(c) for c in form),
            ),
            env.temperature,
            self._environment(),
            None if damping is None else tuple(damping),
        )
        if self.trap.beam == "gaussian":
            from .focus import focus_motion

            try:
                motion = focus_motion(
                    particle, system.trap, system.rotor, gravity=self.trap.gravity
                )
            except ValueError as exc:
                raise ValueError(f"trap.beam = 'gaussian': {exc}") from None
            system = system.replace(focus=motion)
        if self.measurement is None:
            return system
        from .control.loop import measured_loop

        ms = self.measurement
        imp = ms.imprecision
        loop = measured_loop(
            system,
            law=fb.law or "parametric",
            estimator=fb.estimator,
            efficiency=ms.efficiency,
            imprecision=tuple(imp) if isinstance(imp, list) else imp,
            gain=fb.gain(),
            modes=None if fb.modes is None else tuple(fb.modes),
            actuator=fb.actuator or "torque",
            max_torque=fb.max_torque,
            bandpass_width=fb.bandpass_width,
            bandpass_center=fb.bandpass_center,
            delay=fb.delay,
            sensor=fb.detector,
        )
        return system.replace(loop=loop)

    @property
    def n_samples(self) -> int:
        """Number of samples per trajectory, including t = 0."""
        return int(round(self.run.duration / self.output.sample_interval)) + 1

    def sample_times(self):
        """Sample times (s), 0 .. duration."""
        import numpy as np

        return np.arange(self.n_samples) * self.output.sample_interval

    def to_toml_dict(self) -> dict:
        """The resolved config (SI numbers) as a plain dict; parsing it again gives this config
        (the defaults that the checks refuse where they do not apply are left out: a ``rigid``
        body's density and refractive index, the laser's power and aperture beside
        ``trap.field_amplitude``)."""
        data = self.model_dump(mode="json", exclude_none=True)
        if self.particle.shape == "rigid":
            for key in _MATERIAL:
                data["particle"].pop(key, None)
        if self.trap.field_amplitude is not None:
            data["trap"].pop("power", None)
            data["trap"].pop("numerical_aperture", None)
        return data


_MISSING = object()


def _raw_value(data: Any, loc: tuple) -> Any:
    """The value the user wrote at ``loc`` (before unit conversion), or _MISSING."""
    for part in loc:
        try:
            data = data[part]
        except (KeyError, IndexError, TypeError):
            return _MISSING
    return data


def _format_errors(exc: ValidationError, source: str, data: Any = None) -> str:
    lines = []
    for err in exc.errors():
        loc = ".".join(str(p) for p in err["loc"])
        msg = err["msg"].removeprefix("Value error, ")
        if err["type"] == "extra_forbidden":
            msg = "unknown key"
        elif err["type"] == "missing":
            msg = "required value is missing"
        value = err.get("input")
        raw = _raw_value(data, err["loc"]) if data is not None else _MISSING
        if err["type"] == "missing" or isinstance(value, dict):
            shown = ""
        elif raw is not _MISSING and not isinstance(raw, dict) and raw != value:
            unit = KEY_UNITS.get(".".join(str(p) for p in err["loc"][:2]), "")
            si = f" = {value!r} {unit}".rstrip() if unit not in ("", "1") else f" = {value!r}"
            shown = f" (got {raw!r}{si})"
        else:
            shown = f" (got {value!r})"
        lines.append(f"{loc or '<top>'}: {msg}{shown}")
    return f"invalid configuration {source}:\n  " + "\n  ".join(lines)


def _unit_of(annotation: Any) -> str | None:
    """The Unit marker's SI unit in an annotation (through Optional/Union), or None."""
    from typing import get_args

    stack = [annotation]
    while stack:
        ann = stack.pop()
        for meta in getattr(ann, "__metadata__", ()):
            if isinstance(meta, Unit):
                return meta.si
        stack.extend(get_args(ann))
    return None


def _key_units() -> dict[str, str]:
    table: dict[str, str] = {}
    for section, field in Config.model_fields.items():
        model = next(
            (
                a
                for a in (field.annotation, *getattr(field.annotation, "__args__", ()))
                if isinstance(a, type) and issubclass(a, BaseModel)
            ),
            None,
        )
        if model is None:
            continue
        for key, sub in model.model_fields.items():
            # pydantic moves a plain field's Annotated metadata to .metadata; an optional
            # field keeps it inside the union
            marks = [m.si for m in sub.metadata if isinstance(m, Unit)]
            unit = marks[0] if marks else _unit_of(sub.annotation)
            if unit is None and sub.annotation in (int, float):
                unit = "1"
            if unit is not None:
                table[f"{section}.{key}"] = unit
    return table


#: "section.key" -> the SI unit its value is given in ("1": a plain number), for every numeric
#: config key; read from the explicit Unit markers of the fields above (sweeps, file attrs)
KEY_UNITS: dict[str, str] = _key_units()


def parse_config(data: dict, source: str = "") -> Config:
    """Validate a config dict (as read from TOML)."""
    try:
        return Config.model_validate(data)
    except ValidationError as exc:
        raise ConfigError(_format_errors(exc, source, data)) from None


def read_toml(path: str | Path) -> dict:
    """The TOML file as a dict; unreadable or malformed files raise :class:`ConfigError`."""
    p = Path(path)
    try:
        text = p.read_text()
    except OSError as exc:
        raise ConfigError(f"cannot read config {p}: {exc.strerror}") from None
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"invalid TOML in {p}: {exc}") from None


def load_config(path: str | Path | None) -> Config:
    """Read and validate a TOML config; ``None`` gives the built-in defaults."""
    if path is None:
        return parse_config(tomllib.loads(DEFAULT_CONFIG_TOML), "(built-in defaults)")
    return parse_config(read_toml(path), str(path))


#: The paper's cooling simulation (Fig. 3(c) set-up, shortened): used by `nanorotor run` alone.
DEFAULT_CONFIG_TOML = """
[particle]
shape = "dumbbell"
radius = "85 nm"
density = "2000 kg/m^3"
refractive_index = 1.458
[trap]
wavelength = "1550 nm"
power = "500 mW"
numerical_aperture = 0.45
ellipticity = 0.0
angular_frequency = 2.19e6
[feedback]
signal = "py"
strength = "1e7 s/m^2"
[environment]
temperature = 300.0
[run]
trajectories = 100
duration = "1 ms"
seed = 1
method = "fast"
[output]
sample_interval = "1 us"
"""
