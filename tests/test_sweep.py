"""Parameter sweeps on Dask: validation before any work, identical files whichever scheduler and
worker count ran them, a killed worker, a killed client and --resume."""

import json
import math
import os
import signal
import subprocess
import sys
import textwrap

import numpy as np
import pytest
import typer
import xarray as xr
from typer.testing import CliRunner

from nanorotor.cli import app as nanorotor_app
from nanorotor.config import parse_config
from nanorotor.ensemble import chunk_result
from nanorotor.sweeps import SweepError, plan_sweep, run_sweep
from tests.conftest import local_dask_cluster

# the scheduler's HTTP server falls back to a free port when 8787 is taken
pytestmark = pytest.mark.filterwarnings("ignore:Port 8787 is already in use")

BASE = {
    "feedback": {"signal": "py", "strength": "1e9 s/m^2"},
    "run": {"trajectories": 4, "duration": "50 us", "seed": 3, "chunk_size": 2},
    "output": {"sample_interval": "5 us"},
}
SPEC = {
    "mode": "grid",
    "trap": {"ellipticity": {"start": 0, "stop": 0.785, "num": 3}},
    "feedback.strength": ["1e8 s/m^2", "1e9 s/m^2"],
}
TOML = """
[feedback]
signal = "py"
strength = "1e9 s/m^2"
[run]
trajectories = 4
duration = "50 us"
seed = 3
chunk_size = 2
[output]
sample_interval = "5 us"
[sweep]
mode = "grid"
trap.ellipticity = { start = 0, stop = 0.785, num = 3 }
feedback.strength = ["1e8 s/m^2", "1e9 s/m^2"]
"""


def _app() -> typer.Typer:
    """The package's command line (sweep is one of its commands, in nanorotor.cli)."""
    return nanorotor_app


def _text(result) -> str:
    text = result.output + (getattr(result, "stderr", "") or "")
    return " ".join(text.split())


@pytest.fixture(scope="module")
def cluster():
    with local_dask_cluster(2) as both:
        yield both


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    """The sweep run by the local default (its own LocalCluster, one worker process)."""
    out = tmp_path_factory.mktemp("ref") / "ref.nc"
    run_sweep(BASE, SPEC, out, workers=1)
    return out


def _same_file(a, b) -> None:
    with xr.open_dataset(a, engine="h5netcdf") as da, xr.open_dataset(b, engine="h5netcdf") as db:
        xr.testing.assert_identical(da.load(), db.load())
    assert a.read_bytes() == b.read_bytes()


# --- the plan: refusals before any work ------------------------------------------------------


class _NoWork:
    """A client that fails the test if anything is submitted to it."""

    def __getattr__(self, name):
        raise AssertionError(f"work was submitted (client.{name})")


@pytest.mark.parametrize(
    "spec, words",
    [
        ({"trap.elipticity": [0.1]}, ["'trap.elipticity'", "unknown parameter"]),
        ({"traps": {"ellipticity": [0.1]}}, ["'traps.ellipticity'", "unknown parameter"]),
        (
            {"trap.ellipticity": {"start": 0, "stop": 0.5, "num": 0}},
            ["'trap.ellipticity'", "empty range", "num = 0"],
        ),
        (
            {"trap.ellipticity": {"start": 0.5, "stop": 0.0, "step": 0.1}},
            ["'trap.ellipticity'", "empty range"],
        ),
        ({"trap.ellipticity": []}, ["'trap.ellipticity'", "empty list"]),
        (
            {"trap.ellipticity": {"start": 0, "stop": math.pi / 4, "num": 3}},
            ["'trap.ellipticity'", "0.7853981633974483", "less than"],
        ),
        (
            {"feedback.strength": ["1e7 s/m^2", "-1e8 s/m^2"]},
            ["'feedback.strength'", "-1e8 s/m^2", "greater than or equal"],
        ),
        ({"feedback.strength": ["1e7 m"]}, ["'feedback.strength'", "1e7 m", "wrong unit"]),
        (
            {"mode": "zip", "trap.ellipticity": [0.1, 0.2], "feedback.strength": [1e7]},
            ["trap.ellipticity has 2", "feedback.strength has 1", "equal length"],
        ),
        ({"run.trajectories": [1, 2]}, ["'run.trajectories'", "cannot be swept"]),
        ({"mode": "diagonal", "trap.ellipticity": [0.1]}, ["mode", "diagonal"]),
    ],
)
def test_malformed_sweep_is_refused_before_any_work(tmp_path, spec, words):
    out = tmp_path / "s.nc"
    with pytest.raises(SweepError) as info:
        run_sweep(BASE, spec, out, client=_NoWork())
    for w in words:
        assert w in str(info.value)
    assert not out.exists() and not (tmp_path / "s.nc.chunks").exists()


def test_cli_refuses_a_malformed_sweep_with_exit_code_2(tmp_path):
    cfg = tmp_path / "bad.toml"
    cfg.write_text(
        TOML.replace(
            "trap.ellipticity = { start = 0, stop = 0.785, num = 3 }",
            "trap.ellipticity = { start = 0, stop = 0.7854, num = 3 }",
        )
    )
    result = CliRunner().invoke(
        _app(),
        [
            "sweep",
            str(cfg),
            "--output",
            str(tmp_path / "s.nc"),
            "--scheduler",
            "tcp://127.0.0.1:9",
            "--quiet",
        ],
    )
    assert result.exit_code == 2
    assert "trap.ellipticity" in _text(result) and "0.7854" in _text(result)
    result = CliRunner().invoke(_app(), ["sweep", str(tmp_path / "none.toml"), "-q"])
    assert result.exit_code == 2 and "cannot read config" in _text(result)


def test_plan_units_ranges_and_modes():
    plan = plan_sweep(BASE, SPEC)
    assert plan.dims == ("trap.ellipticity", "feedback.strength") and plan.shape == (3, 2)
    assert plan.parameters[0].values == (0.0, 0.3925, 0.785)
    assert plan.parameters[1].values == (1e8, 1e9) and plan.parameters[1].units == "s/m^2"
    assert plan.points[3].trap.ellipticity == 0.3925 and plan.points[3].feedback.strength == 1e9
    log = plan_sweep(
        BASE,
        {
            "mode": "zip",
            "feedback.strength": {
                "start": "1e7 s/m^2",
                "stop": "1e9 s/m^2",
                "num": 3,
                "scale": "log",
            },
            "run.seed": {"start": 1, "stop": 5, "step": 2},
        },
    )
    assert log.dims == ("point",) and log.parameters[0].values == pytest.approx((1e7, 1e8, 1e9))
    assert log.parameters[1].values == (1, 3, 5) and log.points[2].run.seed == 5
    # the worker re-validates the resolved dict: the same config
    assert all(parse_config(p.to_toml_dict()) == p for p in plan.points)


# --- identical files --------------------------------------------------------------------------


def test_cluster_run_is_identical_to_local_run_and_to_direct_computation(
    tmp_path, cluster, reference
):
    _, client = cluster
    out = run_sweep(BASE, SPEC, tmp_path / "cluster.nc", client=client)
    _same_file(reference, out)
    assert not (tmp_path / "cluster.nc.chunks").exists()
    plan = plan_sweep(BASE, SPEC)
    with xr.open_dataset(out, engine="h5netcdf") as ds:
        assert ds["energy"].dims == ("trap.ellipticity", "feedback.strength", "trajectory", "time")
        assert ds["trap.ellipticity"].attrs["units"] == "rad"
        assert ds["final_energy_mean"].attrs["units"] == "K"
        assert json.loads(ds.attrs["sweep"])["parameters"][1]["values"] == [1e8, 1e9]
        assert json.loads(ds.attrs["config"]) == plan.base.to_toml_dict()
        for i, cfg in enumerate(plan.points):
            idx = plan.index(i)
            want = chunk_result(cfg, np.arange(4))
            for name, arr in want.items():
                np.testing.assert_array_equal(ds[name].values[idx], arr)
            last = want["energy"][:, -1]
            assert ds["final_energy_mean"].values[idx] == last.mean()
            assert ds["final_energy_sem"].values[idx] == pytest.approx(
                last.std(ddof=1) / 2, rel=1e-12
            )
            assert ds["clip_count_total"].values[idx] == want["clip_count"].sum()
        sel = ds["final_energy_mean"].sel({"trap.ellipticity": 0.3925, "feedback.strength": 1e9})
        assert float(sel) == ds["final_energy_mean"].values[1, 1]


def test_cli_with_scheduler_gives_the_identical_file(tmp_path, cluster, reference):
    c, _ = cluster
    cfg = tmp_path / "sweep.toml"
    cfg.write_text(TOML)
    out = tmp_path / "cli.nc"
    result = CliRunner().invoke(
        _app(),
        ["sweep", str(cfg), "--output", str(out), "--scheduler", c.scheduler_address, "--quiet"],
    )
    assert result.exit_code == 0, _text(result)
    _same_file(reference, out)


def test_killed_worker_loses_nothing(tmp_path, cluster, reference):
    """SIGKILL a worker holding chunks (running or not yet fetched): they are re-run elsewhere
    and the file is the same (also with chunk size 1 instead of 2)."""
    _, client = cluster
    killed = []

    def progress(done, total):
        if done and not killed:
            # the worker with the most chunks running or finished but not yet fetched
            running, held = client.processing(), client.has_what()
            work = {w: len(running.get(w, ())) + len(held.get(w, ())) for w in running}
            victim = max(work, key=work.get)
            pid = client.run(os.getpid, workers=[victim])[victim]
            os.kill(pid, signal.SIGKILL)
            killed.append((pid, done, total, work[victim]))

    out = run_sweep(
        BASE, SPEC, tmp_path / "kill.nc", client=client, progress=progress, chunk_size=1
    )
    pid, done, total, lost = killed[0]
    assert done < total and lost > 0  # killed mid-sweep, holding chunks the sweep still needed
    _same_file(reference, out)
    client.wait_for_workers(2, timeout=60)  # the nanny restarted it
    assert pid not in client.run(os.getpid).values()


def test_interrupt_then_resume_gives_the_identical_file(tmp_path, cluster, reference):
    _, client = cluster
    out = tmp_path / "res.nc"

    class Stop(Exception):
        pass

    def stop_after_two_chunks(done, total):
        if done >= 4:
            raise Stop

    with pytest.raises(Stop):
        run_sweep(BASE, SPEC, out, client=client, progress=stop_after_two_chunks)
    chunks = sorted((tmp_path / "res.nc.chunks").glob("chunk_*.ckpt"))
    assert len(chunks) == 2 and not out.exists()
    seen = []
    run_sweep(BASE, SPEC, out, client=client, resume=True, progress=lambda d, t: seen.append(d))
    assert seen[0] == 4  # the two finished chunks were reused
    _same_file(reference, out)


def test_killed_client_then_cli_resume(tmp_path, cluster, reference):
    """A client process killed (os._exit) mid-sweep; `--resume` finishes the same file."""
    c, _ = cluster
    out = tmp_path / "k.nc"
    script = textwrap.dedent(f"""
        import os
        from nanorotor.sweeps import run_sweep
        def die(done, total):
            if done >= 6:
                os._exit(9)
        run_sweep({BASE!r}, {SPEC!r}, {str(out)!r}, scheduler={c.scheduler_address!r},
                  progress=die)
    """)
    proc = subprocess.run([sys.executable, "-c", script], capture_output=True, timeout=120)
    assert proc.returncode == 9, proc.stderr.decode()[-2000:]
    assert len(list((tmp_path / "k.nc.chunks").glob("chunk_*.ckpt"))) == 3 and not out.exists()
    cfg = tmp_path / "sweep.toml"
    cfg.write_text(TOML)
    result = CliRunner().invoke(
        _app(),
        ["sweep", str(cfg), "-o", str(out), "--scheduler", c.scheduler_address, "--resume", "-q"],
    )
    assert result.exit_code == 0, _text(result)
    _same_file(reference, out)


def test_zip_mode_file(tmp_path, cluster):
    _, client = cluster
    spec = {"mode": "zip", "feedback.signal": ["py", "xi+eta"], "run.seed": [5, 6]}
    out = run_sweep(BASE, spec, tmp_path / "zip.nc", client=client)
    plan = plan_sweep(BASE, spec)
    with xr.open_dataset(out, engine="h5netcdf") as ds:
        assert ds["energy"].dims == ("point", "trajectory", "time")
        assert list(ds["feedback.signal"].values) == ["py", "xi+eta"]
        assert list(ds["run.seed"].values) == [5, 6] and "feedback.signal" in ds.coords
        for i, cfg in enumerate(plan.points):
            want = chunk_result(cfg, np.arange(4))
            np.testing.assert_array_equal(ds["energy"].values[i], want["energy"])
            np.testing.assert_allclose(
                ds["energy_mean"].values[i], want["energy"].mean(0), rtol=1e-13
            )
