"""Initial states: Boltzmann sampling at temperature T (paper Sec. IV A) or one fixed state.

Trajectory k's state depends only on (seed, k): each trajectory draws from its own generator
``nanorotor.streams.initial_generator(seed, k)``, so results do not depend on how
trajectories are split into chunks or workers.

Sampling (PHYSICS.md Sec. 4):
  * body rates omega1, omega2 ~ sqrt(k_B T / I_x) N(0, 1), omega3 ~ sqrt(k_B T / I_z) N(0, 1);
  * gamma uniform in [0, 2 pi);
  * the axis n by rejection sampling of exp(-(U(n) - U_min)/k_B T) with proposals uniform on the
    sphere -- the canonical measure on orientations is sin(beta) d beta d alpha, so this is the
    Boltzmann distribution exactly (uniform-in-beta proposals would differ at O(eta^2)).
Then alpha' and beta' follow from (omega1, omega2, gamma) by inverting Eqs. (A7)-(A8).
Expected <eps> = 2 k_B T (four quadratic degrees of freedom, small-angle limit).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import constants as sc
from .state import angle_rates_from_body, angles_from_axis, euler_to_vector
from .streams import initial_generator
from .system import System
from .trap import potential

__all__ = ["EulerStates", "thermal_states", "fixed_states"]
_BATCH = 64


@dataclass(frozen=True)
class EulerStates:
    """A batch of states in Euler form; arrays of shape (N,). Angles in rad, rates in rad/s."""

    alpha: np.ndarray
    beta: np.ndarray
    gamma: np.ndarray
    alpha_dot: np.ndarray
    beta_dot: np.ndarray
    omega3: np.ndarray

    def __len__(self) -> int:
        return len(self.alpha)

    def to_vector(self, system: System) -> tuple[np.ndarray, np.ndarray]:
        """(n, L), each (N, 3)."""
        return euler_to_vector(
            self.alpha,
            self.beta,
            self.alpha_dot,
            self.beta_dot,
            self.omega3,
            system.inertia_perp,
            system.inertia_axial,
        )

    def select(self, index) -> EulerStates:
        """A sub-batch."""
        return EulerStates(*(np.asarray(getattr(self, f))[index] for f in _FIELDS))


_FIELDS = ("alpha", "beta", "gamma", "alpha_dot", "beta_dot", "omega3")


def _sample_one(
    rng: np.random.Generator, kT: float, A: float, th: float, Umin: float, sx: float, sz: float
) -> tuple[float, ...]:
    """One Boltzmann state: depth A (J), ellipticity th, potential minimum Umin (J), rate scales
    sx = sqrt(kT / I_x), sz = sqrt(kT / I_z) (rad/s)."""
    while True:
        v = rng.standard_normal((_BATCH, 3))
        v /= np.linalg.norm(v, axis=1)[:, None]
        accept = rng.random(_BATCH) < np.exp(-(potential(v, A, th) - Umin) / kT)
        hits = np.flatnonzero(accept)
        if hits.size:
            n = v[hits[0]]
            break
    alpha, beta = angles_from_axis(n)
    w1, w2 = rng.standard_normal(2) * sx
    w3 = rng.standard_normal() * sz
    gamma = rng.uniform(0.0, 2.0 * np.pi)
    ad, bd = angle_rates_from_body(beta, gamma, w1, w2)
    return float(alpha), float(beta), float(gamma), float(ad), float(bd), float(w3)


def thermal_states(
    system: System, indices, seed: int, temperature: float | None = None
) -> EulerStates:
    """Boltzmann states at ``temperature`` (default: the system's) for trajectory ``indices``."""
    T = system.temperature if temperature is None else temperature
    kT = sc.k * T
    idx = np.atleast_1d(np.asarray(indices, dtype=np.int64))
    # the system's derived quantities once, not per trajectory (they are computed properties)
    consts = (
        system.depth,
        system.ellipticity,
        system.potential_minimum,
        np.sqrt(kT / system.inertia_perp),
        np.sqrt(kT / system.inertia_axial),
    )
    rows = [_sample_one(initial_generator(seed, k), kT, *consts) for k in idx]
    cols = np.array(rows, dtype=float).reshape(len(idx), 6).T
    return EulerStates(*cols)


def fixed_states(
    count: int,
    alpha: float,
    beta: float,
    gamma: float,
    alpha_dot: float,
    beta_dot: float,
    omega3: float,
) -> EulerStates:
    """``count`` copies of one state."""
    vals = (alpha, beta, gamma, alpha_dot, beta_dot, omega3)
    return EulerStates(*(np.full(count, float(v)) for v in vals))
