"""The centre of mass in the Gaussian focus: the compiled force of the general kernel (issue 25).

The kernel's six-degree-of-freedom kick (.rigid_kernel with its ``com`` gate): per lane, at the
fixed position r and orientation R of a kick, the intensity profile g(r) of the paraxial focus
scales the rotation's torque (tau = g(r) tau_rot(R), nanorotor.focus Eq. F4) and the centre of
mass receives the acceleration

    a = [-U_rot(R) grad g(r) + C s(R) g(r) Im L(r)] / m + g_grav,                   (F4, F5)

U_rot = -(w_x u.alpha u + w_y v.alpha v) (the rotation's potential at the focus, Eq. R1; u, v
the rows of R), s = cos^2 th |alpha u|^2 + sin^2 th |alpha v|^2 (= e^dagger S_lab e with
S = alpha^T alpha), C = k^3 E0^2/(12 pi eps0), and with q = 1 + i z/z_R,
d = 1/(1 + (z/z_R)^2), rho^2 = x^2 + y^2 (nanorotor.focus Eq. F2, in real arithmetic):

    g = d exp(-2 rho^2 d / w0^2),
    Re L = (-2x d/w0^2, -2y d/w0^2, 2 (z/z_R) rho^2 d^2/(z_R w0^2) - (z/z_R) d/z_R),
    Im L = (2x (z/z_R) d/w0^2, 2y (z/z_R) d/w0^2,
            k + rho^2 (1 - (z/z_R)^2) d^2/(z_R w0^2) - d/z_R),
    grad g = 2 g Re L.

The drift moves r by v tau. Both kicks act at fixed (r, R), so they commute, and the
composition stays symplectic for H = |pi|^2-terms + m v^2/2 + g(r) U_rot(R) (the scattering
force and gravity are position-only kicks too). :func:`com_parameters` packs the record once per
run (pure numpy).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from .. import constants as sc
from . import compile_target  # noqa: F401  (numba's CPU target, before any compile)

__all__ = [
    "COM_SIZE",
    "alpha_times",
    "com_acceleration",
    "com_acceleration_from",
    "com_parameters",
]

#: length of the parameter array: 1/w0^2, 1/z_R, k, C/m, cos^2 th, sin^2 th, g_grav (3), 1/m
COM_SIZE = 10


def com_parameters(
    rotor,
    trap,
    mass: float,
    *,
    scattering: bool = True,
    gravity=(0.0, 0.0, 0.0),
) -> np.ndarray:
    """The kernel's COM record (:data:`COM_SIZE` float64) for ``rotor`` (its field E0 and body
    polarizability, nanorotor.models.rigid.RigidRotor) in the focus of ``trap``
    (nanorotor.trap.Trap: wavelength, waist, ellipticity; the rotor's E0 is the field at the
    focus), ``mass`` (kg), the scattering force on or off, ``gravity`` (m/s^2, lab frame)."""
    from ..detection import rayleigh_range

    if not (math.isfinite(mass) and mass > 0):
        raise ValueError(f"mass must be > 0 (kg), got {mass!r}")
    g = np.asarray(gravity, dtype=float)
    if g.shape != (3,) or not np.all(np.isfinite(g)):
        raise ValueError(f"gravity must be three finite numbers (m/s^2), got {gravity!r}")
    k = 2.0 * math.pi / trap.wavelength
    e0 = float(rotor.field_amplitude)
    c = k**3 * e0**2 / (12.0 * math.pi * sc.epsilon_0) if scattering else 0.0
    th = float(trap.ellipticity)
    return np.array(
        [
            1.0 / trap.waist**2,
            1.0 / rayleigh_range(trap),
            k,
            c / mass,
            math.cos(th) ** 2,
            math.sin(th) ** 2,
            *g,
            1.0 / mass,
        ]  # fmt: skip
    )


@njit(cache=True, inline="always")
def alpha_times(al, w0, w1, w2):
    """alpha w (body frame) for the body alpha ``al`` = (xx, xy, xz, yy, yz, zz): the product
    of the optical torque (.rigid_kernel._body_torque), the potential and the scattering."""
    return (
        al[0] * w0 + al[1] * w1 + al[2] * w2,
        al[1] * w0 + al[3] * w1 + al[4] * w2,
        al[2] * w0 + al[4] * w1 + al[5] * w2,
    )


@njit(cache=True, inline="always")
def com_acceleration(x, y, z, u0, u1, u2, v0, v1, v2, al, w2x, w2y, cp):
    """(g, a_x, a_y, a_z): the intensity profile g(r) (dimensionless) and the centre of mass's
    acceleration (m/s^2) at position (x, y, z) (m) and the orientation with rows u, v of R
    (module docstring; ``al`` the body alpha (xx, xy, xz, yy, yz, zz), ``w2x`` = 2 w_x,
    ``w2y`` = 2 w_y as the kernel's torque, ``cp`` :func:`com_parameters`)."""
    au0, au1, au2 = alpha_times(al, u0, u1, u2)
    av0, av1, av2 = alpha_times(al, v0, v1, v2)
    return com_acceleration_from(x, y, z, u0, u1, u2, v0, v1, v2, au0, au1, au2, av0, av1, av2,
                                 w2x, w2y, cp)  # fmt: skip


@njit(cache=True, inline="always")
def com_acceleration_from(
    x, y, z, u0, u1, u2, v0, v1, v2, au0, au1, au2, av0, av1, av2, w2x, w2y, cp
):
    """:func:`com_acceleration` from the products alpha u and alpha v (body frame, the torque's
    own, so that a fused kick computes them once): U_rot = -(w2x u.au + w2y v.av)/2 and
    s = cos^2 th |au|^2 + sin^2 th |av|^2 (u.S u = |alpha u|^2)."""
    iw = cp[0]
    iz = cp[1]
    uu = z * iz
    d = 1.0 / (1.0 + uu * uu)
    rho2 = x * x + y * y
    g = d * math.exp(-2.0 * rho2 * d * iw)
    U = -0.5 * (w2x * (u0 * au0 + u1 * au1 + u2 * au2) + w2y * (v0 * av0 + v1 * av1 + v2 * av2))
    # the gradient force -U grad g / m = -2 U g Re L / m
    fg = -2.0 * U * g * cp[9]
    ax = fg * (-2.0 * x * d * iw) + cp[6]
    ay = fg * (-2.0 * y * d * iw) + cp[7]
    az = fg * (2.0 * uu * rho2 * d * d * iz * iw - uu * d * iz) + cp[8]
    if cp[3] != 0.0:  # radiation pressure along Im L
        su = au0 * au0 + au1 * au1 + au2 * au2
        sv = av0 * av0 + av1 * av1 + av2 * av2
        fs = cp[3] * (cp[4] * su + cp[5] * sv) * g
        ax += fs * (2.0 * x * uu * d * iw)
        ay += fs * (2.0 * y * uu * d * iw)
        az += fs * (cp[2] + rho2 * (1.0 - uu * uu) * d * d * iz * iw - d * iz)
    return g, ax, ay, az
