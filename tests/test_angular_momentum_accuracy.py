"""The body angular momentum's error at the default step (issue 26, item 3; docs/integrator.md,
"Accuracy of the angular momentum"), by measurement on the example body.

Claims checked (thermal 300 K states of EXAMPLE_BODY, no noise or feedback, the default step,
against the same kernel at 8x finer steps, whose own error is ~1e4x smaller here):

* normalised by its own scale (the rms of |pi| over the run), the pi error is within 3x of the
  rotation error normalised by the rms libration angle (measured ~0.7-1.1x); the peer
  benchmark's ratio |dpi|/|pi| over max|dR| is large (5-17x) for reasons of normalisation only;
* the error is an accumulating trajectory error, not an output offset: after one step it is a
  few per cent of the error 0.2 ms later (measured 3 %).
"""

from __future__ import annotations

import numpy as np

from nanorotor.integrators.fast_rigid import integrate_rigid_fast, rigid_step
from nanorotor.models import rigid as rg

N_STATES = 8
T_END = 0.2e-3
SAMPLES = 47  # 25 default steps per sample, the default step of a 1-sample run
FINE = 80.0  # 8x the default's 10 steps per period


def _angle(qa, qb):
    s = np.sign(np.sum(qa * qb, axis=-1))[..., None]
    return 4.0 * np.arcsin(np.clip(0.5 * np.linalg.norm(qa - s * qb, axis=-1), 0.0, 1.0))


def _setup():
    rotor = rg.RigidRotor(**rg.EXAMPLE_BODY)
    q0, pi0 = rg.thermal_states(rotor, range(1000), 26, 300.0)
    return rotor, q0[:N_STATES], pi0[:N_STATES]


def _scales(rotor, q, pi):
    phi = rg.small_rotation(rotor, rg.rotation_matrix(q))
    return (
        np.sqrt(np.mean(np.sum(phi**2, -1), axis=1)),
        np.sqrt(np.mean(np.sum(pi**2, -1), axis=1)),
    )


def test_normalised_pi_error_within_3x_of_rotation_error():
    rotor, q0, pi0 = _setup()
    times = np.arange(SAMPLES + 1) * (T_END / SAMPLES)
    q, pi = integrate_rigid_fast(rotor, None, q0, pi0, times)
    qr, pr = integrate_rigid_fast(rotor, None, q0, pi0, times, steps_per_period=FINE)
    phi_rms, pi_rms = _scales(rotor, qr, pr)
    e_rot = np.max(_angle(q[:, -1], qr[:, -1]) / phi_rms)
    e_pi = np.max(np.linalg.norm(pi[:, -1] - pr[:, -1], axis=-1) / pi_rms)
    assert 1e-7 < e_rot < 3e-5 and 1e-7 < e_pi < 3e-5  # the size measured (6.7e-6, 4.7e-6)
    assert e_pi <= 3.0 * e_rot, (e_pi, e_rot)


def test_pi_error_accumulates_and_is_no_output_offset():
    rotor, q0, pi0 = _setup()
    dt, _ = rigid_step(rotor, None, T_END)
    times = np.arange(SAMPLES + 1) * (T_END / SAMPLES)
    qr, pr = integrate_rigid_fast(rotor, None, q0, pi0, times, steps_per_period=FINE)
    _, pi_rms = _scales(rotor, qr, pr)
    errs = []
    for n in (1, int(round(T_END / dt))):
        t = np.array([0.0, n * dt])
        _, pi = integrate_rigid_fast(rotor, None, q0, pi0, t, steps_per_period=10.0)
        _, pf = integrate_rigid_fast(rotor, None, q0, pi0, t, steps_per_period=FINE)
        errs.append(np.max(np.linalg.norm(pi[:, -1] - pf[:, -1], axis=-1) / pi_rms))
    assert errs[0] < 0.1 * errs[1], errs
