"""A rigid cluster of homogeneous spheres (one density and refractive index): mass, exact inertia
tensor, principal frame, and the polarizability tensor by converged coupled multipoles.

Inertia about the centre of mass (exact: touching or separate spheres do not overlap):

    I = sum_i [ (2/5) m_i r_i^2 1 + m_i (|d_i|^2 1 - d_i d_i^T) ],   d_i = c_i - c_com,

the parallel-axis (Huygens-Steiner) theorem. The body frame is the principal frame
(:func:`nanorotor.bodies.body.principal_frame`: I_x >= I_y >= I_z, z the long axis); within a
degenerate pair of moments the axes are chosen to diagonalise the polarizability.

The polarizability is computed by :mod:`nanorotor.bodies.multipole` (Rayleigh-limit coupled
multipoles with exact translation theorems, refined in the truncation degree until it settles)
and cached on the dimensionless shape (centres and radii over the largest radius, about the
centre of mass): the polarizability scales with the cube of the size, so a sweep over the
overall size reuses one solution.

Validation (ValueError naming the parameter, the value and what is allowed):

* at least one sphere; each centre three finite numbers (m); each radius positive and finite;
* no two spheres overlap: |c_i - c_j| >= (r_i + r_j)(1 - TOUCH_RTOL), TOUCH_RTOL = 1e-6; within
  that tolerance they count as touching;
* the cluster is connected (the graph of touching pairs links every sphere): separated spheres
  do not make one rigid particle (nothing holds them together), so such input is refused here;
  :func:`nanorotor.bodies.multipole.solve_polarizability` itself accepts separated spheres.
"""

from __future__ import annotations

import math
from functools import lru_cache

import numpy as np

from .. import constants as sc
from ._checks import check_density, check_index, check_positive
from .body import RigidBody, principal_frame
from .multipole import polarizability_converged

__all__ = [
    "TOUCH_RTOL",
    "Sphere",
    "validate_spheres",
    "cluster_mass",
    "cluster_inertia_tensor",
    "cluster_polarizability",
    "cluster_frame",
    "cluster",
    "dumbbell",
]

#: Relative tolerance on |c_i - c_j| - (r_i + r_j) within which two spheres count as touching.
TOUCH_RTOL = 1e-6

#: The multipole solution is refined until it changes by less than this (relative).
POLARIZABILITY_RTOL = 1e-6

Sphere = tuple[tuple[float, float, float], float]


def validate_spheres(spheres) -> tuple[np.ndarray, np.ndarray]:
    """(centres (N, 3) m, radii (N,) m) after the checks in the module docstring."""
    try:
        items = list(spheres)
    except TypeError:
        raise ValueError(
            f"spheres must be a list of (center, radius) pairs, got {spheres!r}"
        ) from None
    if len(items) < 1:
        raise ValueError("spheres must hold at least one (center, radius) pair, got none")
    centers = np.zeros((len(items), 3))
    radii = np.zeros(len(items))
    for k, item in enumerate(items):
        try:
            center, radius = item
            c = np.asarray(center, dtype=float)
        except (TypeError, ValueError):
            raise ValueError(
                f"spheres[{k}] must be a (center, radius) pair, got {item!r}"
            ) from None
        if c.shape != (3,) or not np.all(np.isfinite(c)):
            raise ValueError(
                f"spheres[{k}].center must be three finite lengths (m), got {center!r}"
            )
        centers[k] = c
        radii[k] = check_positive(f"spheres[{k}].radius", radius)
    n = len(radii)
    touching = np.zeros((n, n), dtype=bool)
    for i in range(n):
        for j in range(i + 1, n):
            d = float(np.linalg.norm(centers[i] - centers[j]))
            s = radii[i] + radii[j]
            if d < s * (1.0 - TOUCH_RTOL):
                raise ValueError(
                    f"spheres[{i}] and spheres[{j}] overlap: centre distance {d:.6g} m < sum of "
                    f"radii {s:.6g} m; spheres must touch (within a relative {TOUCH_RTOL:g}) or "
                    "be apart"
                )
            touching[i, j] = touching[j, i] = d <= s * (1.0 + TOUCH_RTOL)
    seen = {0}
    stack = [0]
    while stack:
        i = stack.pop()
        for j in np.flatnonzero(touching[i]):
            if int(j) not in seen:
                seen.add(int(j))
                stack.append(int(j))
    if len(seen) < n:
        apart = sorted(set(range(n)) - seen)
        raise ValueError(
            f"spheres {apart} do not touch the rest of the cluster (spheres[0]'s connected set is "
            f"{sorted(seen)}); a cluster must be one connected rigid particle: every sphere "
            f"touching another within a relative {TOUCH_RTOL:g}"
        )
    return centers, radii


def cluster_mass(radii, density: float) -> float:
    """Total mass (kg) = density x sum 4/3 pi r^3 (the spheres do not overlap)."""
    r = np.asarray(radii, dtype=float)
    return float(density * 4.0 / 3.0 * math.pi * np.sum(r**3))


def cluster_inertia_tensor(centers, radii, density: float) -> tuple[np.ndarray, np.ndarray]:
    """(inertia tensor about the centre of mass in the geometry frame (kg m^2),
    centre of mass (m))."""
    c = np.asarray(centers, dtype=float).reshape(-1, 3)
    r = np.asarray(radii, dtype=float).reshape(-1)
    m = density * 4.0 / 3.0 * math.pi * r**3
    com = (m[:, None] * c).sum(axis=0) / m.sum()
    d = c - com
    tensor = np.zeros((3, 3))
    for mi, ri, di in zip(m, r, d, strict=True):
        tensor += 0.4 * mi * ri**2 * np.eye(3) + mi * (di @ di * np.eye(3) - np.outer(di, di))
    return tensor, com


@lru_cache(maxsize=256)
def _dimensionless_polarizability(
    key: tuple[tuple[float, float, float, float], ...], permittivity: float
) -> tuple[np.ndarray, float, int]:
    centers = np.array([k[:3] for k in key])
    radii = np.array([k[3] for k in key])
    res = polarizability_converged(centers, radii, permittivity, rtol=POLARIZABILITY_RTOL)
    tensor = np.array(res.tensor, dtype=float)
    tensor.setflags(write=False)
    return tensor, res.error, res.lmax


def _shape_key(centers: np.ndarray, radii: np.ndarray, com: np.ndarray, scale: float):
    rel = (centers - com) / scale
    return tuple(
        (
            round(float(x), 12) + 0.0,
            round(float(y), 12) + 0.0,
            round(float(z), 12) + 0.0,
            round(float(r / scale), 12),
        )
        for (x, y, z), r in zip(rel, radii, strict=True)
    )


def cluster_polarizability(spheres, refractive_index: float = 1.458) -> tuple[np.ndarray, float]:
    """(polarizability tensor in the geometry frame (C m^2/V), estimated relative error) of a
    validated sphere cluster with real ``refractive_index``; cached on the dimensionless shape."""
    centers, radii = validate_spheres(spheres)
    n = check_index(refractive_index)
    _, com = cluster_inertia_tensor(centers, radii, 1.0)
    scale = float(np.max(radii))
    tensor, error, _ = _dimensionless_polarizability(_shape_key(centers, radii, com, scale), n * n)
    return 4.0 * math.pi * sc.epsilon_0 * scale**3 * np.array(tensor), error


def _align_degenerate(moments: np.ndarray, rot: np.ndarray, alpha_geom: np.ndarray) -> np.ndarray:
    """Within a pair of equal moments (relative 1e-9) rotate the two axes to diagonalise the
    polarizability block, larger polarizability first, keeping the frame right-handed."""
    rot = rot.copy()
    for i, j in ((0, 1), (1, 2)):
        if abs(moments[i] - moments[j]) <= 1e-9 * moments[0]:
            axes = rot[[i, j]]
            block = axes @ alpha_geom @ axes.T
            w, v = np.linalg.eigh(block)
            if abs(w[1] - w[0]) <= 1e-9 * max(abs(w[1]), abs(w[0])):
                continue  # isotropic in this plane too: keep the axes
            v = v[:, ::-1]
            new = v.T @ axes
            rot[i], rot[j] = new[0], new[1]
            if np.linalg.det(rot) < 0:
                rot[j] = -rot[j]
    return rot


def cluster_frame(spheres, density: float) -> tuple[float, np.ndarray, np.ndarray]:
    """(mass (kg), principal moments (I_x >= I_y >= I_z, kg m^2), rotation geometry -> body)
    of a validated cluster, without the polarizability (degenerate axes not yet aligned)."""
    centers, radii = validate_spheres(spheres)
    rho = check_density(density)
    tensor, _ = cluster_inertia_tensor(centers, radii, rho)
    moments, rot = principal_frame(tensor)
    return cluster_mass(radii, rho), moments, rot


def cluster(spheres, density: float, refractive_index: float = 1.458) -> RigidBody:
    """A rigid cluster of spheres ``[(center (m, 3 numbers), radius (m)), ...]`` of one
    ``density`` (kg/m^3) and real ``refractive_index``: mass, principal moments, the rotation
    geometry -> principal frame, and the body-frame polarizability (coupled multipoles;
    ``polarizability_error`` is its estimated relative truncation error)."""
    centers, radii = validate_spheres(spheres)
    mass, moments, rot = cluster_frame(spheres, density)
    n = check_index(refractive_index)
    alpha_geom, error = cluster_polarizability(list(zip(centers, radii, strict=True)), n)
    rot = _align_degenerate(moments, rot, alpha_geom)
    return RigidBody.from_geometry(mass, moments, rot, alpha_geom, "cluster", error)


def dumbbell(radius: float, density: float, refractive_index: float = 1.458) -> RigidBody:
    """Two equal touching spheres of ``radius`` (m) on the geometry z axis (centres at +-R):
    the paper's nanodumbbell as a :func:`cluster`."""
    r = check_positive("radius", radius)
    return cluster([((0.0, 0.0, -r), r), ((0.0, 0.0, r), r)], density, refractive_index)
