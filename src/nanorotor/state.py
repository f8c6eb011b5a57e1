"""States of the rotor: Euler angles <-> (n, L), the energy epsilon and the observables.

Euler angles in the z-y'-z'' convention (paper Appendix A). The symmetry axis in the lab frame is

    n = (sin b cos a, sin b sin a, cos b)                                   (paper Eq. 6)

and the angular momentum L = I_x n x n' + I_z omega3 n (PHYSICS.md Sec. 2). Body rates (A7-A9):

    omega1 = b' sin g - a' sin b cos g,   omega2 = b' cos g + a' sin b sin g,
    omega3 = a' cos b + g'.

The energy the paper plots (Sec. IV A), in kelvin, evaluated with the *unmodulated* potential:

    eps = [1/2 I_x (omega1^2 + omega2^2) + U - U_min] / k_B
        = [(|L|^2 - (L.n)^2) / (2 I_x) + U(n) - U_min] / k_B.
"""

from __future__ import annotations

import numpy as np

from . import constants as sc
from .trap import potential, potential_minimum

__all__ = [
    "axis_from_angles",
    "axis_rate_from_angles",
    "angles_from_axis",
    "euler_to_vector",
    "angle_rates_from_body",
    "energy_vector",
    "energy_euler",
    "tip_coordinates",
    "dipole_components",
]


def axis_from_angles(alpha: np.ndarray, beta: np.ndarray) -> np.ndarray:
    """n (..., 3) from (alpha, beta) (rad)."""
    alpha, beta = np.asarray(alpha, dtype=float), np.asarray(beta, dtype=float)
    sb = np.sin(beta)
    return np.stack([sb * np.cos(alpha), sb * np.sin(alpha), np.cos(beta)], axis=-1)


def axis_rate_from_angles(alpha, beta, alpha_dot, beta_dot) -> np.ndarray:
    """n' (..., 3) (1/s) from angles (rad) and their rates (rad/s)."""
    ca, sa = np.cos(alpha), np.sin(alpha)
    cb, sb = np.cos(beta), np.sin(beta)
    return np.stack(
        [
            cb * ca * beta_dot - sb * sa * alpha_dot,
            cb * sa * beta_dot + sb * ca * alpha_dot,
            -sb * beta_dot,
        ],
        axis=-1,
    )


def angles_from_axis(n: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(alpha, beta) (rad) of a unit axis n; alpha in (-pi, pi], beta in [0, pi]."""
    n = np.asarray(n, dtype=float)
    beta = np.arccos(np.clip(n[..., 2], -1.0, 1.0))
    alpha = np.arctan2(n[..., 1], n[..., 0])
    return alpha, beta


def euler_to_vector(alpha, beta, alpha_dot, beta_dot, omega3, inertia_perp, inertia_axial):
    """(n, L): axis (..., 3) and angular momentum (..., 3) (kg m^2/s)."""
    n = axis_from_angles(alpha, beta)
    ndot = axis_rate_from_angles(alpha, beta, alpha_dot, beta_dot)
    L = inertia_perp * np.cross(n, ndot) + inertia_axial * np.asarray(omega3)[..., None] * n
    return n, L


def angle_rates_from_body(beta, gamma, omega1, omega2):
    """(alpha_dot, beta_dot) (rad/s) from body rates: the inverse of Eqs. (A7)-(A8)."""
    sg, cg, sb = np.sin(gamma), np.cos(gamma), np.sin(beta)
    beta_dot = omega1 * sg + omega2 * cg
    alpha_dot = (omega2 * sg - omega1 * cg) / sb
    return alpha_dot, beta_dot


def energy_vector(n, L, inertia_perp, depth, ellipticity) -> np.ndarray:
    """epsilon (K) from (n, L) with the unmodulated potential.

    Written without cancellation so that it stays accurate far below k_B T (Fig. 4(a) reaches
    ~1e-9 K): with |n| = 1, U - U_min = A [(cos^2 th - sin^2 th) n_y^2 + cos^2 th n_z^2] and
    |L|^2 - (L.n)^2 = |L x n|^2.
    """
    n, L = np.asarray(n, dtype=float), np.asarray(L, dtype=float)
    nx, ny, nz = n[..., 0], n[..., 1], n[..., 2]
    Lx, Ly, Lz = L[..., 0], L[..., 1], L[..., 2]
    norm2 = nx * nx + ny * ny + nz * nz
    cross2 = (Ly * nz - Lz * ny) ** 2 + (Lz * nx - Lx * nz) ** 2 + (Lx * ny - Ly * nx) ** 2
    c2, s2 = np.cos(ellipticity) ** 2, np.sin(ellipticity) ** 2
    total = cross2 / (2.0 * inertia_perp) + depth * ((c2 - s2) * ny * ny + c2 * nz * nz)
    return total / (norm2 * sc.k)


def energy_euler(alpha, beta, alpha_dot, beta_dot, inertia_perp, depth, ellipticity) -> np.ndarray:
    """epsilon (K) from Euler angles: [1/2 I_x (b'^2 + a'^2 sin^2 b) + U - U_min] / k_B."""
    kinetic = 0.5 * inertia_perp * (beta_dot**2 + alpha_dot**2 * np.sin(beta) ** 2)
    n = axis_from_angles(alpha, beta)
    return (
        kinetic + potential(n, depth, ellipticity) - potential_minimum(depth, ellipticity)
    ) / sc.k


def tip_coordinates(n) -> tuple[np.ndarray, np.ndarray]:
    """(Y/2R, Z/2R) = (sin b sin a, cos b) = (n_y, n_z): the tip of Fig. 2."""
    n = np.asarray(n)
    return n[..., 1], n[..., 2]


def dipole_components(n) -> tuple[np.ndarray, np.ndarray]:
    """(p_y, p_z) = (n_x n_y, n_x n_z): Eq. (3) over E0 (alpha_z - alpha_x), linear polarisation."""
    n = np.asarray(n)
    return n[..., 0] * n[..., 1], n[..., 0] * n[..., 2]
