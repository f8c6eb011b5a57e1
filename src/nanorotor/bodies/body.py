"""The description of a trapped rigid body: mass, principal inertia, principal frame and
polarizability tensor (SI units), and the small-angle libration frequencies it has in the trap.

Conventions (PHYSICS.md Sec. 10):

* Body axes are the principal axes of inertia, ordered so that ``I_x >= I_y >= I_z``: the body z
  axis is the axis of *smallest* moment, the long axis of an elongated particle (the paper's
  z''' axis of the dumbbell, as in :class:`nanorotor.particle.Dumbbell`). The frame is
  right-handed.
* ``rotation`` R maps geometry-frame components to body-frame components, ``v_body = R v_geom``:
  its rows are the body axes written in the geometry (input) frame.
* ``polarizability`` is the 3x3 real symmetric tensor alpha (C m^2/V, ``p = alpha E``) in the
  body frame, ``alpha_body = R alpha_geom R^T``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["RigidBody", "principal_frame", "libration_frequencies"]


def _as_matrix(value, name: str) -> np.ndarray:
    a = np.asarray(value, dtype=float)
    if a.shape != (3, 3) or not np.all(np.isfinite(a)):
        raise ValueError(f"{name} must be a finite 3x3 matrix, got {value!r}")
    return a


def _tuple3x3(a: np.ndarray) -> tuple[tuple[float, float, float], ...]:
    return tuple(tuple(float(x) for x in row) for row in a)


def principal_frame(inertia_tensor) -> tuple[np.ndarray, np.ndarray]:
    """(moments, R) for a symmetric inertia tensor (kg m^2) given in some frame: moments in
    descending order (I_x >= I_y >= I_z) and the right-handed rotation R (rows = principal
    axes in the given frame) with ``R I R^T = diag(moments)``."""
    tensor = _as_matrix(inertia_tensor, "inertia_tensor")
    tensor = 0.5 * (tensor + tensor.T)
    w, v = np.linalg.eigh(tensor)  # ascending
    order = np.argsort(w)[::-1]
    w = w[order]
    rot = v[:, order].T
    scale = max(abs(float(w[0])), 1e-300)
    if abs(w[0] - w[2]) <= 1e-12 * scale:  # isotropic: keep the geometry axes
        rot = np.eye(3)
    else:
        for i, j in ((0, 1), (1, 2)):
            if abs(w[i] - w[j]) <= 1e-12 * scale:
                # degenerate pair: the first axis is the geometry axis closest to the plane,
                # projected into it; the second completes the pair
                basis = rot[[i, j]]
                proj = basis.T @ basis  # projector onto the plane
                k = int(np.argmax(np.linalg.norm(proj, axis=0)))
                first = proj[:, k] / np.linalg.norm(proj[:, k])
                other = rot[3 - i - j]
                rot[i] = first
                rot[j] = np.cross(other, first) if (i, j) == (0, 1) else np.cross(first, other)
    # a deterministic sign: the largest component of each axis positive, then right-handed
    for k in range(3):
        j = int(np.argmax(np.abs(rot[k])))
        if rot[k, j] < 0:
            rot[k] = -rot[k]
    if np.linalg.det(rot) < 0:
        rot[2] = -rot[2]
    return w, rot


@dataclass(frozen=True)
class RigidBody:
    """A rigid body as the dynamics sees it. SI units.

    ``mass`` (kg); ``moments_of_inertia`` (I_x, I_y, I_z) about the body axes (kg m^2,
    I_x >= I_y >= I_z); ``rotation`` (3x3, geometry -> body, rows = body axes in the geometry
    frame); ``polarizability`` (3x3 real symmetric, body frame, C m^2/V). ``shape`` names where
    it came from; ``polarizability_error`` is the estimated relative accuracy of the
    polarizability (0 for closed forms).
    """

    mass: float
    moments_of_inertia: tuple[float, float, float]
    rotation: tuple[tuple[float, float, float], ...]
    polarizability: tuple[tuple[float, float, float], ...]
    shape: str = "rigid"
    polarizability_error: float = 0.0

    def __post_init__(self) -> None:
        if not (math.isfinite(self.mass) and self.mass > 0):
            raise ValueError(f"mass must be positive and finite (kg), got {self.mass!r}")
        moments = np.asarray(self.moments_of_inertia, dtype=float)
        if moments.shape != (3,) or not np.all(np.isfinite(moments)) or np.any(moments <= 0):
            raise ValueError(
                f"moments_of_inertia must be three positive numbers (kg m^2), got "
                f"{self.moments_of_inertia!r}"
            )
        if not (moments[0] >= moments[1] >= moments[2]):
            raise ValueError(
                f"moments_of_inertia must be ordered I_x >= I_y >= I_z, got {tuple(moments)}"
            )
        # triangle inequality of a real mass distribution (with a relative slack for rounding)
        if moments[1] + moments[2] < moments[0] * (1.0 - 1e-12):
            raise ValueError(
                f"moments_of_inertia {tuple(moments)} violate I_y + I_z >= I_x (no real body)"
            )
        rot = _as_matrix(self.rotation, "rotation")
        if not np.allclose(rot @ rot.T, np.eye(3), atol=1e-10) or np.linalg.det(rot) < 0:
            raise ValueError(f"rotation must be a proper rotation matrix, got {self.rotation!r}")
        alpha = _as_matrix(self.polarizability, "polarizability")
        if np.max(np.abs(alpha - alpha.T)) > 1e-10 * np.max(np.abs(alpha)):
            raise ValueError(f"polarizability must be symmetric, got {self.polarizability!r}")
        object.__setattr__(self, "moments_of_inertia", tuple(float(x) for x in moments))
        object.__setattr__(self, "rotation", _tuple3x3(rot))
        object.__setattr__(self, "polarizability", _tuple3x3(0.5 * (alpha + alpha.T)))

    @classmethod
    def from_geometry(
        cls,
        mass: float,
        moments,
        rotation: np.ndarray,
        alpha_geom: np.ndarray,
        shape: str,
        polarizability_error: float = 0.0,
    ) -> RigidBody:
        """The body of a shape given in its geometry frame: ``moments`` and ``rotation`` R of
        its principal frame (:func:`principal_frame`), and its polarizability ``alpha_geom`` in
        the geometry frame, turned into the body frame: alpha_body = R alpha_geom R^T."""
        return cls(
            mass=mass,
            moments_of_inertia=tuple(moments),
            rotation=rotation,
            polarizability=rotation @ alpha_geom @ rotation.T,
            shape=shape,
            polarizability_error=polarizability_error,
        )

    @property
    def rotation_matrix(self) -> np.ndarray:
        """R (geometry -> body) as an array."""
        return np.array(self.rotation)

    @property
    def polarizability_tensor(self) -> np.ndarray:
        """alpha in the body frame (C m^2/V) as an array."""
        return np.array(self.polarizability)

    @property
    def inertia_tensor(self) -> np.ndarray:
        """diag(I_x, I_y, I_z) (kg m^2), body frame."""
        return np.diag(self.moments_of_inertia)

    @property
    def principal_polarizabilities(self) -> tuple[float, float, float]:
        """Eigenvalues of alpha (C m^2/V), descending."""
        w = np.linalg.eigvalsh(self.polarizability_tensor)
        return tuple(float(x) for x in w[::-1])


def libration_frequencies(
    body: RigidBody, field_amplitude: float, ellipticity: float = 0.0
) -> tuple[float, float, float]:
    """Small-angle libration frequencies (omega_x, omega_y, omega_z) (rad/s) about lab x, y, z
    in E = E0 (cos th, i sin th, 0), 0 <= th < pi/4 (PHYSICS.md Sec. 10): the order of
    :func:`nanorotor.models.rigid.libration_frequencies` and of ``nanorotor info --json``.

    At equilibrium the axis of the largest principal polarizability a1 lies along lab x, of the
    middle one a2 along y, of a3 along z. For rotations phi about the lab axes the Hessian of
    U = -sum_k w_k e_k^T alpha_lab e_k (w_x = E0^2 cos^2 th / 4, w_y = E0^2 sin^2 th / 4) is
    diagonal (the potential is even under the coordinate reflections):

        H_z = 2 (w_x - w_y)(a1 - a2),   H_y = 2 w_x (a1 - a3),   H_x = 2 w_y (a2 - a3),

    and the frequencies solve H u = omega^2 I_lab u with the inertia tensor in the lab frame at
    equilibrium. When the polarizability axes are principal axes of inertia (the ellipsoid, every
    symmetric cluster) this is ``omega_z^2 = E0^2 (a1 - a2) cos(2 th) / (2 I_3)``,
    ``omega_y^2 = E0^2 (a1 - a3) cos^2 th / (2 I_2)``, ``omega_x^2 = E0^2 (a2 - a3) sin^2 th /
    (2 I_1)``, I_k the moment about the a_k axis; otherwise the modes mix and each frequency is
    labelled by the lab axis that dominates its mode. For a symmetric top in linear light
    omega_z = omega_y = omega with omega^2 = E0^2 (alpha_par - alpha_perp) / (2 I_x) = 2 A / I_x,
    A = (alpha_par - alpha_perp) E0^2 / 4, the convention of :mod:`nanorotor.trap`.
    """
    if not (0.0 <= ellipticity < math.pi / 4):
        raise ValueError(f"ellipticity (theta) must be in [0, pi/4), got {ellipticity!r}")
    w, v = np.linalg.eigh(body.polarizability_tensor)
    order = np.argsort(w)[::-1]
    a1, a2, a3 = w[order]
    vecs = v[:, order]  # columns: body-frame axes of a1, a2, a3
    if np.linalg.det(vecs) < 0:
        vecs[:, 2] = -vecs[:, 2]
    rot_eq = vecs.T  # body -> lab at equilibrium: a1 axis -> x, a2 -> y, a3 -> z
    inertia_lab = rot_eq @ body.inertia_tensor @ rot_eq.T
    e2 = float(field_amplitude) ** 2
    wx = e2 * math.cos(ellipticity) ** 2 / 4.0
    wy = e2 * math.sin(ellipticity) ** 2 / 4.0
    hess = np.diag([2.0 * wy * (a2 - a3), 2.0 * wx * (a1 - a3), 2.0 * (wx - wy) * (a1 - a2)])
    off = inertia_lab - np.diag(np.diag(inertia_lab))
    if np.max(np.abs(off)) <= 1e-12 * np.max(np.abs(inertia_lab)):
        omega2 = np.diag(hess) / np.diag(inertia_lab)  # lab x, y, z
    else:
        import scipy.linalg  # here: not needed by the symmetric tops (0.04 s of nanorotor info)

        vals, modes = scipy.linalg.eigh(hess, inertia_lab)
        omega2 = np.zeros(3)
        axes = np.argmax(np.abs(modes), axis=0)
        if len(set(axes.tolist())) < 3:  # strongly mixed: label by ascending frequency
            axes = np.argsort(np.argsort(vals))
        omega2[axes] = vals
    wx_, wy_, wz_ = (math.sqrt(max(float(x), 0.0)) for x in omega2)
    return wx_, wy_, wz_
