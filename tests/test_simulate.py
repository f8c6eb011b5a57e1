"""nanorotor.simulate / nanorotor.sweep: in memory, the same Dataset as the command line's file.

The second route is the file that `nanorotor run` / `run_ensemble` (and `run_sweep`) write for
the same config, read back with xarray: the two must be identical (values bitwise, dims,
coordinates, attrs)."""

import json

import numpy as np
import pytest
import xarray as xr

import nanorotor
from nanorotor.config import ConfigError
from nanorotor.ensemble import run_ensemble
from nanorotor.sweeps import SweepError, run_sweep
from tests.conftest import local_dask_cluster

pytestmark = pytest.mark.filterwarnings("ignore:Port 8787 is already in use")

SMALL = {
    "feedback": {"signal": "py", "strength": "1e9 s/m^2"},
    "run": {"trajectories": 6, "duration": "40 us", "seed": 7, "chunk_size": 4},
    "output": {"sample_interval": "2 us"},
}
REDUCED = {
    **SMALL,
    "environment": {"pressure": "1e-3 Torr"},
    "output": {
        "sample_interval": "2 us",
        "variables": ["energy", "p_y"],
        "statistics": ["energy"],
        "final": ["energy"],
        "psd": ["p_y"],
        "psd_window": "10 us",
    },
}
RIGID = {
    "particle": {
        "shape": "ellipsoid",
        "semi_axes": ["150 nm", "90 nm", "60 nm"],
        "density": "2200 kg/m^3",
    },
    "trap": {"ellipticity": 0.2},
    "feedback": {"signal": "xi+eta+zeta", "strength": "1e8 s/m^2"},
    "run": {"trajectories": 3, "duration": "20 us", "seed": 2},
    "output": {"sample_interval": "2 us", "variables": ["energy", "quaternion", "mode_energy"]},
}


def _file(config, path, **kw) -> xr.Dataset:
    run_ensemble(nanorotor.resolve_config(config), path, **kw)
    return xr.load_dataset(path, engine="h5netcdf")


@pytest.mark.parametrize("config", [SMALL, REDUCED, RIGID], ids=["series", "reduced", "rigid"])
def test_simulate_equals_the_run_file(tmp_path, config):
    ds = nanorotor.simulate(config, progress=False, workers=1)
    xr.testing.assert_identical(ds, _file(config, tmp_path / "run.nc", workers=1))
    assert ds.attrs["config"] == json.dumps(
        nanorotor.resolve_config(config).to_toml_dict(), sort_keys=True
    )


def test_simulate_does_not_depend_on_workers_or_chunks(tmp_path):
    one = nanorotor.simulate(REDUCED, progress=False, workers=1, chunk_size=1)
    two = nanorotor.simulate(REDUCED, progress=False, workers=2, chunk_size=5)
    xr.testing.assert_identical(one, two)


def test_simulate_writes_no_file(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    nanorotor.simulate(SMALL, progress=False)
    assert list(tmp_path.iterdir()) == []


def test_the_config_in_every_form_gives_the_same_dataset(tmp_path):
    text = """
[feedback]
signal = "py"
strength = "1e9 s/m^2"
[run]
trajectories = 6
duration = "40 us"
seed = 7
chunk_size = 4
[output]
sample_interval = "2 us"
"""
    path = tmp_path / "small.toml"
    path.write_text(text)
    want = nanorotor.simulate(SMALL, progress=False)
    for form in (text, path, str(path), nanorotor.resolve_config(SMALL)):
        xr.testing.assert_identical(nanorotor.simulate(form, progress=False), want)


def test_overrides_by_dict_and_keyword_are_the_config_keys():
    base = {**SMALL, "feedback": {"signal": "py", "strength": "1e7 s/m^2"}}
    want = nanorotor.simulate(SMALL, progress=False)
    by_dict = nanorotor.simulate(base, {"feedback.strength": "1e9 s/m^2"}, progress=False)
    by_kw = nanorotor.simulate(base, progress=False, **{"feedback.strength": 1e9})
    xr.testing.assert_identical(by_dict, want)
    xr.testing.assert_identical(by_kw, want)
    # the override reaches the resolved config that the Dataset carries
    assert json.loads(by_dict.attrs["config"])["feedback"]["strength"] == 1e9


def test_defaults_are_those_of_nanorotor_run():
    cfg = nanorotor.resolve_config(None, {"run.trajectories": 2})
    from nanorotor.config import load_config

    want = load_config(None).to_toml_dict()
    want["run"]["trajectories"] = 2
    assert cfg.to_toml_dict() == want


def test_progress_callable_sees_every_trajectory():
    seen = []
    nanorotor.simulate(SMALL, progress=lambda done, total: seen.append((done, total)))
    assert seen[0] == (0, 6) and seen[-1] == (6, 6)
    assert [d for d, _ in seen] == sorted(d for d, _ in seen)


@pytest.mark.parametrize(
    "call, words",
    [
        (lambda: nanorotor.simulate(SMALL, {"feedback.strenght": 1.0}), ["strenght", "keys"]),
        (lambda: nanorotor.simulate(SMALL, {"fedback.strength": 1.0}), ["fedback", "sections"]),
        (lambda: nanorotor.simulate(SMALL, {"feedback.strength": "-1 s/m^2"}), ["strength"]),
        (
            lambda: nanorotor.simulate(SMALL, {"run.seed": 1}, **{"run.seed": 2}),
            ["'run.seed'", "twice"],
        ),
        (lambda: nanorotor.simulate("no_such_file.toml"), ["no_such_file.toml", "no such file"]),
        (lambda: nanorotor.simulate("[run\n"), ["invalid TOML"]),
        (lambda: nanorotor.simulate(42), ["int"]),
        (
            lambda: nanorotor.simulate({**SMALL, "sweep": {"trap.ellipticity": [0.1]}}),
            ["[sweep]", "nanorotor.sweep"],
        ),
    ],
)
def test_bad_input_is_refused_naming_the_key(call, words):
    with pytest.raises(ConfigError) as err:
        call()
    for w in words:
        assert w in str(err.value)


# --- sweeps ----------------------------------------------------------------------------------

SPEC = {"trap.ellipticity": [0.0, 0.3], "feedback.strength": ["1e8 s/m^2", "1e9 s/m^2"]}


@pytest.fixture(scope="module")
def client():
    with local_dask_cluster(1) as (_, cl):
        yield cl


@pytest.mark.parametrize(
    "spec",
    [SPEC, {"mode": "zip", "feedback.signal": ["py", "xi+eta"], "run.seed": [5, 6]}],
    ids=["grid", "zip"],
)
def test_sweep_equals_the_sweep_file(tmp_path, client, spec):
    ds = nanorotor.sweep(REDUCED, spec=spec, client=client, progress=False)
    out = run_sweep(REDUCED, spec, tmp_path / "sweep.nc", client=client)
    xr.testing.assert_identical(ds, xr.load_dataset(out, engine="h5netcdf"))
    if "mode" not in spec:
        assert ds["energy"].dims == ("trap.ellipticity", "feedback.strength", "trajectory", "time")
        # each point is its own simulate()
        point = nanorotor.simulate(
            REDUCED, {"trap.ellipticity": 0.3, "feedback.strength": 1e8}, progress=False
        )
        np.testing.assert_array_equal(ds["energy"].values[1, 0], point["energy"].values)


def test_sweep_table_from_the_config_and_overrides(client):
    with_table = {**SMALL, "sweep": {"trap.ellipticity": [0.0, 0.3]}}
    a = nanorotor.sweep(with_table, {"run.trajectories": 2}, client=client, progress=False)
    b = nanorotor.sweep(
        {**SMALL, "run": {**SMALL["run"], "trajectories": 2}},
        spec={"trap.ellipticity": [0.0, 0.3]},
        client=client,
        progress=False,
    )
    xr.testing.assert_identical(a, b)
    assert a.sizes["trajectory"] == 2


def test_sweep_refuses_two_tables_and_unknown_keys(client):
    with pytest.raises(SweepError, match="spec was also given"):
        nanorotor.sweep({**SMALL, "sweep": {"trap.ellipticity": [0.1]}}, spec=SPEC, client=client)
    with pytest.raises(SweepError, match="trap.elipticity"):
        nanorotor.sweep(SMALL, spec={"trap.elipticity": [0.1]}, client=client)


RIGID = {
    "shape": "rigid",
    "mass": "2.06e-17 kg",
    "moments_of_inertia": [1.0e-31, 0.8e-31, 0.3e-31],
    "polarizability": [3.0e-32, 3.3e-32, 4.3e-32],
    "feedback_length": "85 nm",
}


@pytest.mark.parametrize(
    "data",
    [
        {},
        {"particle": RIGID},
        {"particle": RIGID, "trap": {"field_amplitude": "1.4e7 V/m", "ellipticity": 0.3}},
        {"particle": {"shape": "ellipsoid", "semi_axes": ["150 nm", "90 nm", "60 nm"]}},
        {"trap": {"angular_frequency": 2e6}},
    ],
    ids=["defaults", "rigid", "rigid with E0", "ellipsoid", "omega"],
)
def test_the_resolved_config_parses_back_to_itself(data):
    """A Config (or its resolved dict) handed back to simulate is the same config: the dump
    leaves out the defaults that the checks refuse where they do not apply (a rigid body's
    material, the laser's power and aperture beside field_amplitude)."""
    cfg = nanorotor.parse_config({**data, "run": {"trajectories": 2, "duration": "20 us"}})
    again = nanorotor.parse_config(cfg.to_toml_dict())
    assert again == cfg
    a = nanorotor.simulate(cfg, progress=False)
    b = nanorotor.simulate(cfg.to_toml_dict(), progress=False)
    xr.testing.assert_identical(a, b)
