"""The lab's feedback loop on a general (asymmetric) rigid body: detection noise, delay and the
unclipped modulation in the general engine's kernel, each checked by a second route.

* detection noise: white noise on the measured q q' modulates the potential, and a parametric
  oscillator heats at Gamma = omega^2 S_eps / 4 (Savard, O'Hara & Thomas 1997), mode by mode;
* delay: q q' of one mode oscillates at 2 omega_k, so a delay tau multiplies the cooling power
  by cos(2 omega_k tau);
* unclipped modulation: the kernel's exact kick with m < 0 against the DOP853 reference route,
  whose right-hand side clips at the same bounds.

(The symmetric top on both engines with the same lab features: tests/test_engines.py.)
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import constants as sc
from scipy.spatial.transform import Rotation

from nanorotor.integrators.fast_rigid import integrate_rigid_fast, rigid_step
from nanorotor.integrators.reference_rigid import integrate_rigid
from nanorotor.models.rigid import (
    EXAMPLE_BODY,
    RigidFeedback,
    RigidRotor,
    energy,
    equilibrium_rotations,
    libration_modes,
    mode_energies,
    modulation,
    quaternion_from_matrix,
    rotation_matrix,
)
from nanorotor.streams import noise_rng_states


def rotation_error(qa: np.ndarray, qb: np.ndarray) -> float:
    """max |R entry| difference of two runs' orientations (the accuracy tests' measure)."""
    return float(np.max(np.abs(rotation_matrix(qa) - rotation_matrix(qb))))


ROTOR = RigidRotor(**EXAMPLE_BODY)
OMEGA, MODES = libration_modes(ROTOR)  # about lab x, y, z


def mode_states(k: int, phases: np.ndarray, kelvin: float = 1.0):
    """States (q (N, 4), pi (N, 3)) of small-angle mode k alone with energy ``kelvin`` (K) at
    the given phases: phi = a cos(ph) V_k, phi' = -a omega_k sin(ph) V_k about the principal
    equilibrium R0 (R = exp([phi]) R0, Omega_body = R0^T phi', as models.rigid.mode_energies
    reads them), a = sqrt(2 k_B kelvin) / omega_k (V^T I_lab V = 1)."""
    R0 = equilibrium_rotations(ROTOR)[0]
    a = math.sqrt(2.0 * sc.k * kelvin) / OMEGA[k]
    phi = a * np.cos(phases)[:, None] * MODES[:, k]
    rate = -a * OMEGA[k] * np.sin(phases)[:, None] * MODES[:, k]
    R = Rotation.from_rotvec(phi).as_matrix() @ R0
    pi = (rate @ R0) * ROTOR.inertia  # Omega_body = R0^T phi'
    return quaternion_from_matrix(R), pi


def test_mode_states_hold_one_mode():
    q, pi = mode_states(1, np.linspace(0, 2 * np.pi, 8, endpoint=False))
    E = mode_energies(ROTOR, q, pi)
    assert np.allclose(E[:, 1], 1.0, rtol=1e-2)
    assert np.all(np.abs(E[:, [0, 2]]) < 1e-3)


@pytest.mark.parametrize("k", [0, 1, 2], ids=["mode x", "mode y", "mode z"])
def test_detection_noise_heats_each_mode_at_the_parametric_rate(k):
    """Noise of one-sided PSD S on the measured q q' is eps = chi R_f^2 noise on the potential,
    held over a step h (spectrum S sinc^2(pi f h)): mode k, alone, heats as exp(Gamma_k t) with
    Gamma_k = omega_k^2 / 4 (chi R_f^2)^2 S sinc^2(omega_k h) (the symmetric top's test in
    test_noise_dynamics, here per mode of the asymmetric example body; the noise is
    multiplicative, so the unexcited modes stay at rest). S is chosen per mode so that
    Gamma_k t = 0.2 over the window. Estimate ln(<E_noisy>/<E_base>)/t from the same 8000
    states with and without the noise, its standard error by the delta method from the paired
    trajectories (SE about 2.7 %); tolerance 4 SE. chi = 1e6 s/m^2 keeps the feedback's own cooling
    small."""
    N, chi, window = 8000, 1e6, 0.5e-3
    chi_r2 = chi * ROTOR.feedback_length**2
    S = 0.8 / (OMEGA[k] ** 2 * chi_r2**2 * window)
    rng = np.random.default_rng(7)
    q0, pi0 = mode_states(k, rng.uniform(0, 2 * np.pi, N))
    t = np.array([0.0, window])
    e = []
    for fb in (RigidFeedback("xi", chi), RigidFeedback("xi", chi, detection_noise=S)):
        q, pi = integrate_rigid_fast(
            ROTOR, fb, q0, pi0, t, rng_state=noise_rng_states(3, range(N)), workers=2
        )
        e.append(energy(ROTOR, q[:, -1], pi[:, -1]))
    e_base, e_noisy = e
    measured = math.log(e_noisy.mean() / e_base.mean()) / window
    x = e_noisy / e_noisy.mean() - e_base / e_base.mean()
    sem = x.std(ddof=1) / math.sqrt(N) / window
    h, _ = rigid_step(ROTOR, RigidFeedback("xi", chi), window)
    wh = OMEGA[k] * h
    gamma = OMEGA[k] ** 2 / 4 * chi_r2**2 * S * (math.sin(wh) / wh) ** 2
    assert abs(measured - gamma) < 4 * sem, (measured, sem, gamma)
    assert sem < 0.04 * gamma
    if k == 1:  # the fastest mode, omega h = 2 pi / 10: the held noise's sinc^2 = 0.875 tells
        assert abs(measured - gamma / (math.sin(wh) / wh) ** 2) > 3 * sem


@pytest.mark.parametrize("fraction, factor", [(0.5, 1.0), (0.25, -1.0)])
def test_feedback_delay_shifts_the_phase_of_the_cooling(fraction, factor):
    """Mode z alone (it moves the long axis along lab y, which the xi signal measures): q q'
    oscillates at 2 omega_z, so a delay tau multiplies the cooling power by cos(2 omega_z tau):
    T_z/2 cools as without delay, T_z/4 heats as strongly. 24 phases of a 1 K mode, chi small
    enough that omega_c tau << 1; tolerance 5 % of the undelayed power (as the symmetric top's
    test in test_noise_dynamics)."""
    q0, pi0 = mode_states(2, np.linspace(0, 2 * np.pi, 24, endpoint=False))
    t = np.array([0.0, 0.5e-3])
    period = 2 * np.pi / OMEGA[2]
    powers = []
    for delay in (0.0, fraction * period):
        fb = RigidFeedback("xi", 1e7, delay=delay)
        q, pi = integrate_rigid_fast(ROTOR, fb, q0, pi0, t)
        e = energy(ROTOR, q, pi)
        powers.append((e[:, -1] - e[:, 0]).mean())
    assert powers[0] < 0
    assert powers[1] / powers[0] == pytest.approx(factor, abs=0.05)


def test_a_delay_shorter_than_the_history_is_refused_and_the_default_step_fits_it():
    from nanorotor.integrators.compositions import DEFAULT_COMPOSITION

    fb = RigidFeedback("py", 1e7, delay=0.05 * 2 * np.pi / max(OMEGA))
    q0, pi0 = mode_states(1, np.zeros(2))
    with pytest.raises(ValueError, match="delay"):
        integrate_rigid_fast(ROTOR, fb, q0, pi0, np.array([0.0, 1e-6]), steps_per_period=10)
    dt, _ = rigid_step(ROTOR, fb, 1e-6)
    assert fb.delay / dt >= DEFAULT_COMPOSITION.min_delay_steps()
    q, _ = integrate_rigid_fast(ROTOR, fb, q0, pi0, np.array([0.0, 1e-6]))
    assert np.all(np.isfinite(q))


@pytest.mark.parametrize("max_modulation", [None, 1.5])
def test_the_unclipped_modulation_follows_the_reference_route(max_modulation):
    """clip_modulation = false: m = 1 + chi R_f^2 q q' goes below 0 (an inverted potential) and
    the kernel's exact kick follows it (with max_modulation 1.5, m stays in [-0.5, 2.5], the
    bounds switched exactly): the fast route at 40 steps per period against DOP853 (rtol
    1e-12) on a 100 K state of mode y, rotation error < 1e-6 over 50 us (sampled every
    0.5 us). The reference's m goes below 0 and the clipped run ends elsewhere (the key acts:
    6.8e-4 apart)."""
    q0, pi0 = mode_states(1, np.array([0.3]), kelvin=100.0)
    t = np.linspace(0.0, 50e-6, 101)
    out = {}
    for clip in (False, True):
        fb = RigidFeedback("xi+eta", 6e10, max_modulation=max_modulation, clip_modulation=clip)
        qf, pf = integrate_rigid_fast(ROTOR, fb, q0, pi0, t, steps_per_period=40)
        qr, pr = integrate_rigid(ROTOR, q0, pi0, t, fb, rtol=1e-12)
        assert rotation_error(qf, qr) < 1e-6, clip
        out[clip] = (qr, pr, fb)
    qr, pr, fb = out[False]
    m = modulation(ROTOR, rotation_matrix(qr), pr, fb.signal, fb.strength, (-np.inf, np.inf))
    assert np.min(m) < -0.1
    assert rotation_error(out[True][0], qr) > 1e-4  # 100x the accuracy asserted above


TABLE_BODY = {
    "shape": "rigid",
    "mass": "2.06e-17 kg",
    "moments_of_inertia": [1.0e-31, 0.8e-31, 0.3e-31],
    "polarizability": [
        [3.0e-32, 0.1e-32, 0.0],
        [0.1e-32, 3.3e-32, 0.2e-32],
        [0.0, 0.2e-32, 4.3e-32],
    ],
    "feedback_length": "85 nm",
}


@pytest.mark.parametrize("detector, signal", [("pbs45", "py"), ("split", "pz")])
def test_the_detector_in_the_loop_follows_the_reference_route(detector, signal):
    """feedback.detector on an asymmetric body with a full polarizability table: the kernel's
    loop on the calibrated detector signal (feedback.rigid_detector's h, c0 = I^-1 h) against the
    DOP853 route, whose right-hand side evaluates the same signal by the numpy route: energy
    within 1e-8 relative and the rotation within 1e-8 over 50 us at 40 steps per period, two
    thermal states (measured: 8e-11, 1.5e-10); the detector's loop is not the ideal one (16-26 %
    apart in eps: the detector's q is n_x n_y only to first order)."""
    import nanorotor

    cfg = {
        "particle": TABLE_BODY,
        "trap": {"field_amplitude": "1.4e7 V/m"},
        "feedback": {"signal": signal, "detector": detector, "strength": "1e9 s/m^2"},
        "run": {"trajectories": 2, "duration": "50 us", "steps_per_period": 40, "seed": 3},
        "output": {"sample_interval": "5 us", "variables": ["energy", "quaternion"]},
    }
    fast = nanorotor.simulate(cfg, progress=False)
    ref = nanorotor.simulate(cfg, {"run.method": "reference"}, progress=False)
    e = ref["energy"].values
    assert np.max(np.abs(fast["energy"].values - e) / e) < 1e-8
    assert rotation_error(fast["quaternion"].values, ref["quaternion"].values) < 1e-8
    ideal = nanorotor.simulate(cfg, {"feedback.detector": "ideal"}, progress=False)
    assert np.max(np.abs(ideal["energy"].values - e) / e) > 0.05
