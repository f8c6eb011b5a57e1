"""Optical detection of the orientation: 45-degree PBS (P45) and split detection (Px).

Paper Sec. III and Appendix B (Seberson & Robicheaux, PRA 99, 013821 (2019)); the full model,
conventions and measured accuracies are in ``docs/detection.md``. SI units throughout, time
dependence exp(-i omega t), beam along +z, focus at the origin.

Model
-----
* Incident field at the particle (on the axis at z = offset): the Gaussian beam of Eq. (10),

      E_inc(z) = E0 w0/w(z) exp(i(k z - psi(z))) e,   psi = arctan(z/z_R),  z_R = pi w0^2/lambda,

  e = (cos th, i sin th, 0) (th = trap.ellipticity; th = 0 is linear x). ``focal_field=
  "angular_spectrum"`` instead uses the exact (Debye/Richards-Wolf) field of the far field below;
  with it the optical theorem holds to quadrature accuracy.
* Induced dipole p = alpha_lab E_inc, alpha_lab = alpha_x I + (alpha_z - alpha_x) n n^T
  (= R^T diag(alpha_x, alpha_x, alpha_z) R, independent of gamma), optionally with the
  radiation-reaction correction alpha_eff = alpha / (1 - i k^3 alpha / (6 pi eps0)).
* Far fields on a sphere of radius r about the focus, written as E = E_inf(theta, phi) e^{ikr}/r:

      dipole (Eqs. 11-12):  E_inf = k^2/(4 pi eps0) [p - r (r.p)] exp(-i k offset cos theta)
      beam:                 E_inf = -i E0 z_R exp(-sin^2 theta / theta0^2) sqrt(cos theta)
                                    [(e.rho) theta_hat + (e.phi) phi_hat],   theta0 = w0 / z_R.

  The beam's far field is that of a collimated Gaussian sent through an aplanatic lens; on the
  axis it is exactly the z -> infinity limit of Eq. (10) (Gouy phase -pi/2: the factor -i).
* Collimating aplanatic lens (Novotny & Hecht, *Principles of Nano-Optics*, Ch. 3.5): the ray
  leaving the focus at (theta, phi) exits parallel to z at rho = f sin theta, same phi; the
  field is rotated theta_hat -> rho_hat, phi_hat -> phi_hat and scaled by 1/sqrt(cos theta)
  (energy conservation, sine condition). Aperture sin theta <= NA (collection NA, default the
  trap's NA). Because dA = f^2 cos theta dOmega, power integrals over the collimated aperture are
  integrals of |E_inf|^2 / (2 Z0) over the solid angle, which is what is evaluated.
* Detectors: P45 = int (S+ - S-).z dA = (1/Z0) int Re(E_x^* E_y) dA (Eqs. 13-15);
  Px = right half (x > 0) minus left half of int S.z dA (Eq. 18). The total field is incident +
  scattered, so each signal is (incident) + (homodyne, 2 Re E_inc^* E_sc) + (|E_sc|^2).

Quadrature: Gauss-Legendre in theta on [0, arcsin NA] and in phi on each half plane
(-pi/2, pi/2) and (pi/2, 3pi/2) separately, so that the split-detector edge is a panel edge.
The integrands are smooth, and trigonometric polynomials of degree <= 2 in phi, so the defaults
(64 x 2*32 nodes) are converged to ~1e-13 relative (tested).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from . import constants as sc
from .particle import Dumbbell, Spheroid
from .state import axis_from_angles
from .trap import Trap

__all__ = [
    "rayleigh_range",
    "far_field_divergence",
    "radiation_reaction_polarizability",
    "effective_polarizability",
    "polarizability_tensor",
    "polarization_vector",
    "effective_polarizability_tensor",
    "incident_field_on_axis",
    "induced_dipole",
    "dipole_from_polarizability",
    "dipole_scattered_power",
    "scattered_power_in_cone",
    "incident_power_in_cone",
    "incident_power_fraction_in_cone",
    "DetectorKernels",
    "detector_kernels",
    "signals_from_dipole",
    "detector_signals",
    "detector_signals_from_polarizability",
    "alpha_bar",
    "axial_offset_formula",
    "axial_offset_force_balance",
    "axial_offset_force_balance_tensor",
    "axial_offset_dipole_force",
    "signal_calibration",
    "dipole_from_signals",
    "shot_noise_imprecision",
]

Z0 = sc.mu_0 * sc.c  # impedance of free space (ohm)
EPS0 = sc.epsilon_0

Particle = Dumbbell | Spheroid


# ----------------------------------------------------------------------------- beam & particle
def rayleigh_range(trap: Trap) -> float:
    """z_R = pi w0^2 / lambda (m), with the trap's waist w0 = lambda/(pi NA)."""
    return math.pi * trap.waist**2 / trap.wavelength


def far_field_divergence(trap: Trap) -> float:
    """theta0 = w0 / z_R = lambda / (pi w0) (rad): 1/e field half-angle of the beam's far field.

    With w0 = lambda/(pi NA) this equals NA.
    """
    return trap.waist / rayleigh_range(trap)


def radiation_reaction_polarizability(alpha: complex, wavelength: float) -> complex:
    """alpha_eff = alpha / (1 - i k^3 alpha / (6 pi eps0)) (C m^2/V).

    The radiative correction (Draine 1988; Novotny & Hecht Ch. 15) that makes a point dipole obey
    the optical theorem: a lossless (real) alpha acquires
    Im(alpha_eff) = k^3 |alpha_eff|^2 / (6 pi eps0).
    """
    k = 2.0 * math.pi / wavelength
    return alpha / (1.0 - 1j * k**3 * alpha / (6.0 * math.pi * EPS0))


def effective_polarizability(
    particle: Particle, wavelength: float, radiation_reaction: bool = True
) -> tuple[complex, complex]:
    """Body-frame (alpha_x, alpha_z) in C m^2/V, optionally radiation-reaction corrected."""
    a_x, a_z = (complex(a) for a in particle.polarizability)
    if radiation_reaction:
        a_x = radiation_reaction_polarizability(a_x, wavelength)
        a_z = radiation_reaction_polarizability(a_z, wavelength)
    return a_x, a_z


def polarizability_tensor(
    alpha_angle: np.ndarray, beta_angle: np.ndarray, alpha_x: complex, alpha_z: complex
) -> np.ndarray:
    """Lab-frame tensor alpha_x I + (alpha_z - alpha_x) n n^T, shape (..., 3, 3) (C m^2/V).

    n = (sin b cos a, sin b sin a, cos b); equal to R^T diag(ax, ax, az) R for z-y'-z'' angles.
    """
    n = axis_from_angles(alpha_angle, beta_angle)
    return alpha_x * np.eye(3) + (alpha_z - alpha_x) * n[..., :, None] * n[..., None, :]


def effective_polarizability_tensor(
    alpha: np.ndarray, wavelength: float, radiation_reaction: bool = True
) -> np.ndarray:
    """A real symmetric polarizability tensor (3, 3) (C m^2/V) as the complex tensor the dipole
    sees: with radiation reaction, ``radiation_reaction_polarizability`` applied to each
    principal value, alpha_eff = V diag(alpha_eff(a_k)) V^T (alpha = V diag(a_k) V^T; the same
    function of alpha in any frame, so R alpha_eff R^T is the effective lab tensor); without, alpha
    itself (as complex). For diag(a_x, a_x, a_z) it is diag of ``effective_polarizability``.
    """
    a = np.asarray(alpha)
    if (
        a.shape != (3, 3)
        or np.iscomplexobj(a)
        or np.max(np.abs(a - a.T)) > 1e-12 * np.max(np.abs(a))
    ):
        raise ValueError("alpha must be a real symmetric 3x3 tensor (C m^2/V)")
    a = 0.5 * (a + a.T).astype(float)
    if not radiation_reaction:
        return a.astype(complex)
    w, v = np.linalg.eigh(a)
    eff = np.array([radiation_reaction_polarizability(x, wavelength) for x in w])
    return (v * eff) @ v.T


def polarization_vector(ellipticity: float) -> np.ndarray:
    """e = (cos th, i sin th, 0) (dimensionless, |e| = 1); th = 0 is linear along x."""
    return np.array([math.cos(ellipticity), 1j * math.sin(ellipticity), 0.0], dtype=complex)


def _beam_profile(theta: np.ndarray, theta0: float) -> np.ndarray:
    """g(theta) = exp(-sin^2 theta/theta0^2) sqrt(cos theta): beam far field / (E0 z_R)."""
    return np.exp(-(np.sin(theta) ** 2) / theta0**2) * np.sqrt(np.clip(np.cos(theta), 0.0, None))


def incident_field_on_axis(
    z: np.ndarray | float, trap: Trap, focal_field: str = "paraxial", n_quad: int = 400
) -> np.ndarray:
    """Complex amplitude E(z) (V/m) of the incident field on the axis; the field is E(z) e.

    ``"paraxial"``: Eq. (10), E0 w0/w(z) exp(i(kz - arctan(z/z_R))).
    ``"angular_spectrum"``: the exact focal field of the beam's far field (see module doc),
    E(z) = (k z_R E0 / 2) int_0^{pi/2} g(theta) (1 + cos theta) e^{ikz cos theta} sin theta dtheta,
    which tends to Eq. (10) in the paraxial limit (at NA = 0.45: E(0)/E0 = 0.9992).
    """
    z = np.asarray(z, dtype=float)
    k = 2.0 * math.pi / trap.wavelength
    zr = rayleigh_range(trap)
    e0 = trap.field_amplitude
    if focal_field == "paraxial":
        u = z / zr
        return e0 / np.sqrt(1.0 + u**2) * np.exp(1j * (k * z - np.arctan(u)))
    if focal_field == "angular_spectrum":
        x, w = np.polynomial.legendre.leggauss(n_quad)
        th = 0.25 * math.pi * (x + 1.0)
        w = 0.25 * math.pi * w
        g = _beam_profile(th, far_field_divergence(trap))
        integrand = w * g * (1.0 + np.cos(th)) * np.sin(th)
        phase = np.exp(1j * k * z[..., None] * np.cos(th))
        return 0.5 * k * zr * e0 * np.sum(integrand * phase, axis=-1)
    raise ValueError(f"focal_field must be 'paraxial' or 'angular_spectrum', got {focal_field!r}")


def induced_dipole(
    alpha_angle: np.ndarray | float,
    beta_angle: np.ndarray | float,
    *,
    particle: Particle,
    trap: Trap,
    offset: float = 0.0,
    radiation_reaction: bool = True,
    focal_field: str = "paraxial",
) -> np.ndarray:
    """Induced dipole p = alpha_lab E_inc(0, 0, offset), shape (..., 3), complex (C m)."""
    a_x, a_z = effective_polarizability(particle, trap.wavelength, radiation_reaction)
    tensor = polarizability_tensor(alpha_angle, beta_angle, a_x, a_z)
    return dipole_from_polarizability(tensor, trap=trap, offset=offset, focal_field=focal_field)


def dipole_from_polarizability(
    alpha_lab: np.ndarray, *, trap: Trap, offset: float = 0.0, focal_field: str = "paraxial"
) -> np.ndarray:
    """p = alpha_lab E_inc(0, 0, offset) (..., 3), complex (C m), for lab-frame tensors
    alpha_lab (..., 3, 3) (C m^2/V; any body: R alpha_eff R^T of a general rigid body, see
    ``effective_polarizability_tensor``). E_inc = E(offset) e as ``incident_field_on_axis``
    and ``polarization_vector`` (the model of the module doc)."""
    field = complex(incident_field_on_axis(offset, trap, focal_field)) * polarization_vector(
        trap.ellipticity
    )
    return alpha_lab @ field


# ----------------------------------------------------------------------------- power checks
def dipole_scattered_power(p: np.ndarray, wavelength: float) -> np.ndarray:
    """Total power radiated by a dipole, c k^4 |p|^2 / (12 pi eps0) (W); p (..., 3) in C m."""
    k = 2.0 * math.pi / wavelength
    p = np.asarray(p)
    return sc.c * k**4 * np.sum(np.abs(p) ** 2, axis=-1) / (12.0 * math.pi * EPS0)


def _gauss(n: int, a: float, b: float) -> tuple[np.ndarray, np.ndarray]:
    x, w = np.polynomial.legendre.leggauss(n)
    return 0.5 * (b - a) * x + 0.5 * (a + b), 0.5 * (b - a) * w


def _grid(theta_max: float, n_theta: int, n_phi: int):
    """Polar grid: theta nodes, phi nodes of the right (x>0) and left half, weights dOmega."""
    th, wt = _gauss(n_theta, 0.0, theta_max)
    ph_r, wp_r = _gauss(n_phi, -0.5 * math.pi, 0.5 * math.pi)
    ph = np.concatenate([ph_r, ph_r + math.pi])
    wp = np.concatenate([wp_r, wp_r])
    side = np.concatenate([np.ones(n_phi), -np.ones(n_phi)])  # sign(x) = sign(cos phi)
    T, P = np.meshgrid(th, ph, indexing="ij")
    W = (wt * np.sin(th))[:, None] * wp[None, :]
    S = np.broadcast_to(side[None, :], T.shape)
    return T, P, W, S


def scattered_power_in_cone(
    p: np.ndarray, wavelength: float, theta_max: float = math.pi, n_theta: int = 64, n_phi: int = 32
) -> np.ndarray:
    """int |E_sc,inf|^2/(2 Z0) dOmega over theta <= theta_max (W), by the detector quadrature.

    theta_max = pi gives the dipole's total scattered power (checks the field normalisation).
    """
    k = 2.0 * math.pi / wavelength
    T, P, W, _ = _grid(theta_max, n_theta, n_phi)
    rhat = np.stack([np.sin(T) * np.cos(P), np.sin(T) * np.sin(P), np.cos(T)], axis=-1)
    p = np.asarray(p, dtype=complex)
    rp = np.einsum("...i,abi->...ab", p, rhat)
    perp = p[..., None, None, :] - rp[..., None] * rhat
    e2 = (k**2 / (4.0 * math.pi * EPS0)) ** 2 * np.sum(np.abs(perp) ** 2, axis=-1)
    return np.sum(W * e2, axis=(-2, -1)) / (2.0 * Z0)


def incident_power_fraction_in_cone(trap: Trap, numerical_aperture: float) -> float:
    """Analytic fraction of the beam power within sin theta <= NA: 1 - exp(-2 NA^2/theta0^2)."""
    return 1.0 - math.exp(-2.0 * numerical_aperture**2 / far_field_divergence(trap) ** 2)


def incident_power_in_cone(
    trap: Trap, numerical_aperture: float | None = None, n_theta: int = 64, n_phi: int = 32
) -> float:
    """Beam power through the collimated aperture sin theta <= NA (W), by the detector quadrature.

    Equals P (1 - exp(-2 NA^2/theta0^2)); for NA = 1 it is P up to exp(-2/theta0^2).
    """
    na = trap.numerical_aperture if numerical_aperture is None else numerical_aperture
    T, _, W, _ = _grid(math.asin(na), n_theta, n_phi)
    amp2 = (trap.field_amplitude * rayleigh_range(trap)) ** 2 * _beam_profile(
        T, far_field_divergence(trap)
    ) ** 2
    return float(np.sum(W * amp2) / (2.0 * Z0))


# ----------------------------------------------------------------------------- detector kernels
@dataclass(frozen=True)
class DetectorKernels:
    """Bilinear forms giving the detector signals for any dipole p (C m).

    signal = incident + Re(h . p) + Re(p^dagger M p); signals are "p45", "px" and "sum"
    (the total power through the aperture). Units: h in W/(C m), M in W/(C m)^2, incident in W.
    """

    h: dict
    M: dict
    incident: dict


def detector_kernels(
    trap: Trap,
    *,
    offset: float = 0.0,
    collection_na: float | None = None,
    n_theta: int = 64,
    n_phi: int = 32,
) -> DetectorKernels:
    """Integrate the lens-collimated fields over the aperture once (see module doc).

    n_theta Gauss-Legendre nodes in theta in [0, arcsin NA], n_phi per half plane in phi.
    """
    na = trap.numerical_aperture if collection_na is None else collection_na
    if not (0.0 < na <= 1.0):
        raise ValueError(f"collection_na must be in (0, 1], got {na!r}")
    k = 2.0 * math.pi / trap.wavelength
    T, P, W, S = _grid(math.asin(na), n_theta, n_phi)
    ct, st, cp, sp = np.cos(T), np.sin(T), np.cos(P), np.sin(P)
    zeros = np.zeros_like(T)
    theta_hat = np.stack([ct * cp, ct * sp, -st], axis=-1)
    phi_hat = np.stack([-sp, cp, zeros], axis=-1)
    rho2 = np.stack([cp, sp], axis=-1)  # rho_hat in the collimated (x, y) plane
    phi2 = np.stack([-sp, cp], axis=-1)
    # Collimated transverse field per unit p: Wm[..., a, j], a in (x, y), j dipole component
    Wm = rho2[..., :, None] * theta_hat[..., None, :] + phi2[..., :, None] * phi_hat[..., None, :]
    pref = k**2 / (4.0 * math.pi * EPS0) * np.exp(-1j * k * offset * ct)  # (..)
    e = polarization_vector(trap.ellipticity)
    # collimated incident field: -i E0 z_R g(theta) (e_x, e_y); the lens undoes the rotation
    einc = (
        -1j
        * trap.field_amplitude
        * rayleigh_range(trap)
        * _beam_profile(T, far_field_divergence(trap))
    )[..., None] * e[:2]
    weights = {"p45": W, "px": W * S, "sum": W}
    h, M, inc = {}, {}, {}
    for name, w in weights.items():
        if name == "p45":
            # (1/Z0) Re(Ex^* Ey): homodyne Re(Einc_x^* Esc_y + Einc_y^* Esc_x)
            hk = (
                np.conj(einc[..., 0])[..., None] * Wm[..., 1, :]
                + np.conj(einc[..., 1])[..., None] * Wm[..., 0, :]
            )
            h[name] = np.einsum("ab,abj->j", w * pref, hk) / Z0
            M[name] = np.einsum("ab,abi,abj->ij", w, Wm[..., 0, :], Wm[..., 1, :]) * (
                np.abs(pref[0, 0]) ** 2 / Z0
            )
            inc[name] = float(np.sum(w * np.real(np.conj(einc[..., 0]) * einc[..., 1])) / Z0)
        else:
            # (1/2Z0) |E|^2: homodyne (1/Z0) Re(Einc^* . Esc), scattered (1/2Z0)|Esc|^2
            hk = (
                np.conj(einc[..., 0])[..., None] * Wm[..., 0, :]
                + np.conj(einc[..., 1])[..., None] * Wm[..., 1, :]
            )
            h[name] = np.einsum("ab,abj->j", w * pref, hk) / Z0
            M[name] = np.einsum("ab,abci,abcj->ij", w, Wm, Wm) * (
                np.abs(pref[0, 0]) ** 2 / (2.0 * Z0)
            )
            inc[name] = float(np.sum(w * np.sum(np.abs(einc) ** 2, axis=-1)) / (2.0 * Z0))
    return DetectorKernels(h=h, M=M, incident=inc)


def signals_from_dipole(p: np.ndarray, kernels: DetectorKernels) -> dict:
    """Detector signals (W) for dipoles p (..., 3) (C m).

    Keys: "p45", "px", "sum" (total); "<name>_homodyne" (2 Re E_inc^* E_sc part),
    "<name>_scattered" (|E_sc|^2 part), "<name>_incident" (beam alone; 0 for p45 and px).
    """
    p = np.asarray(p, dtype=complex)
    out = {}
    for name in ("p45", "px", "sum"):
        hom = np.real(p @ kernels.h[name])
        scat = np.real(np.einsum("...i,ij,...j->...", np.conj(p), kernels.M[name], p))
        inc = kernels.incident[name]
        out[name] = inc + hom + scat
        out[f"{name}_homodyne"] = hom
        out[f"{name}_scattered"] = scat
        out[f"{name}_incident"] = inc
    return out


def detector_signals(
    alpha_angle: np.ndarray | float,
    beta_angle: np.ndarray | float,
    *,
    particle: Particle,
    trap: Trap,
    offset: float = 0.0,
    radiation_reaction: bool = True,
    n_theta: int = 64,
    n_phi: int = 32,
    collection_na: float | None = None,
    focal_field: str = "paraxial",
) -> dict:
    """P45 and Px (W) for orientations (alpha, beta) (rad), vectorised over broadcast arrays.

    offset: axial position z_d of the particle (m), e.g. ``axial_offset_force_balance``.
    Returns the dict of ``signals_from_dipole`` ("p45", "px", "p45_homodyne", "px_homodyne",
    "p45_scattered", "px_scattered", "sum", ...) plus "p" (the dipole, C m).
    """
    p = induced_dipole(
        alpha_angle,
        beta_angle,
        particle=particle,
        trap=trap,
        offset=offset,
        radiation_reaction=radiation_reaction,
        focal_field=focal_field,
    )
    kern = detector_kernels(
        trap, offset=offset, collection_na=collection_na, n_theta=n_theta, n_phi=n_phi
    )
    out = signals_from_dipole(p, kern)
    out["p"] = p
    return out


def detector_signals_from_polarizability(
    alpha_lab: np.ndarray,
    *,
    trap: Trap,
    offset: float = 0.0,
    n_theta: int = 64,
    n_phi: int = 32,
    collection_na: float | None = None,
    focal_field: str = "paraxial",
    kernels: DetectorKernels | None = None,
) -> dict:
    """P45 and Px (W) of a particle of any shape, from its lab-frame polarizability tensors
    alpha_lab (..., 3, 3) (C m^2/V, complex with radiation reaction: R alpha_eff R^T of a
    general body, ``effective_polarizability_tensor``): the dipole of
    ``dipole_from_polarizability`` through ``signals_from_dipole``. Returns the same dict as
    :func:`detector_signals` (with "p"); ``kernels`` (from ``detector_kernels`` at this offset)
    skips the aperture integrals."""
    p = dipole_from_polarizability(alpha_lab, trap=trap, offset=offset, focal_field=focal_field)
    kern = (
        detector_kernels(
            trap, offset=offset, collection_na=collection_na, n_theta=n_theta, n_phi=n_phi
        )
        if kernels is None
        else kernels
    )
    out = signals_from_dipole(p, kern)
    out["p"] = p
    return out


# ----------------------------------------------------------------------------- axial offset
def _radius(particle: Particle) -> float:
    if isinstance(particle, Dumbbell):
        return particle.radius
    return particle.semi_axis_short


def alpha_bar(particle: Particle, component: str = "par") -> float:
    """Dimensionless alpha_bar = Re(alpha)/(4 pi eps0 R^3) (paper Eq. 19, Appendix B).

    R: sphere radius (dumbbell) or short semi-axis (spheroid). component "par" (alpha_z, the
    long axis: the one the field sees at equilibrium), "perp" (alpha_x) or "mean" ((az+2ax)/3).
    """
    a_x, a_z = (complex(a).real for a in particle.polarizability)
    val = {"par": a_z, "perp": a_x, "mean": (a_z + 2.0 * a_x) / 3.0}[component]
    return val / (4.0 * math.pi * EPS0 * _radius(particle) ** 3)


def axial_offset_formula(
    alpha_bar: float, radius: float, wavelength: float, numerical_aperture: float
) -> float:
    """Eq. (19): z_d / z_R = (32 alpha_bar / 3) (pi R / lambda)^3 / NA^2 (dimensionless).

    Paper numbers (alpha_bar = 0.59, R = 85 nm, lambda = 1550 nm, NA = 0.45) give 0.159; the
    paper's text quotes ~0.14.
    """
    return (32.0 * alpha_bar / 3.0) * (math.pi * radius / wavelength) ** 3 / numerical_aperture**2


def axial_offset_force_balance(
    particle: Particle, trap: Trap, radiation_reaction: bool = False
) -> float:
    """z_d (m) from Appendix B: scattering force F_z = I0 sigma / c balanced by m omega_z^2 z_d.

    sigma = k^4 |alpha|^2/(6 pi eps0^2) (+ absorption k Im(alpha)/eps0 for a lossy particle),
    m omega_z^2 = Re(alpha) E0^2 / (2 z_R^2) (the paper's 2 alpha0 NA^6 pi^3 P0/(c eps0 lambda^4)),
    with alpha = e^* . alpha_lab . e at the equilibrium orientation (long axis along x).
    Momentum per scattered photon is hbar k (plane wave), as in the paper; the Gouy-phase
    reduction of the scattering force is in ``axial_offset_dipole_force``.
    """
    a_x, a_z = (complex(a) for a in particle.polarizability)
    tensor_raw = polarizability_tensor(0.0, math.pi / 2, a_x, a_z)
    tensor_eff = None
    if radiation_reaction:
        ae_x, ae_z = effective_polarizability(particle, trap.wavelength, True)
        tensor_eff = polarizability_tensor(0.0, math.pi / 2, ae_x, ae_z)
    return _force_balance_offset(tensor_raw, tensor_eff, trap)


def axial_offset_force_balance_tensor(
    alpha: np.ndarray, trap: Trap, radiation_reaction: bool = False
) -> float:
    """z_d (m) of :func:`axial_offset_force_balance` for a body given by its real symmetric
    polarizability tensor alpha (3, 3) (C m^2/V, any frame: a general rigid body's body-frame
    tensor): the same balance with the lab tensor at the equilibrium orientation, the long axis
    (largest principal value a1) along x and the middle one (a2) along y, alpha_lab =
    diag(a1, a2, a3) (the minimum of U of docs/rigid_body.md Eq. R1). For diag(a_x, a_x, a_z)
    it is the symmetric top's offset."""
    a = np.asarray(alpha, dtype=float)
    w = np.linalg.eigvalsh(0.5 * (a + a.T))[::-1]  # a1 >= a2 >= a3
    tensor_raw = np.diag(w).astype(complex)
    tensor_eff = None
    if radiation_reaction:
        tensor_eff = np.diag([radiation_reaction_polarizability(x, trap.wavelength) for x in w])
    return _force_balance_offset(tensor_raw, tensor_eff, trap)


def _force_balance_offset(
    tensor_raw: np.ndarray, tensor_eff: np.ndarray | None, trap: Trap
) -> float:
    """The Appendix B balance of :func:`axial_offset_force_balance` for the lab tensors (3, 3)
    at the equilibrium orientation: raw (absorption) and radiation-reaction corrected (the
    scattering and the stiffness; None: the raw one)."""
    k = 2.0 * math.pi / trap.wavelength
    e = polarization_vector(trap.ellipticity)
    p_raw = tensor_raw @ e  # dipole per unit field
    p_eff = p_raw if tensor_eff is None else tensor_eff @ e
    sigma_sc = k**4 * np.sum(np.abs(p_eff) ** 2) / (6.0 * math.pi * EPS0**2)
    sigma_abs = k * np.imag(np.vdot(e, p_raw)) / EPS0  # intrinsic absorption (0 for real index)
    e0 = trap.field_amplitude
    intensity = 0.5 * sc.c * EPS0 * e0**2
    force = intensity * (sigma_sc + sigma_abs) / sc.c
    stiffness = np.real(np.vdot(e, p_eff)) * e0**2 / (2.0 * rayleigh_range(trap) ** 2)
    return float(force / stiffness)


def axial_offset_dipole_force(particle: Particle, trap: Trap) -> float:
    """z_d (m) where the full time-averaged dipole force of the Eq. (10) beam vanishes on axis.

    F_z = Re(alpha)/4 d|E|^2/dz + Im(alpha)/2 |E|^2 d(kz - psi)/dz with the radiation-reaction
    alpha (its Im part is the scattering), solved exactly (no linearisation). Differs from the
    Appendix B estimate by the Gouy factor (1 - 1/(k z_R)) and the anharmonic trap.
    """
    k = 2.0 * math.pi / trap.wavelength
    zr = rayleigh_range(trap)
    ae_x, ae_z = effective_polarizability(particle, trap.wavelength, True)
    e = polarization_vector(trap.ellipticity)
    a = complex(np.vdot(e, polarizability_tensor(0.0, math.pi / 2, ae_x, ae_z) @ e))

    def force(u: float) -> float:  # in units of E0^2 / 2
        grad = -a.real * (u / zr) / (1.0 + u**2) ** 2
        scat = a.imag * (k - 1.0 / (zr * (1.0 + u**2))) / (1.0 + u**2)
        return grad + scat

    from scipy.optimize import brentq  # here: scipy.optimize takes ~0.3 s to import

    return brentq(force, 0.0, 1.0, xtol=1e-15) * zr


# ----------------------------------------------------------------------------- calibration
def signal_calibration(
    *,
    particle: Particle,
    trap: Trap,
    offset: float = 0.0,
    radiation_reaction: bool = True,
    delta: float = 1e-4,
    n_theta: int = 64,
    n_phi: int = 32,
    focal_field: str = "paraxial",
) -> dict:
    """Small-angle slopes of the detector signals about alpha = 0, beta = pi/2.

    Returns "p45_per_py" = dP45/dp_y and "px_per_pz" = dPx/dp_z in W per unit of the
    *normalised* components p_y = n_x n_y, p_z = n_x n_z (``state.dipole_components``, the q of
    the feedback), by symmetric differences at angle +-delta (exact for the linear and
    quadratic terms); "p45_per_dipole", "px_per_dipole" in W/(C m) per unit of the physical
    Re-dipole scale |E_inc| (alpha_z - alpha_x); plus the equilibrium values "p45_0", "px_0" (W).
    """
    kw = dict(
        particle=particle,
        trap=trap,
        offset=offset,
        radiation_reaction=radiation_reaction,
        n_theta=n_theta,
        n_phi=n_phi,
        focal_field=focal_field,
    )
    a = np.array([delta, -delta, 0.0, 0.0, 0.0])
    b = np.array([math.pi / 2, math.pi / 2, math.pi / 2 - delta, math.pi / 2 + delta, math.pi / 2])
    s = detector_signals(a, b, **kw)
    n = axis_from_angles(a, b)
    py = n[:, 0] * n[:, 1]
    pz = n[:, 0] * n[:, 2]
    k45 = (s["p45"][0] - s["p45"][1]) / (py[0] - py[1])
    kx = (s["px"][2] - s["px"][3]) / (pz[2] - pz[3])
    ax, az = effective_polarizability(particle, trap.wavelength, radiation_reaction)
    scale = abs(complex(incident_field_on_axis(offset, trap, focal_field))) * abs(az - ax)
    return {
        "p45_per_py": float(k45),
        "px_per_pz": float(kx),
        "p45_per_dipole": float(k45 / scale),
        "px_per_dipole": float(kx / scale),
        "dipole_scale": float(scale),
        "p45_0": float(s["p45"][4]),
        "px_0": float(s["px"][4]),
    }


def dipole_from_signals(
    p45: np.ndarray | float, px: np.ndarray | float, calibration: dict
) -> tuple[np.ndarray, np.ndarray]:
    """Measured (p_y, p_z) (normalised, as ``state.dipole_components``) from detector output (W)."""
    py = (np.asarray(p45) - calibration["p45_0"]) / calibration["p45_per_py"]
    pz = (np.asarray(px) - calibration["px_0"]) / calibration["px_per_pz"]
    return py, pz


# ------------------------------------------------------------------------ feedback on detectors
DETECTORS = {"pbs45": ("p45", 1), "split": ("px", 2)}  # name -> (signal key, component of v)


def detector_quadratic_form(
    detector: str,
    *,
    particle: Particle,
    trap: Trap,
    offset: float = 0.0,
    radiation_reaction: bool = True,
    n_theta: int = 64,
    n_phi: int = 32,
) -> tuple[float, ...]:
    """The calibrated detector output as an exact function of the axis n, for feedback.

    With linear polarisation the induced dipole is p = c1 x + c2 v, v = n_x n, with
    c1 = E alpha_x and c2 = E (alpha_z - alpha_x) (E: the complex field at the particle), so the
    detector power (homodyne plus scattered, ``signals_from_dipole``) is exactly
    P = P0 + a.v + v^T B v. The measured signal is calibrated on its small-angle slope:
    q = (P(v) - P(v0)) / (dP/dv_k at v0), v0 = (1, 0, 0), with k = y for the 45-degree PBS
    (q -> p_y = n_x n_y) and k = z for the split detector (q -> p_z = n_x n_z).

    Returns (a_x, a_y, a_z, B_xx, B_xy, B_xz, B_yy, B_yz, B_zz, c, 1/slope) with
    q = (a.v + v^T B v - c) / slope.
    """
    if detector not in DETECTORS:
        raise ValueError(f"detector must be one of {', '.join(DETECTORS)}; got {detector!r}")
    if trap.ellipticity != 0.0:
        raise ValueError("detector-based feedback is implemented for linear polarisation only")
    key, comp = DETECTORS[detector]
    kern = detector_kernels(trap, offset=offset, n_theta=n_theta, n_phi=n_phi)
    a_x, a_z = effective_polarizability(particle, trap.wavelength, radiation_reaction)
    E = complex(incident_field_on_axis(offset, trap))
    c1, c2 = E * a_x, E * (a_z - a_x)
    h, M = kern.h[key], kern.M[key]
    a = np.array(
        [
            np.real(c2 * h[j] + np.conj(c1) * c2 * M[0, j] + np.conj(c2) * c1 * M[j, 0])
            for j in range(3)
        ]
    )
    B = np.real(abs(c2) ** 2 * 0.5 * (M + M.T))
    v0 = np.array([1.0, 0.0, 0.0])
    slope = a[comp] + 2.0 * (B @ v0)[comp]
    c = float(a @ v0 + v0 @ B @ v0)
    return (*a, B[0, 0], B[0, 1], B[0, 2], B[1, 1], B[1, 2], B[2, 2], c, 1.0 / slope)


def detector_signal(n: np.ndarray, form: tuple[float, ...]) -> np.ndarray:
    """The calibrated detector signal q(n) of :func:`detector_quadratic_form`."""
    from .feedback.signals import DetectorSignal

    return DetectorSignal("detector", form).q(n)


def shot_noise_imprecision(
    power: float, slope: float, efficiency: float, wavelength: float
) -> float:
    """The imprecision S_imp (rad^2/Hz, two-sided) of an angle read from a balanced detector by
    its photon shot noise: S_imp = hbar omega_L P / (eta slope^2) (docs/feedback.md, Eq. F26).

    ``power`` P (W): the total power on the detector's two ports; ``slope`` (W/rad): the
    difference signal's response dP/dtheta to the angle; ``efficiency`` eta (0 < eta <= 1):
    the fraction of the light's photons detected; ``wavelength`` (m) of the light.

    Each port counts photons at the rate eta P_i/(hbar omega_L), independently and Poisson, so
    the power estimate (hbar omega_L/eta) x (count rate) of each has the white two-sided PSD
    hbar omega_L P_i/eta, and their difference hbar omega_L (P_+ + P_-)/eta; divided by the
    slope squared it is the angle's.
    """
    if not (math.isfinite(efficiency) and 0 < efficiency <= 1):
        raise ValueError(f"efficiency must be in (0, 1], got {efficiency!r}")
    if not (power > 0 and math.isfinite(power)):
        raise ValueError(f"power must be > 0 (W), got {power!r}")
    if not (slope != 0 and math.isfinite(slope)):
        raise ValueError(f"slope must be finite and nonzero (W/rad), got {slope!r}")
    omega_l = 2.0 * math.pi * sc.c / wavelength
    return sc.hbar * omega_l * power / (efficiency * slope**2)
