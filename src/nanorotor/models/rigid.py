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

import functools
import math
from dataclasses import dataclass
from types import MappingProxyType

import numpy as np

from .. import constants as sc
from ..feedback.parametric import FeedbackLaw
from ..feedback.signals import Signal
from . import quaternions as _quaternions
from .quaternions import (  # noqa: F401  (re-exported: part of this model's API)
    normalize_quaternion,
    quaternion_conjugate,
    quaternion_from_matrix,
    quaternion_multiply,
    quaternion_rate,
    rotation_matrix,
)

__all__ = [
    "EXAMPLE_BODY",
    "RIGID_TERMS",
    "RIGID_SIGNALS",
    "RigidRotor",
    "RigidFeedback",
    *_quaternions.__all__,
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
class RigidFeedback(FeedbackLaw):
    """Parametric feedback on a rigid body: a signal and a piecewise-constant chi(t), with the
    lab's detection noise and delay (nanorotor.feedback.parametric.FeedbackLaw, shared with the
    symmetric top's Feedback).

    ``strength`` chi (s/m^2) holds from t = 0; each ``(time, strength)`` pair of ``schedule`` sets
    chi from that time on (right-continuous). ``max_modulation`` bounds |m - 1| (None: only
    m >= 0, or no bound with ``clip_modulation=False``). ``detection_noise``: one-sided PSD
    (s^-2/Hz) of white noise on the measured q q' (held over a step); ``delay`` (s): the
    modulation uses the signal measured that long before (the laser unmodulated until then).
    ``detector``: "ideal" (q from the orientation) or "pbs45" (signal py) / "split" (pz), whose
    calibrated signal (nanorotor.feedback.rigid_detector, coefficients ``detector_form``,
    set by the config from the body and the trap) the loop then measures.
    """

    clip_modulation: bool = True
    detector: str = "ideal"
    detector_form: tuple[float, ...] | None = None

    def __post_init__(self) -> None:
        parse_rigid_signal(self.signal)
        self._check_detector(self.detector)
        if self.detector != "ideal" and self.detector_form is not None:
            object.__setattr__(self, "detector_form", tuple(float(c) for c in self.detector_form))
        object.__setattr__(self, "schedule", tuple((float(t), float(s)) for t, s in self.schedule))
        self._check_law()

    @property
    def terms(self) -> tuple[str, ...]:
        return parse_rigid_signal(self.signal)

    @property
    def has_terms(self) -> bool:
        """Whether the signal has any term."""
        return bool(self.terms)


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

    @functools.cached_property
    def _principal(self) -> tuple[np.ndarray, np.ndarray]:
        """The eigendecomposition of alpha, computed once per rotor (read-only arrays): the
        per-step routes (the SDE reference) ask for the axes at every right-hand side."""
        w, v = np.linalg.eigh(self.polarizability_tensor)  # ascending
        w, v = w[::-1].copy(), v[:, ::-1].copy()
        for k in range(3):  # deterministic signs: the largest component positive
            j = int(np.argmax(np.abs(v[:, k])))
            if v[j, k] < 0:
                v[:, k] = -v[:, k]
        v[:, 2] = np.cross(v[:, 0], v[:, 1])  # right-handed (e1, e2, e1 x e2)
        w.flags.writeable = False
        v.flags.writeable = False
        return w, v

    @property
    def _eig(self) -> tuple[np.ndarray, np.ndarray]:
        w, v = self._principal
        return w.copy(), v.copy()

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
    return np.clip(m, bounds[0], bounds[1])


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
    lo, hi = float(bounds[0]), float(bounds[1])
    kappa = float(c @ tau)
    s = 1.0 + float(c @ pi)
    region = "low" if s <= lo else ("high" if s >= hi else "free")
    t_left = float(dt)
    while t_left > 0.0:
        if region == "free":
            if s > 0.0 and kappa > 0.0 and math.isfinite(hi):
                t_sw, nxt = math.log(hi / s) / kappa, "high"
            elif s > 0.0 and kappa < 0.0 and lo > 0.0:
                t_sw, nxt = math.log(lo / s) / kappa, "low"
            elif s < 0.0 and kappa > 0.0 and math.isfinite(lo):  # unclipped: s < 0 grows to lo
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


# the small-angle theory and the sampler (models/rigid_modes.py), part of this model's API;
# imported last: that module builds on the definitions above
from . import rigid_modes as _rigid_modes  # noqa: E402
from .rigid_modes import (  # noqa: E402, F401  (re-exported)
    FREE_AXIS_RATIO,
    canonical_mean_potential,
    closed_form_libration_frequencies,
    equilibrium_rotations,
    lab_inertia,
    libration_frequencies,
    libration_modes,
    linearised_matrix,
    mode_cooling_coefficients,
    mode_energies,
    normal_mode_frequencies,
    potential_hessian,
    signal_gradients,
    small_rotation,
    thermal_states,
)

__all__ += _rigid_modes.__all__
