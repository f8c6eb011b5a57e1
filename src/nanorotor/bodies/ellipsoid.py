"""Homogeneous dielectric ellipsoid: exact inertia and exact quasi-static polarizability.

For semi-axes (a1, a2, a3) along the geometry axes x, y, z, volume V = 4 pi a1 a2 a3 / 3 and mass
m = rho V:

* Inertia about the axes: ``I_1 = m (a2^2 + a3^2) / 5`` and cyclic (a standard integral).
* Polarizability (uniform field, quasi-static): the field inside is uniform and
  ``alpha_i = eps0 V (eps - 1) / (1 + L_i (eps - 1))``, eps = n^2, with the depolarisation
  factors ``L_i = (a1 a2 a3 / 2) int_0^inf ds / ((s + a_i^2) sqrt((s+a1^2)(s+a2^2)(s+a3^2)))``
  (Bohren & Huffman, *Absorption and Scattering of Light by Small Particles*, Wiley 1983,
  Eqs. 5.32-5.33; Landau & Lifshitz, *Electrodynamics of Continuous Media*, Sec. 4).
  In Carlson's symmetric form (B. C. Carlson, Numer. Algorithms 10, 13 (1995); DLMF Sec. 19.16)
  ``L_1 = (a1 a2 a3 / 3) R_D(a2^2, a3^2, a1^2)`` and cyclic, evaluated with
  ``scipy.special.elliprd``; they sum to 1 (checked in tests/test_bodies.py).
"""

from __future__ import annotations

import math

import numpy as np

from .. import constants as sc
from ._checks import check_density, check_index, check_positive
from .body import RigidBody, principal_frame

__all__ = ["depolarization_factors", "ellipsoid_polarizability", "ellipsoid"]


def _semi_axes(semi_axes) -> tuple[float, float, float]:
    try:
        vals = tuple(float(x) for x in semi_axes)
    except TypeError:
        raise ValueError(f"semi_axes must be three lengths (m), got {semi_axes!r}") from None
    if len(vals) != 3:
        raise ValueError(f"semi_axes must be three lengths (m), got {semi_axes!r}")
    for k, v in enumerate(vals):
        check_positive(f"semi_axes[{k}]", v)
    return vals


def depolarization_factors(semi_axes) -> tuple[float, float, float]:
    """(L_1, L_2, L_3) (dimensionless, sum 1) of the ellipsoid with semi-axes (a1, a2, a3),
    ``L_i = (a1 a2 a3 / 3) R_D(a_j^2, a_k^2, a_i^2)`` (Carlson's elliptic integral R_D)."""
    from scipy.special import elliprd  # here: not needed by the defaults' dumbbell

    a = _semi_axes(semi_axes)
    scale = max(a)
    a = tuple(x / scale for x in a)  # dimensionless, O(1) arguments
    prod = a[0] * a[1] * a[2]
    sq = [x * x for x in a]
    out = []
    for i in range(3):
        j, k = (i + 1) % 3, (i + 2) % 3
        out.append(prod / 3.0 * float(elliprd(sq[j], sq[k], sq[i])))
    return tuple(out)


def ellipsoid_polarizability(semi_axes, refractive_index: float) -> tuple[float, float, float]:
    """(alpha_1, alpha_2, alpha_3) (C m^2/V) along the semi-axes (a1, a2, a3) (m):
    ``alpha_i = eps0 V (eps - 1) / (1 + L_i (eps - 1))``, eps = n^2."""
    a = _semi_axes(semi_axes)
    n = check_index(refractive_index)
    chi = n * n - 1.0
    volume = 4.0 / 3.0 * math.pi * a[0] * a[1] * a[2]
    return tuple(sc.epsilon_0 * volume * chi / (1.0 + li * chi) for li in depolarization_factors(a))


def ellipsoid(semi_axes, density: float, refractive_index: float = 1.458) -> RigidBody:
    """A homogeneous ellipsoid with semi-axes (a1, a2, a3) (m) along the geometry x, y, z axes,
    ``density`` (kg/m^3) and real ``refractive_index`` (>= 1).

    The body frame orders the axes by moment of inertia (I_x >= I_y >= I_z), so the body z axis
    is the longest semi-axis; ``rotation`` says which geometry axis went where.
    """
    a = _semi_axes(semi_axes)
    rho = check_density(density)
    volume = 4.0 / 3.0 * math.pi * a[0] * a[1] * a[2]
    mass = rho * volume
    inertia_geom = np.diag(
        [
            mass * (a[1] ** 2 + a[2] ** 2) / 5.0,
            mass * (a[0] ** 2 + a[2] ** 2) / 5.0,
            mass * (a[0] ** 2 + a[1] ** 2) / 5.0,
        ]
    )
    moments, rot = principal_frame(inertia_geom)
    alpha_geom = np.diag(ellipsoid_polarizability(a, refractive_index))
    return RigidBody.from_geometry(mass, moments, rot, alpha_geom, "ellipsoid")
