"""Noise of a general rigid body: per-axis gas damping and shot noise from the polarizability
tensor (docs/rigid_body.md, "Noise"). Pure functions, SI units.

Conventions as in :mod:`nanorotor.noise`: damping rates Gamma_i (1/s) with d pi_i/dt =
-Gamma_i pi_i about body principal axis i; diffusion D with <d pi_i d pi_j> = 2 D_ij dt.

* **Gas**: Gamma = (Gamma_x, Gamma_y, Gamma_z) about the body axes (given, or from a shape model:
  the dumbbell's (Gamma_perp, Gamma_perp, Gamma_par), :func:`symmetric_top_damping`);
  fluctuation-dissipation at the gas temperature gives D_i = Gamma_i I_i k_B T_gas, and the exact
  Ornstein-Uhlenbeck step over h is pi_i -> e^{-Gamma_i h} pi_i + sqrt(I_i k_B T (1 -
  e^{-2 Gamma_i h})) xi_i (:func:`rigid_ou_parameters`).
* **Shot noise** (docs/noise.md Sec. 2, generalised): D_ij = K Re(G_i^* . G_j), K = hbar k^3 /
  (24 pi eps0), G_i = e_i x (alpha_lab E) - alpha_lab (e_i x E). In the body frame, with
  E_body = E0 (cos th u + i sin th v), u = R^T x, v = R^T y (real alpha):

      D_body = K E0^2 (cos^2 th M(u)^T M(u) + sin^2 th M(v)^T M(v)),
      M(u) e_b = e_b x (alpha u) - alpha (e_b x u),   i.e. M(u) = -[alpha u]_x + alpha [u]_x,

  and D_lab = R D_body R^T. An isotropic part of alpha drops out (M = 0 for alpha = 1). For a
  symmetric top (alpha = alpha_x + (alpha_z - alpha_x) n n) this is
  nanorotor.noise.shot_noise_diffusion. Heating rate at equilibrium: d<eps>/dt = sum_i
  D_body,ii / I_i / k_B (the symmetric spin left out, as in eps; its D is 0 there anyway).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .. import constants as sc

__all__ = [
    "RigidNoise",
    "symmetric_top_damping",
    "rigid_gas_diffusion",
    "rigid_ou_parameters",
    "shot_noise_constant",
    "rigid_shot_matrix",
    "rigid_shot_noise_diffusion",
    "rigid_shot_noise_heating_rate",
    "rigid_shot_parameters",
]


def _rates(gamma) -> np.ndarray:
    g = np.asarray(gamma, dtype=float)
    if g.shape != (3,) or not np.all(np.isfinite(g)) or np.any(g < 0):
        raise ValueError(
            f"rotational_damping must be three rates >= 0 (1/s) about body x, y, z; got {gamma!r}"
        )
    return g


@dataclass(frozen=True)
class RigidNoise:
    """The noise of a rigid-body run: gas damping rates ``gas_damping`` (Gamma_x, Gamma_y,
    Gamma_z) (1/s, body axes) with the gas at ``gas_temperature`` (K), and shot noise at
    ``wavelength`` (m; None: no shot noise)."""

    gas_damping: tuple[float, float, float] = (0.0, 0.0, 0.0)
    gas_temperature: float = 300.0
    wavelength: float | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "gas_damping", tuple(float(x) for x in _rates(self.gas_damping)))
        T = float(self.gas_temperature)
        if not (math.isfinite(T) and T > 0):
            raise ValueError(f"gas_temperature must be positive (K), got {self.gas_temperature!r}")
        object.__setattr__(self, "gas_temperature", T)
        if self.wavelength is not None:
            lam = float(self.wavelength)
            if not (math.isfinite(lam) and lam > 0):
                raise ValueError(f"wavelength must be positive (m), got {self.wavelength!r}")
            object.__setattr__(self, "wavelength", lam)

    @property
    def gas(self) -> bool:
        return any(g > 0 for g in self.gas_damping)

    @property
    def shot(self) -> bool:
        return self.wavelength is not None

    @property
    def active(self) -> bool:
        return self.gas or self.shot


def symmetric_top_damping(
    gamma_perp: float, gamma_par: float, symmetry_axis: int = 2
) -> tuple[float, float, float]:
    """(Gamma_x, Gamma_y, Gamma_z) of a symmetric top with (Gamma_perp, Gamma_par) (1/s) from
    nanorotor.noise.gas_damping_rates, the symmetry axis along body ``symmetry_axis``."""
    g = [float(gamma_perp)] * 3
    g[int(symmetry_axis)] = float(gamma_par)
    return tuple(_rates(g))


def rigid_gas_diffusion(inertia, gamma, gas_temperature: float) -> np.ndarray:
    """D_i = Gamma_i I_i k_B T_gas (3,) (kg^2 m^4 s^-3), fluctuation-dissipation per body axis."""
    return _rates(gamma) * np.asarray(inertia, dtype=float) * sc.k * float(gas_temperature)


def rigid_ou_parameters(h: float, gamma, inertia, kT: float) -> np.ndarray:
    """(e_x, e_y, e_z, s_x, s_y, s_z) of the exact OU step over h (s): pi_i -> e_i pi_i + s_i xi_i,
    e_i = exp(-Gamma_i h), s_i = sqrt(I_i kT (1 - e_i^2)); kT (J) the gas energy."""
    g = _rates(gamma)
    inertia = np.asarray(inertia, dtype=float)
    e = np.exp(-g * h)
    s = np.sqrt(inertia * kT * -np.expm1(-2.0 * g * h))
    return np.concatenate([e, s])


def shot_noise_constant(wavelength: float) -> float:
    """K = hbar k^3 / (24 pi eps0) (SI; D = K Re(G^* . G)), k = 2 pi / wavelength (m)."""
    k = 2.0 * math.pi / float(wavelength)
    return sc.hbar * k**3 / (24.0 * math.pi * sc.epsilon_0)


def rigid_shot_matrix(alpha: np.ndarray, u: np.ndarray) -> np.ndarray:
    """M(u) = -[alpha u]_x + alpha [u]_x (3x3; (..., 3, 3) for vectors u (..., 3)): column b is
    e_b x (alpha u) - alpha (e_b x u), the change of the body-frame dipole alpha u under a
    rotation about body axis b (the field fixed in the lab)."""
    alpha = np.asarray(alpha, dtype=float)
    u = np.asarray(u, dtype=float)

    def times_alpha(v):  # alpha v for vectors (..., 3), bitwise alpha @ v for one vector
        return (alpha @ v[..., None])[..., 0]

    au = times_alpha(u)
    cols = [np.cross(e, au) - times_alpha(np.cross(e, u)) for e in np.eye(3)]
    return np.stack(cols, axis=-1)


def rigid_shot_noise_diffusion(
    rotor, wavelength: float, R: np.ndarray | None = None, frame: str = "body"
) -> np.ndarray:
    """The shot-noise diffusion D (3x3, kg^2 m^4 s^-3) of ``rotor`` (a RigidRotor) at orientation
    R (default: the equilibrium), in the body frame (``frame="body"``, about the body axes) or the
    lab frame (``"lab"``, R D_body R^T). R may be a stack (..., 3, 3) of orientations (the SDE
    reference route, one per trajectory); D is then (..., 3, 3)."""
    from ..models.rigid import equilibrium_rotations

    if R is None:
        R = equilibrium_rotations(rotor)[0]
    R = np.asarray(R, dtype=float)
    if frame not in ("body", "lab"):
        raise ValueError(f"frame must be 'body' or 'lab', got {frame!r}")
    alpha = rotor.polarizability_tensor
    th = rotor.ellipticity
    u, v = R[..., 0, :], R[..., 1, :]  # body components of lab x, y
    Mu, Mv = rigid_shot_matrix(alpha, u), rigid_shot_matrix(alpha, v)

    def t(M):
        return np.swapaxes(M, -1, -2)

    D = (
        shot_noise_constant(wavelength)
        * rotor.field_amplitude**2
        * (math.cos(th) ** 2 * t(Mu) @ Mu + math.sin(th) ** 2 * t(Mv) @ Mv)
    )
    D = 0.5 * (D + t(D))
    return D if frame == "body" else R @ D @ t(R)


def rigid_shot_noise_heating_rate(rotor, wavelength: float, R: np.ndarray | None = None) -> float:
    """d<eps>/dt (K/s) from shot noise at orientation R (default: equilibrium): sum_i D_ii / I_i
    over the body axes / k_B, the symmetric spin (RigidRotor.symmetry_axis) left out as in eps."""
    D = rigid_shot_noise_diffusion(rotor, wavelength, R)
    terms = np.diag(D) / rotor.inertia
    s = rotor.symmetry_axis
    if s is not None:
        terms[s] = 0.0
    return float(np.sum(terms) / sc.k)


def rigid_shot_parameters(h: float, rotor, wavelength: float | None) -> np.ndarray:
    """(sqrt(2 K h), E0 cos th, E0 sin th) of the kernel's shot-noise step over h (s); zeros
    without shot noise."""
    if wavelength is None:
        return np.zeros(3)
    e0, th = rotor.field_amplitude, rotor.ellipticity
    return np.array(
        [math.sqrt(2.0 * shot_noise_constant(wavelength) * h), e0 * math.cos(th), e0 * math.sin(th)]
    )
