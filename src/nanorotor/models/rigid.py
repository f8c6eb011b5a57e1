"""A general rigid body in the trap: three moments of inertia, any real polarizability tensor.

Pure numpy, SI units. The derivations and the checks behind every formula are in
docs/rigid_body.md; PHYSICS.md Sec. 10 states the physics. Conventions:

* Orientation: a unit quaternion q = (w, x, y, z) that rotates body to lab, v_lab = R(q) v_body
  (:func:`rotation_matrix`). The body frame is the principal frame of inertia, I = diag(I_x, I_y,
  I_z); no ordering of the moments is imposed.
* State: (q, pi) with pi the body-frame angular momentum, Omega = I^-1 pi the body angular
  velocity and omega = R Omega the lab angular velocity.
* Field E = E0 (cos th, i sin th, 0), 0 <= th < pi/4. Potential (docs/rigid_body.md Eq. R1)

      U(R) = -(E0^2/4) (cos^2 th alpha_lab,xx + sin^2 th alpha_lab,yy),  alpha_lab = R alpha R^T,

  lab torque (Eq. R2) tau = 2 sum_k w_k (alpha_lab e_k) x e_k, w_x = E0^2 cos^2 th / 4,
  w_y = E0^2 sin^2 th / 4, and body torque R^T tau.
* Equations of motion (Eq. R3), with the parametric feedback m(t) of Eq. (R4):

      q' = 1/2 q (x) (0, Omega),     pi' = pi x Omega + m(t) R^T tau,
      m(t) = clip(1 + chi(t) R_f^2 sum_i q_i q_i', m_min, m_max),  m_min >= 0.

* Axes for signals: the long axis n = R e1 (e1 the eigenvector of the largest eigenvalue of
  alpha, body frame) and the middle axis m = R e2. Signal terms (Eq. R5): ``xi`` = n_y,
  ``eta`` = n_z, ``zeta`` = m_z, ``py`` = n_x n_y, ``pz`` = n_x n_z, joined by ``+``.
  q q' = c(R) . pi is linear in pi (Eq. R6, :func:`product_vector`).
* Energy (Eq. R7): eps = (T + U - U_min)/k_B (K); for a body with two equal moments the spin
  about the third (symmetry) axis is left out of T.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from itertools import permutations
from types import MappingProxyType

import numpy as np

from .. import constants as sc
from ..feedback.signals import Signal
from ..streams import initial_generator

__all__ = [
    "EXAMPLE_BODY",
    "RIGID_TERMS",
    "RIGID_SIGNALS",
    "RigidRotor",
    "RigidFeedback",
    "normalize_quaternion",
    "quaternion_multiply",
    "quaternion_conjugate",
    "rotation_matrix",
    "quaternion_from_matrix",
    "quaternion_rate",
    "parse_rigid_signal",
    "lab_polarizability",
    "potential",
    "potential_excess",
    "lab_torque",
    "body_torque",
    "axes",
    "lab_angular_velocity",
    "signal_values",
    "signal_product",
    "product_vector",
    "feedback_vector",
    "modulation",
    "feedback_kick",
    "rhs",
    "kinetic_energy",
    "energy",
    "equilibrium_rotations",
    "potential_hessian",
    "lab_inertia",
    "libration_frequencies",
    "libration_modes",
    "closed_form_libration_frequencies",
    "linearised_matrix",
    "normal_mode_frequencies",
    "small_rotation",
    "mode_energies",
    "thermal_states",
    "canonical_mean_potential",
]

#: the ideal signal terms of a rigid body, in the order a combined signal sums them
RIGID_TERMS: tuple[str, ...] = ("py", "pz", "xi", "eta", "zeta")
#: the signal names a general body accepts (any ``+`` combination of the terms is accepted too)
RIGID_SIGNALS: tuple[str, ...] = (
    "none",
    "py",
    "pz",
    "py+pz",
    "xi",
    "eta",
    "zeta",
    "xi+eta",
    "xi+eta+zeta",
)
#: relative tolerance below which two moments count as equal (a symmetric top, Eq. R7)
SYMMETRY_RTOL = 1e-12
_N_AXIS_TERMS = ("py", "pz", "xi", "eta")


# --------------------------------------------------------------------------------------------
# Quaternions
# --------------------------------------------------------------------------------------------


def normalize_quaternion(q: np.ndarray) -> np.ndarray:
    """q / |q| for quaternions (..., 4); a zero quaternion raises ValueError."""
    q = np.asarray(q, dtype=float)
    if q.shape[-1] != 4:
        raise ValueError(f"a quaternion has 4 components (w, x, y, z), got shape {q.shape}")
    norm = np.linalg.norm(q, axis=-1, keepdims=True)
    if np.any(~np.isfinite(norm)) or np.any(norm == 0.0):
        raise ValueError(f"quaternion must be finite and non-zero, got {q.tolist()!r}")
    return q / norm


def quaternion_multiply(p: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Hamilton product p (x) q for (..., 4) arrays, (w, x, y, z) order:
    (p0 q0 - p.q, p0 q + q0 p + p x q)."""
    p, q = np.asarray(p, dtype=float), np.asarray(q, dtype=float)
    pw, pv = p[..., :1], p[..., 1:]
    qw, qv = q[..., :1], q[..., 1:]
    w = pw * qw - np.sum(pv * qv, axis=-1, keepdims=True)
    v = pw * qv + qw * pv + np.cross(pv, qv)
    return np.concatenate([w, v], axis=-1)


def quaternion_conjugate(q: np.ndarray) -> np.ndarray:
    """(w, -x, -y, -z): the inverse rotation of a unit quaternion."""
    q = np.asarray(q, dtype=float)
    return q * np.array([1.0, -1.0, -1.0, -1.0])


def rotation_matrix(q: np.ndarray) -> np.ndarray:
    """R(q) (..., 3, 3), body -> lab, v_lab = R v_body = q (0, v_body) q*, for quaternions
    (..., 4) (normalised here; a zero quaternion raises ValueError)."""
    q = normalize_quaternion(q)
    w, x, y, z = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    R = np.empty(q.shape[:-1] + (3, 3))
    R[..., 0, 0] = 1 - 2 * (y * y + z * z)
    R[..., 0, 1] = 2 * (x * y - w * z)
    R[..., 0, 2] = 2 * (x * z + w * y)
    R[..., 1, 0] = 2 * (x * y + w * z)
    R[..., 1, 1] = 1 - 2 * (x * x + z * z)
    R[..., 1, 2] = 2 * (y * z - w * x)
    R[..., 2, 0] = 2 * (x * z - w * y)
    R[..., 2, 1] = 2 * (y * z + w * x)
    R[..., 2, 2] = 1 - 2 * (x * x + y * y)
    return R


def quaternion_from_matrix(R: np.ndarray) -> np.ndarray:
    """A unit quaternion (..., 4) with rotation_matrix(q) = R, for proper rotations R (..., 3, 3)
    (Shepperd's method: the largest of w^2, x^2, y^2, z^2 is taken from the diagonal; w >= 0
    where that is the branch taken)."""
    R = np.asarray(R, dtype=float)
    flat = R.reshape(-1, 3, 3)
    out = np.empty((flat.shape[0], 4))
    for i, m in enumerate(flat):
        tr = m[0, 0] + m[1, 1] + m[2, 2]
        cands = np.array([tr, m[0, 0], m[1, 1], m[2, 2]])
        k = int(np.argmax(cands))
        if k == 0:
            s = 2.0 * math.sqrt(1.0 + tr)
            q = [
                0.25 * s,
                (m[2, 1] - m[1, 2]) / s,
                (m[0, 2] - m[2, 0]) / s,
                (m[1, 0] - m[0, 1]) / s,
            ]
        elif k == 1:
            s = 2.0 * math.sqrt(1.0 + m[0, 0] - m[1, 1] - m[2, 2])
            q = [
                (m[2, 1] - m[1, 2]) / s,
                0.25 * s,
                (m[0, 1] + m[1, 0]) / s,
                (m[0, 2] + m[2, 0]) / s,
            ]
        elif k == 2:
            s = 2.0 * math.sqrt(1.0 + m[1, 1] - m[0, 0] - m[2, 2])
            q = [
                (m[0, 2] - m[2, 0]) / s,
                (m[0, 1] + m[1, 0]) / s,
                0.25 * s,
                (m[1, 2] + m[2, 1]) / s,
            ]
        else:
            s = 2.0 * math.sqrt(1.0 + m[2, 2] - m[0, 0] - m[1, 1])
            q = [
                (m[1, 0] - m[0, 1]) / s,
                (m[0, 2] + m[2, 0]) / s,
                (m[1, 2] + m[2, 1]) / s,
                0.25 * s,
            ]
        out[i] = q
    out /= np.linalg.norm(out, axis=1, keepdims=True)
    return out.reshape(R.shape[:-2] + (4,))


def quaternion_rate(q: np.ndarray, omega_body: np.ndarray) -> np.ndarray:
    """q' = 1/2 q (x) (0, Omega) (1/s) for the body angular velocity Omega (rad/s) (Eq. R3);
    this is R' = R [Omega]_x."""
    omega_body = np.asarray(omega_body, dtype=float)
    zero = np.zeros(omega_body.shape[:-1] + (1,))
    return 0.5 * quaternion_multiply(q, np.concatenate([zero, omega_body], axis=-1))


# --------------------------------------------------------------------------------------------
# Feedback description
# --------------------------------------------------------------------------------------------


def parse_rigid_signal(name: str) -> tuple[str, ...]:
    """The terms of a signal name (``none``, ``xi+eta+zeta``, ...), in :data:`RIGID_TERMS`
    order; an unknown or repeated term raises ValueError naming the value."""
    if not isinstance(name, str):
        raise ValueError(f"feedback signal must be a name, got {name!r}")
    if name == "none":
        return ()
    terms = name.split("+")
    if any(t not in RIGID_TERMS for t in terms) or len(set(terms)) != len(terms):
        raise ValueError(
            f"feedback signal must be 'none' or distinct terms among {', '.join(RIGID_TERMS)} "
            f"joined by '+'; got {name!r}"
        )
    return tuple(t for t in RIGID_TERMS if t in terms)


@dataclass(frozen=True)
class RigidFeedback:
    """Ideal parametric feedback on a rigid body: a signal and a piecewise-constant chi(t).

    ``strength`` chi (s/m^2) holds from t = 0; each ``(time, strength)`` pair of ``schedule`` sets
    chi from that time on (right-continuous). ``max_modulation`` bounds |m - 1| (None: only
    m >= 0).
    """

    signal: str = "none"
    strength: float = 0.0
    schedule: tuple[tuple[float, float], ...] = field(default_factory=tuple)
    max_modulation: float | None = None

    def __post_init__(self) -> None:
        parse_rigid_signal(self.signal)
        if not (math.isfinite(self.strength) and self.strength >= 0):
            raise ValueError(f"feedback strength must be >= 0 (s/m^2), got {self.strength!r}")
        sched = tuple((float(t), float(s)) for t, s in self.schedule)
        times = [t for t, _ in sched]
        if any(not (math.isfinite(t) and t >= 0) for t in times):
            raise ValueError(f"feedback schedule times must be >= 0 (s), got {times!r}")
        if any(b <= a for a, b in zip(times, times[1:], strict=False)):
            raise ValueError(f"feedback schedule times must increase strictly, got {times!r}")
        if any(not (math.isfinite(s) and s >= 0) for _, s in sched):
            raise ValueError(f"feedback schedule strengths must be >= 0, got {sched!r}")
        if self.max_modulation is not None and not (
            math.isfinite(self.max_modulation) and self.max_modulation >= 0
        ):
            raise ValueError(f"feedback max_modulation must be >= 0, got {self.max_modulation!r}")
        object.__setattr__(self, "schedule", sched)

    @property
    def terms(self) -> tuple[str, ...]:
        return parse_rigid_signal(self.signal)

    @property
    def active(self) -> bool:
        """Whether any feedback acts at any time."""
        return bool(self.terms) and (self.strength > 0 or any(s > 0 for _, s in self.schedule))

    @property
    def breakpoints(self) -> tuple[float, ...]:
        """Times (s) at which chi jumps."""
        return tuple(t for t, _ in self.schedule)

    def strength_table(self) -> tuple[np.ndarray, np.ndarray]:
        """(times, values) of the piecewise-constant chi(t) (s, s/m^2), times[0] = 0."""
        times = np.array([0.0] + [t for t, _ in self.schedule])
        values = np.array([self.strength] + [s for _, s in self.schedule])
        if not self.terms:
            values[:] = 0.0
        return times, values

    def strength_at(self, t: float | np.ndarray) -> np.ndarray:
        """chi(t) (s/m^2), right-continuous."""
        times, values = self.strength_table()
        idx = np.searchsorted(times, np.asarray(t, dtype=float), side="right") - 1
        return values[np.clip(idx, 0, len(values) - 1)]

    def clip_bounds(self) -> tuple[float, float]:
        """(m_min, m_max) of the clipped modulation (Eq. R4)."""
        if self.max_modulation is None:
            return 0.0, math.inf
        return max(0.0, 1.0 - self.max_modulation), 1.0 + self.max_modulation


# --------------------------------------------------------------------------------------------
# The body in the trap
# --------------------------------------------------------------------------------------------


def _polarizability_matrix(value) -> np.ndarray:
    try:
        a = np.asarray(value, dtype=float)
    except (TypeError, ValueError):  # a ragged table
        a = np.full((0,), np.nan)
    if a.shape == (3,):
        a = np.diag(a)
    if a.shape != (3, 3) or not np.all(np.isfinite(a)):
        raise ValueError(
            f"polarizability must be 3 finite numbers or a finite 3x3 table (C m^2/V), "
            f"got {value!r}"
        )
    scale = float(np.max(np.abs(a)))
    if scale == 0.0:
        raise ValueError(f"polarizability must not vanish, got {value!r}")
    asym = float(np.max(np.abs(a - a.T)))
    if asym > 1e-12 * scale:
        raise ValueError(
            f"polarizability must be a symmetric table; got {a.tolist()!r} "
            f"(largest |alpha_ij - alpha_ji| = {asym:.3g})"
        )
    return 0.5 * (a + a.T)


#: the asymmetric example body of issue 13 and docs/rigid_body.md ("The issue's example body"),
#: as RigidRotor keyword arguments (SI): I = (1.0, 0.8, 0.3)e-31 kg m^2, alpha = (3.0, 3.3,
#: 4.3)e-32 C m^2/V along body x, y, z, E0 = 1.4e7 V/m, theta = 0.39, R_f = 85 nm; the tests
#: and benchmarks of the general body use it (read-only)
EXAMPLE_BODY = MappingProxyType(
    {
        "moments_of_inertia": (1.0e-31, 0.8e-31, 0.3e-31),
        "polarizability": (3.0e-32, 3.3e-32, 4.3e-32),
        "field_amplitude": 1.4e7,
        "ellipticity": 0.39,
        "feedback_length": 85e-9,
    }
)


@dataclass(frozen=True)
class RigidRotor:
    """A rigid body in the trap. SI units.

    ``moments_of_inertia`` (I_x, I_y, I_z) (kg m^2) about the body axes (the principal frame of
    inertia, any order); ``polarizability`` alpha in the body frame (C m^2/V): three numbers
    (a diagonal tensor) or a 3x3 real symmetric table; ``field_amplitude`` E0 (V/m);
    ``ellipticity`` theta (rad) in [0, pi/4); ``feedback_length`` R_f (m) in chi R_f^2 q q'.
    """

    moments_of_inertia: tuple[float, float, float]
    polarizability: tuple[tuple[float, float, float], ...]
    field_amplitude: float
    ellipticity: float = 0.0
    feedback_length: float = 85e-9

    def __post_init__(self) -> None:
        moments = np.asarray(self.moments_of_inertia, dtype=float)
        if moments.shape != (3,):
            raise ValueError(
                "moments_of_inertia must be three numbers (kg m^2), got "
                f"{self.moments_of_inertia!r}"
            )
        for name, value in zip(("I_x", "I_y", "I_z"), moments, strict=True):
            if not (math.isfinite(value) and value > 0):
                raise ValueError(
                    f"moments_of_inertia: {name} must be positive and finite (kg m^2), "
                    f"got {float(value)!r}"
                )
        names = ("I_x", "I_y", "I_z")
        for c in range(3):
            a, b = [k for k in range(3) if k != c]
            # I_a + I_b >= I_c holds for every real mass distribution (slack for rounding)
            if moments[a] + moments[b] < moments[c] * (1.0 - 1e-12):
                raise ValueError(
                    f"moments_of_inertia {tuple(float(m) for m in moments)} violate the triangle "
                    f"inequality {names[a]} + {names[b]} >= {names[c]} "
                    f"({moments[a]:.6g} + {moments[b]:.6g} < {moments[c]:.6g}): no real body"
                )
        alpha = _polarizability_matrix(self.polarizability)
        e0 = float(self.field_amplitude)
        if not (math.isfinite(e0) and e0 >= 0):
            raise ValueError(f"field_amplitude must be >= 0 and finite (V/m), got {e0!r}")
        th = float(self.ellipticity)
        if not (math.isfinite(th) and 0.0 <= th < math.pi / 4):
            raise ValueError(
                f"ellipticity (theta) must be in [0, pi/4) rad, got {self.ellipticity!r} "
                "(at pi/4 and beyond the ordering of the axes is lost)"
            )
        rf = float(self.feedback_length)
        if not (math.isfinite(rf) and rf > 0):
            raise ValueError(f"feedback_length must be positive (m), got {self.feedback_length!r}")
        object.__setattr__(self, "moments_of_inertia", tuple(float(m) for m in moments))
        object.__setattr__(
            self, "polarizability", tuple(tuple(float(x) for x in row) for row in alpha)
        )
        object.__setattr__(self, "field_amplitude", e0)
        object.__setattr__(self, "ellipticity", th)
        object.__setattr__(self, "feedback_length", rf)

    # --- construction from the symmetric top and from a body description -----------------
    @classmethod
    def from_symmetric_top(
        cls,
        inertia_perp: float,
        inertia_axial: float,
        depth: float,
        ellipticity: float = 0.0,
        feedback_length: float = 85e-9,
        field_amplitude: float = 1.0e7,
    ) -> RigidRotor:
        """The body of the paper's symmetric top: I = (I_perp, I_perp, I_axial) with the
        symmetry axis along body z, alpha = diag(a_perp, a_perp, a_perp + Delta) with
        Delta = 4 A / E0^2, so that U = const - A (cos^2 th n_x^2 + sin^2 th n_y^2) as in
        nanorotor.trap (a_perp = Delta is arbitrary: it only shifts U by a constant)."""
        delta = 4.0 * depth / field_amplitude**2
        return cls(
            (inertia_perp, inertia_perp, inertia_axial),
            (delta, delta, 2.0 * delta),
            field_amplitude,
            ellipticity,
            feedback_length,
        )

    @classmethod
    def from_body(
        cls,
        body,
        field_amplitude: float,
        ellipticity: float = 0.0,
        feedback_length: float = 85e-9,
    ) -> RigidRotor:
        """From a :class:`nanorotor.bodies.RigidBody` (its principal moments and body-frame
        polarizability tensor; the real part, as the potential uses)."""
        alpha = np.real(np.asarray(body.polarizability_tensor))
        return cls(
            tuple(body.moments_of_inertia), alpha, field_amplitude, ellipticity, feedback_length
        )

    # --- derived quantities ----------------------------------------------------------------
    @property
    def inertia(self) -> np.ndarray:
        """(I_x, I_y, I_z) (kg m^2) as an array."""
        return np.array(self.moments_of_inertia)

    @property
    def inertia_tensor(self) -> np.ndarray:
        """diag(I_x, I_y, I_z) (kg m^2), body frame."""
        return np.diag(self.moments_of_inertia)

    @property
    def polarizability_tensor(self) -> np.ndarray:
        """alpha (3x3, C m^2/V), body frame."""
        return np.array(self.polarizability)

    @property
    def _eig(self) -> tuple[np.ndarray, np.ndarray]:
        w, v = np.linalg.eigh(self.polarizability_tensor)  # ascending
        w, v = w[::-1], v[:, ::-1].copy()
        for k in range(3):  # deterministic signs: the largest component positive
            j = int(np.argmax(np.abs(v[:, k])))
            if v[j, k] < 0:
                v[:, k] = -v[:, k]
        v[:, 2] = np.cross(v[:, 0], v[:, 1])  # right-handed (e1, e2, e1 x e2)
        return w, v

    @property
    def principal_polarizabilities(self) -> tuple[float, float, float]:
        """(alpha_1, alpha_2, alpha_3) (C m^2/V), descending."""
        return tuple(float(x) for x in self._eig[0])

    @property
    def polarizability_axes(self) -> np.ndarray:
        """3x3 matrix E whose columns are (e1, e2, e1 x e2) in the body frame: e1 the long axis
        (largest alpha), e2 the middle axis; for equal eigenvalues the choice within their
        eigenspace is numpy's."""
        return self._eig[1]

    @property
    def long_axis(self) -> np.ndarray:
        """e1 (body frame), the eigenvector of the largest eigenvalue of alpha."""
        return self.polarizability_axes[:, 0].copy()

    @property
    def middle_axis(self) -> np.ndarray:
        """e2 (body frame), the eigenvector of the middle eigenvalue of alpha."""
        return self.polarizability_axes[:, 1].copy()

    @property
    def field_weights(self) -> tuple[float, float]:
        """(w_x, w_y) = (E0^2 cos^2 th / 4, E0^2 sin^2 th / 4) (V^2/m^2)."""
        e2 = self.field_amplitude**2
        return 0.25 * e2 * math.cos(self.ellipticity) ** 2, 0.25 * e2 * math.sin(
            self.ellipticity
        ) ** 2

    @property
    def potential_minimum(self) -> float:
        """U_min = -(E0^2/4)(cos^2 th alpha_1 + sin^2 th alpha_2) (J), at e1 || x, e2 || y."""
        a1, a2, _ = self.principal_polarizabilities
        wx, wy = self.field_weights
        return -(wx * a1 + wy * a2)

    @property
    def symmetry_axis(self) -> int | None:
        """The body axis (0, 1, 2) whose spin is left out of eps: the third axis when exactly two
        moments are equal (to SYMMETRY_RTOL), else None (nothing left out; also for a sphere)."""
        m = self.inertia
        equal = [
            abs(m[a] - m[b]) <= SYMMETRY_RTOL * max(m[a], m[b]) for a, b in ((1, 2), (0, 2), (0, 1))
        ]
        if sum(equal) == 1:
            return int(np.flatnonzero(equal)[0])
        return None


# --------------------------------------------------------------------------------------------
# Potential, torque, axes, signals
# --------------------------------------------------------------------------------------------


def lab_polarizability(rotor: RigidRotor, R: np.ndarray) -> np.ndarray:
    """alpha_lab = R alpha R^T (..., 3, 3) (C m^2/V)."""
    R = np.asarray(R, dtype=float)
    return R @ rotor.polarizability_tensor @ np.swapaxes(R, -1, -2)


def potential(rotor: RigidRotor, R: np.ndarray) -> np.ndarray:
    """U(R) = -(E0^2/4)(cos^2 th alpha_lab,xx + sin^2 th alpha_lab,yy) (J), Eq. (R1)."""
    a = lab_polarizability(rotor, R)
    wx, wy = rotor.field_weights
    return -(wx * a[..., 0, 0] + wy * a[..., 1, 1])


def potential_excess(rotor: RigidRotor, R: np.ndarray) -> np.ndarray:
    """U - U_min (J) >= 0 without cancellation (Eq. R1'): with M = R E (the columns: the lab
    components of e1, e2, e3), u = M[0] and v = M[1],

        U - U_min = w_x [(a1-a2) u_2^2 + (a1-a3) u_3^2] + w_y [(a2-a3) v_3^2 - (a1-a2) v_1^2],

    every term O(angle^2) near equilibrium, so it stays accurate far below k_B T."""
    R = np.asarray(R, dtype=float)
    a1, a2, a3 = rotor.principal_polarizabilities
    wx, wy = rotor.field_weights
    M = R @ rotor.polarizability_axes
    u, v = M[..., 0, :], M[..., 1, :]
    return wx * ((a1 - a2) * u[..., 1] ** 2 + (a1 - a3) * u[..., 2] ** 2) + wy * (
        (a2 - a3) * v[..., 2] ** 2 - (a1 - a2) * v[..., 0] ** 2
    )


def lab_torque(rotor: RigidRotor, R: np.ndarray) -> np.ndarray:
    """tau = 2 sum_k w_k (alpha_lab e_k) x e_k (..., 3) (N m), Eq. (R2): the unmodulated optical
    torque in the lab frame, tau = (-2 w_y a_yz, 2 w_x a_xz, 2 (w_y - w_x) a_xy)."""
    a = lab_polarizability(rotor, R)
    wx, wy = rotor.field_weights
    return np.stack(
        [-2 * wy * a[..., 1, 2], 2 * wx * a[..., 0, 2], 2 * (wy - wx) * a[..., 0, 1]], axis=-1
    )


def body_torque(rotor: RigidRotor, R: np.ndarray) -> np.ndarray:
    """R^T tau (..., 3) (N m), the torque in the body frame."""
    R = np.asarray(R, dtype=float)
    return np.einsum("...ji,...j->...i", R, lab_torque(rotor, R))


def axes(rotor: RigidRotor, R: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(n, m) = (R e1, R e2) (..., 3): the long and middle axes in the lab frame."""
    R = np.asarray(R, dtype=float)
    return R @ rotor.long_axis, R @ rotor.middle_axis


def lab_angular_velocity(rotor: RigidRotor, R: np.ndarray, pi: np.ndarray) -> np.ndarray:
    """omega = R I^-1 pi (..., 3) (rad/s)."""
    R = np.asarray(R, dtype=float)
    return np.einsum("...ij,...j->...i", R, np.asarray(pi, dtype=float) / rotor.inertia)


def signal_values(rotor: RigidRotor, R: np.ndarray, signal: str) -> np.ndarray:
    """The terms' q_i (..., len(terms)) (dimensionless) of ``signal`` at orientations R."""
    terms = parse_rigid_signal(signal)
    n, m = axes(rotor, R)
    table = {
        "py": n[..., 0] * n[..., 1],
        "pz": n[..., 0] * n[..., 2],
        "xi": n[..., 1],
        "eta": n[..., 2],
        "zeta": m[..., 2],
    }
    return np.stack([table[t] for t in terms], axis=-1) if terms else np.zeros(n.shape[:-1] + (0,))


def signal_product(rotor: RigidRotor, R: np.ndarray, pi: np.ndarray, signal: str) -> np.ndarray:
    """q q' = sum_i q_i q_i' (1/s) from the exact axis rates n' = omega x n, m' = omega x m
    (Eq. R5). The n terms use nanorotor.feedback.signals (the symmetric top's formulas)."""
    terms = parse_rigid_signal(signal)
    n, m = axes(rotor, R)
    w = lab_angular_velocity(rotor, R, pi)
    total = np.zeros(n.shape[:-1])
    n_terms = tuple(t for t in terms if t in _N_AXIS_TERMS)
    if n_terms:
        total = total + Signal(n_terms).product(n, np.cross(w, n))
    if "zeta" in terms:
        total = total + m[..., 2] * np.cross(w, m)[..., 2]
    return total


def product_vector(rotor: RigidRotor, R: np.ndarray, signal: str) -> np.ndarray:
    """c0(R) (..., 3) (1/(kg m^2)) with q q' = c0 . pi exactly (Eq. R6):

        q q' = g_n . n' + g_m . m' = omega . (n x g_n + m x g_m),  omega = R I^-1 pi,
        c0 = I^-1 R^T (n x g_n + m x g_m),

    g_n = sum_i q_i grad_n q_i over the n terms, g_m = m_z z-hat for ``zeta``. It depends on the
    orientation only, so the feedback factor m = 1 + chi R_f^2 c0 . pi is affine in pi (a torque
    kick at fixed orientation is exactly solvable)."""
    terms = parse_rigid_signal(signal)
    R = np.asarray(R, dtype=float)
    n, m = axes(rotor, R)
    h = np.zeros(n.shape)
    n_terms = tuple(t for t in terms if t in _N_AXIS_TERMS)
    if n_terms:
        h = h + np.cross(n, Signal(n_terms).gradient(n))
    if "zeta" in terms:
        gm = np.zeros(m.shape)
        gm[..., 2] = m[..., 2]
        h = h + np.cross(m, gm)
    return np.einsum("...ji,...j->...i", R, h) / rotor.inertia


def feedback_vector(rotor: RigidRotor, R: np.ndarray, signal: str, strength: float) -> np.ndarray:
    """c(R) = chi R_f^2 c0(R) (s/(kg m^2)), so that chi R_f^2 q q' = c . pi (Eq. R6)."""
    return strength * rotor.feedback_length**2 * product_vector(rotor, R, signal)


def modulation(
    rotor: RigidRotor,
    R: np.ndarray,
    pi: np.ndarray,
    signal: str,
    strength: float,
    bounds: tuple[float, float] = (0.0, math.inf),
) -> np.ndarray:
    """m = clip(1 + chi R_f^2 q q', m_min, m_max) (dimensionless), Eq. (R4)."""
    c = feedback_vector(rotor, R, signal, strength)
    m = 1.0 + np.sum(c * np.asarray(pi, dtype=float), axis=-1)
    return np.clip(m, max(0.0, bounds[0]), bounds[1])


def feedback_kick(
    pi: np.ndarray,
    torque_body: np.ndarray,
    c: np.ndarray,
    dt: float,
    bounds: tuple[float, float] = (0.0, math.inf),
) -> np.ndarray:
    """pi after time dt (s) of the torque sub-flow at fixed orientation (Eq. R6'):

        pi' = m tau_b,   m = clip(1 + c . pi, m_min, m_max),

    with tau_b the (unmodulated) body torque (N m) and c = chi R_f^2 c0(R) from
    :func:`feedback_vector`, both fixed while R is. It is exactly solvable: pi moves along
    tau_b, and s = 1 + c . pi obeys s' = kappa m with kappa = c . tau_b, so unclipped
    s(t) = s0 exp(kappa t) and pi(t) = pi0 + tau_b s0 expm1(kappa t)/kappa; clipped, m is
    constant and pi(t) = pi0 + tau_b m t; the switching times follow in closed form. (For the
    splitting kernel: this kick composed with the free rotation is a geometric integrator.)"""
    pi = np.array(pi, dtype=float)
    tau = np.asarray(torque_body, dtype=float)
    c = np.asarray(c, dtype=float)
    lo, hi = max(0.0, float(bounds[0])), float(bounds[1])
    kappa = float(c @ tau)
    s = 1.0 + float(c @ pi)
    region = "low" if s <= lo else ("high" if s >= hi else "free")
    t_left = float(dt)
    while t_left > 0.0:
        if region == "free":
            if kappa > 0.0 and math.isfinite(hi):
                t_sw, nxt = math.log(hi / s) / kappa, "high"
            elif kappa < 0.0 and lo > 0.0:
                t_sw, nxt = math.log(lo / s) / kappa, "low"
            else:
                t_sw, nxt = math.inf, "free"
            step = min(t_left, t_sw)
            grow = step if kappa == 0.0 else math.expm1(kappa * step) / kappa
            pi = pi + tau * (s * grow)
            s = s * math.exp(kappa * step)
        else:
            m = lo if region == "low" else hi
            rate = kappa * m  # s' while clipped
            leaving = (region == "low" and rate > 0.0) or (region == "high" and rate < 0.0)
            t_sw = (m - s) / rate if leaving else math.inf
            nxt = "free"
            step = min(t_left, max(t_sw, 0.0))
            pi = pi + tau * (m * step)
            s = s + rate * step
        t_left -= step
        if step < t_sw:
            break
        region = nxt
        s = lo if nxt == "low" else (hi if nxt == "high" else s)
    return pi


def rhs(
    t: float, y: np.ndarray, rotor: RigidRotor, feedback: RigidFeedback | None = None
) -> np.ndarray:
    """d/dt (q, pi) (7,) for one state y = (w, x, y, z, pi_x, pi_y, pi_z), Eq. (R3): the plain
    numpy statement of the equations (the reference integrator uses a scalar transcription of
    it, tested against this one)."""
    y = np.asarray(y, dtype=float)
    q, pi = y[:4], y[4:]
    R = rotation_matrix(q)
    Om = pi / rotor.inertia
    m = 1.0
    if feedback is not None and feedback.active:
        chi = float(feedback.strength_at(t))
        m = float(modulation(rotor, R, pi, feedback.signal, chi, feedback.clip_bounds()))
    qdot = quaternion_rate(q, Om)
    pidot = np.cross(pi, Om) + m * body_torque(rotor, R)
    return np.concatenate([qdot, pidot])


# --------------------------------------------------------------------------------------------
# Energy
# --------------------------------------------------------------------------------------------


def kinetic_energy(
    rotor: RigidRotor, pi: np.ndarray, *, omit_symmetric_spin: bool = True
) -> np.ndarray:
    """T = sum_i pi_i^2 / (2 I_i) (J); with ``omit_symmetric_spin`` the spin term about the
    symmetry axis of a body with exactly two equal moments is left out (Eq. R7)."""
    pi = np.asarray(pi, dtype=float)
    terms = pi**2 / (2.0 * rotor.inertia)
    s = rotor.symmetry_axis
    if omit_symmetric_spin and s is not None:
        terms = terms.copy()
        terms[..., s] = 0.0
    return np.sum(terms, axis=-1)


def energy(rotor: RigidRotor, q: np.ndarray, pi: np.ndarray) -> np.ndarray:
    """eps = (T + U - U_min)/k_B (K) with the unmodulated potential (Eq. R7); for a symmetric
    top the spin about the symmetry axis is left out (the paper's eps)."""
    R = rotation_matrix(q)
    return (kinetic_energy(rotor, pi) + potential_excess(rotor, R)) / sc.k


# --------------------------------------------------------------------------------------------
# Small-angle theory
# --------------------------------------------------------------------------------------------

_GENERATORS = np.array(
    [
        [[0.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]],
        [[0.0, 0.0, 1.0], [0.0, 0.0, 0.0], [-1.0, 0.0, 0.0]],
        [[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 0.0]],
    ]
)  # [e_x]_x, [e_y]_x, [e_z]_x


#: the rotations by pi about lab x, y, z (and 1): the symmetries of U that map equilibria
_FLIPS = np.array(
    [np.eye(3), np.diag([1.0, -1, -1]), np.diag([-1.0, 1, -1]), np.diag([-1.0, -1, 1])]
)


def equilibrium_rotations(rotor: RigidRotor) -> np.ndarray:
    """The four minima of U (4, 3, 3) for 0 <= th < pi/4 (Eq. R8): R0 = E^T (e1 -> x, e2 -> y,
    e1 x e2 -> z) and its images under the rotations by pi about lab x, y, z (the potential's
    symmetry: e1 -> +-x, e2 -> +-y). For a degenerate alpha there are more (a continuum)."""
    R0 = rotor.polarizability_axes.T
    return np.array([f @ R0 for f in _FLIPS])


def potential_hessian(rotor: RigidRotor, R: np.ndarray | None = None) -> np.ndarray:
    """K_ij = d^2 U(exp([phi]_x) R) / d phi_i d phi_j at phi = 0 (3x3, J/rad^2): the Hessian of U
    with respect to small lab-frame rotations phi (Eq. R9), at R (default: the equilibrium).

    With A = alpha_lab, G_i = [e_i]_x and X = [phi]_x, exp(X) A exp(-X) = A + [X, A]
    + 1/2 [X, [X, A]] + ..., so K_ij = -sum_k w_k e_k^T 1/2 ([G_i, [G_j, A]] + [G_j, [G_i, A]])
    e_k. At equilibrium this is

        K = (E0^2/2) diag((a2 - a3) sin^2 th, (a1 - a3) cos^2 th, (a1 - a2) cos 2th),

    for any body (the lab alpha is diagonal there)."""
    if R is None:
        R = equilibrium_rotations(rotor)[0]
    A = lab_polarizability(rotor, R)
    wx, wy = rotor.field_weights
    W = np.diag([wx, wy, 0.0])
    K = np.empty((3, 3))
    for i in range(3):
        for j in range(3):
            Gi, Gj = _GENERATORS[i], _GENERATORS[j]
            inner = Gj @ A - A @ Gj
            nested = Gi @ inner - inner @ Gi  # [G_i, [G_j, A]]
            K[i, j] = -np.trace(W @ nested)
    return 0.5 * (K + K.T)


def lab_inertia(rotor: RigidRotor, R: np.ndarray | None = None) -> np.ndarray:
    """I_lab = R I R^T (3x3, kg m^2), at R (default: the equilibrium)."""
    if R is None:
        R = equilibrium_rotations(rotor)[0]
    return R @ rotor.inertia_tensor @ R.T


def _assign_to_axes(vectors: np.ndarray) -> list[int]:
    """The permutation p (p[axis] = column) that matches each lab axis to the mode vector with
    the largest product of |components| (for decoupled modes: the axis each mode rotates about)."""
    mag = np.abs(vectors) / np.linalg.norm(vectors, axis=0)
    best = max(permutations(range(3)), key=lambda p: np.prod([mag[a, p[a]] for a in range(3)]))
    return list(best)


def libration_modes(rotor: RigidRotor) -> tuple[np.ndarray, np.ndarray]:
    """(omega, V): libration frequencies (3,) (rad/s) and mode vectors V (3x3, columns, lab
    rotation components, V^T I_lab V = 1) of I_lab phi'' = -K phi (Eq. R10), ordered as rotations
    about lab x, y, z (each mode assigned to the lab axis it rotates about most)."""
    K = potential_hessian(rotor)
    J = lab_inertia(rotor)
    # generalised symmetric eigenproblem K v = w^2 J v via J = C C^T
    C = np.linalg.cholesky(J)
    Ci = np.linalg.inv(C)
    w2, Y = np.linalg.eigh(Ci @ K @ Ci.T)
    V = Ci.T @ Y
    p = _assign_to_axes(V)
    w2, V = w2[p], V[:, p]
    return np.sqrt(np.clip(w2, 0.0, None)), V


def libration_frequencies(rotor: RigidRotor) -> tuple[float, float, float]:
    """(omega_x, omega_y, omega_z) (rad/s): sqrt(eig(I_lab^-1 K)) at equilibrium, the small-angle
    libration frequencies about lab x, y, z (0 for a free axis), Eq. (R10)."""
    w, _ = libration_modes(rotor)
    return tuple(float(x) for x in w)


def closed_form_libration_frequencies(rotor: RigidRotor) -> tuple[float, float, float]:
    """(omega_x, omega_y, omega_z) (rad/s) when the principal axes of alpha and of inertia
    coincide (Eq. R11):

        omega_x^2 = E0^2 (a2 - a3) sin^2 th / (2 I'_x),
        omega_y^2 = E0^2 (a1 - a3) cos^2 th / (2 I'_y),
        omega_z^2 = E0^2 (a1 - a2) cos 2th / (2 I'_z),

    I'_x, I'_y, I'_z the moments about the body axes that lie along lab x, y, z at equilibrium
    (the a1, a2, a3 axes). ValueError when the axes do not coincide."""
    E = rotor.polarizability_axes
    alpha = rotor.polarizability_tensor
    if np.max(np.abs(alpha - np.diag(np.diag(alpha)))) > 1e-12 * np.max(np.abs(alpha)):
        raise ValueError(
            "closed-form libration frequencies need alpha diagonal in the principal frame of "
            f"inertia; got {alpha.tolist()!r}"
        )
    moments = np.abs(E.T) @ rotor.inertia  # moment about e1, e2, e3 (E is a signed permutation)
    a1, a2, a3 = rotor.principal_polarizabilities
    e2 = rotor.field_amplitude**2
    th = rotor.ellipticity
    wx2 = e2 * (a2 - a3) * math.sin(th) ** 2 / (2.0 * moments[0])
    wy2 = e2 * (a1 - a3) * math.cos(th) ** 2 / (2.0 * moments[1])
    wz2 = e2 * (a1 - a2) * math.cos(2.0 * th) / (2.0 * moments[2])
    return tuple(math.sqrt(max(w, 0.0)) for w in (wx2, wy2, wz2))


def linearised_matrix(rotor: RigidRotor, spin_rate: float = 0.0) -> np.ndarray:
    """The 6x6 matrix B of d/dt (phi, dL) = B (phi, dL) (Eq. R12): the equations linearised about
    the equilibrium spinning at ``spin_rate`` (rad/s) about the long axis e1 (lab x), with phi
    the small lab rotation and dL the lab angular momentum deviation:

        phi' = J^-1 (dL + L0 x phi),     dL' = -K phi,     L0 = J Omega0,

    J = I_lab, K the Hessian of U. A steady spin needs e1 to be a principal axis of inertia with
    the other two moments equal, and alpha uniaxial about e1 (else the linearisation is
    time-periodic and ValueError is raised); with spin_rate = 0 it holds for any body."""
    J = lab_inertia(rotor)
    K = potential_hessian(rotor)
    L0 = np.zeros(3)
    if spin_rate != 0.0:
        a1, a2, a3 = rotor.principal_polarizabilities
        off = np.abs(J[0, 1:])
        same = abs(J[1, 1] - J[2, 2]) <= 1e-12 * J[1, 1] and abs(J[1, 2]) <= 1e-12 * J[1, 1]
        if np.any(off > 1e-12 * J[0, 0]) or not same or abs(a2 - a3) > 1e-12 * abs(a1):
            raise ValueError(
                "a steady spin about the long axis needs a symmetric top about it (two equal "
                "moments about the other axes) and alpha uniaxial about it"
            )
        L0 = J @ np.array([spin_rate, 0.0, 0.0])
    Ji = np.linalg.inv(J)
    L0x = np.array([[0.0, -L0[2], L0[1]], [L0[2], 0.0, -L0[0]], [-L0[1], L0[0], 0.0]])
    B = np.zeros((6, 6))
    B[:3, :3] = Ji @ L0x
    B[:3, 3:] = Ji
    B[3:, :3] = -K
    return B


def normal_mode_frequencies(rotor: RigidRotor, spin_rate: float = 0.0) -> np.ndarray:
    """The three non-negative normal-mode frequencies (rad/s, descending) of the linearised
    motion about the equilibrium spinning at ``spin_rate`` about the long axis: |Im| of the
    eigenvalues of :func:`linearised_matrix` (they come in pairs +-i omega). For the symmetric
    top these are (omega_+, omega_-, 0), paper Eqs. (8)-(9) and Appendix C."""
    ev = np.linalg.eigvals(linearised_matrix(rotor, spin_rate))
    w = np.sort(np.abs(ev.imag))[::-1]
    return w[::2].copy()


def _nearest_equilibrium(
    rotor: RigidRotor, R: np.ndarray, free_axis: int | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """(e, phi): the index of the nearest equilibrium R0_e = F_e R0 and the rotation vector phi
    with R = exp([phi]_x) R0_e.

    ``free_axis`` k (a body with a free rotation about lab axis k at equilibrium, a symmetric
    top's spin): the rotation about that axis is unbounded, so phi is the swing part alone --
    the least rotation exp([phi]_x) that carries e_k to R R0_e^T e_k (phi . e_k = 0; the
    swing-twist decomposition R R0_e^T = exp([phi]_x) twist(e_k)) -- and the nearest
    equilibrium is the one whose axis k is nearest."""
    R = np.asarray(R, dtype=float)
    eq = equilibrium_rotations(rotor)
    Q = np.einsum("...ij,ekj->...eik", R, eq)  # R R0_e^T for each equilibrium e
    if free_axis is not None:
        k = free_axis
        e = np.argmax(Q[..., :, k, k], axis=-1)
        Qn = np.take_along_axis(Q, e[..., None, None, None], axis=-3)[..., 0, :, :]
        u = Qn[..., :, k]  # where e_k went
        c = np.cross(np.eye(3)[k], u)
        s = np.linalg.norm(c, axis=-1)
        angle = np.arctan2(s, u[..., k])
        ok = s > 1e-300
        return e, c * np.where(ok, angle / np.where(ok, s, 1.0), 1.0)[..., None]
    e = np.argmax(np.trace(Q, axis1=-2, axis2=-1), axis=-1)
    Qn = np.take_along_axis(Q, e[..., None, None, None], axis=-3)[..., 0, :, :]
    tr_n = np.trace(Qn, axis1=-2, axis2=-1)
    angle = np.arccos(np.clip(0.5 * (tr_n - 1.0), -1.0, 1.0))
    axis2 = np.stack(
        [
            Qn[..., 2, 1] - Qn[..., 1, 2],
            Qn[..., 0, 2] - Qn[..., 2, 0],
            Qn[..., 1, 0] - Qn[..., 0, 1],
        ],
        axis=-1,
    )
    sin = np.sin(angle)
    ok = sin > 1e-8
    scale = np.where(ok, angle / np.where(ok, 2.0 * sin, 1.0), 0.5 + angle**2 / 12.0)
    return e, axis2 * scale[..., None]


def small_rotation(rotor: RigidRotor, R: np.ndarray) -> np.ndarray:
    """phi (..., 3) (rad): the lab rotation vector with R = exp([phi]_x) R0 for the nearest of
    the four equilibria R0 (the rotation of least angle)."""
    return _nearest_equilibrium(rotor, R)[1]


#: a mode slower than this fraction of the fastest is a free rotation (mode_energies)
FREE_AXIS_RATIO = 1e-6


def mode_energies(rotor: RigidRotor, q: np.ndarray, pi: np.ndarray) -> np.ndarray:
    """Small-angle energies of the three libration modes (..., 3) (K), ordered as rotations about
    lab x, y, z (Eq. R10'). The state is first mapped onto the principal equilibrium R0 by the
    symmetry F_e of U (a rotation by pi about a lab axis, R -> F_e R, phi -> F_e phi); then, with
    V from :func:`libration_modes`, a = V^-1 phi, a' = V^-1 (R0 Omega) and
    E_k = (a_k'^2 + omega_k^2 a_k^2)/2 / k_B. R0 Omega (the body angular velocity carried to the
    equilibrium) makes the kinetic part exact, sum_k a_k'^2 / 2 = T, so the sum of the E_k is eps
    up to the anharmonic part of U, O(k_B T / K) relative.

    A body with one free axis (omega_k = 0: a symmetric top's spin about its axis, a collinear
    cluster) has no bounded angle about it: phi is then the swing of that axis alone
    (:func:`_nearest_equilibrium`), so the other two modes are its librations and E_k of the
    free mode is the kinetic energy of the spin (constant without torque about the axis)."""
    R = rotation_matrix(q)
    w, V = libration_modes(rotor)
    Vi = np.linalg.inv(V)
    free = np.flatnonzero(w <= FREE_AXIS_RATIO * np.max(w))
    e, phi = _nearest_equilibrium(rotor, R, int(free[0]) if free.size == 1 else None)
    phi = phi * np.diagonal(_FLIPS[e], axis1=-2, axis2=-1)
    R0 = equilibrium_rotations(rotor)[0]
    om = (np.asarray(pi, dtype=float) / rotor.inertia) @ R0.T
    a = phi @ Vi.T
    ad = om @ Vi.T
    return 0.5 * (ad**2 + (w**2) * a**2) / sc.k


# --------------------------------------------------------------------------------------------
# Thermal states
# --------------------------------------------------------------------------------------------

_BATCH = 1024


def thermal_states(
    rotor: RigidRotor, indices, seed: int, temperature: float
) -> tuple[np.ndarray, np.ndarray]:
    """Canonical states at ``temperature`` (K) for trajectories ``indices``: (q (N, 4), pi (N, 3)).

    Trajectory k draws from nanorotor.streams.initial_generator(seed, k) only, so its state
    depends on (seed, k) alone. Orientation: uniform (Haar) quaternions, q = g/|g| with g ~ N(0,
    1_4), accepted with probability exp(-(U - U_min)/k_B T) (rejection sampling, Eq. R13), in
    batches of 1024; momentum: pi_i = sqrt(k_B T I_i) N(0, 1) in the body frame."""
    if not (math.isfinite(temperature) and temperature > 0):
        raise ValueError(f"temperature must be positive (K), got {temperature!r}")
    kT = sc.k * temperature
    idx = np.atleast_1d(np.asarray(indices, dtype=np.int64))
    sig = np.sqrt(kT * rotor.inertia)
    qs = np.empty((idx.size, 4))
    ps = np.empty((idx.size, 3))
    for row, k in enumerate(idx):
        rng = initial_generator(seed, int(k))
        while True:
            g = rng.standard_normal((_BATCH, 4))
            g /= np.linalg.norm(g, axis=1, keepdims=True)
            du = potential_excess(rotor, rotation_matrix(g))
            hits = np.flatnonzero(rng.random(_BATCH) < np.exp(-du / kT))
            if hits.size:
                qs[row] = g[hits[0]]
                break
        ps[row] = sig * rng.standard_normal(3)
    return qs, ps


def canonical_mean_potential(
    rotor: RigidRotor, temperature: float, n_polar: int = 200, n_azimuth: int = 128
) -> float:
    """<U - U_min> (J) in the canonical orientation distribution at ``temperature`` (K), by
    quadrature over SO(3) (Eq. R14).

    U depends on R only through u = R^T x and v = R^T y written in the alpha axes (u, v the
    first two rows of M = R E). Under the Haar measure u is uniform on the sphere and v uniform
    on the circle normal to u: u = (cos t, sin t cos p, sin t sin p), v = cos s f1 + sin s f2
    with f1 = du/dt, f2 = (du/dp)/sin t, measure sin t dt dp ds / (8 pi^2). Gauss-Legendre in t
    on [0, pi] (``n_polar`` nodes), trapezoid (spectrally accurate for periodic integrands) in p
    and s (``n_azimuth`` each); converged when the nodes resolve the widths sqrt(k_B T / K_ii).
    """
    kT = sc.k * temperature
    a1, a2, a3 = rotor.principal_polarizabilities
    wx, wy = rotor.field_weights
    x, wts = np.polynomial.legendre.leggauss(n_polar)
    t = 0.5 * math.pi * (x + 1.0)
    wt = 0.5 * math.pi * wts * np.sin(t)
    ang = 2.0 * math.pi * np.arange(n_azimuth) / n_azimuth
    p = ang[:, None]
    s = ang[None, :]
    num = 0.0
    den = 0.0
    for ti, wi in zip(t, wt, strict=True):
        ct, st = math.cos(ti), math.sin(ti)
        u2, u3 = st * np.cos(p), st * np.sin(p)
        # v = cos s (-sin t, cos t cos p, cos t sin p) + sin s (0, -sin p, cos p)
        v1 = -np.cos(s) * st + 0.0 * p
        v3 = np.cos(s) * ct * np.sin(p) + np.sin(s) * np.cos(p)
        du = wx * ((a1 - a2) * u2**2 + (a1 - a3) * u3**2) + wy * (
            (a2 - a3) * v3**2 - (a1 - a2) * v1**2
        )
        b = np.exp(-du / kT)
        num += wi * float(np.sum(du * b))
        den += wi * float(np.sum(b))
    return num / den
