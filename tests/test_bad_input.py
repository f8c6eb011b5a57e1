"""Bad input at the command line: exit status 2, one message that names the key (or flag) and
the value, no traceback, and no file left behind -- for every command and for random
corruptions of a valid config (hypothesis)."""

from __future__ import annotations

import copy
import tomllib

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from typer.testing import CliRunner

from nanorotor.cli import app
from nanorotor.config import KEY_UNITS
from nanorotor.units import to_si

runner = CliRunner()

VALID = """
[feedback]
signal = "py"
strength = "1e7 s/m^2"
[run]
trajectories = 2
duration = "10 us"
seed = 1
[output]
sample_interval = "5 us"
variables = ["energy"]
"""


def _toml(data: dict) -> str:
    """A TOML writer for the shallow tables of these tests (strings, numbers, booleans and
    lists of them)."""

    def value(v):
        if isinstance(v, bool):
            return "true" if v else "false"
        if isinstance(v, str):
            return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
        if isinstance(v, list):
            return "[" + ", ".join(value(x) for x in v) + "]"
        return repr(v)

    lines = []
    for table, entries in data.items():
        lines.append(f"[{table}]")
        lines.extend(f"{k} = {value(v)}" for k, v in entries.items())
    return "\n".join(lines) + "\n"


def _invoke(tmp_path, args):
    res = runner.invoke(app, args)
    return res, " ".join(res.output.split())  # stdout and stderr, interleaved


def _files(tmp_path) -> set[str]:
    return {p.name for p in tmp_path.iterdir()}


def _assert_refused(res, text, *words):
    assert res.exit_code == 2, (res.exit_code, text)
    assert (
        "Traceback" not in text and res.exception is None or isinstance(res.exception, SystemExit)
    ), text
    assert text.count("error:") == 1, text
    for w in words:
        assert w in text, (w, text)


@pytest.mark.parametrize(
    "key,bad,words",
    [
        ("output.variables", ["energy", "speed"], ["output.variables", "speed"]),
        ("run.method", "rk45", ["run.method", "rk45"]),
        ("run.steps_per_period", -3, ["run.steps_per_period", "-3"]),
        ("run.chunk_size", 0, ["run.chunk_size", "0"]),
        ("particle.shape", "cube", ["particle.shape", "cube"]),
        ("environment.temperature", "-4 K", ["environment.temperature", "-4 K"]),
        ("run.integrator", "rk4", ["run.integrator", "rk4"]),
        ("trap.ellipticity", 0.8, ["trap.ellipticity", "0.8"]),
    ],
)
@pytest.mark.parametrize("command", ["run", "info"])
def test_bad_key_is_refused_naming_key_and_value(tmp_path, command, key, bad, words):
    data = tomllib.loads(VALID)
    section, name = key.split(".")
    data.setdefault(section, {})[name] = bad
    cfg = tmp_path / "c.toml"
    cfg.write_text(_toml(data))
    before = _files(tmp_path)
    args = [command, str(cfg)] + (["-o", str(tmp_path / "r.nc"), "-q"] if command == "run" else [])
    res, text = _invoke(tmp_path, args)
    _assert_refused(res, text, *words)
    assert _files(tmp_path) == before


@pytest.mark.parametrize(
    "args,words",
    [
        (["run", "{cfg}", "--workers", "0"], ["--workers", "0"]),
        (["run", "{cfg}", "--chunk-size", "0"], ["--chunk-size", "0"]),
        (["run", "{cfg}", "-o", "{tmp}/results.h5"], ["--output", ".nc", "results.h5"]),
        (["run", "{tmp}/missing.toml"], ["missing.toml"]),
        (["run", "{broken}"], ["invalid TOML", "broken.toml"]),
        (["info", "{broken}"], ["invalid TOML"]),
        (["detect", "{broken}"], ["invalid TOML"]),
        (["detect", "{cfg}", "--beta", "4"], ["--beta", "4"]),
        (["reproduce", "fig9"], ["fig9"]),
        (["sweep", "{tmp}/missing.toml"], ["missing.toml"]),
    ],
)
def test_bad_flag_or_file_is_refused(tmp_path, args, words):
    cfg = tmp_path / "c.toml"
    cfg.write_text(VALID)
    broken = tmp_path / "broken.toml"
    broken.write_text("[run\ntrajectories = = 3\n")
    args = [a.format(cfg=cfg, tmp=tmp_path, broken=broken) for a in args]
    if args[0] == "run":
        args += ["-q"] if "-o" in args else ["-o", str(tmp_path / "r.nc"), "-q"]
    before = _files(tmp_path)
    res, text = _invoke(tmp_path, args)
    _assert_refused(res, text, *words)
    assert _files(tmp_path) == before


#: corruptions of a valid value: each makes the config invalid for the key it replaces
BAD_VALUES = {
    "feedback.signal": st.sampled_from(["PY", "zetta", "xi++eta", "", "py+py"]),
    "feedback.strength": st.sampled_from(["-1 s/m^2", "1e7 m", "fast", -5.0]),
    "run.trajectories": st.sampled_from([0, -3, 2.5, "many"]),
    "run.duration": st.sampled_from(["-1 ms", "0 s", "3 kg", "7 us"]),
    "run.seed": st.sampled_from([-1, "one", 1.5]),
    "output.sample_interval": st.sampled_from(["0 s", "-2 us", "1 m", "20 ms"]),
    "trap.power": st.sampled_from(["0 W", "-1 W", "5 V"]),
    "trap.numerical_aperture": st.sampled_from([0.0, 1.5, -0.2]),
    "particle.radius": st.sampled_from(["0 nm", "-85 nm", "85 s"]),
    "environment.pressure": st.sampled_from(["-1 Torr", "1 K"]),
}


@settings(
    max_examples=25,
    deadline=None,
    suppress_health_check=[HealthCheck.function_scoped_fixture],
)
@given(
    key=st.sampled_from(sorted(BAD_VALUES)),
    data=st.data(),
)
def test_random_corruption_of_a_valid_config_is_refused(tmp_path_factory, key, data):
    """Replace one key of a valid config by a wrong value (type, unit, sign or range): the run
    is refused with exit 2, the message names the key and the value, no traceback, no file."""
    bad = data.draw(BAD_VALUES[key])
    tmp = tmp_path_factory.mktemp("mut")
    cfg_data = copy.deepcopy(tomllib.loads(VALID))
    section, name = key.split(".")
    cfg_data.setdefault(section, {})[name] = bad
    cfg = tmp / "c.toml"
    cfg.write_text(_toml(cfg_data))
    before = _files(tmp)
    res, text = _invoke(tmp, ["run", str(cfg), "-o", str(tmp / "r.nc"), "-q"])
    _assert_refused(res, text, name)
    shown = {str(bad), repr(bad)}
    if isinstance(bad, str):  # a rule across keys states the value in SI units ("0.02 s")
        try:
            shown.add(f"{to_si(bad, KEY_UNITS[key]):g}")
        except (KeyError, ValueError):
            pass
    assert any(v in text for v in shown), (key, bad, text)
    assert _files(tmp) == before
