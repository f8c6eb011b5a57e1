"""Config validation, the CLI's exit codes and messages, atomic output, resume."""

import json
import math

import numpy as np
import pytest
import xarray as xr
from typer.testing import CliRunner

from nanorotor.cli import app
from nanorotor.config import ConfigError, load_config, parse_config
from nanorotor.ensemble import run_ensemble

runner = CliRunner()

REF = """
[feedback]
signal = "py"
strength = "1e9 s/m^2"
[run]
trajectories = 3
duration = "20 us"
seed = 2
method = "reference"
[output]
sample_interval = "2 us"
"""


def test_defaults_are_the_paper():
    cfg = load_config(None)
    s = cfg.system()
    assert s.omega == 2.19e6
    assert s.feedback.signal == "py" and s.feedback.strength == 1e7
    assert s.particle.radius == pytest.approx(85e-9)


def test_units_are_converted():
    cfg = parse_config(
        {
            "particle": {"radius": "0.1 um"},
            "trap": {"power": "0.2 W"},
            "run": {"duration": "2 ms"},
            "output": {"sample_interval": "10 us"},
            "feedback": {
                "signal": "xi",
                "strength": "1e-5 s/mm^2",
                "schedule": [{"time": "1 ms", "strength": 2e7}],
            },
        }
    )
    assert cfg.particle.radius == pytest.approx(1e-7)
    assert cfg.trap.power == pytest.approx(0.2)
    assert cfg.feedback.strength == pytest.approx(10.0)
    assert cfg.n_samples == 201
    assert cfg.system().feedback.strength_at(1e-3) == 2e7


@pytest.mark.parametrize(
    "data, words",
    [
        ({"particle": {"radius": "-85 nm"}}, ["particle.radius", "greater than 0", "-85 nm"]),
        ({"particle": {"radius": "85 kg"}}, ["particle.radius", "wrong unit", "85 kg"]),
        ({"trap": {"numerical_aperture": 1.5}}, ["trap.numerical_aperture", "1.5"]),
        ({"trap": {"ellipticity": math.pi / 4}}, ["trap.ellipticity", "less than"]),
        ({"run": {"trajectories": 0}}, ["run.trajectories", "0"]),
        ({"output": {"sample_interval": "2 ms"}}, ["sample_interval", "longer than"]),
        ({"output": {"sample_interval": "0.3 ms"}}, ["whole number"]),
        ({"bogus": 1}, ["bogus", "unknown key"]),
        ({"trap": {"powr": 1}}, ["trap.powr", "unknown key"]),
        ({"feedback": {"signal": "zetta"}}, ["feedback.signal", "zetta", "xi+eta"]),
        ({"initial": {"beta": 1.0}}, ["initial.alpha", "missing"]),
        ({"trap": {"angular_frequency": "2 MHz"}}, ["angular_frequency", "rad/s"]),
        (
            {
                "feedback": {
                    "schedule": [{"time": "2 ms", "strength": 1}, {"time": "1 ms", "strength": 2}]
                }
            },
            ["schedule", "increase"],
        ),
    ],
)
def test_bad_config_names_key_value_and_rule(data, words):
    with pytest.raises(ConfigError) as exc:
        parse_config(data, "test.toml")
    for w in words:
        assert w in str(exc.value), (w, str(exc.value))


def test_cli_bad_config_exit_2_and_no_output(tmp_path):
    cfg = tmp_path / "bad.toml"
    cfg.write_text('[particle]\nradius = "-1 nm"\n')
    out = tmp_path / "r.nc"
    res = runner.invoke(app, ["run", str(cfg), "-o", str(out)])
    assert res.exit_code == 2
    assert "particle.radius" in res.output
    assert not list(tmp_path.glob("r.nc*"))


def test_cli_info_prints_derived_quantities(tmp_path):
    res = runner.invoke(app, ["info", "--json"])
    assert res.exit_code == 0, res.output
    q = json.loads(res.output)
    assert q["omega"]["value"] == 2.19e6
    assert q["hbar omega / k_B"]["value"] == pytest.approx(16.7e-6, rel=1e-2)  # paper Sec. IV B
    assert q["omega_c (thermal, sqrt(k_B T I_z)/I_x)"]["value"] == pytest.approx(1.07e5, rel=1e-2)
    assert q["mass"]["value"] == pytest.approx(1.029e-17, rel=1e-3)


def test_run_writes_contract_and_resume_is_identical(tmp_path):
    cfg_path = tmp_path / "c.toml"
    cfg_path.write_text(REF)
    cfg = load_config(cfg_path)
    full = tmp_path / "full.nc"
    run_ensemble(cfg, full, workers=1, chunk_size=1)
    ds = xr.open_dataset(full, engine="h5netcdf")
    for v in ("alpha", "beta", "energy", "p_y", "p_z", "tip_y", "tip_z"):
        assert ds[v].dims == ("trajectory", "time") and "units" in ds[v].attrs
    assert ds["omega3"].dims == ("trajectory",) and "clip_count" in ds
    np.testing.assert_allclose(ds["time"].values, np.arange(11) * 2e-6)
    assert json.loads(ds.attrs["config"])["run"]["seed"] == 2 and "nanorotor_version" in ds.attrs
    np.testing.assert_allclose(ds["tip_y"], np.sin(ds["beta"]) * np.sin(ds["alpha"]), atol=1e-12)
    # interrupt after the first chunk, then resume
    part = tmp_path / "part.nc"

    class Stop(Exception):
        pass

    def stop_after_one(done, total):
        if done >= 1:
            raise Stop

    with pytest.raises(Stop):
        run_ensemble(cfg, part, workers=1, chunk_size=1, progress=stop_after_one)
    assert not part.exists()  # never a partial file under the final name
    assert len(list((tmp_path / "part.nc.chunks").glob("chunk_*.ckpt"))) == 1
    run_ensemble(cfg, part, workers=1, chunk_size=1, resume=True)
    assert part.read_bytes() == full.read_bytes()
    assert not (tmp_path / "part.nc.chunks").exists()
    # chunking and workers do not change the numbers
    other = tmp_path / "other.nc"
    run_ensemble(cfg, other, workers=2, chunk_size=2)
    xr.testing.assert_identical(xr.open_dataset(other, engine="h5netcdf").load(), ds.load())


def test_cli_detect_json_follows_p_y():
    vals = []
    for a in (0.002, 0.004):
        res = runner.invoke(app, ["detect", "--alpha", str(a), "--json"])
        assert res.exit_code == 0, res.output
        vals.append(json.loads(res.output))
    assert set(vals[0]) >= {"p45", "px"}
    # small angles: P45 is linear in p_y ~ alpha, so doubling alpha doubles the homodyne part
    assert vals[1]["p45_homodyne"] / vals[0]["p45_homodyne"] == pytest.approx(2.0, rel=1e-3)
    assert abs(vals[0]["px_homodyne"]) < 1e-6 * abs(vals[0]["p45_homodyne"])  # p_z = 0 here
    bad = runner.invoke(app, ["detect", "--offset", "4 kg"])
    assert bad.exit_code == 2 and "offset" in bad.output


def test_cli_detect_figure(tmp_path):
    png = tmp_path / "signals.png"
    res = runner.invoke(app, ["detect", "--figure", str(png), "--json"])
    assert res.exit_code == 0, res.output
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_fast_results_do_not_depend_on_chunks_or_workers(tmp_path):
    data = {
        "trap": {"angular_frequency": 2.19e6, "ellipticity": 0.3},
        "feedback": {"signal": "xi+eta", "strength": "1e9 s/m^2"},
        "run": {"trajectories": 37, "duration": "50 us", "seed": 9},
        "output": {"sample_interval": "5 us"},
    }
    cfg = parse_config(data, "t")
    a, b = tmp_path / "a.nc", tmp_path / "b.nc"
    run_ensemble(cfg, a, workers=1, chunk_size=37)
    run_ensemble(cfg, b, workers=2, chunk_size=5)  # lanes and blocks fall differently
    assert a.read_bytes() == b.read_bytes()


def test_resolved_config_round_trips():
    """Results files and sweeps re-read the resolved config: it must validate to the same."""
    data = {
        "environment": {"pressure": "1e-3 Torr", "gas": "N2"},
        "noise": {"shot_noise": True},
        "feedback": {
            "signal": "py",
            "strength": "1e7 s/m^2",
            "max_modulation": 0.5,
            "schedule": [{"time": "1 ms", "strength": 1e8}],
        },
        "initial": {"alpha": 0.1, "beta": 1.5},
    }
    cfg = parse_config(data, "t")
    again = parse_config(json.loads(json.dumps(cfg.to_toml_dict())), "resolved")
    assert again == cfg
    assert load_config(None) == parse_config(load_config(None).to_toml_dict(), "resolved")


def test_readme_config_example_is_valid():
    """The configuration shown in the README validates (docs that run)."""
    import tomllib
    from pathlib import Path

    text = (Path(__file__).resolve().parents[1] / "README.md").read_text()
    start = text.index("```toml") + len("```toml")
    cfg = parse_config(tomllib.loads(text[start : text.index("```", start)]), "README.md")
    assert cfg.system().environment.shot_noise
