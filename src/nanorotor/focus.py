"""The paraxial Gaussian focus and the six degrees of freedom of a trapped body.

Issue 25, the physics: the centre of mass (COM) of a point-dipole body in the focused Gaussian
beam, coupled to its rotation. Pure numpy/scipy, SI units; the kernel that integrates it is
nanorotor.integrators.com_step (the same force, compiled; tested against this module), and a
run's :class:`FocusMotion` (``trap.beam = "gaussian"``) is built here. docs/physics.md, section
"The Gaussian focus and six degrees of freedom", states the same formulas with the labels used
below.

Conventions (as nanorotor.detection and nanorotor.models.rigid): time dependence exp(-i w t),
beam along +z, focus at the origin, waist w0 = ``trap.waist`` = lambda/(pi NA), Rayleigh range
z_R = pi w0^2/lambda (``detection.rayleigh_range``), E0 = ``trap.field_amplitude`` (given, or
from power and focus -- also when ``trap.angular_frequency`` is set: that is the symmetric top's
rotation-only shortcut and has no COM counterpart), polarisation e = (cos th, i sin th, 0)
(``detection.polarization_vector``). Orientation R rotates body to lab; phi is a small *lab*
rotation, R -> exp([phi]_x) R (as ``models.rigid.potential_hessian``).

Model
-----
* (F1) Paraxial Gaussian beam, with q = 1 + i z/z_R (u = z/z_R, rho^2 = x^2 + y^2):

      E(r) = E0 e A(r),  A(r) = exp(ikz) exp(-rho^2 / (w0^2 q)) / q
           = w0/w(z) exp(-rho^2/w^2) exp(i(kz + k rho^2/(2 R(z)) - psi(z))),

  w = w0 sqrt(1+u^2), 1/R(z) = z/(z^2+z_R^2), psi = arctan u; on the axis Eq. (10) of the paper
  (``detection.incident_field_on_axis``). The polarisation is held fixed: the longitudinal
  component O(rho/z_R) of a real focus is neglected (paraxial).
* (F2) Its logarithmic gradient L = grad ln A and Hessian H = grad grad ln A (exact):

      L = (-2x/(w0^2 q), -2y/(w0^2 q), ik + i rho^2/(z_R w0^2 q^2) - i/(z_R q)),
      H_xx = H_yy = -2/(w0^2 q),  H_xz = 2i x/(z_R w0^2 q^2),  H_yz = 2i y/(z_R w0^2 q^2),
      H_zz = -(1/z_R^2) (1/q^2 - 2 rho^2/(w0^2 q^3)),  H_xy = 0;

  grad E_j = E_j L; the intensity profile g = |A|^2 = exp(-2 rho^2/w^2) w0^2/w^2 has
  grad g = 2 g Re L and grad grad g = g (4 Re L Re L^T + 2 Re H); the phase phi_A = arg A has
  grad phi_A = Im L, on the axis (0, 0, k - 1/(z_R (1+u^2))) (the Gouy-reduced wavenumber).
* (F3) Potential of a body with lab polarizability alpha_lab = R alpha R^T (real, body frame
  alpha) at r:

      U(r, R) = -1/4 Re(E^* . alpha_lab E) = g(r) U_rot(R),
      U_rot(R) = -(E0^2/4)(cos^2 th alpha_lab,xx + sin^2 th alpha_lab,yy),

  the potential of docs/rigid_body.md Eq. (R1) (``models.rigid.potential``) times the intensity
  profile: in the paraxial point-dipole model U *factorises*.
* (F4) Gradient force F_grad = -grad U = -U_rot grad g; torque tau = -dU/dphi =
  1/2 Re(p x E^*) = g(r) tau_rot(R), p = alpha_lab E, tau_rot of Eq. (R2)
  (``models.rigid.lab_torque``). Only the conservative torque is kept (the small spin-transfer
  torque of the radiation-reaction Im(alpha) with elliptical light is left out).
* (F5) Scattering (radiation-pressure) force: the dipole scatters sigma = k^4 |p|^2/(6 pi eps0^2
  |E|^2) = k^4 s(R)/(6 pi eps0^2), s(R) = e^dagger S_lab e with S = alpha^dagger alpha (body
  frame; alpha_eff of ``detection.effective_polarizability_tensor`` with radiation reaction, else
  the real alpha), and takes momentum along the local phase gradient:

      F_scat = (I sigma / c) Im(L)/k = (k^3 E0^2 / (12 pi eps0)) s(R) g(r) Im L(r),

  I = c eps0 |E|^2 / 2. This is the Im(alpha) part of the full time-averaged dipole force
  1/2 Re(p_j^* grad E_j) = 1/4 Re(a) grad|E|^2 + 1/2 Im(a) |E|^2 grad phi_A
  (``detection.axial_offset_dipole_force`` on the axis), with Im(a) = k^3 |alpha_eff e|^2
  /(6 pi eps0) for a lossless body (the optical theorem). Absorption is not included (real
  alpha, as ``nanorotor.rigid_system`` bodies are).
  ``radiation_reaction=False`` (the default) is the consistent partner of the real-alpha U:
  the full radiation-reaction force has Im(a_eff)/Re(a_eff) = k^3 a/(6 pi eps0) exactly, the
  ratio of the raw Rayleigh sigma to the real stiffness, so the balance (F7) is the same
  (z_d = ``detection.axial_offset_dipole_force`` to rounding). ``True`` puts alpha_eff in sigma
  alone: sigma smaller by 1/(1+x^2), x = k^3 a/(6 pi eps0) (2.7e-4 for the paper's dumbbell),
  while U keeps the real alpha (its Re(alpha_eff) = alpha/(1+x^2) is not used).
* (F6) Gravity, optional: F = m g (g a vector in m/s^2; a vertical beam pointing up has
  g = (0, 0, -9.81)).
* (F7) Equilibrium: R0 = ``models.rigid.equilibrium_rotations(rotor)[0]`` (the long axis along x,
  the middle one along y); because U factorises it is the orientational equilibrium at every
  r. r_eq solves F_grad + F_scat + m g = 0 from the origin (first along the axis, where
  F_x = F_y = 0 exactly, then in 3D when gravity has a transverse part). On the axis, with
  a = e^dagger alpha_lab e and b = k^3 s / (6 pi eps0) (= Im(a_eff)), u_d = z_d/z_R solves

      a u / (1 + u^2) = b (k z_R - 1/(1 + u^2))         (no gravity),

  so u_d = u_B (1 + u_d^2 - 1/(k z_R)) with u_B = b k z_R / a the Appendix B linear estimate
  (scattering with the plane-wave momentum hbar k balanced by the harmonic stiffness): the exact
  offset is smaller by the Gouy factor 1 - 1/(k z_R) = 1 - NA^2/2 and larger by 1 + u_d^2.
* (F8) Small oscillations in q = (x, y, z, phi_x, phi_y, phi_z) about (r_eq, R0): M q'' = -K q,
  M = diag(m, m, m, J_lab), J_lab = R0 I R0^T, K = Hess U + K_nc, Hess U (analytic, from F3):

      d2U/dr dr = U_rot grad grad g,   d2U/dr dphi = -grad g tau_rot^T,
      d2U/dphi dphi = g K_rot (``models.rigid.potential_hessian``),

  and K_nc = -d F_scat / d(r, phi) (non-conservative; symmetric on the beam axis). At the focus,
  point polarizability a = e^dagger alpha_lab e:

      m Omega_x^2 = m Omega_y^2 = a E0^2 / w0^2,   m Omega_z^2 = a E0^2 / (2 z_R^2),

  (Taylor expansion g = 1 - 2 rho^2/w0^2 - z^2/z_R^2 + ...; the axial stiffness is
  ``detection._force_balance_offset``'s a E0^2/(2 z_R^2)); on the axis at u = z/z_R (conservative
  part) m Omega_rho^2 = a E0^2 / (w0^2 (1+u^2)^2), m Omega_z^2 = a E0^2 (1 - 3u^2) / (2 z_R^2
  (1+u^2)^3), and the librations are those of the rotation-only theory
  (``models.rigid.libration_modes``) scaled by sqrt(g) = (1+u^2)^(-1/2).
* (F9) Coupling. Because U = g(r) U_rot(R), d2U/dr dphi = -grad g tau_rot(R) vanishes wherever
  the torque does: at *every* equilibrium (the focus and the offset z_d alike), to rounding; the
  first-order orientation dependence of F_scat, e^dagger [G_j, S_lab] e, also vanishes at R0
  (S_lab diagonal there). So in this model the six modes about (r_eq, R0) are three COM modes
  and three librations, exactly decoupled. The coupling is non-zero for a *tilted* body (R not
  an equilibrium, so tau_rot != 0) away from the focal point (grad g != 0): there
  d2U/dr dphi = -grad g tau_rot^T (tested by finite differences). Coupling at an equilibrium
  needs physics beyond this model: the longitudinal and cross-polarised fields of a
  non-paraxial focus, a body comparable to the waist, or the spin-transfer torque.

Limits: a point dipole (body much smaller than w0: :func:`check_trappable` refuses a body
larger than the waist), the paraxial beam (marginal at NA = 0.45, theta0 = NA; the exact focus
would make Omega_x != Omega_y), no gas damping of the COM.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass

import numpy as np

from . import constants as sc
from .detection import effective_polarizability_tensor, polarization_vector, rayleigh_range
from .trap import Trap

__all__ = [
    "FocusBody",
    "FocusModes",
    "MODE_LABELS",
    "as_focus_body",
    "beam_amplitude",
    "beam_log_gradient",
    "beam_log_hessian",
    "gaussian_beam_field",
    "gaussian_beam_gradient",
    "intensity_profile",
    "intensity_profile_gradient",
    "intensity_profile_hessian",
    "phase_gradient",
    "small_rotation_matrix",
    "lab_polarizability",
    "rotational_potential",
    "potential",
    "gradient_force",
    "torque",
    "scattering_tensor",
    "scattering_cross_section",
    "scattering_force",
    "scattering_jacobian",
    "total_force",
    "orientational_equilibrium",
    "check_trappable",
    "equilibrium",
    "equilibrium_offset",
    "potential_hessian",
    "stiffness_matrix",
    "small_oscillations",
    "com_frequencies",
    "closed_form_com_frequencies",
    "FocusMotion",
    "focus_motion",
]

EPS0 = sc.epsilon_0
#: the coordinates of the 6x6 theory, in order (phi: a small lab rotation)
MODE_LABELS = ("x", "y", "z", "phi_x", "phi_y", "phi_z")
_GENERATORS = np.array(
    [
        [[0.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]],
        [[0.0, 0.0, 1.0], [0.0, 0.0, 0.0], [-1.0, 0.0, 0.0]],
        [[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 0.0]],
    ]
)  # [e_x]_x, [e_y]_x, [e_z]_x


# ----------------------------------------------------------------------------- the body
@dataclass(frozen=True)
class FocusBody:
    """What the focus needs of a body. SI units.

    ``mass`` (kg); ``moments_of_inertia`` (3,) about the body axes (kg m^2, the principal frame of
    inertia); ``polarizability`` (3, 3) real symmetric, body frame (C m^2/V); ``extent`` (m) the
    body's largest dimension (end to end), None where unknown."""

    mass: float
    moments_of_inertia: tuple[float, float, float]
    polarizability: tuple[tuple[float, float, float], ...]
    extent: float | None = None

    def __post_init__(self) -> None:
        if not (math.isfinite(self.mass) and self.mass > 0):
            raise ValueError(f"mass must be positive and finite (kg), got {self.mass!r}")
        a = np.asarray(self.polarizability, dtype=float)
        if a.shape == (3,):
            a = np.diag(a)
        if a.shape != (3, 3) or not np.all(np.isfinite(a)):
            raise ValueError(f"polarizability must be a 3x3 real table (C m^2/V), got {a!r}")
        if np.max(np.abs(a - a.T)) > 1e-12 * np.max(np.abs(a)):
            raise ValueError("polarizability must be symmetric")
        m = np.asarray(self.moments_of_inertia, dtype=float)
        if m.shape != (3,) or not np.all(np.isfinite(m)) or np.any(m <= 0):
            raise ValueError(f"moments_of_inertia must be three positive numbers, got {m!r}")
        object.__setattr__(self, "polarizability", tuple(tuple(float(x) for x in r) for r in a))
        object.__setattr__(self, "moments_of_inertia", tuple(float(x) for x in m))
        if self.extent is not None and not (math.isfinite(self.extent) and self.extent > 0):
            raise ValueError(f"extent must be positive (m), got {self.extent!r}")

    @property
    def alpha(self) -> np.ndarray:
        """The body-frame polarizability (3, 3) (C m^2/V)."""
        return np.array(self.polarizability)

    @property
    def inertia(self) -> np.ndarray:
        """(I_x, I_y, I_z) (kg m^2)."""
        return np.array(self.moments_of_inertia)

    def rotor(self, trap: Trap):
        """The body's :class:`nanorotor.models.rigid.RigidRotor` in the trap's E0 (the
        rotation-only model; R_f is irrelevant here and set to 1 m)."""
        from .models.rigid import RigidRotor

        return RigidRotor(
            self.moments_of_inertia,
            self.polarizability,
            trap.field_amplitude,
            trap.ellipticity,
            1.0,
        )


def _rigid_particle_extent(p) -> float:
    """The largest dimension (m) of a RigidParticle: from its spheres or semi-axes, else (a
    ``rigid`` body given by its tensors) twice its rms radius sqrt(tr I / (2 m)), a lower bound."""
    if p.spheres:
        c = np.array([s[0] for s in p.spheres], dtype=float)
        r = np.array([s[1] for s in p.spheres], dtype=float)
        d = np.linalg.norm(c[:, None, :] - c[None, :, :], axis=-1) + r[:, None] + r[None, :]
        return float(np.max(d))
    if p.semi_axes:
        return 2.0 * float(max(p.semi_axes))
    return 2.0 * math.sqrt(sum(p.moments_of_inertia) / (2.0 * p.mass))


def as_focus_body(obj) -> tuple[FocusBody, Trap | None]:
    """(body, trap or None) of what a run describes: a :class:`FocusBody`; a symmetric top
    (``particle.Dumbbell``: extent 4R; ``particle.Spheroid``: 2a; as
    ``RigidParticle.from_symmetric_top``: symmetry axis along body z, real parts); a
    ``rigid_system.RigidParticle``; a ``bodies.RigidBody``; or a ``system.System`` /
    ``rigid_system.RigidSystem`` (its particle and its trap)."""
    from .particle import Dumbbell, Spheroid
    from .rigid_system import RigidParticle

    if isinstance(obj, FocusBody):
        return obj, None
    if hasattr(obj, "particle") and hasattr(obj, "trap"):
        body, _ = as_focus_body(obj.particle)
        return body, obj.trap
    if isinstance(obj, Dumbbell | Spheroid):
        extent = 4.0 * obj.radius if isinstance(obj, Dumbbell) else 2.0 * obj.semi_axis_long
        rp = RigidParticle.from_symmetric_top(obj, type(obj).__name__.lower())
        return FocusBody(rp.mass, rp.moments_of_inertia, rp.polarizability, extent), None
    if isinstance(obj, RigidParticle):
        extent = _rigid_particle_extent(obj)
        return FocusBody(obj.mass, obj.moments_of_inertia, obj.polarizability, extent), None
    if all(hasattr(obj, k) for k in ("mass", "moments_of_inertia", "polarizability_tensor")):
        alpha = np.real(np.asarray(obj.polarizability_tensor))
        return FocusBody(float(obj.mass), tuple(obj.moments_of_inertia), alpha), None
    raise ValueError(
        "need a FocusBody, a particle (Dumbbell, Spheroid, RigidParticle, RigidBody) or a "
        f"System / RigidSystem; got {type(obj).__name__}"
    )


def _body_and_trap(system_or_body, trap: Trap | None) -> tuple[FocusBody, Trap]:
    body, own = as_focus_body(system_or_body)
    trap = trap if trap is not None else own
    if trap is None:
        raise ValueError("give the trap (a body alone does not carry one)")
    return body, trap


# ----------------------------------------------------------------------------- the beam (F1, F2)
def _beam_parts(r: np.ndarray, trap: Trap):
    r = np.asarray(r, dtype=float)
    if r.shape[-1:] != (3,):
        raise ValueError(f"positions must have shape (..., 3) (m), got {r.shape}")
    x, y, z = r[..., 0], r[..., 1], r[..., 2]
    zr = rayleigh_range(trap)
    w0 = trap.waist
    k = 2.0 * math.pi / trap.wavelength
    q = 1.0 + 1j * z / zr
    return x, y, z, x**2 + y**2, q, zr, w0, k


def beam_amplitude(r: np.ndarray, trap: Trap) -> np.ndarray:
    """A(r) = exp(ikz) exp(-rho^2/(w0^2 q))/q (dimensionless, complex), q = 1 + iz/z_R, Eq. (F1);
    the field is E0 A(r) e. r (..., 3) in m."""
    x, y, z, rho2, q, zr, w0, k = _beam_parts(r, trap)
    return np.exp(1j * k * z - rho2 / (w0**2 * q)) / q


def beam_log_gradient(r: np.ndarray, trap: Trap) -> np.ndarray:
    """L = grad ln A (..., 3) (1/m, complex), Eq. (F2)."""
    x, y, z, rho2, q, zr, w0, k = _beam_parts(r, trap)
    lz = 1j * k + 1j * rho2 / (zr * w0**2 * q**2) - 1j / (zr * q)
    return np.stack([-2.0 * x / (w0**2 * q), -2.0 * y / (w0**2 * q), lz], axis=-1)


def beam_log_hessian(r: np.ndarray, trap: Trap) -> np.ndarray:
    """H = grad grad ln A (..., 3, 3) (1/m^2, complex, symmetric), Eq. (F2)."""
    x, y, z, rho2, q, zr, w0, k = _beam_parts(r, trap)
    H = np.zeros(q.shape + (3, 3), dtype=complex)
    H[..., 0, 0] = H[..., 1, 1] = -2.0 / (w0**2 * q)
    H[..., 0, 2] = H[..., 2, 0] = 2j * x / (zr * w0**2 * q**2)
    H[..., 1, 2] = H[..., 2, 1] = 2j * y / (zr * w0**2 * q**2)
    H[..., 2, 2] = -(1.0 / q**2 - 2.0 * rho2 / (w0**2 * q**3)) / zr**2
    return H


def gaussian_beam_field(r: np.ndarray, trap: Trap) -> np.ndarray:
    """E(r) = E0 A(r) e (..., 3) (V/m, complex), Eq. (F1); on the axis it is
    ``detection.incident_field_on_axis(z, trap) * detection.polarization_vector(th)``."""
    e = polarization_vector(trap.ellipticity)
    return trap.field_amplitude * beam_amplitude(r, trap)[..., None] * e


def gaussian_beam_gradient(r: np.ndarray, trap: Trap) -> np.ndarray:
    """dE_j/dr_i (..., 3, 3) (V/m^2, complex; index [..., i, j]) = L_i E_j, Eq. (F2)."""
    return beam_log_gradient(r, trap)[..., :, None] * gaussian_beam_field(r, trap)[..., None, :]


def intensity_profile(r: np.ndarray, trap: Trap) -> np.ndarray:
    """g = |A|^2 = exp(-2 rho^2/w^2) w0^2/w^2 (dimensionless): |E|^2 / E0^2."""
    return np.abs(beam_amplitude(r, trap)) ** 2


def intensity_profile_gradient(r: np.ndarray, trap: Trap) -> np.ndarray:
    """grad g = 2 g Re L (..., 3) (1/m)."""
    return 2.0 * intensity_profile(r, trap)[..., None] * beam_log_gradient(r, trap).real


def intensity_profile_hessian(r: np.ndarray, trap: Trap) -> np.ndarray:
    """grad grad g = g (4 Re L Re L^T + 2 Re H) (..., 3, 3) (1/m^2)."""
    g = intensity_profile(r, trap)[..., None, None]
    L = beam_log_gradient(r, trap).real
    return g * (4.0 * L[..., :, None] * L[..., None, :] + 2.0 * beam_log_hessian(r, trap).real)


def phase_gradient(r: np.ndarray, trap: Trap) -> np.ndarray:
    """grad arg A = Im L (..., 3) (rad/m): the local propagation vector; on the axis
    (0, 0, k - 1/(z_R (1+u^2))), the Gouy-reduced wavenumber."""
    return beam_log_gradient(r, trap).imag


# ----------------------------------------------------------------------------- body in the field
def small_rotation_matrix(phi: np.ndarray) -> np.ndarray:
    """exp([phi]_x) (..., 3, 3) (Rodrigues): the rotation by |phi| (rad) about phi/|phi|."""
    phi = np.asarray(phi, dtype=float)
    th = np.linalg.norm(phi, axis=-1)[..., None, None]
    X = np.einsum("...k,kij->...ij", phi, _GENERATORS)
    small = th < 1e-8
    ths = np.where(small, 1.0, th)
    a = np.where(small, 1.0 - th**2 / 6.0, np.sin(ths) / ths)
    b = np.where(small, 0.5 - th**2 / 24.0, (1.0 - np.cos(ths)) / ths**2)
    return np.eye(3) + a * X + b * (X @ X)


def lab_polarizability(body: FocusBody, R: np.ndarray) -> np.ndarray:
    """alpha_lab = R alpha R^T (..., 3, 3) (C m^2/V)."""
    R = np.asarray(R, dtype=float)
    return R @ body.alpha @ np.swapaxes(R, -1, -2)


def _weights(trap: Trap) -> np.ndarray:
    """diag(w_x, w_y, 0) with w_x = E0^2 cos^2 th/4, w_y = E0^2 sin^2 th/4 (V^2/m^2)."""
    e2 = trap.field_amplitude**2
    th = trap.ellipticity
    return np.array([0.25 * e2 * math.cos(th) ** 2, 0.25 * e2 * math.sin(th) ** 2, 0.0])


def rotational_potential(body: FocusBody, R: np.ndarray, trap: Trap) -> np.ndarray:
    """U_rot(R) = -(E0^2/4)(cos^2 th alpha_lab,xx + sin^2 th alpha_lab,yy) (J): U at the focus,
    docs/rigid_body.md Eq. (R1)."""
    a = lab_polarizability(body, R)
    w = _weights(trap)
    return -(w[0] * a[..., 0, 0] + w[1] * a[..., 1, 1])


def _rotational_torque(body: FocusBody, R: np.ndarray, trap: Trap) -> np.ndarray:
    """tau_rot(R) = -dU_rot/dphi (..., 3) (N m), Eq. (R2)."""
    a = lab_polarizability(body, R)
    wx, wy, _ = _weights(trap)
    return np.stack(
        [-2 * wy * a[..., 1, 2], 2 * wx * a[..., 0, 2], 2 * (wy - wx) * a[..., 0, 1]], axis=-1
    )


def potential(r: np.ndarray, R: np.ndarray, body: FocusBody, trap: Trap) -> np.ndarray:
    """U(r, R) = -1/4 Re(E^* . alpha_lab E) (J), Eq. (F3), from the field itself (the
    factorised g(r) U_rot(R) is the second route)."""
    E = gaussian_beam_field(r, trap)
    a = lab_polarizability(body, R).astype(complex)
    return -0.25 * np.real(np.einsum("...i,...ij,...j->...", np.conj(E), a, E))


def gradient_force(r: np.ndarray, R: np.ndarray, body: FocusBody, trap: Trap) -> np.ndarray:
    """F_grad = -grad U = -U_rot(R) grad g(r) (..., 3) (N), Eq. (F4)."""
    return -rotational_potential(body, R, trap)[..., None] * intensity_profile_gradient(r, trap)


def torque(r: np.ndarray, R: np.ndarray, body: FocusBody, trap: Trap) -> np.ndarray:
    """tau = 1/2 Re(p x E^*) (..., 3) (N m), p = alpha_lab E (real alpha): the conservative
    optical torque -dU/dphi, Eq. (F4); equal to g(r) ``models.rigid.lab_torque``."""
    E = gaussian_beam_field(r, trap)
    p = np.einsum("...ij,...j->...i", lab_polarizability(body, R), E)
    return 0.5 * np.real(np.cross(p, np.conj(E)))


def scattering_tensor(body: FocusBody, trap: Trap, radiation_reaction: bool = False) -> np.ndarray:
    """S = alpha^dagger alpha (3, 3) (C^2 m^4/V^2, real symmetric, body frame) with alpha the
    radiation-reaction corrected tensor (``detection.effective_polarizability_tensor``) or the
    real one: |p|^2 = |E|^2 e^dagger R S R^T e."""
    a = effective_polarizability_tensor(body.alpha, trap.wavelength, radiation_reaction)
    S = np.real(np.conj(a).T @ a)
    return 0.5 * (S + S.T)


def _scattering_weight(body, R, trap, radiation_reaction) -> np.ndarray:
    """s(R) = e^dagger S_lab e (C^2 m^4/V^2), real."""
    S = scattering_tensor(body, trap, radiation_reaction)
    R = np.asarray(R, dtype=float)
    Sl = R @ S @ np.swapaxes(R, -1, -2)
    e = polarization_vector(trap.ellipticity)
    return np.real(np.einsum("i,...ij,j->...", np.conj(e), Sl, e))


def scattering_cross_section(
    body: FocusBody, R: np.ndarray, trap: Trap, radiation_reaction: bool = False
) -> np.ndarray:
    """sigma = k^4 |p|^2 / (6 pi eps0^2 |E|^2) = k^4 s(R)/(6 pi eps0^2) (m^2), Eq. (F5);
    independent of position (p is proportional to the local field)."""
    k = 2.0 * math.pi / trap.wavelength
    return k**4 * _scattering_weight(body, R, trap, radiation_reaction) / (6.0 * math.pi * EPS0**2)


def scattering_force(
    r: np.ndarray, R: np.ndarray, body: FocusBody, trap: Trap, radiation_reaction: bool = False
) -> np.ndarray:
    """F_scat = (I sigma/c) Im(L)/k (..., 3) (N), I = c eps0 E0^2 g/2, Eq. (F5): radiation
    pressure along the local phase gradient (Gouy-reduced on the axis)."""
    k = 2.0 * math.pi / trap.wavelength
    intensity = 0.5 * sc.c * EPS0 * trap.field_amplitude**2 * intensity_profile(r, trap)
    sigma = scattering_cross_section(body, R, trap, radiation_reaction)
    return (intensity * sigma / sc.c)[..., None] * phase_gradient(r, trap) / k


def scattering_jacobian(
    r: np.ndarray, R: np.ndarray, body: FocusBody, trap: Trap, radiation_reaction: bool = False
) -> np.ndarray:
    """dF_scat_i / dq_j (3, 6) (N/m, N/rad), q = (x, y, z, phi_x, phi_y, phi_z), analytic:

        dF/dr_j = C s g (2 Re L_j Im L + Im H_:j),   dF/dphi_j = C g Im L e^dagger [G_j, S_lab] e,

    C = k^3 E0^2 / (12 pi eps0), G_j = [e_j]_x."""
    r = np.asarray(r, dtype=float)
    k = 2.0 * math.pi / trap.wavelength
    C = k**3 * trap.field_amplitude**2 / (12.0 * math.pi * EPS0)
    g = float(intensity_profile(r, trap))
    L = beam_log_gradient(r, trap)
    H = beam_log_hessian(r, trap)
    s = float(_scattering_weight(body, R, trap, radiation_reaction))
    J = np.zeros((3, 6))
    J[:, :3] = C * s * g * (2.0 * L.imag[:, None] * L.real[None, :] + H.imag)
    S = scattering_tensor(body, trap, radiation_reaction)
    Sl = np.asarray(R) @ S @ np.asarray(R).T
    e = polarization_vector(trap.ellipticity)
    ds = np.array([2.0 * np.real(np.conj(e) @ G @ Sl @ e) for G in _GENERATORS])
    J[:, 3:] = C * g * L.imag[:, None] * ds[None, :]
    return J


def total_force(
    r: np.ndarray,
    R: np.ndarray,
    body: FocusBody,
    trap: Trap,
    *,
    gravity=None,
    scattering: bool = True,
    radiation_reaction: bool = False,
) -> np.ndarray:
    """F_grad + F_scat (optional) + m g (optional) (..., 3) (N), Eqs. (F4)-(F6)."""
    F = gradient_force(r, R, body, trap)
    if scattering:
        F = F + scattering_force(r, R, body, trap, radiation_reaction)
    if gravity is not None:
        F = F + body.mass * np.asarray(gravity, dtype=float)
    return F


# ----------------------------------------------------------------------------- equilibrium (F7)
def orientational_equilibrium(body: FocusBody, trap: Trap) -> np.ndarray:
    """R0 (3, 3): the minimum of U_rot (``models.rigid.equilibrium_rotations(rotor)[0]``: long
    axis along lab x, middle along y); the orientational equilibrium at every r (U factorises)."""
    from .models.rigid import equilibrium_rotations

    return equilibrium_rotations(body.rotor(trap))[0]


def _on_axis_force(u, body, R0, trap, gravity, scattering, radiation_reaction):
    """F_z (N) on the axis at u = z/z_R (a float, or an array for an array u)."""
    u = np.asarray(u, dtype=float)
    r = np.stack([0.0 * u, 0.0 * u, u * rayleigh_range(trap)], axis=-1)
    F = total_force(
        r,
        R0,
        body,
        trap,
        gravity=gravity,
        scattering=scattering,
        radiation_reaction=radiation_reaction,
    )
    return F[..., 2] if F.ndim > 1 else float(F[2])


def check_trappable(
    body: FocusBody,
    trap: Trap,
    *,
    gravity=None,
    scattering: bool = True,
    radiation_reaction: bool = False,
) -> float:
    """Raise ValueError unless the focus holds the body; return u_d = z_d / z_R on the axis.

    Refused: a body whose largest dimension exceeds the waist w0 (the point-dipole model of
    the focus does not hold); a body whose polarizability along the light is not positive
    (no gradient trap); no stable zero of the axial force F_z(0, 0, z) (scattering, plus gravity
    along the beam, exceeds the largest restoring axial gradient force
    (9/(32 sqrt 3)) a E0^2 / z_R, at z = z_R/sqrt 3). The zero is found by bracketing to the
    last bits (:func:`_bracket_root`; no scipy.optimize, whose import would double the time of
    ``nanorotor info``)."""
    w0 = trap.waist
    if body.extent is not None and body.extent > w0:
        raise ValueError(
            f"the body ({body.extent:.3g} m end to end) is larger than the beam waist "
            f"w0 = {w0:.3g} m: the point-dipole model of the focus (field uniform over the "
            "body) does not hold"
        )
    R0 = orientational_equilibrium(body, trap)
    a_e = -4.0 * float(rotational_potential(body, R0, trap)) / trap.field_amplitude**2
    if not a_e > 0:
        raise ValueError(
            "the polarizability along the light, e^dagger alpha_lab e, is not positive: the "
            "gradient force repels the body from the focus (no trap)"
        )
    args = (body, R0, trap, gravity, scattering, radiation_reaction)
    u = np.linspace(-2.0, 2.0, 801)
    f = _on_axis_force(u, *args)
    # stable zeros: F_z going from + to - with increasing z; the one nearest the focus
    idx = [i for i in range(len(u) - 1) if f[i] > 0 >= f[i + 1] or f[i] >= 0 > f[i + 1]]
    if not idx:
        zr = rayleigh_range(trap)
        grad_max = 9.0 / (32.0 * math.sqrt(3.0)) * a_e * trap.field_amplitude**2 / zr
        push = _on_axis_force(0.0, *args)
        raise ValueError(
            "no stable equilibrium on the beam axis: the scattering (radiation-pressure) force "
            f"{push:.3g} N at the focus (with gravity along the beam) exceeds the largest "
            f"restoring axial gradient force {grad_max:.3g} N (at z = z_R/sqrt 3)"
        )
    i = min(idx, key=lambda j: abs(u[j] + u[j + 1]))
    if f[i + 1] == 0.0:
        return float(u[i + 1])
    return _bracket_root(lambda v: _on_axis_force(v, *args), float(u[i]), float(u[i + 1]))


def _bracket_root(f, a: float, b: float, points: int = 65) -> float:
    """The zero of f in [a, b] (f(a) and f(b) of opposite signs, or one of them 0) to the last
    bits: f (vectorised) on ``points`` equally spaced points of the bracket, the sign change
    taken as the new bracket, ~8 rounds of 65 points from a width of 0.005 to rounding."""
    fa = float(f(a))
    if fa == 0.0:
        return a
    while b - a > 4.0 * np.finfo(float).eps * max(abs(a), abs(b)):
        u = np.linspace(a, b, points)
        fu = np.asarray(f(u), dtype=float)
        j = int(np.argmax(np.sign(fu) != np.sign(fa)))  # the first sign change (fu[0] = f(a))
        if j == 0:  # f(b) rounded to f(a)'s side: nothing left to resolve
            break
        if fu[j] == 0.0:
            return float(u[j])
        if (u[j - 1], u[j]) == (a, b):
            break
        a, b, fa = float(u[j - 1]), float(u[j]), float(fu[j - 1])
    return 0.5 * (a + b)


def equilibrium(
    system_or_body,
    trap: Trap | None = None,
    *,
    gravity=None,
    scattering: bool = True,
    radiation_reaction: bool = False,
) -> tuple[np.ndarray, np.ndarray]:
    """(r_eq (3,) in m, R0 (3, 3)): the equilibrium of the COM with the body at its
    orientational equilibrium, Eq. (F7), after :func:`check_trappable`. On the axis (no
    gravity, or gravity along z) x = y = 0 exactly; a transverse gravity is solved in 3D by
    Newton's method (scipy.optimize.root, analytic Jacobian) from the on-axis solution;
    ValueError if that fails (gravity beyond the transverse gradient force)."""
    body, trap = _body_and_trap(system_or_body, trap)
    kw = dict(gravity=gravity, scattering=scattering, radiation_reaction=radiation_reaction)
    u = check_trappable(body, trap, **kw)
    R0 = orientational_equilibrium(body, trap)
    zr = rayleigh_range(trap)
    r0 = np.array([0.0, 0.0, u * zr])
    g = np.zeros(3) if gravity is None else np.asarray(gravity, dtype=float)
    if g[0] == 0.0 and g[1] == 0.0:
        return r0, R0
    from scipy.optimize import root  # only here: ``nanorotor info`` stays without scipy.optimize

    scale = np.array([trap.waist, trap.waist, zr])
    K = stiffness_matrix(
        r0, R0, body, trap, scattering=scattering, radiation_reaction=radiation_reaction
    )[:3, :3]
    fscale = float(np.max(np.abs(np.diag(K)) * scale))

    def fun(v):
        r = v * scale
        F = total_force(r, R0, body, trap, **kw) / fscale
        Kr = stiffness_matrix(
            r, R0, body, trap, scattering=scattering, radiation_reaction=radiation_reaction
        )[:3, :3]
        return F, -Kr * scale[None, :] / fscale

    sol = root(fun, r0 / scale, jac=True, method="hybr", options={"xtol": 1e-13})
    r = sol.x * scale
    Kr = stiffness_matrix(
        r, R0, body, trap, scattering=scattering, radiation_reaction=radiation_reaction
    )[:3, :3]
    ok = bool(np.all(np.isfinite(sol.x))) and np.max(np.abs(sol.fun)) < 1e-11
    stable = np.all(np.linalg.eigvals(0.5 * (Kr + Kr.T)).real > 0)
    if not (ok and stable) or np.linalg.norm(sol.x[:2]) > 1.0:
        raise ValueError(
            "no stable equilibrium near the focus: the transverse force (gravity, "
            f"m |g_perp| = {body.mass * math.hypot(g[0], g[1]):.3g} N) exceeds the transverse "
            "gradient force of the focus"
        )
    return r, R0


def equilibrium_offset(
    system_or_body,
    trap: Trap | None = None,
    *,
    gravity=None,
    scattering: bool = True,
    radiation_reaction: bool = False,
) -> tuple[float, float, float]:
    """(x, y, z) (m) of the COM equilibrium, :func:`equilibrium` (for ``info --json``); z is the
    axial offset z_d pushed downstream by the scattering force."""
    r, _ = equilibrium(
        system_or_body,
        trap,
        gravity=gravity,
        scattering=scattering,
        radiation_reaction=radiation_reaction,
    )
    return tuple(float(v) for v in r)


# ----------------------------------------------------------------------------- small oscillations
def potential_hessian(r: np.ndarray, R: np.ndarray, body: FocusBody, trap: Trap) -> np.ndarray:
    """d2U/dq dq (6, 6) (J/m^2, J/(m rad), J/rad^2) at (r, R), q = (x, y, z, phi), Eq. (F8):
    U_rot grad grad g, -grad g tau_rot^T, g K_rot (K_rot of ``models.rigid.potential_hessian``)."""
    from .models.rigid import potential_hessian as rot_hessian

    r = np.asarray(r, dtype=float)
    R = np.asarray(R, dtype=float)
    H = np.zeros((6, 6))
    H[:3, :3] = float(rotational_potential(body, R, trap)) * intensity_profile_hessian(r, trap)
    mixed = -np.outer(intensity_profile_gradient(r, trap), _rotational_torque(body, R, trap))
    H[:3, 3:] = mixed
    H[3:, :3] = mixed.T
    H[3:, 3:] = float(intensity_profile(r, trap)) * rot_hessian(body.rotor(trap), R)
    return H


def stiffness_matrix(
    r: np.ndarray,
    R: np.ndarray,
    body: FocusBody,
    trap: Trap,
    *,
    scattering: bool = True,
    radiation_reaction: bool = False,
) -> np.ndarray:
    """K = Hess U + K_nc (6, 6), K_nc = -dF_scat/dq in the force rows (the scattering torque is
    not modelled): the linearised generalised force is -K dq, Eq. (F8)."""
    K = potential_hessian(r, R, body, trap)
    if scattering:
        K[:3, :] -= scattering_jacobian(r, R, body, trap, radiation_reaction)
    return K


@dataclass(frozen=True)
class FocusModes:
    """The 6x6 small-oscillation theory about (position, rotation), Eq. (F8). SI units.

    ``frequencies`` (6,) (rad/s) and ``vectors`` (6, 6) (columns, V^T M V = 1 for a symmetric
    K) in :data:`MODE_LABELS` order, each mode assigned to the coordinate it moves most (mass
    weighted); complex frequencies only where K is not symmetric (off the axis, where the
    scattering force has a curl). ``hessian`` is Hess U, ``stiffness`` K, ``mass_matrix`` M."""

    position: np.ndarray
    rotation: np.ndarray
    hessian: np.ndarray
    stiffness: np.ndarray
    mass_matrix: np.ndarray
    frequencies: np.ndarray
    vectors: np.ndarray

    @property
    def com_frequencies(self) -> tuple[float, float, float]:
        """(Omega_x, Omega_y, Omega_z) (rad/s)."""
        return tuple(float(np.real(w)) for w in self.frequencies[:3])

    @property
    def libration_frequencies(self) -> tuple[float, float, float]:
        """The three librations about lab x, y, z (rad/s; 0 for a free axis)."""
        return tuple(float(np.real(w)) for w in self.frequencies[3:])

    @property
    def coupling(self) -> np.ndarray:
        """K[:3, 3:] (3, 3) (N/rad): translation-rotation block of the stiffness."""
        return self.stiffness[:3, 3:].copy()

    @property
    def coupling_ratio(self) -> float:
        """max |K_ia| / sqrt(K_ii K_aa) over translations i and rotations a with K_ii, K_aa > 0
        (dimensionless; 0: decoupled)."""
        d = np.diag(self.stiffness)
        best = 0.0
        for i in range(3):
            for a in range(3, 6):
                if d[i] > 0 and d[a] > 0:
                    best = max(best, abs(self.stiffness[i, a]) / math.sqrt(d[i] * d[a]))
        return best


def _clean_degenerate(w2: np.ndarray, Y: np.ndarray) -> np.ndarray:
    """Rotate the orthonormal columns Y within each degenerate eigenspace of w2 onto the
    coordinate axes they overlap most (so that decoupled degenerate modes come out pure)."""
    Y = Y.copy()
    scale = float(np.max(np.abs(w2))) or 1.0
    n = len(w2)
    used = np.zeros(n, bool)
    for i in range(n):
        if used[i]:
            continue
        tol = 1e-9 * max(abs(w2[i]), 1e-3 * scale)
        group = [j for j in range(n) if not used[j] and abs(w2[j] - w2[i]) <= tol]
        used[group] = True
        if len(group) < 2:
            continue
        B = Y[:, group]
        rows = np.argsort(-np.linalg.norm(B, axis=1))[: len(group)]
        P = B @ B.T
        Q, _ = np.linalg.qr(P[:, np.sort(rows)])
        Y[:, group] = Q
    return Y


#: the 720 orderings of the six modes (for :func:`_assignment`)
_PERMUTATIONS = np.array(list(itertools.permutations(range(6))))


def _assignment(cost: np.ndarray) -> np.ndarray:
    """cols (6,) minimising sum_i cost[i, cols[i]]: the linear assignment of the six coordinates
    to the six modes, by trying every ordering (what scipy.optimize.linear_sum_assignment
    returns for a unique optimum, without importing scipy.optimize)."""
    totals = cost[np.arange(6), _PERMUTATIONS].sum(axis=1)
    return _PERMUTATIONS[int(np.argmin(totals))]


def small_oscillations(
    system_or_body,
    trap: Trap | None = None,
    *,
    position=None,
    rotation=None,
    gravity=None,
    scattering: bool = True,
    radiation_reaction: bool = False,
) -> FocusModes:
    """The six normal modes of M q'' = -K q about (position, rotation), Eq. (F8); by default
    about the equilibrium (:func:`equilibrium`). M = diag(m, m, m, R I R^T)."""
    body, trap = _body_and_trap(system_or_body, trap)
    kw = dict(scattering=scattering, radiation_reaction=radiation_reaction)
    if position is None:
        r, R0 = equilibrium(body, trap, gravity=gravity, **kw)
    else:
        r, R0 = np.asarray(position, dtype=float), orientational_equilibrium(body, trap)
    R = R0 if rotation is None else np.asarray(rotation, dtype=float)
    H = potential_hessian(r, R, body, trap)
    K = stiffness_matrix(r, R, body, trap, **kw)
    M = np.zeros((6, 6))
    M[:3, :3] = body.mass * np.eye(3)
    M[3:, 3:] = R @ np.diag(body.inertia) @ R.T
    C = np.linalg.cholesky(M)
    Ci = np.linalg.inv(C)
    A = Ci @ K @ Ci.T
    if np.max(np.abs(A - A.T)) <= 1e-10 * np.max(np.abs(A)):
        w2, Y = np.linalg.eigh(0.5 * (A + A.T))
        Y = _clean_degenerate(w2, Y)
        w2 = np.einsum("ij,ik,kj->j", Y, 0.5 * (A + A.T), Y)
        freqs = np.sqrt(np.clip(w2, 0.0, None))
    else:
        w2, Y = np.linalg.eig(A)
        freqs = np.sqrt(w2.astype(complex))
    cost = -np.log(np.abs(Y) + 1e-300)
    cols = _assignment(cost)  # cols[coordinate] = mode
    V = Ci.T @ Y
    return FocusModes(r, R, H, K, M, freqs[cols], V[:, cols])


def com_frequencies(
    system_or_body,
    trap: Trap | None = None,
    *,
    gravity=None,
    scattering: bool = True,
    radiation_reaction: bool = False,
) -> tuple[float, float, float]:
    """(Omega_x, Omega_y, Omega_z) (rad/s): the COM normal-mode frequencies about the
    equilibrium (:func:`small_oscillations`), for ``info --json``."""
    return small_oscillations(
        system_or_body,
        trap,
        gravity=gravity,
        scattering=scattering,
        radiation_reaction=radiation_reaction,
    ).com_frequencies


def closed_form_com_frequencies(
    system_or_body, trap: Trap | None = None, z: float = 0.0
) -> tuple[float, float, float]:
    """(Omega_x, Omega_y, Omega_z) (rad/s) of the gradient force alone on the axis at z, Eq.
    (F8), a = e^dagger alpha_lab e at R0, u = z/z_R:

        m Omega_x^2 = m Omega_y^2 = a E0^2 / (w0^2 (1+u^2)^2),
        m Omega_z^2 = a E0^2 (1 - 3u^2) / (2 z_R^2 (1+u^2)^3)   (a E0^2/w0^2, a E0^2/(2 z_R^2)
        at the focus)."""
    body, trap = _body_and_trap(system_or_body, trap)
    R0 = orientational_equilibrium(body, trap)
    e2 = trap.field_amplitude**2
    a = -4.0 * float(rotational_potential(body, R0, trap)) / e2
    zr, w0 = rayleigh_range(trap), trap.waist
    u = z / zr
    wr2 = a * e2 / (body.mass * w0**2 * (1.0 + u**2) ** 2)
    wz2 = a * e2 * (1.0 - 3.0 * u**2) / (2.0 * body.mass * zr**2 * (1.0 + u**2) ** 3)
    return math.sqrt(wr2), math.sqrt(wr2), math.sqrt(max(wz2, 0.0))


# ----------------------------------------------------------------------------- six-DOF runs
@dataclass(frozen=True)
class FocusMotion:
    """The centre of mass of a run in the Gaussian focus (``trap.beam = "gaussian"``): the
    kernel's record ``kernel`` (nanorotor.integrators.com_step.com_parameters), the
    equilibrium ``equilibrium`` (3,) (m), the COM block of the stiffness ``stiffness`` (3, 3)
    (N/m, symmetrised: K_tt of Eq. F8 at the equilibrium) and the ``mass`` (kg)."""

    kernel: tuple[float, ...]
    equilibrium: tuple[float, float, float]
    stiffness: tuple[tuple[float, float, float], ...]
    mass: float

    def thermal_states(self, temperature: float, generators) -> np.ndarray:
        """(N, 6) positions (m) and velocities (m/s) of the harmonic canonical state about the
        equilibrium at ``temperature`` (K): r - r_eq ~ N(0, k_B T K^-1), v ~ N(0, k_B T / m),
        one trajectory per generator (numpy Generators: the run's own per-trajectory streams,
        so a state depends on its trajectory alone)."""
        kT = sc.k * float(temperature)
        L = np.linalg.cholesky(kT * np.linalg.inv(np.array(self.stiffness)))
        out = np.empty((len(generators), 6))
        for i, g in enumerate(generators):
            z = g.standard_normal(6)
            out[i, :3] = np.array(self.equilibrium) + L @ z[:3]
            out[i, 3:] = math.sqrt(kT / self.mass) * z[3:]
        return out

    def at_rest(self, n: int) -> np.ndarray:
        """(n, 6): at the equilibrium, at rest (a fixed ``[initial]`` orientation)."""
        out = np.zeros((n, 6))
        out[:, :3] = self.equilibrium
        return out

    def energy(self, com: np.ndarray) -> np.ndarray:
        """E = m v^2/2 + (r - r_eq)^T K (r - r_eq)/2 (K, as E/k_B) of samples (..., 6): the
        centre of mass's small-oscillation energy above its equilibrium."""
        d = com[..., :3] - np.array(self.equilibrium)
        pot = 0.5 * np.einsum("...i,ij,...j->...", d, np.array(self.stiffness), d)
        return (0.5 * self.mass * np.sum(com[..., 3:] ** 2, axis=-1) + pot) / sc.k


def focus_motion(particle, trap: Trap, rotor, *, gravity=None) -> FocusMotion:
    """The :class:`FocusMotion` of ``particle`` (what :func:`as_focus_body` accepts) in the
    focus of ``trap`` whose field the ``rotor`` (nanorotor.models.rigid.RigidRotor) sees, with
    the scattering force and optional ``gravity`` (m/s^2); ValueError where the focus does not
    trap it (:func:`check_trappable`)."""
    from .integrators.com_step import com_parameters

    body, _ = as_focus_body(particle)
    r, R0 = equilibrium(body, trap, gravity=gravity)
    K = stiffness_matrix(r, R0, body, trap)[:3, :3]
    K = 0.5 * (K + K.T)
    g = (0.0, 0.0, 0.0) if gravity is None else tuple(float(x) for x in gravity)
    kern = com_parameters(rotor, trap, body.mass, gravity=g)
    return FocusMotion(
        tuple(float(x) for x in kern),
        tuple(float(x) for x in r),
        tuple(tuple(float(x) for x in row) for row in K),
        float(body.mass),
    )
