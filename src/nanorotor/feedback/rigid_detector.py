"""The 45-degree PBS and split-detector signals of a general rigid body, for the feedback loop.

The general body's counterpart of the symmetric top's :class:`.signals.DetectorSignal`
(docs/detection.md, "Detectors for a general rigid body"; paper Sec. III, Eqs. 13-18). SI units.

Model. The body's effective polarizability (radiation reaction on its principal values,
``detection.effective_polarizability_tensor``) is A (body frame, complex symmetric), the lab
tensor R A R^T, R = R(q) body -> lab. The dipole in the field E_inc = E e of the particle at the
axial offset z_d (``detection.dipole_from_polarizability``; E complex, e = (cos th, i sin th, 0))
is, with the rows u = R^T x, v = R^T y, r = R^T z of R (the kernel's ``_rows``),

    a = (E A) e_b,   e_b = R^T e = cos th u + i sin th v   (the body-frame dipole),
    p = R a = (u.a, v.a, r.a)                                (lab)                    (D1)

and a detector's power (``detection.signals_from_dipole``) is, less its incident constant,

    P(R) = Re(k . p) + p^dagger H p,   H = (M + M^dagger)/2                            (D2)

(k, M the detector's aperture kernels, ``detection.detector_kernels``). Since R' = R [Omega]_x
(Omega = I^-1 pi the body angular velocity), p' = R (Omega x a - (E A)(Omega x e_b)), so with
G = k + 2 conj(H p) (dP = Re(G . dp)) and G_b = R^T G,

    P' = g(R) . Omega,   g = Re(a x G_b) - Re(e_b x (E A) G_b)                        (D3)

Calibration, as the symmetric engine's (``detection.detector_quadratic_form``): at the
orientation R0 that puts the long axis e1 along x and the middle axis e2 along y (the minimum of
docs/rigid_body.md Eq. R1), q = (P(R) - P(R0)) / slope, slope = dP/dtheta for the rotation about
lab z (``pbs45``: n_y = theta) or about lab -y (``split``: n_z = theta) at R0, so that q -> n_x n_y
(p_y) or n_x n_z (p_z) to first order in the angles (linear polarisation; an elliptical one
makes the split signal see the rotation about x too); for a symmetric top it is the symmetric
engine's calibrated signal (the same function of the axis, to rounding; tested). The measured
product (docs/rigid_body.md Eq. R6) is then

    q q' = h . Omega,   h = q g / slope,   so   q q' = c0 . pi,   c0 = I^-1 h.          (D4)

:func:`rigid_detector_form` computes the coefficient array once per run (pure numpy);
:func:`detector_rate_vector` (numba, inline) is h for the kernel; :func:`rigid_detector_signal`
evaluates q and h for orientations in numpy arrays (observables, tests).

Coefficient array ``coef`` (float64, :data:`FORM_SIZE` = 31):

======  ==========================================================  ============
index   content                                                     units
======  ==========================================================  ============
0-5     Re(E A): body (xx, xy, xz, yy, yz, zz)                      C m
6-11    Im(E A): the same entries                                   C m
12, 13  cos th, sin th of the polarisation e                        1
14-16   Re k: lab (x, y, z)                                         W/(C m)
17-19   Im k                                                        W/(C m)
20-25   Re H: lab (xx, xy, xz, yy, yz, zz)                          W/(C m)^2
26-28   Im H: (xy, xz, yz) (antisymmetric: Im H_yx = -Im H_xy)      W/(C m)^2
29      P(R0): the power (D2) at the calibration orientation        W
30      1/slope                                                     1/W
======  ==========================================================  ============
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ..integrators import compile_target  # noqa: F401  (numba's CPU target, before any compile)

__all__ = [
    "FORM_SIZE",
    "rigid_detector_form",
    "detector_rate_vector",
    "detector_signal_value",
    "rigid_detector_signal",
    "detected_power",
]

#: length of the coefficient array of :func:`rigid_detector_form`
FORM_SIZE = 31
_P_REF, _INV = 29, 30


@njit(cache=True, inline="always")
def _power_rate(u0, u1, u2, v0, v1, v2, r0, r1, r2, c):
    """(P, g0, g1, g2): the power (D2) less its incident constant (W) and g of (D3) (W s, body
    frame; P' = g . Omega) at the orientation with rows u, v, r, for coefficients c."""
    ar00, ar01, ar02, ar11, ar12, ar22 = c[0], c[1], c[2], c[3], c[4], c[5]
    ai00, ai01, ai02, ai11, ai12, ai22 = c[6], c[7], c[8], c[9], c[10], c[11]
    # e_b = er + i ei (D1)
    er0 = c[12] * u0
    er1 = c[12] * u1
    er2 = c[12] * u2
    ei0 = c[13] * v0
    ei1 = c[13] * v1
    ei2 = c[13] * v2
    # a = (E A) e_b
    a0r = ar00 * er0 + ar01 * er1 + ar02 * er2 - (ai00 * ei0 + ai01 * ei1 + ai02 * ei2)
    a1r = ar01 * er0 + ar11 * er1 + ar12 * er2 - (ai01 * ei0 + ai11 * ei1 + ai12 * ei2)
    a2r = ar02 * er0 + ar12 * er1 + ar22 * er2 - (ai02 * ei0 + ai12 * ei1 + ai22 * ei2)
    a0i = ai00 * er0 + ai01 * er1 + ai02 * er2 + (ar00 * ei0 + ar01 * ei1 + ar02 * ei2)
    a1i = ai01 * er0 + ai11 * er1 + ai12 * er2 + (ar01 * ei0 + ar11 * ei1 + ar12 * ei2)
    a2i = ai02 * er0 + ai12 * er1 + ai22 * er2 + (ar02 * ei0 + ar12 * ei1 + ar22 * ei2)
    # p = R a (lab)
    pxr = u0 * a0r + u1 * a1r + u2 * a2r
    pyr = v0 * a0r + v1 * a1r + v2 * a2r
    pzr = r0 * a0r + r1 * a1r + r2 * a2r
    pxi = u0 * a0i + u1 * a1i + u2 * a2i
    pyi = v0 * a0i + v1 * a1i + v2 * a2i
    pzi = r0 * a0i + r1 * a1i + r2 * a2i
    # H p, H = Hr + i Hi (Hr symmetric, Hi antisymmetric)
    h00, h01, h02, h11, h12, h22 = c[20], c[21], c[22], c[23], c[24], c[25]
    j01, j02, j12 = c[26], c[27], c[28]
    hpxr = h00 * pxr + h01 * pyr + h02 * pzr - (j01 * pyi + j02 * pzi)
    hpyr = h01 * pxr + h11 * pyr + h12 * pzr - (-j01 * pxi + j12 * pzi)
    hpzr = h02 * pxr + h12 * pyr + h22 * pzr - (-j02 * pxi - j12 * pyi)
    hpxi = h00 * pxi + h01 * pyi + h02 * pzi + (j01 * pyr + j02 * pzr)
    hpyi = h01 * pxi + h11 * pyi + h12 * pzi + (-j01 * pxr + j12 * pzr)
    hpzi = h02 * pxi + h12 * pyi + h22 * pzi + (-j02 * pxr - j12 * pyr)
    kxr, kyr, kzr, kxi, kyi, kzi = c[14], c[15], c[16], c[17], c[18], c[19]
    power = (
        (kxr * pxr + kyr * pyr + kzr * pzr)
        - (kxi * pxi + kyi * pyi + kzi * pzi)
        + (pxr * hpxr + pyr * hpyr + pzr * hpzr)
        + (pxi * hpxi + pyi * hpyi + pzi * hpzi)
    )
    # G = k + 2 conj(H p), G_b = R^T G
    gxr = kxr + 2.0 * hpxr
    gyr = kyr + 2.0 * hpyr
    gzr = kzr + 2.0 * hpzr
    gxi = kxi - 2.0 * hpxi
    gyi = kyi - 2.0 * hpyi
    gzi = kzi - 2.0 * hpzi
    b0r = gxr * u0 + gyr * v0 + gzr * r0
    b1r = gxr * u1 + gyr * v1 + gzr * r1
    b2r = gxr * u2 + gyr * v2 + gzr * r2
    b0i = gxi * u0 + gyi * v0 + gzi * r0
    b1i = gxi * u1 + gyi * v1 + gzi * r1
    b2i = gxi * u2 + gyi * v2 + gzi * r2
    # B = (E A) G_b
    c0r = ar00 * b0r + ar01 * b1r + ar02 * b2r - (ai00 * b0i + ai01 * b1i + ai02 * b2i)
    c1r = ar01 * b0r + ar11 * b1r + ar12 * b2r - (ai01 * b0i + ai11 * b1i + ai12 * b2i)
    c2r = ar02 * b0r + ar12 * b1r + ar22 * b2r - (ai02 * b0i + ai12 * b1i + ai22 * b2i)
    c0i = ai00 * b0r + ai01 * b1r + ai02 * b2r + (ar00 * b0i + ar01 * b1i + ar02 * b2i)
    c1i = ai01 * b0r + ai11 * b1r + ai12 * b2r + (ar01 * b0i + ar11 * b1i + ar12 * b2i)
    c2i = ai02 * b0r + ai12 * b1r + ai22 * b2r + (ar02 * b0i + ar12 * b1i + ar22 * b2i)
    # g = Re(a x G_b) - Re(e_b x B) (D3)
    g0 = (a1r * b2r - a2r * b1r) - (a1i * b2i - a2i * b1i)
    g1 = (a2r * b0r - a0r * b2r) - (a2i * b0i - a0i * b2i)
    g2 = (a0r * b1r - a1r * b0r) - (a0i * b1i - a1i * b0i)
    g0 -= (er1 * c2r - er2 * c1r) - (ei1 * c2i - ei2 * c1i)
    g1 -= (er2 * c0r - er0 * c2r) - (ei2 * c0i - ei0 * c2i)
    g2 -= (er0 * c1r - er1 * c0r) - (ei0 * c1i - ei1 * c0i)
    return power, g0, g1, g2


@njit(cache=True, inline="always")
def detector_signal_value(u0, u1, u2, v0, v1, v2, r0, r1, r2, coef):
    """The calibrated detector signal q = (P(R) - P(R0)) / slope (dimensionless) at the
    orientation whose rows are u = R^T x, v = R^T y, r = R^T z."""
    power, _, _, _ = _power_rate(u0, u1, u2, v0, v1, v2, r0, r1, r2, coef)
    return (power - coef[_P_REF]) * coef[_INV]


@njit(cache=True, inline="always")
def detector_rate_vector(u0, u1, u2, v0, v1, v2, r0, r1, r2, coef):
    """h (body frame, dimensionless) with q q' = h . Omega_body (Eq. D4), for the calibrated
    detector signal q of ``coef`` (:func:`rigid_detector_form`) at the orientation whose rows are
    u = R^T x, v = R^T y, r = R^T z (``rigid_kernel._rows``). The kernel's feedback vector is
    c0 = I^-1 h (1/(kg m^2)): q q' = c0 . pi."""
    power, g0, g1, g2 = _power_rate(u0, u1, u2, v0, v1, v2, r0, r1, r2, coef)
    inv = coef[_INV]
    f = (power - coef[_P_REF]) * inv * inv
    return f * g0, f * g1, f * g2


@njit(cache=True)
def _evaluate(R, coef, q, h):
    for i in range(R.shape[0]):
        u0, u1, u2 = R[i, 0, 0], R[i, 0, 1], R[i, 0, 2]
        v0, v1, v2 = R[i, 1, 0], R[i, 1, 1], R[i, 1, 2]
        r0, r1, r2 = R[i, 2, 0], R[i, 2, 1], R[i, 2, 2]
        q[i] = detector_signal_value(u0, u1, u2, v0, v1, v2, r0, r1, r2, coef)
        h[i, 0], h[i, 1], h[i, 2] = detector_rate_vector(u0, u1, u2, v0, v1, v2, r0, r1, r2, coef)


def rigid_detector_signal(R: np.ndarray, coef: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(q (...), h (..., 3)) of the calibrated detector signal for rotation matrices R (..., 3, 3)
    (body -> lab): q as :func:`detector_signal_value`, h of Eq. (D4) (q q' = h . Omega_body), by
    the kernel's own functions."""
    R = np.asarray(R, dtype=np.float64)
    if R.shape[-2:] != (3, 3):
        raise ValueError(f"R must be (..., 3, 3), got {R.shape}")
    flat = np.ascontiguousarray(R.reshape(-1, 3, 3))
    q = np.empty(flat.shape[0])
    h = np.empty((flat.shape[0], 3))
    _evaluate(flat, _check_form(coef), q, h)
    return q.reshape(R.shape[:-2]), h.reshape(R.shape[:-2] + (3,))


def _check_form(coef: np.ndarray) -> np.ndarray:
    c = np.ascontiguousarray(coef, dtype=np.float64)
    if c.shape != (FORM_SIZE,) or not np.all(np.isfinite(c)) or c[_INV] == 0.0:
        raise ValueError(f"coef must be the {FORM_SIZE} numbers of rigid_detector_form")
    return c


def _sym6(m: np.ndarray) -> list[float]:
    return [m[0, 0], m[0, 1], m[0, 2], m[1, 1], m[1, 2], m[2, 2]]


def rigid_detector_form(
    detector: str,
    *,
    particle,
    trap,
    offset: float | None = None,
    radiation_reaction: bool = True,
    n_theta: int = 64,
    n_phi: int = 32,
) -> np.ndarray:
    """The coefficient array (module doc, :data:`FORM_SIZE` float64) of the calibrated
    ``detector`` ("pbs45" or "split") signal of a general body, computed once per run.

    ``particle``: a :class:`nanorotor.rigid_system.RigidParticle` (its body-frame real
    polarizability tensor, C m^2/V, and its axes e1, e2); ``trap``: the run's
    :class:`nanorotor.trap.Trap` (the general system's: ``RigidSystem.trap``); ``offset`` (m):
    the axial position of the particle, default the radiation-pressure force balance
    (``detection.axial_offset_force_balance_tensor``, as the traces and the symmetric engine);
    radiation reaction and the aperture quadrature as ``detection.detector_kernels``, the
    paraxial focal field (Eq. 10) as the symmetric engine's detector. Raises ValueError for an
    unknown detector or a body without small-angle response (slope 0: e.g. a1 = a2 for pbs45).
    """
    from ..detection import DETECTORS

    kern, ea = _aperture(detector, particle, trap, offset, radiation_reaction, n_theta, n_phi)
    key, comp = DETECTORS[detector]
    k = np.asarray(kern.h[key], dtype=complex)
    M = np.asarray(kern.M[key], dtype=complex)
    H = 0.5 * (M + M.conj().T)
    th = trap.ellipticity
    coef = np.array(
        [
            *_sym6(ea.real),
            *_sym6(ea.imag),
            math.cos(th),
            math.sin(th),
            *k.real,
            *k.imag,
            *_sym6(H.real),
            H.imag[0, 1],
            H.imag[0, 2],
            H.imag[1, 2],
            0.0,
            1.0,
        ]
    )
    # calibration orientation R0: e1 -> x, e2 -> y (R0 = E^T, E the body axes as columns)
    E = particle.rotor(trap).polarizability_axes
    R0 = E.T
    u, v, r = R0[0], R0[1], R0[2]
    p0, g0, g1, g2 = _power_rate(*u, *v, *r, coef)
    # the rotation that moves n = x towards lab axis `comp` (z for pbs45, -y for split), body
    axis = np.cross([1.0, 0.0, 0.0], np.eye(3)[comp])
    slope = float(np.dot([g0, g1, g2], R0.T @ axis))
    scale = abs(ea).max() * max(np.abs(k).max(), 2.0 * abs(ea).max() * np.abs(H).max())
    if not (math.isfinite(slope) and abs(slope) > 1e-9 * scale):
        raise ValueError(
            f"the {detector} detector has no small-angle response for this body (slope "
            f"{slope:.3g} W): its calibration q -> {('n_x n_y', 'n_x n_z')[comp - 1]} needs "
            "distinct principal polarizabilities"
        )
    coef[_P_REF] = p0
    coef[_INV] = 1.0 / slope
    return coef


def _aperture(detector, particle, trap, offset, radiation_reaction, n_theta, n_phi):
    """(kernels, E A): the detector's aperture kernels at the particle's axial offset (the
    force balance unless given) and the body-frame E A of :func:`rigid_detector_form`."""
    from ..detection import (
        DETECTORS,
        axial_offset_force_balance_tensor,
        detector_kernels,
        effective_polarizability_tensor,
        incident_field_on_axis,
    )

    if detector not in DETECTORS:
        raise ValueError(f"detector must be one of {', '.join(DETECTORS)}; got {detector!r}")
    alpha = particle.polarizability_tensor
    z = axial_offset_force_balance_tensor(alpha, trap) if offset is None else float(offset)
    kern = detector_kernels(trap, offset=z, n_theta=n_theta, n_phi=n_phi)
    ea = complex(incident_field_on_axis(z, trap)) * effective_polarizability_tensor(
        alpha, trap.wavelength, radiation_reaction
    )
    return kern, ea


def detected_power(
    detector: str,
    *,
    particle,
    trap,
    offset: float | None = None,
    radiation_reaction: bool = True,
    n_theta: int = 64,
    n_phi: int = 32,
) -> float:
    """The total power on ``detector``'s two ports (W) with the body at its calibration
    orientation R0 (e1 along x, e2 along y): the aperture's "sum" signal
    (``detection.signals_from_dipole``: the beam through the collection aperture, its
    interference with the scattered light and the scattered light), whose photon shot noise is
    the detector's imprecision (``detection.shot_noise_imprecision``). Arguments as
    :func:`rigid_detector_form`."""
    kern, ea = _aperture(detector, particle, trap, offset, radiation_reaction, n_theta, n_phi)
    from ..detection import polarization_vector

    R0 = particle.rotor(trap).polarizability_axes.T  # body -> lab at R0
    p = R0 @ ea @ R0.T @ polarization_vector(trap.ellipticity)  # lab dipole (C m)
    h, M = np.asarray(kern.h["sum"]), np.asarray(kern.M["sum"])
    power = kern.incident["sum"] + np.real(p @ h) + np.real(np.conj(p) @ M @ p)
    return float(power)
