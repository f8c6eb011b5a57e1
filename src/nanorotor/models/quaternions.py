"""Unit quaternions of rigid-body orientation: q = (w, x, y, z) rotating body to lab,
v_lab = R(q) v_body = q (0, v) q* (docs/rigid_body.md, "Conventions"). Pure numpy, batched over
leading axes. Part of the general body's model (re-exported by nanorotor.models.rigid).
"""

from __future__ import annotations

import math

import numpy as np

__all__ = [
    "normalize_quaternion",
    "quaternion_multiply",
    "quaternion_conjugate",
    "rotation_matrix",
    "quaternion_from_matrix",
    "quaternion_rate",
]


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
