"""One model, two engines: the table of what each engine has, the automatic choice, and the
symmetric top on the general engine against its own fast path (second route: the symmetric-top
engine on the same state; the same gas damping, shot noise and small-angle frequencies)."""

from pathlib import Path

import numpy as np
import pytest

import nanorotor
from nanorotor.config import ConfigError, parse_config
from nanorotor.engines import FEATURES, choose_engine, features_markdown
from nanorotor.rigid_system import RigidSystem
from nanorotor.system import System

DOCS = Path(__file__).parents[1] / "docs"

STATE = {"quaternion": [0.9, 0.1, 0.35, 0.2], "body_angular_velocity": [2e5, -1e5, 3e5]}
BASE = {
    "feedback": {"signal": "xi+eta", "strength": "1e9 s/m^2"},
    "trap": {"ellipticity": 0.3},
    "initial": STATE,
    "run": {"trajectories": 2, "duration": "200 us", "seed": 1},
    "output": {"sample_interval": "10 us", "variables": ["energy", "p_y", "p_z", "tip_z"]},
}
ELLIPSOID = {"shape": "ellipsoid", "semi_axes": ["150 nm", "90 nm", "60 nm"]}


def test_the_docs_hold_the_table_of_the_code():
    assert features_markdown() in (DOCS / "rigid_body.md").read_text()


def test_every_row_is_missing_from_exactly_one_engine():
    for f in FEATURES:
        assert f.symmetric != f.general, f.name
        assert f.why


@pytest.mark.parametrize(
    "data, engine",
    [
        ({}, "symmetric"),  # the paper's dumbbell
        (
            {
                "particle": {
                    "shape": "spheroid",
                    "semi_axis_long": 1.7e-7,
                    "semi_axis_short": 8.5e-8,
                }
            },
            "symmetric",
        ),
        ({"particle": ELLIPSOID}, "general"),
        ({"output": {"variables": ["energy", "quaternion", "mode_energy"]}}, "general"),
        ({"feedback": {"signal": "xi+eta+zeta", "strength": 1e8}}, "general"),
        ({"initial": {"quaternion": [1, 0, 0, 0]}}, "general"),  # axis along lab z
        ({"run": {"engine": "general"}}, "general"),
        ({"run": {"engine": "symmetric"}}, "symmetric"),
        ({"feedback": {"signal": "py", "strength": 1e8, "delay": "1 us"}}, "symmetric"),
        ({"particle": ELLIPSOID, "feedback": {"signal": "py", "delay": "1 us"}}, "general"),
        ({"run": {"step_rule": "any-state"}}, "general"),
    ],
)
def test_auto_takes_the_symmetric_fast_path_where_it_applies(data, engine):
    cfg = parse_config(data)
    assert choose_engine(cfg) == engine == cfg.engine
    want = RigidSystem if engine == "general" else System
    assert isinstance(cfg.system(), want)


def test_the_default_engine_stays_out_of_the_resolved_config():
    """Results files and checkpoints of today name the same resolved config."""
    assert "engine" not in parse_config({}).to_toml_dict()["run"]


@pytest.mark.parametrize(
    "data, words",
    [
        (
            {"particle": ELLIPSOID, "run": {"engine": "symmetric"}},
            ["run.engine = 'symmetric'", "not a symmetric top"],
        ),
        (
            {
                "run": {"engine": "general"},
                "trap": {"angular_frequency": 2e6},
                "noise": {"shot_noise": True},
            },
            ["run.engine = 'general'", "trap.angular_frequency with noise.shot_noise"],
        ),
    ],
)
def test_a_forced_engine_is_refused_with_the_reason(data, words):
    with pytest.raises(ConfigError) as err:
        parse_config(data)
    for w in words:
        assert w in str(err.value)


@pytest.mark.parametrize("extra", [{}, {"trap.angular_frequency": 2.19e6}], ids=["laser", "omega"])
@pytest.mark.parametrize("signal", ["xi+eta", "none"])
def test_a_symmetric_top_on_the_general_engine_follows_its_fast_path(extra, signal):
    """The same (hot, 7,500 K) state on both engines at 40 steps per period: energy within 1e-8
    (relative) and p_y, p_z, tip_z within 1e-8 over 0.2 ms (at the default steps each engine's
    own error at such a state is ~1e-6, docs/integrator.md: the engines converge to one
    solution)."""
    over = {**extra, "feedback.signal": signal, "run.steps_per_period": 40}
    a = nanorotor.simulate(BASE, {**over, "run.engine": "symmetric"}, progress=False)
    b = nanorotor.simulate(BASE, {**over, "run.engine": "general"}, progress=False)
    e = a["energy"].values
    assert np.all(e > 1.0)  # a real libration, not a state at rest
    assert np.max(np.abs(b["energy"].values - e) / e) < 1e-8
    for v in ("p_y", "p_z", "tip_z"):
        assert np.max(np.abs(b[v].values - a[v].values)) < 1e-8, v


LAB = {
    "delay": {"feedback.delay": "1.57 us", "feedback.strength": "1e8 s/m^2"},
    "detection noise": {"feedback.detection_noise": "1e3 1/s^2/Hz"},
    "delay and detection noise": {
        "feedback.delay": "1.57 us",
        "feedback.strength": "1e8 s/m^2",
        "feedback.detection_noise": "1e3 1/s^2/Hz",
    },
    "unclipped": {"feedback.clip_modulation": False, "feedback.strength": "3e10 s/m^2"},
}


@pytest.mark.parametrize("lab", list(LAB.values()), ids=list(LAB))
def test_the_lab_loop_is_the_same_on_both_engines(lab):
    """Delay, detection noise and unclipped modulation on a symmetric top: the general engine
    against the symmetric one, the same (hot) state and the same step (sampled every 1 us so
    that both engines' step rules give one dt at 40 steps per period), energy and p_y, p_z,
    tip_z within 1e-8 over 0.1 ms. Detection noise: both kernels draw it from the trajectory's
    stream at each step start, so the noisy runs agree too. (The strong unclipped case drives m
    below 0; the delayed loop heats, the 1e8 s/m^2 keeps it below the chaotic tumbling where
    the engines' roundings would part. A finite max_modulation is left out: the symmetric
    kernel clips the kick's mean modulation there, the general one switches exactly, and they
    differ by the former's error, 2 % in eps at 3e10 s/m^2.)"""
    from nanorotor.api import resolve_config
    from nanorotor.integrators.fast_rigid import rigid_step
    from nanorotor.integrators.step_rule import choose_step

    over = {**lab, "run.steps_per_period": 40, "output.sample_interval": "1 us"}
    over["run.duration"] = "100 us"
    sym = resolve_config(BASE, {**over, "run.engine": "symmetric"}).system()
    gen = resolve_config(BASE, {**over, "run.engine": "general"}).system()
    dt_sym = choose_step(sym.omega, 1e-6, 40)
    assert rigid_step(gen.rotor, gen.feedback, 1e-6, steps_per_period=40) == dt_sym
    a = nanorotor.simulate(BASE, {**over, "run.engine": "symmetric"}, progress=False)
    b = nanorotor.simulate(BASE, {**over, "run.engine": "general"}, progress=False)
    e = a["energy"].values
    assert np.max(np.abs(b["energy"].values - e) / e) < 1e-8
    for v in ("p_y", "p_z", "tip_z"):
        assert np.max(np.abs(b[v].values - a[v].values)) < 1e-8, v
    off = {"feedback.delay": 0.0, "feedback.detection_noise": 0.0, "feedback.clip_modulation": True}
    without = {**over, **{k: v for k, v in off.items() if k in lab}, "run.engine": "general"}
    c = nanorotor.simulate(BASE, without, progress=False)
    assert np.max(np.abs(c["energy"].values - e) / e) > 1e-3  # the feature acts


@pytest.mark.parametrize("detector, signal", [("pbs45", "py"), ("split", "pz")])
def test_the_detector_in_the_loop_is_the_same_on_both_engines(detector, signal):
    """feedback.detector on a dumbbell (linear polarisation, as the detectors need): the general
    engine's calibrated detector signal (feedback.rigid_detector, from the full tensor) against
    the symmetric engine's quadratic form, the same state and step: energy and p_y, p_z, tip_z
    within 1e-8 over 0.1 ms, and the detector's loop differs from the ideal signal's (the
    detector's q is n_x n_y only to first order)."""
    over = {
        "trap.ellipticity": 0.0,
        "feedback.signal": signal,
        "feedback.detector": detector,
        "feedback.strength": "1e10 s/m^2",
        "run.steps_per_period": 40,
        "output.sample_interval": "1 us",
        "run.duration": "100 us",
    }
    a = nanorotor.simulate(BASE, {**over, "run.engine": "symmetric"}, progress=False)
    b = nanorotor.simulate(BASE, {**over, "run.engine": "general"}, progress=False)
    e = a["energy"].values
    assert np.max(np.abs(b["energy"].values - e) / e) < 1e-8
    for v in ("p_y", "p_z", "tip_z"):
        assert np.max(np.abs(b[v].values - a[v].values)) < 1e-8, v
    ideal = {**over, "feedback.detector": "ideal", "run.engine": "general"}
    c = nanorotor.simulate(BASE, ideal, progress=False)
    assert np.max(np.abs(c["energy"].values - e) / e) > 1e-4


def test_the_general_system_of_a_symmetric_top_has_its_physics():
    """Small-angle frequencies, gas damping and shot-noise heating of the converted body equal
    the symmetric top's own formulas."""
    data = {
        "trap": {"ellipticity": 0.3},
        "environment": {"pressure": "1e-3 Torr"},
        "noise": {"shot_noise": True},
    }
    sym = parse_config(data).system()
    gen = parse_config({**data, "run": {"engine": "general"}}).system()
    assert isinstance(sym, System) and isinstance(gen, RigidSystem)
    w_x, w_y, w_z = gen.libration_frequencies
    assert w_x == pytest.approx(0.0, abs=1e-6 * sym.omega)  # the free spin about the axis
    assert sorted([w_y, w_z]) == pytest.approx(sorted([sym.omega_xi, sym.omega_eta]), rel=1e-12)
    g_perp, g_axial = sym.gas_damping
    assert gen.gas_damping == (g_perp, g_perp, g_axial)
    assert gen.shot_noise_heating_rate == pytest.approx(sym.shot_noise_heating_rate, rel=1e-10)


def test_omega_given_sets_the_field_of_the_general_engine():
    sym = parse_config({"trap": {"angular_frequency": 2.5e6}}).system()
    gen = parse_config({"trap": {"angular_frequency": 2.5e6}, "run": {"engine": "general"}})
    assert max(gen.system().libration_frequencies) == pytest.approx(sym.omega, rel=1e-12)


def test_quaternion_and_mode_energy_of_the_dumbbell():
    """Asked for, the dumbbell runs on the general engine. Its energy is the symmetric top's
    (the spin about the axis left out): at small angles the sum of the two librations' mode
    energies (lab y, z); the lab-x mode of the symmetric top is the free spin, whose energy the
    trap cannot change (constant in time)."""
    ds = nanorotor.simulate(
        {**BASE, "initial": None, "environment": {"temperature": 1.0}},
        {"output.variables": ["energy", "quaternion", "mode_energy"]},
        progress=False,
    )
    q = ds["quaternion"].values
    assert np.allclose(np.linalg.norm(q, axis=-1), 1.0, atol=1e-12)
    e, modes = ds["energy"].values, ds["mode_energy"].values
    # at 1 K the librations are ~5e-3 rad: the quadratic form is the energy up to the
    # anharmonic part, O(k_B T / K) ~ 3e-5 relative (measured 3e-5 .. 7e-5)
    assert np.allclose(modes[..., 1] + modes[..., 2], e, rtol=3e-4)
    spin = modes[..., 0]
    assert np.allclose(spin, spin[:, :1], rtol=1e-9)


EULER = {
    "alpha": 0.05,
    "beta": 1.52,
    "gamma": 0.3,
    "alpha_dot": 1e5,
    "beta_dot": -2e5,
    "omega3": 3e5,
}


def test_euler_angles_give_the_same_state_on_both_engines():
    """[initial] by Euler angles on the general engine (R = Rz Ry Rz and the body rates of
    Eqs. A7-A9) is the symmetric engine's state: equal at t = 0 to rounding, and the two runs
    agree to 1e-8 at 40 steps per period."""
    cfg = {**BASE, "initial": EULER}
    a, b = (
        nanorotor.simulate(cfg, {"run.engine": e, "run.steps_per_period": 40}, progress=False)
        for e in ("symmetric", "general")
    )
    for v in ("energy", "p_y", "p_z", "tip_z"):
        x, y = a[v].values, b[v].values
        scale = max(1.0, float(np.max(np.abs(x))))
        assert np.max(np.abs(y[:, 0] - x[:, 0])) < 1e-12 * scale, v
        assert np.max(np.abs(y - x)) < 1e-8 * scale, v


def test_a_general_body_takes_euler_angles():
    data = {"particle": ELLIPSOID, "initial": EULER, "run": {"trajectories": 1, "duration": "4 us"}}
    cfg = parse_config({**data, "output": {"sample_interval": "2 us"}})
    q, w = cfg.initial.orientation_and_rates()
    from nanorotor.models.rigid import rotation_matrix

    R = rotation_matrix(np.array(q))
    # the body z axis is the direction of the Euler angles (alpha, beta)
    a, b = EULER["alpha"], EULER["beta"]
    assert R[:, 2] == pytest.approx(
        [np.sin(b) * np.cos(a), np.sin(b) * np.sin(a), np.cos(b)], abs=1e-14
    )
    assert w[2] == EULER["omega3"]
    assert cfg.engine == "general"
