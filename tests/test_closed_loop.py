"""The measured loop in the kernel against its linear theory (issue 23; docs/feedback.md).

Second route for every claim: nanorotor.control.linear's closed-loop Lyapunov steady state of
each mode (the exact discretisation of the sampled loop at the kernel's step), against the full
nonlinear rigid-body simulation with thermal gas noise, photon-recoil backaction and the
quantum-limited imprecision. Statistic: per trajectory the time average of the occupation over
the second half of the run; the mean over trajectories and its standard error (trajectories are
independent); the runs start from thermal states near the predicted steady state. Assertions at
3 SE (plus the theory's own O(phi^2) anharmonic and splitting error, far below the SE here).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from nanorotor import constants as sc
from nanorotor.config import parse_config
from nanorotor.control import linear
from nanorotor.ensemble import initial_states, integrate_rigid_states
from nanorotor.integrators.fast_rigid import rigid_step
from nanorotor.models import rigid as rg

N_TRAJ = 1000
PRESSURE = 1e-6  # Pa: thermal and backaction heating both present

ASYMMETRIC = {
    "particle": {
        "shape": "rigid",
        "mass": "2.06e-17 kg",
        "moments_of_inertia": [1.0e-31, 0.8e-31, 0.3e-31],
        "polarizability": [3.0e-32, 3.3e-32, 4.3e-32],
        "feedback_length": "85 nm",
    },
    "trap": {"field_amplitude": 1.4e7, "ellipticity": 0.39},
    "environment": {"rotational_damping": [2e-4, 2e-4, 2e-4]},
}


def _config(body: str, eta: float, law: dict, temperature: float, duration: float):
    base = {} if body == "dumbbell" else {k: dict(v) for k, v in ASYMMETRIC.items()}
    env = base.setdefault("environment", {})
    env.update(pressure=PRESSURE, temperature=temperature, gas_temperature=300.0)
    base["measurement"] = {"efficiency": eta}
    base["feedback"] = {"estimator": "kalman", **law}
    base["run"] = {"trajectories": N_TRAJ, "duration": duration, "seed": 5}
    base["output"] = {"sample_interval": 1e-5, "variables": ["occupation"]}
    return parse_config(base)


def _theory(cfg):
    """{axis: occupation} of the linear theory at the kernel's step, and that step."""
    s = cfg.system()
    dt, _ = rigid_step(s.rotor, s.feedback, cfg.output.sample_interval, temperature=s.temperature)
    out = {}
    for m in s.loop.modes:
        est, gain = s.loop.design(m, dt)
        out[m.axis] = linear.steady_state(m.model(dt), est, gain).occupation
    return out, dt


def _run(cfg, loop=False):
    s = cfg.system()
    times = cfg.sample_times()
    idx = np.arange(cfg.run.trajectories)
    states = initial_states(cfg, s, idx)
    out = np.empty((idx.size, times.size, 9)) if loop else None
    q, pi = integrate_rigid_states(cfg, s, states, times, 2, idx, loop_out=out)
    return s, q, pi, out


def _late_mean(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Mean over trajectories of each trajectory's average over the second half, and its SE."""
    per = x[:, x.shape[1] // 2 :].mean(axis=1)
    return per.mean(axis=0), per.std(axis=0, ddof=1) / math.sqrt(per.shape[0])


def _start_temperature(theory: dict, cfg) -> float:
    """The temperature whose thermal state holds the largest predicted occupation."""
    s = cfg.system()
    w = {m.axis: m.frequency for m in s.loop.modes}
    return max((n + 0.5) * sc.hbar * w[a] / sc.k for a, n in theory.items())


CASES = [
    ("dumbbell", 0.005, {"law": "cold-damping", "damping": "optimal"}),
    ("dumbbell", 0.1, {"law": "cold-damping", "damping": 2.6e3}),
    ("dumbbell", 1.0, {"law": "cold-damping", "damping": 1e5}),
    ("dumbbell", 0.005, {"law": "lqg", "control_cost": "optimal"}),
    ("dumbbell", 0.1, {"law": "lqg", "control_cost": 1e-2}),
    ("dumbbell", 1.0, {"law": "lqg", "control_cost": "optimal"}),
    ("asymmetric", 0.005, {"law": "cold-damping", "damping": 3e3}),
    ("asymmetric", 0.1, {"law": "cold-damping", "damping": "optimal"}),
    ("asymmetric", 1.0, {"law": "lqg", "control_cost": "optimal"}),
    ("asymmetric", 0.1, {"law": "lqg", "control_cost": 1e-2}),
]


@pytest.mark.parametrize(("body", "eta", "law"), CASES)
def test_steady_occupation_matches_the_linear_theory(body, eta, law):
    """Each mode's simulated steady occupation within 3 SE of the closed-loop theory (1,000
    trajectories, 3 ms, the last 1.5 ms averaged; 6 ms at eta = 0.005, whose estimator-limited
    loop relaxes over ~1.5 ms), for cold damping and LQG on the Kalman
    estimate at eta = 0.005, 0.1 and 1, on the paper's dumbbell (two librations, the free spin
    about the field) and an asymmetric body (three)."""
    duration = 6e-3 if eta < 0.01 else 3e-3
    probe = _config(body, eta, law, 1e-4, duration)
    theory, _ = _theory(probe)
    cfg = _config(body, eta, law, _start_temperature(theory, probe), duration)
    s, q, pi, _ = _run(cfg)
    from nanorotor.modes import occupation

    occ = occupation(s.rotor, q, pi)
    mean, se = _late_mean(occ)
    for k, axis in enumerate("xyz"):
        if axis not in theory:
            assert np.all(np.isnan(occ[..., k]))  # the free axis has no phonons
            continue
        z = (mean[k] - theory[axis]) / se[k]
        assert abs(z) < 3.0, (axis, mean[k], se[k], theory[axis])


def _true_modes(s, q, pi):
    """theta and theta' of the modes from the states (the kernel's definition, numpy route) of a
    body without a free axis (a free axis takes the swing and the flip by the sign of Q_kk in
    the kernel; not done here): phi of the nearest equilibrium F_e R0 (sine form), mapped to
    R0, theta = M phi; theta' = M F_e (R Omega)."""
    assert s.loop.free_axis < 0, "the numpy route here is for bodies without a free axis"
    loop = s.loop
    R = rg.rotation_matrix(q)
    R0 = np.array(loop.r0)
    M = np.array(loop.angle_matrix)
    Q = R @ R0.T
    flips = np.array([[1, 1, 1], [1, -1, -1], [-1, 1, -1], [-1, -1, 1]], dtype=float)
    tr = np.einsum("...i,ei->...e", np.diagonal(Q, axis1=-2, axis2=-1), flips)
    f = flips[np.argmax(tr, axis=-1)]
    Qe = Q * f[..., None, :]
    phi = 0.5 * np.stack(
        [
            Qe[..., 2, 1] - Qe[..., 1, 2],
            Qe[..., 0, 2] - Qe[..., 2, 0],
            Qe[..., 1, 0] - Qe[..., 0, 1],
        ],
        axis=-1,
    )
    om = np.einsum("...ij,...j->...i", R, pi / s.rotor.inertia)
    return (phi * f) @ M.T, (om * f) @ M.T


def test_estimation_error_matches_the_riccati_covariance():
    """theta - theta_hat and theta' - theta'_hat of the in-loop Kalman filter (the ``estimate``
    and ``estimate_rate`` outputs) have the filtered covariance of the Riccati equation, within
    3 SE, on the asymmetric body at eta = 0.1 under cold damping; and the ``record`` minus the
    true angle has the imprecision's variance S_imp/dt."""
    law = {"law": "cold-damping", "damping": 2e4}
    probe = _config("asymmetric", 0.1, law, 1e-4, 2e-3)
    theory, dt = _theory(probe)
    cfg = _config("asymmetric", 0.1, law, _start_temperature(theory, probe), 2e-3)
    cfg = cfg.model_copy(
        update={"output": cfg.output.model_copy(update={"variables": ["record", "estimate"]})}
    )
    s, q, pi, out = _run(cfg, loop=True)
    theta, rate = _true_modes(s, q, pi)
    for mode in s.loop.modes:
        j = "xyz".index(mode.axis)
        est, gain = s.loop.design(mode, dt)
        ss = linear.steady_state(mode.model(dt), est, gain)
        for col, true, var in (
            (3 + j, theta[..., j], ss.error_covariance[0, 0]),
            (6 + j, rate[..., j], ss.error_covariance[1, 1]),
            (j, theta[..., j], mode.imprecision / dt),
        ):
            err2 = (out[..., col] - true) ** 2
            mean, se = _late_mean(err2)
            assert abs(mean - var) < 3.0 * se, (mode.axis, col, mean, se, var)


def test_lqg_cools_at_least_as_well_as_cold_damping():
    """At equal eta (0.005, 0.1, 1), both at their optimal gains, LQG's theory occupation is at
    most cold damping's, on both bodies (the simulation's agreement with the theory is the test
    above)."""
    for body in ("dumbbell", "asymmetric"):
        for eta in (0.005, 0.1, 1.0):
            cd, _ = _theory(
                _config(body, eta, {"law": "cold-damping", "damping": "optimal"}, 1e-4, 1e-3)
            )
            lq, _ = _theory(
                _config(body, eta, {"law": "lqg", "control_cost": "optimal"}, 1e-4, 1e-3)
            )
            for axis in cd:
                assert lq[axis] <= cd[axis] * (1 + 1e-9), (body, eta, axis)


def test_loop_results_do_not_depend_on_chunks_or_workers():
    """The same seed gives the same record, estimate and occupation bitwise whichever
    trajectories run together and on how many threads (per-lane random streams; the Kalman
    gain's recursion is the same for every block)."""
    from nanorotor.ensemble import trajectory_observables

    cfg = _config("asymmetric", 0.1, {"law": "lqg", "control_cost": 1e-2}, 1e-4, 2e-4)
    cfg = cfg.model_copy(
        update={
            "output": cfg.output.model_copy(
                update={"variables": ["occupation", "record", "estimate", "estimate_rate"]}
            )
        }
    )
    whole = trajectory_observables(cfg, np.arange(40), workers=2)
    part = trajectory_observables(cfg, np.arange(33, 37), workers=1)
    for name in ("occupation", "record", "estimate", "estimate_rate"):
        assert np.array_equal(whole[name][33:37], part[name], equal_nan=True), name


def _parametric(record: dict | None, eta_temperature: float = 1.0, delay: float = 0.0):
    base = {k: dict(v) for k, v in ASYMMETRIC.items()}
    base["environment"].update(
        pressure=PRESSURE, temperature=eta_temperature, gas_temperature=300.0
    )
    base["feedback"] = {"signal": "xi+eta+zeta", "strength": 1e11, "delay": delay}
    base["run"] = {"trajectories": 300, "duration": 1e-3, "seed": 3, "steps_per_period": 40}
    base["output"] = {"sample_interval": 1e-5, "variables": ["mode_energy"]}
    if record is None:
        base["noise"] = {"shot_noise": True}
    else:
        base["measurement"] = record
        base["feedback"]["estimator"] = "kalman"
    cfg = parse_config(base)
    s, q, pi, _ = _run(cfg)
    return rg.mode_energies(s.rotor, q, pi).sum(axis=-1)  # (trajectory, time) K


def test_parametric_feedback_on_a_perfect_record_is_the_ideal_loop():
    """Parametric feedback on the record (the Kalman estimate's q q', the filter's prediction
    following the applied modulation; deep modulation, chi R_f^2 q q' ~ 0.4 at the start) with
    a vanishing imprecision cools as the ideal signal does, at 40 loop samples per period: the
    paired difference of the ensemble-mean mode energy below 3 % of it at every 0.1 ms over 1 ms
    (measured 0.6 %, 0.8 %; at 10 samples per period the hold of m over a sample costs 16 % at
    0.2 ms: docs/feedback.md). At eta = 1 it cools to within 10 % of the ideal loop at 1 ms and
    not below it (the imprecision heats)."""
    ideal = _parametric(None)
    perfect = _parametric({"imprecision": 1e-30})
    for i in range(10, ideal.shape[1], 10):
        assert abs(perfect[:, i].mean() - ideal[:, i].mean()) < 0.03 * ideal[:, i].mean(), i
    quantum = _parametric({"efficiency": 1.0})
    a, b = ideal[:, -1].mean(), quantum[:, -1].mean()
    assert a * (1 - 0.03) < b < 1.1 * a, (a, b)


def test_delayed_parametric_feedback_on_a_perfect_record_is_the_delayed_ideal_loop():
    """feedback.delay on parametric feedback on the record: the modulation applies the
    estimate's q q' of d = 3 loop samples before (40 per period), held over a sample, so on a
    vanishing imprecision it is the ideal signal's lab delay (the interpolated history) of
    d + 1/2 steps: the paired difference of the ensemble-mean mode energy below 2 % of it at
    every 0.1 ms over 1 ms (measured <= 0.72 %), while the delay itself changes the energy by
    31-37 % (the undelayed ideal loop against the delayed one)."""
    base = {k: dict(v) for k, v in ASYMMETRIC.items()}
    base["environment"]["pressure"] = PRESSURE
    s = parse_config(base).system()
    dt, _ = rigid_step(s.rotor, s.feedback, 1e-5, steps_per_period=40)
    ideal = _parametric(None, delay=3.5 * dt)
    perfect = _parametric({"imprecision": 1e-30}, delay=3 * dt)
    undelayed = _parametric(None)
    for i in range(10, ideal.shape[1], 10):
        a, b, c = ideal[:, i].mean(), perfect[:, i].mean(), undelayed[:, i].mean()
        assert abs(b - a) < 0.02 * a, (i, a, b)
        assert abs(c - a) > 0.25 * a, (i, a, c)


def test_writing_the_record_changes_neither_the_states_nor_the_streams():
    """loop_out asks the kernel for one more measurement after the run; its draws are undone, so
    the samples and the returned random streams are those of a run without it (bitwise)."""
    from nanorotor.integrators.fast_rigid import integrate_rigid_fast
    from nanorotor.streams import noise_rng_states

    cfg = _config(
        "dumbbell", 0.1, {"law": "cold-damping", "damping": ["optimal", 3e3, 3e3]}, 1e-4, 1e-4
    )
    s = cfg.system()
    times = cfg.sample_times()
    q0, pi0 = initial_states(cfg, s, np.arange(5))
    out = []
    for loop_out in (None, np.empty((5, times.size, 9))):
        rng = noise_rng_states(1, np.arange(5))
        q, pi = integrate_rigid_fast(
            s.rotor, s.feedback, q0, pi0, times, noise=s.noise, rng_state=rng, loop=s.loop,
            loop_out=loop_out, temperature=s.temperature,
        )  # fmt: skip
        out.append((q, pi, rng))
    for a, b in zip(out[0], out[1], strict=True):
        assert np.array_equal(a, b)


def _delayed(delay: float, damping: float, temperature: float, duration: float, n: int):
    cfg = _config("dumbbell", 0.1, {"law": "cold-damping", "damping": damping}, 1e-4, duration)
    data = cfg.to_toml_dict()
    data["feedback"]["delay"] = delay
    data["environment"]["temperature"] = temperature
    data["run"]["trajectories"] = n
    return parse_config(data)


def test_a_delayed_loop_matches_its_theory_and_a_late_one_anti_damps():
    """feedback.delay on a linear law: the torque acts d loop samples (steps, dt = 0.3125 us
    here) after its estimate. At d = 1 the simulated occupation is within 3 SE of the delayed
    loop's theory (control.linear.delayed_occupation, itself checked against a Monte Carlo of
    the sampled loop in docs/feedback.md); at d = 3 (a lag of ~2.2 rad at omega) the theory has
    no steady state and the simulation anti-damps (the occupation grows >20x in 0.1 ms), while
    the same loop without delay cools -- an off-by-one in the kernel's buffer would break one
    of the three."""
    cfg = _delayed(3.2e-7, 1e5, 1e-4, 3e-3, N_TRAJ)
    theory, dt = _theory(cfg)
    assert cfg.system().loop.delay_steps(dt) == 1
    s = cfg.system()
    th = {m.axis: s.loop.occupation_theory(m, dt) for m in s.loop.modes}
    cfg = _delayed(3.2e-7, 1e5, _start_temperature(th, cfg), 3e-3, N_TRAJ)
    s, q, pi, _ = _run(cfg)
    from nanorotor.modes import occupation

    mean, se = _late_mean(occupation(s.rotor, q, pi))
    for k, axis in ((1, "y"), (2, "z")):
        assert abs(mean[k] - th[axis]) < 3.0 * se[k], (axis, mean[k], se[k], th[axis])
    late = _delayed(9.4e-7, 1e5, 1e-3, 1e-4, 50)
    assert late.system().loop.delay_steps(dt) == 3
    with pytest.raises(ValueError, match="unstable"):
        late.system().loop.occupation_theory(late.system().loop.modes[0], dt)
    for delay, grows in ((9.4e-7, True), (0.0, False)):
        s, q, pi, _ = _run(_delayed(delay, 1e5, 1e-3, 1e-4, 50))
        occ = occupation(s.rotor, q, pi)[..., 1:].mean(axis=(0, 2))
        assert (occ[-1] > 20 * occ[0]) == grows, (delay, occ[0], occ[-1])
