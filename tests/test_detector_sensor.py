"""The 45-degree PBS and split detectors as the measured loop's sensor (issue 23, item 1;
docs/feedback.md, "A detector as the sensor", Eq. F26).

Second routes: the shot-noise imprecision S_imp = hbar omega_L P / (eta slope^2) against photon
counting by Poisson draws; the detector's record y_k = f_k q(R) / c_k against the mode angle of
the ideal sensor computed in numpy (the kernel's definition, written out independently) at small
angles about every equilibrium; and in the kernel, the occupation under a detector-sensed loop
and under the ideal sensor with the same imprecision, each within 3 SE of the linear theory,
and the record's noise variance S_imp/dt.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from nanorotor import constants as sc
from nanorotor.config import parse_config
from nanorotor.control import linear
from nanorotor.detection import shot_noise_imprecision
from nanorotor.ensemble import initial_states, integrate_rigid_states
from nanorotor.feedback.rigid_detector import rigid_detector_signal
from nanorotor.integrators.fast_rigid import rigid_step
from nanorotor.models import rigid as rg

#: an asymmetric body in linear polarisation (the rotation about the field, lab x, is free)
ASYMMETRIC = {
    "particle": {
        "shape": "rigid",
        "mass": "2.06e-17 kg",
        "moments_of_inertia": [1.0e-31, 0.8e-31, 0.3e-31],
        "polarizability": [3.0e-32, 3.3e-32, 4.3e-32],
        "feedback_length": "85 nm",
    },
    "trap": {"field_amplitude": 1.4e7},
    "environment": {"rotational_damping": [2e-4, 2e-4, 2e-4]},
}
BODIES = {"dumbbell": {}, "asymmetric": ASYMMETRIC}
#: which lab axis each detector records, and the sign of its calibrated signal there
SEES = {"pbs45": ("z", 1.0), "split": ("y", -1.0)}
N_TRAJ = 1000


def _config(body, detector, *, imprecision=None, temperature=1e-4, duration=2e-3, **fb):
    data = {k: dict(v) for k, v in BODIES[body].items()}
    env = data.setdefault("environment", {})
    env.update(pressure=1e-6, temperature=temperature, gas_temperature=300.0)
    data["feedback"] = {
        "law": "cold-damping",
        "estimator": "kalman",
        "damping": "optimal",
        "detector": detector,
        **fb,
    }
    data["measurement"] = (
        {"efficiency": 0.1} if imprecision is None else {"imprecision": imprecision}
    )
    data["run"] = {"trajectories": N_TRAJ, "duration": duration, "seed": 11}
    data["output"] = {"sample_interval": 1e-5, "variables": ["occupation"]}
    return parse_config(data)


def test_shot_noise_imprecision_is_photon_counting():
    """Two ports counting Poisson photons at eta P_i/(hbar omega_L): the difference of the power
    estimates (hbar omega_L/eta) n_i/dt, divided by the slope, has the variance S_imp/dt of
    Eq. F26 (2e5 samples: the sample variance's relative SE is sqrt(2/N) = 0.3 %; 3 SE)."""
    rng = np.random.default_rng(3)
    wavelength, eta, slope, dt = 1550e-9, 0.3, 2e-5, 1e-9
    p_plus, p_minus = 0.25, 0.18  # W
    e_photon = sc.hbar * 2 * math.pi * sc.c / wavelength
    n = 200_000
    counts = [rng.poisson(eta * p * dt / e_photon, n) for p in (p_plus, p_minus)]
    theta = (counts[0] - counts[1]) * e_photon / (eta * dt) / slope
    expected = shot_noise_imprecision(p_plus + p_minus, slope, eta, wavelength) / dt
    assert abs(theta.var() / expected - 1) < 3 * math.sqrt(2 / n)


@pytest.mark.parametrize("bad", [{"efficiency": 0.0}, {"power": -1.0}, {"slope": 0.0}])
def test_shot_noise_imprecision_refuses_bad_input(bad):
    args = {"power": 0.4, "slope": 1e-5, "efficiency": 0.5, "wavelength": 1.55e-6} | bad
    with pytest.raises(ValueError, match=next(iter(bad))):
        shot_noise_imprecision(**args)


def _mode_angles(loop, R):
    """theta = M F_e phi of the kernel (nanorotor.integrators.loop_step.mode_angles) for a body
    whose free axis is lab x: the swing of axis x from its nearest equilibrium, in numpy."""
    assert loop.free_axis == 0
    Q = R @ np.array(loop.r0).T
    fx = np.where(Q[..., 0, 0] < 0, -1.0, 1.0)
    f = np.stack([fx, np.ones_like(fx), fx], axis=-1)
    swing = np.stack([np.zeros_like(fx), -Q[..., 2, 0] * fx, Q[..., 1, 0] * fx], axis=-1)
    return (swing * f) @ np.array(loop.angle_matrix).T, f


@pytest.mark.parametrize("body", sorted(BODIES))
@pytest.mark.parametrize("detector", sorted(SEES))
def test_detector_record_is_the_mode_angle_at_small_angles(body, detector):
    """The detector records the one mode it sees (pbs45: about lab z; split: about lab y, its
    calibrated signal q -> -theta_y), with sensitivity 1 by its calibration; y = f_k q / c_k
    equals the ideal sensor's mode angle theta_k to O(theta^2) about each of the four
    equilibria F_e R0 (random rotations of 1e-4 rad), and does not see the other mode."""
    loop = _config(body, detector).system().loop
    axis, sign = SEES[detector]
    k = "xyz".index(axis)
    gain = np.array(loop.sensor_gain)
    assert [a for a in "xyz" if gain["xyz".index(a)] != 0] == [axis]
    assert gain[k] == pytest.approx(sign, rel=1e-6)
    from scipy.spatial.transform import Rotation

    rng = np.random.default_rng(7)
    flips = [np.diag(f) for f in ([1, 1, 1], [1, -1, -1], [-1, 1, -1], [-1, -1, 1])]
    vec = rng.normal(size=(64, 3)) * 1e-4
    vec[:, 0] = 0.0  # the free rotation about x changes nothing
    R0 = np.array(loop.r0)
    R = np.stack([Rotation.from_rotvec(v).as_matrix() @ F @ R0 for v in vec for F in flips])
    theta, f = _mode_angles(loop, R)
    q, _ = rigid_detector_signal(R, np.array(loop.sensor_form))
    y = f[:, k] * q * gain[k]
    scale = np.abs(vec).max()
    np.testing.assert_allclose(y, theta[:, k], rtol=0, atol=5 * scale**2)
    assert np.max(np.abs(theta[:, k])) > 100 * 5 * scale**2  # the check is not vacuous


def _run(cfg, loop_out=False):
    s = cfg.system()
    times = cfg.sample_times()
    idx = np.arange(cfg.run.trajectories)
    out = np.empty((idx.size, times.size, 9)) if loop_out else None
    q, pi = integrate_rigid_states(cfg, s, initial_states(cfg, s, idx), times, 2, idx, loop_out=out)
    return s, q, pi, out


def _late_mean(x):
    per = x[:, x.shape[1] // 2 :].mean(axis=1)
    return per.mean(axis=0), per.std(axis=0, ddof=1) / math.sqrt(per.shape[0])


def _theory(cfg, axis):
    s = cfg.system()
    dt, _ = rigid_step(s.rotor, s.feedback, cfg.output.sample_interval, temperature=s.temperature)
    mode = next(m for m in s.loop.modes if m.axis == axis)
    est, gain = s.loop.design(mode, dt)
    return linear.steady_state(mode.model(dt), est, gain).occupation, mode, dt


@pytest.mark.parametrize(("body", "detector"), [("asymmetric", "pbs45"), ("dumbbell", "split")])
def test_detector_loop_and_ideal_sensor_agree_with_the_theory(body, detector):
    """Cold damping at its optimum on the mode a detector records (eta = 0.1): the simulated
    steady occupation (1,000 trajectories, 2 ms, the last 1 ms averaged, from the thermal state
    at the predicted occupation) within 3 SE of the linear theory with the detector's S_imp,
    and so is the ideal sensor's given that S_imp as measurement.imprecision; on the
    asymmetric body also the record's noise, y - theta, has the variance S_imp / dt (3 SE)."""
    from nanorotor.modes import occupation

    axis, _ = SEES[detector]
    k = "xyz".index(axis)
    n_th, mode, dt = _theory(_config(body, detector), axis)
    temperature = (n_th + 0.5) * sc.hbar * mode.frequency / sc.k
    imp = [float(mode.imprecision)] * 3  # the modes outside the loop are only recorded
    routes = {
        "detector": _config(body, detector, temperature=temperature, modes=[axis]),
        "ideal": _config(body, "ideal", temperature=temperature, imprecision=imp, modes=[axis]),
    }
    for name, cfg in routes.items():
        assert _theory(cfg, axis)[0] == pytest.approx(n_th, rel=1e-9), name
        want_record = name == "detector" and body == "asymmetric"
        s, q, pi, out = _run(cfg, loop_out=want_record)
        mean, se = _late_mean(occupation(s.rotor, q, pi))
        assert abs(mean[k] - n_th) < 3 * se[k], (name, mean[k], se[k], n_th)
        if want_record:
            theta, _ = _mode_angles(s.loop, rg.rotation_matrix(q))
            err2 = (out[..., k] - theta[..., k]) ** 2
            m2, se2 = _late_mean(err2)
            assert abs(m2 - mode.imprecision / dt) < 3 * se2, (m2, se2, mode.imprecision / dt)
            other = "y" if axis == "z" else "z"
            assert np.all(np.isnan(out[..., "xyz".index(other)]))  # the detector misses it


def test_a_detector_sensor_is_far_from_the_quantum_limit_on_the_paper_dumbbell():
    """The forward detectors read a phase quadrature through its small amplitude part (the
    offset z_d): their S_imp at eta is above the quantum limit hbar^2/(4 eta S_ba) of the same
    mode, by the factors docs/feedback.md quotes (pbs45 ~3.8e3, split ~2.5e5 at 1e-6 Pa)."""
    ratios = {}
    for detector, (axis, _) in SEES.items():
        loop = _config("dumbbell", detector).system().loop
        mode = next(m for m in loop.modes if m.axis == axis)
        limit = linear.imprecision_at_efficiency(mode.backaction, 0.1)
        ratios[detector] = mode.imprecision / limit
    assert 3.0e3 < ratios["pbs45"] < 4.5e3, ratios
    assert ratios["split"] > 10 * ratios["pbs45"], ratios


def _parametric_z_energy(detector: str, record: dict) -> np.ndarray:
    """Mode z's energy (K) at 1 ms of parametric feedback on the record (signal py, 1e10)."""
    data = {
        "environment": {"pressure": 1e-6, "temperature": 1.0, "gas_temperature": 300.0},
        "feedback": {"signal": "py", "strength": 1e10, "detector": detector, "estimator": "kalman"},
        "measurement": record,
        "run": {"trajectories": 300, "duration": 1e-3, "seed": 3, "steps_per_period": 40},
        "output": {"sample_interval": 1e-4, "variables": ["mode_energy"]},
    }
    s, q, pi, _ = _run(parse_config(data))
    return rg.mode_energies(s.rotor, q[:, -1:], pi[:, -1:])[:, 0, 2]


def test_parametric_feedback_on_a_detector_record_is_that_of_the_ideal_sensor():
    """Parametric feedback on the pbs45 record at eta = 1 (the modulation's q q' from the
    Kalman estimate of mode z, the one the detector sees) and on the ideal sensor's record with
    the detector's S_imp: mode z's mean energy at 1 ms agrees within 3 combined SE (300
    trajectories each, independent noise)."""
    cfg = parse_config(
        {
            "feedback": {
                "signal": "py",
                "strength": 1e10,
                "detector": "pbs45",
                "estimator": "kalman",
            },
            "measurement": {"efficiency": 1.0},
        }
    )
    s_imp = next(m for m in cfg.system().loop.modes if m.axis == "z").imprecision
    a = _parametric_z_energy("pbs45", {"efficiency": 1.0})
    b = _parametric_z_energy("ideal", {"imprecision": [s_imp] * 3})
    se = math.hypot(a.std(ddof=1) / math.sqrt(a.size), b.std(ddof=1) / math.sqrt(b.size))
    assert abs(a.mean() - b.mean()) < 3 * se, (a.mean(), b.mean(), se)
