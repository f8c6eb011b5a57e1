"""Reference route with gas and shot noise: a fixed small step, stochastic RK4, in numpy.

The vector-form SDE (docs/noise.md):

    dn = (L x n)/I_x dt
    dL = [m n x F(n) - Gamma_perp L_perp - Gamma_par L_par] dt + sqrt(2 D(n)) dW,
    D(n) = k_B T_gas (Gamma_perp I_x (1 - n n^T) + Gamma_par I_z n n^T) + D_shot(n).

The noise enters only dL and D depends only on n, so Ito and Stratonovich agree. Each step is
one classical RK4 step of the drift followed by the Gaussian increment sqrt(2 D(n) h) xi: weak
order 1 -- slow, simple, and independent of the fast engine's splitting (docs/integrator.md),
which is what a second route should be. Trajectory k draws its noise from
``nanorotor.streams.noise_generator(seed, k)``.
"""

from __future__ import annotations

import math

import numpy as np

from .. import constants as sc
from ..feedback import modulation
from ..streams import noise_generator
from ..system import System

__all__ = ["integrate_reference_sde", "shot_noise_generators"]


def shot_noise_generators(system: System, n: np.ndarray):
    """(Gr, Gi), each (N, 3, 3), with D_shot = K (Gr Gr^T + Gi Gi^T), K folded in.

    G_i = (alpha_z - alpha_x) [(n.E)(e_i x n) - n ((E x n).e_i)] (the alpha_x parts cancel),
    E = E0 (cos th, i sin th, 0) with E0 consistent with the trap depth (docs/noise.md Sec. 2).
    """
    from ..noise import effective_field_amplitude

    p, tr = system.particle, system.trap
    E0 = effective_field_amplitude(p, tr)
    a_perp, a_par = p.polarizability
    da = complex(a_par - a_perp)
    k = 2 * math.pi / tr.wavelength
    K = sc.hbar * k**3 / (24 * math.pi * sc.epsilon_0)
    E = E0 * np.array([math.cos(tr.ellipticity), 1j * math.sin(tr.ellipticity), 0.0])
    nE = n @ E  # (N,)
    Exn = np.cross(E[None, :], n)  # (N, 3)
    eye = np.eye(3)
    G = np.empty(n.shape[:1] + (3, 3), dtype=complex)
    for i in range(3):
        G[:, i, :] = da * (nE[:, None] * np.cross(eye[i][None, :], n) - n * Exn[:, i : i + 1])
    G *= math.sqrt(K)
    return G.real, G.imag


def _drift(system: System, n, L, t, gammas):
    I_x = system.inertia_perp
    A, th = system.depth, system.ellipticity
    c2, s2 = math.cos(th) ** 2, math.sin(th) ** 2
    nd = np.cross(L, n) / I_x
    F = np.zeros_like(n)
    F[:, 0] = 2 * A * c2 * n[:, 0]
    F[:, 1] = 2 * A * s2 * n[:, 1]
    torque = np.cross(n, F)
    fb = system.feedback
    if fb.active:
        qq = fb.product(n, nd)
        lo, hi = fb.clip_bounds()
        m = np.clip(modulation(qq, float(fb.strength_at(t)), system.feedback_length), lo, hi)
        torque = torque * m[:, None]
    g_perp, g_par = gammas
    Ln = np.sum(L * n, axis=1)[:, None] * n
    Ldot = torque - g_perp * (L - Ln) - g_par * Ln
    return nd, Ldot


def integrate_reference_sde(
    system: System,
    n0: np.ndarray,
    L0: np.ndarray,
    times: np.ndarray,
    *,
    seed: int,
    indices,
    steps_per_period: int = 200,
) -> tuple[np.ndarray, np.ndarray]:
    """(n, L) samples (N, S, 3) at equally spaced ``times`` with gas and shot noise."""
    times = np.asarray(times, dtype=float)
    interval = times[1] - times[0]
    per_sample = max(1, math.ceil(interval / (system.period / steps_per_period)))
    h = interval / per_sample
    gammas = system.gas_damping
    kT = sc.k * system.gas_temperature
    gens = [noise_generator(seed, k) for k in indices]
    n, L = np.array(n0, dtype=float), np.array(L0, dtype=float)
    N, S = n.shape[0], times.size
    n_out, L_out = np.empty((N, S, 3)), np.empty((N, S, 3))
    n_out[:, 0], L_out[:, 0] = n, L
    shot = system.environment.shot_noise
    for j in range(1, S):
        draws = np.stack([g.standard_normal((per_sample, 10)) for g in gens], axis=1)
        for step in range(per_sample):
            t = times[j - 1] + step * h
            k1 = _drift(system, n, L, t, gammas)
            k2 = _drift(system, n + 0.5 * h * k1[0], L + 0.5 * h * k1[1], t + 0.5 * h, gammas)
            k3 = _drift(system, n + 0.5 * h * k2[0], L + 0.5 * h * k2[1], t + 0.5 * h, gammas)
            k4 = _drift(system, n + h * k3[0], L + h * k3[1], t + h, gammas)
            n = n + h / 6 * (k1[0] + 2 * k2[0] + 2 * k3[0] + k4[0])
            L = L + h / 6 * (k1[1] + 2 * k2[1] + 2 * k3[1] + k4[1])
            n /= np.linalg.norm(n, axis=1)[:, None]
            xi = draws[step]  # (N, 10): 3 + 1 for the gas, 6 for the shot noise
            if gammas[0] > 0 or gammas[1] > 0:
                par = np.sum(xi[:, :3] * n, axis=1)[:, None] * n
                perp = xi[:, :3] - par
                L = L + math.sqrt(2 * h * kT) * (
                    math.sqrt(gammas[0] * system.inertia_perp) * perp
                    + math.sqrt(gammas[1] * system.inertia_axial) * xi[:, 3:4] * n
                )
            if shot:
                Gr, Gi = shot_noise_generators(system, n)
                L = L + math.sqrt(2 * h) * (
                    np.einsum("nik,nk->ni", Gr, xi[:, 4:7])
                    + np.einsum("nik,nk->ni", Gi, xi[:, 7:10])
                )
        n_out[:, j], L_out[:, j] = n, L
    return n_out, L_out
