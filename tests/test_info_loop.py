"""``nanorotor info`` of a measured loop (issue 23; docs/modes.md, docs/feedback.md): per mode
``measurement_rate``, ``occupation_theory`` and ``occupation_minimum``, each equal to the linear
theory (nanorotor.control.linear) computed directly from the mode's own numbers, and checked by
a second route -- Gamma_meas = eta Gamma_ba at the quantum limit (Eq. F8) and the closed-form
weak-measurement estimates (Eqs. F22-F24) within their stated tolerances; and the bad input of
the loop's keys refused at the command line, exit 2, naming the key."""

from __future__ import annotations

import json
import math

import pytest
from typer.testing import CliRunner

from nanorotor import modes
from nanorotor.cli import app
from nanorotor.config import parse_config
from nanorotor.control import linear as cl
from nanorotor.integrators.fast_rigid import rigid_step

#: the paper's dumbbell at 1e-6 Pa (linear polarisation: lab x free, y and z confined)
DUMBBELL = {"environment": {"pressure": 1e-6}}
#: the asymmetric example body (three confined modes; a body given by its tensors: no gas)
ASYMMETRIC = {
    "particle": {
        "shape": "rigid",
        "mass": "2.06e-17 kg",
        "moments_of_inertia": [1.0e-31, 0.8e-31, 0.3e-31],
        "polarizability": [3.0e-32, 3.3e-32, 4.3e-32],
        "feedback_length": "85 nm",
    },
    "trap": {"field_amplitude": 1.4e7, "ellipticity": 0.39},
}
ETA = 0.1
COLD = {"law": "cold-damping", "estimator": "kalman", "damping": 2.6e3}


def _cfg(body: dict, feedback: dict | None = None, measurement: dict | None = None, **extra):
    data = {k: dict(v) for k, v in body.items()}
    if feedback is not None:
        data["feedback"] = feedback
        data["measurement"] = measurement or {"efficiency": ETA}
    for k, v in extra.items():
        data.setdefault(k, {}).update(v)
    return data


def _raw(body: dict, **sections):
    """``body`` with ``sections`` as given (no [measurement] added)."""
    return {**{k: dict(v) for k, v in body.items()}, **sections}


def _toml(data: dict) -> str:
    lines = []
    for section, table in data.items():
        lines.append(f"[{section}]")
        lines += [f"{k} = {json.dumps(v)}" for k, v in table.items()]
    return "\n".join(lines) + "\n"


def _info(tmp_path, data: dict, *flags: str):
    path = tmp_path / "c.toml"
    path.write_text(_toml(data))
    # a wide terminal: the text table's headers unbroken
    return CliRunner().invoke(app, ["info", *flags, str(path)], env={"COLUMNS": "240"})


def _direct(data: dict):
    """Per confined mode: (Mode without a loop, its ModeModel rebuilt from the mode's own
    numbers by ModeModel.quantum_limited at the kernel's step, the step): the linear theory
    computed directly, not through the loop."""
    cfg = parse_config(data)
    s = cfg.system()
    dt, _ = rigid_step(s.rotor, s.feedback, cfg.output.sample_interval, temperature=s.temperature)
    free = modes.confined_modes(s)  # Mode's own fields (the loop's are filled by measured_modes)
    out = []
    for m in free:
        model = cl.ModeModel.quantum_limited(
            m.frequency, m.moment, m.damping_rate, s.gas_temperature, m.backaction_rate, ETA, dt
        )
        out.append((m, model))
    return out, dt


CASES = {
    "dumbbell-cold-2.6e3": _cfg(DUMBBELL, COLD),
    "dumbbell-cold-optimal": _cfg(DUMBBELL, {"law": "cold-damping", "estimator": "kalman"}),
    "dumbbell-lqg": _cfg(DUMBBELL, {"law": "lqg", "estimator": "kalman"}),
    "dumbbell-bandpass": _cfg(DUMBBELL, {**COLD, "estimator": "bandpass"}),
    "asymmetric-lqg": _cfg(ASYMMETRIC, {"law": "lqg", "estimator": "kalman"}),
    "asymmetric-cold-z": _cfg(ASYMMETRIC, {**COLD, "modes": ["z"]}),
}


@pytest.mark.parametrize("name", sorted(CASES))
def test_info_loop_fields_are_the_linear_theory(tmp_path, name):
    """info --json: measurement_rate = theta_zpf^2/(4 S_imp), occupation_theory = steady_state
    of the configured law and estimator (its gain: the configured one, or the optimum),
    occupation_minimum = linear.occupation_minimum, all from ModeModel.quantum_limited of the
    mode's frequency, moment, gas damping and backaction rate at the kernel's step (1e-9; the
    two builds of D_th differ by rounding: Gamma_th hbar omega J against J Gamma k_B T). A mode
    the law does not act on (the asymmetric body's x and y under modes = ["z"]) has no
    occupation_theory without gas (it heats without bound)."""
    data = CASES[name]
    res = _info(tmp_path, data, "--json")
    assert res.exit_code == 0, res.output
    entry = json.loads(res.output)["modes"]
    got = {m["axis"]: m for m in entry["value"]}
    fb = data["feedback"]
    direct, dt = _direct(data)
    assert modes.loop_sample_time(parse_config(data), parse_config(data).system()) == dt
    assert [m.axis for m, _ in direct] == [m["axis"] for m in entry["value"]]
    for m, model in direct:
        g = got[m.axis]
        assert g["measurement_rate"] == pytest.approx(model.measurement_rate, rel=1e-9)
        # second route (Eq. F8): Gamma_meas = eta Gamma_ba at the quantum limit
        assert g["measurement_rate"] == pytest.approx(ETA * m.backaction_rate, rel=1e-12)
        assert g["occupation_minimum"] == pytest.approx(cl.occupation_minimum(model), rel=1e-9)
        acts = fb.get("modes") is None or m.axis in fb["modes"]
        if not acts:
            assert g["occupation_theory"] is None
            continue
        est = cl.kalman(model) if fb["estimator"] == "kalman" else cl.bandpass(model)
        if fb["law"] == "lqg":
            L = cl.lqr_gain(model, cl.optimal_control_cost(model))
        else:
            gamma = fb.get("damping") or cl.optimal_damping(model, fb["estimator"])
            L = cl.cold_damping_gain(model, gamma)
        n = cl.steady_state(model, est, L).occupation
        assert g["occupation_theory"] == pytest.approx(n, rel=1e-9)
        assert g["occupation_theory"] >= g["occupation_minimum"] * (1 - 1e-9)
        if fb["law"] == "lqg":  # occupation_minimum is the LQG value (Eq. F24)
            assert g["occupation_theory"] == pytest.approx(g["occupation_minimum"], rel=1e-9)


@pytest.mark.parametrize("body", [DUMBBELL, ASYMMETRIC], ids=["dumbbell", "asymmetric"])
def test_info_loop_minimum_is_the_weak_measurement_limit(tmp_path, body):
    """The second route of the occupations, the closed forms of the weak-measurement limit
    (docs/feedback.md; Gamma_meas, Gamma_tot << omega holds: Gamma_tot/omega ~ 1e-3):
    n_cond = (sqrt(Gamma_tot/Gamma_meas) - 1)/2 (F22), LQG at its optimum n_cond +
    Gamma_tot/omega (F24) and cold damping on the Kalman estimate at its optimum n_cond +
    sqrt(2) Gamma_tot/omega (F23), within their stated 0.05 Gamma_tot/omega at 200 samples per
    period (run.steps_per_period = 200). At the step rule's ~10 samples per period the same
    forms hold to 0.5 Gamma_tot/omega (measured 1.10-1.28 Gamma_tot/omega for LQG, 1.3-1.37
    for cold damping: the O(Gamma_meas dt) artefact of point sampling, F22), i.e. to ~1e-3
    phonons."""
    for spp, tol in ((200, 0.05), (None, 0.5)):
        extra = {} if spp is None else {"run": {"steps_per_period": spp}}
        for fb, excess in (
            ({"law": "lqg", "estimator": "kalman"}, 1.0),
            ({"law": "cold-damping", "estimator": "kalman"}, math.sqrt(2)),
        ):
            data = _cfg(body, fb, **extra)
            res = _info(tmp_path, data, "--json")
            assert res.exit_code == 0, res.output
            cfg = parse_config(data)
            free = {m.axis: m for m in modes.confined_modes(cfg.system())}
            for g in json.loads(res.output)["modes"]["value"]:
                m = free[g["axis"]]
                G = m.thermal_rate + m.backaction_rate  # Gamma_tot (phonons/s)
                W = m.frequency
                n_cond = 0.5 * (math.sqrt(G / g["measurement_rate"]) - 1.0)
                assert G / W < 0.01
                assert abs(g["occupation_theory"] - n_cond - excess * G / W) < tol * G / W, (
                    spp,
                    fb,
                    g,
                )
                assert abs(g["occupation_minimum"] - n_cond - G / W) < tol * G / W, (spp, g)


def test_info_loop_mode_outside_the_law_with_gas_is_the_gas_equilibrium(tmp_path):
    """The dumbbell's y mode left alone (feedback.modes = ["z"]) under gas: occupation_theory
    is the estimator's loop at zero gain, the gas equilibrium heated by the backaction,
    Gamma_tot/Gamma - 1/2 (energy balance: d<E>/dt = -Gamma <E> + hbar omega Gamma_tot),
    within 1e-5 (the discrete Lyapunov equation at a spectral radius 1 - Gamma dt/2 ~ 1 - 5e-12);
    reached in ~1/Gamma (hours at 1e-6 Pa)."""
    data = _cfg(DUMBBELL, {**COLD, "modes": ["z"]})
    res = _info(tmp_path, data, "--json")
    assert res.exit_code == 0, res.output
    got = {m["axis"]: m for m in json.loads(res.output)["modes"]["value"]}
    free = {m.axis: m for m in modes.confined_modes(parse_config(data).system())}
    m = free["y"]
    want = (m.thermal_rate + m.backaction_rate) / m.damping_rate - 0.5
    assert got["y"]["occupation_theory"] == pytest.approx(want, rel=1e-5)
    assert got["z"]["occupation_theory"] < 3


def test_info_without_measurement_has_null_loop_fields_and_no_columns(tmp_path):
    """No [measurement]: the three fields are null in --json, and the text table leaves their
    columns out; with one, the text table shows them."""
    res = _info(tmp_path, DUMBBELL, "--json")
    assert res.exit_code == 0, res.output
    for m in json.loads(res.output)["modes"]["value"]:
        assert m["measurement_rate"] is None
        assert m["occupation_theory"] is None and m["occupation_minimum"] is None
    text = _info(tmp_path, DUMBBELL)
    assert text.exit_code == 0 and "minimum" not in text.output
    text = _info(tmp_path, CASES["dumbbell-cold-2.6e3"])
    assert text.exit_code == 0, text.output
    for word in ("theory", "minimum"):  # a narrow console (80 columns) wraps the headers
        assert word in text.output


# --------------------------------------------------------------------------------------------
# bad input of the measured loop's keys: exit 2, naming the key
# --------------------------------------------------------------------------------------------

LOOP_BAD = {
    "eta-0": (_cfg(DUMBBELL, COLD, {"efficiency": 0}), ["measurement.efficiency", "0"]),
    "eta-1.5": (_cfg(DUMBBELL, COLD, {"efficiency": 1.5}), ["measurement.efficiency", "1.5"]),
    "eta-negative": (
        _cfg(DUMBBELL, COLD, {"efficiency": -0.1}),
        ["measurement.efficiency", "-0.1"],
    ),
    "imprecision-0": (
        _cfg(DUMBBELL, COLD, {"imprecision": 0.0}),
        ["measurement.imprecision", "0"],
    ),
    "imprecision-negative": (
        _cfg(DUMBBELL, COLD, {"imprecision": -1e-20}),
        ["measurement.imprecision", "-1e-20"],
    ),
    "efficiency-and-imprecision": (
        _cfg(DUMBBELL, COLD, {"efficiency": 0.1, "imprecision": 1e-20}),
        ["[measurement]", "efficiency", "imprecision"],
    ),
    "estimator-without-linear-law": (
        _raw(DUMBBELL, feedback={"estimator": "kalman"}),
        ["feedback.estimator", "kalman", "feedback.law"],
    ),
    "linear-law-without-measurement": (
        _raw(DUMBBELL, feedback=COLD),
        ["feedback.law", "cold-damping", "[measurement]"],
    ),
    "lqg-with-bandpass": (
        _cfg(DUMBBELL, {"law": "lqg", "estimator": "bandpass"}),
        ["feedback.law", "lqg", "feedback.estimator", "kalman", "bandpass"],
    ),
    "modes-free-axis": (
        _cfg(DUMBBELL, {**COLD, "modes": ["x"]}),
        ["feedback.modes", "x", "free"],
    ),
    "polarization-about-y": (
        _cfg(DUMBBELL, {**COLD, "modes": ["y"], "actuator": "polarization"}),
        ["feedback.actuator", "polarization", "feedback.modes", "z"],
    ),
    "record-without-measurement": (
        _raw(DUMBBELL, output={"variables": ["energy", "record"]}),
        ["output.variables", "record", "[measurement]"],
    ),
    "detector-with-imprecision": (
        _cfg(DUMBBELL, {**COLD, "detector": "pbs45"}, {"imprecision": 1e-20}),
        ["measurement.imprecision", "pbs45", "shot noise", "measurement.efficiency"],
    ),
    "detector-mode-it-does-not-see": (
        _cfg(DUMBBELL, {**COLD, "detector": "pbs45", "modes": ["y"]}),
        ["feedback.modes", "pbs45", "lab y", "lab z"],
    ),
    "detection-noise-with-linear-law": (
        _cfg(DUMBBELL, {**COLD, "detection_noise": 1e-12}),
        ["detection_noise", "cold-damping", "[measurement]"],
    ),
    "estimate-without-measurement": (
        _raw(DUMBBELL, output={"variables": ["estimate"]}),
        ["output.variables", "estimate", "[measurement]"],
    ),
}


@pytest.mark.parametrize("command", ["run", "info"])
@pytest.mark.parametrize("name", sorted(LOOP_BAD))
def test_bad_loop_input_is_refused_naming_the_key(tmp_path, command, name):
    """Each bad loop config: exit 2, one 'error:' line, no traceback, the key (and where it
    applies the value and what is allowed) named; nothing written."""
    data, words = LOOP_BAD[name]
    path = tmp_path / "c.toml"
    path.write_text(_toml(data))
    before = {p.name for p in tmp_path.iterdir()}
    args = [command, str(path)]
    if command == "run":
        args += ["-o", str(tmp_path / "r.nc"), "-q"]
    res = CliRunner().invoke(app, args)
    text = " ".join(res.output.split())
    assert res.exit_code == 2, (res.exit_code, text)
    assert res.exception is None or isinstance(res.exception, SystemExit), text
    assert "Traceback" not in text and text.count("error:") == 1, text
    for w in words:
        assert w in text, (w, text)
    assert {p.name for p in tmp_path.iterdir()} == before


@pytest.mark.parametrize(
    "data",
    [{"run": {"engine": "general"}}, CASES["dumbbell-lqg"]],
    ids=["run.engine", "measurement"],
)
def test_info_of_a_symmetric_top_on_the_general_engine(tmp_path, data):
    """A symmetric top that runs on the general engine (run.engine = "general", or a
    [measurement]) still has the top's derived quantities (from its symmetric System), plus the
    general engine's step, the step a run takes (it raised 'too many values to unpack')."""
    res = _info(tmp_path, data, "--json")
    assert res.exit_code == 0, res.output
    q = json.loads(res.output)
    cfg = parse_config(data)
    dt = modes.loop_sample_time(cfg, cfg.system())
    assert q["time step (general engine)"]["value"] == dt
    assert q["omega_eta"]["unit"] == "rad/s" and len(q["modes"]["value"]) == 2
