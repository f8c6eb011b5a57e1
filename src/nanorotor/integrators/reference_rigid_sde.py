"""The noisy reference route of a general rigid body: a fixed small step, classical RK4 of the
drift, then a Gaussian increment, in numpy (the SDE counterpart of reference_rigid's DOP853).

The SDE, state (q, pi) (unit quaternion body -> lab, body angular momentum; docs/rigid_body.md):

    dq  = 1/2 q (x) (0, Omega) dt,                        Omega = I^-1 pi,
    dpi = [pi x Omega + m(t) R^T tau - Gamma pi] dt + sqrt(2 D(q)) dW,
    D(q) = k_B T_gas diag(Gamma_k I_k) + D_shot(q),

Gamma = diag(Gamma_x, Gamma_y, Gamma_z) the gas damping about the body axes, D_shot(q) the shot
noise's body-frame diffusion at the current orientation
(:func:`nanorotor.noise.rigid_noise.rigid_shot_noise_diffusion`, the one statement of it) and
m(t) = clip(1 + chi(t) R_f^2 q q', m_min, m_max) the feedback of Eq. (R4).

* **Ito = Stratonovich** here: the noise enters only dpi and its amplitude sqrt(2 D(q)) depends
  only on q, so the correction (1/2) sum_j (d sigma_ik / d y_j) sigma_jk, which differentiates
  along the directions the noise moves (pi), vanishes.
* **Step**: one classical RK4 step of the whole drift -- Euler's equations with the optical
  torque, the clipped feedback and the gas damping -Gamma_k pi_k as a drift term -- then q
  renormalised, then the increment pi += sqrt(2 h D(q)) xi (xi three standard normals; the
  symmetric square root of D from its eigendecomposition, D evaluated at the new q). Weak
  order 1. The damping is a drift term, not the exact Ornstein-Uhlenbeck step, so that this
  route shares no piece with the fast kernel (which splits the drift into exact sub-flows and
  draws an exact OU step with a Cholesky factor, docs/integrator.md): the two agree only if both
  are right. Its price is a bias of the stationary distribution at first order in the step: for
  the OU part alone the stationary variance of pi_k is I_k k_B T (1 + Gamma_k h + O((Gamma h)^2))
  (RK4's factor a = 1 - x + x^2/2 - x^3/6 + x^4/24, x = Gamma_k h, in 2 D h / (1 - a^2)),
  1.7e-3 relative at Gamma = 2e5 /s and the default step of the issue's example body
  (h = 8.5 ns); ~1e-7 for the paper's dumbbell at 1e-3 Torr (Gamma ~ 6 /s, h = 14 ns).
* **Step size**: h <= period / ``steps_per_period`` (period = 2 pi / the fastest libration
  frequency), the sample intervals cut at the chi schedule's breakpoints so that no step
  straddles a jump of chi (chi constant in each piece, as DOP853's segments in
  reference_rigid). A body spinning much faster than it librates needs more steps.
* **Noise streams**: trajectory k draws its normals from
  ``nanorotor.streams.noise_generator(seed, k)`` (numpy's PCG64; the kernel uses xoshiro256+),
  three per step, so results depend on neither the chunking nor the workers.

Slow (numpy over the ensemble: ~2.5 ms a step up to a few tens of trajectories, ~4.5 ms for 256
with gas, shot noise and feedback) but simple: it is the second route the fast engine's noise is
checked against (tests/test_reference_rigid_sde.py; docs/rigid_body.md, "The SDE reference").
"""

from __future__ import annotations

import math

import numpy as np

from ..models.rigid import (
    RigidFeedback,
    RigidRotor,
    body_torque,
    modulation,
    normalize_quaternion,
    quaternion_rate,
    rotation_matrix,
)
from ..noise.rigid_noise import rigid_gas_diffusion, rigid_shot_noise_diffusion
from ..streams import noise_generator

__all__ = ["integrate_rigid_sde", "rigid_drift", "DEFAULT_STEPS_PER_PERIOD"]

#: steps per period of the fastest libration (as the symmetric top's SDE reference)
DEFAULT_STEPS_PER_PERIOD = 200


def rigid_drift(
    rotor: RigidRotor,
    feedback: RigidFeedback,
    chi: float,
    gamma: np.ndarray,
    q: np.ndarray,
    pi: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """(q', pi') (N, 4), (N, 3) of states (q, pi) at feedback strength ``chi`` (s/m^2): the
    right-hand side of :func:`nanorotor.models.rigid.rhs` (Eqs. R3-R4) for a batch of states,
    with the gas damping -gamma_k pi_k (gamma (3,), 1/s, body axes) added. R comes from q/|q|;
    q' = 1/2 q (x) (0, Omega) is taken on q as it is (linear in q)."""
    R = rotation_matrix(q)
    omega = pi / rotor.inertia
    tau = body_torque(rotor, R)
    if feedback.active:
        m = modulation(rotor, R, pi, feedback.signal, chi, feedback.clip_bounds())
        tau = tau * m[..., None]
    return quaternion_rate(q, omega), _cross(pi, omega) + tau - gamma * pi


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a x b for (N, 3) arrays (np.cross's arithmetic, without its per-call overhead)."""
    out = np.empty(a.shape)
    out[:, 0] = a[:, 1] * b[:, 2] - a[:, 2] * b[:, 1]
    out[:, 1] = a[:, 2] * b[:, 0] - a[:, 0] * b[:, 2]
    out[:, 2] = a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]
    return out


def _pieces(t0: float, t1: float, breakpoints, h_max: float):
    """(start, step, steps) of the pieces of [t0, t1] between the breakpoints inside it, each
    cut into equal steps no longer than h_max."""
    cuts = [t0] + [b for b in breakpoints if t0 < b < t1] + [t1]
    out = []
    for a, b in zip(cuts[:-1], cuts[1:], strict=True):
        n = max(1, math.ceil((b - a) / h_max * (1.0 - 1e-12)))
        out.append((a, (b - a) / n, n))
    return out


def _sqrt_psd(D: np.ndarray) -> np.ndarray:
    """The symmetric square root of positive semidefinite matrices (..., 3, 3) (eigenvalues
    below 0, rounding, set to 0: D_shot of a uniaxial alpha is singular)."""
    w, V = np.linalg.eigh(D)
    return (V * np.sqrt(np.clip(w, 0.0, None))[..., None, :]) @ np.swapaxes(V, -1, -2)


def integrate_rigid_sde(
    system,
    q0: np.ndarray,
    pi0: np.ndarray,
    times: np.ndarray,
    *,
    seed: int,
    indices,
    steps_per_period: int = DEFAULT_STEPS_PER_PERIOD,
) -> tuple[np.ndarray, np.ndarray]:
    """(q, pi) samples (N, S, 4), (N, S, 3) at ``times`` (s, increasing, from the initial time)
    of the states q0 (N, 4), pi0 (N, 3) (kg m^2/s) of ``system`` (a
    :class:`~nanorotor.rigid_system.RigidSystem`: its rotor, feedback and noise), with gas and
    shot noise; trajectory ``indices[i]`` draws from ``noise_generator(seed, indices[i])``.
    Without noise it is RK4 of the deterministic equations (no draws)."""
    times = np.asarray(times, dtype=float)
    if times.ndim != 1 or times.size < 2 or np.any(np.diff(times) <= 0):
        raise ValueError("times must be an increasing 1-D array with at least two entries")
    if not (steps_per_period >= 1):
        raise ValueError(f"steps_per_period must be >= 1, got {steps_per_period!r}")
    rotor, fb, noise = system.rotor, system.feedback, system.noise
    q = normalize_quaternion(np.atleast_2d(q0))
    pi = np.array(np.atleast_2d(pi0), dtype=float)
    N, S = q.shape[0], times.size
    if pi.shape != (N, 3):
        raise ValueError(f"pi0 must have shape ({N}, 3), got {pi.shape}")
    idx = np.atleast_1d(np.asarray(indices))
    if idx.shape != (N,):
        raise ValueError(f"indices must name the {N} trajectories, got {len(idx)}")
    h_max = system.period / float(steps_per_period)
    gamma = np.array(noise.gas_damping)
    d_gas = rigid_gas_diffusion(rotor.inertia, gamma, noise.gas_temperature)  # (3,)
    gens = [noise_generator(seed, int(k)) for k in idx] if noise.active else []
    bps = fb.breakpoints if fb.active else ()
    q_out, p_out = np.empty((N, S, 4)), np.empty((N, S, 3))
    q_out[:, 0], p_out[:, 0] = q, pi
    for j in range(1, S):
        pieces = _pieces(float(times[j - 1]), float(times[j]), bps, h_max)
        if gens:
            steps = sum(n for _, _, n in pieces)
            xi = np.stack([g.standard_normal((steps, 3)) for g in gens], axis=1)  # (steps, N, 3)
        s = 0
        for a, h, n in pieces:
            chi = float(fb.strength_at(a))  # right-continuous: the piece's value
            for _ in range(n):
                k1 = rigid_drift(rotor, fb, chi, gamma, q, pi)
                k2 = rigid_drift(rotor, fb, chi, gamma, q + 0.5 * h * k1[0], pi + 0.5 * h * k1[1])
                k3 = rigid_drift(rotor, fb, chi, gamma, q + 0.5 * h * k2[0], pi + 0.5 * h * k2[1])
                k4 = rigid_drift(rotor, fb, chi, gamma, q + h * k3[0], pi + h * k3[1])
                q = q + h / 6 * (k1[0] + 2 * k2[0] + 2 * k3[0] + k4[0])
                pi = pi + h / 6 * (k1[1] + 2 * k2[1] + 2 * k3[1] + k4[1])
                q = q / np.linalg.norm(q, axis=1, keepdims=True)
                if gens:
                    pi = pi + _increment(rotor, noise, d_gas, q, h, xi[s])
                s += 1
        q_out[:, j], p_out[:, j] = q, pi
    if not math.isfinite(float(np.sum(p_out))):
        raise RuntimeError("rigid SDE reference integration produced non-finite values")
    return q_out, p_out


def _increment(rotor, noise, d_gas: np.ndarray, q: np.ndarray, h: float, xi: np.ndarray):
    """sqrt(2 h D(q)) xi (N, 3): D = diag(d_gas) + D_shot(q) in the body frame."""
    if not noise.shot:  # D diagonal: its square root per axis
        return np.sqrt(2.0 * h * d_gas) * xi
    D = rigid_shot_noise_diffusion(rotor, noise.wavelength, rotation_matrix(q), frame="body")
    D = D + np.diag(d_gas)
    B = _sqrt_psd(2.0 * h * D)
    return (B @ xi[..., None])[..., 0]
