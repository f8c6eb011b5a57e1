"""The success path of ``nanorotor run`` through the command line (typer's CliRunner): the
results file and its figures, ``--resume`` after an interruption (the checkpoints are reused:
only the missing chunks are computed) and after the results file was removed, and
``--workers 2``. Every results file is compared byte for byte with the uninterrupted
single-worker run."""

from __future__ import annotations

import tomllib
from pathlib import Path

import numpy as np
import pytest
import xarray as xr
from matplotlib import image as mpimg
from typer.testing import CliRunner

import nanorotor.ensemble as ensemble
from nanorotor.cli import app
from nanorotor.config import parse_config
from nanorotor.ensemble import run_ensemble

CONFIG = """
[feedback]
signal = "py"
strength = "1e9 s/m^2"
[run]
trajectories = 6
duration = "0.2 ms"
seed = 3
chunk_size = 2
[output]
sample_interval = "10 us"
"""
N_TRAJ, N_CHUNKS, S = 6, 3, 21
PNG = b"\x89PNG\r\n\x1a\n"


def _cli(*args):
    res = CliRunner().invoke(app, [str(a) for a in args])
    return res, " ".join(res.output.split())


def _beside(out: Path) -> list[str]:
    return sorted(p.name for p in out.parent.iterdir())


def _only_results_and_figures(out: Path) -> None:
    """Beside the results file: its figures (at least the energy summary and the trajectory
    figure, tip_y and tip_z being default variables), each a valid non-empty PNG or PDF, and
    nothing else (no checkpoints, lock or partial file)."""
    names = _beside(out)
    stem = out.stem
    assert out.name in names
    figures = [n for n in names if n != out.name]
    assert {f"{stem}_energy.png", f"{stem}_trajectory0.png"} <= set(figures), names
    for name in figures:
        assert name.startswith(stem + "_") and name.endswith((".png", ".pdf")), names
        if name.endswith(".png"):
            _check_png(out.with_name(name))
        else:
            data = out.with_name(name).read_bytes()
            assert data[:5] == b"%PDF-" and len(data) > 1000, name


@pytest.fixture(scope="module")
def config_file(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("cfg") / "run.toml"
    path.write_text(CONFIG)
    return path


@pytest.fixture(scope="module")
def reference(tmp_path_factory, config_file) -> Path:
    """The plain run: one worker, figures on (the default)."""
    out = tmp_path_factory.mktemp("ref") / "res.nc"
    res, text = _cli("run", config_file, "-o", out, "--workers", 1)
    assert res.exit_code == 0, text
    return out


def _check_png(path: Path) -> None:
    data = path.read_bytes()
    assert data[:8] == PNG and len(data) > 5000, path
    img = mpimg.imread(path)
    assert img.ndim == 3 and img.shape[0] > 100 and img.shape[1] > 100
    assert float(np.std(img[..., :3])) > 0.01  # not a blank canvas


def test_run_writes_results_and_figures(reference):
    """Exit 0, the results file with every trajectory and sample, and beside it only its
    figures, valid and non-blank."""
    out = reference
    _only_results_and_figures(out)
    with xr.open_dataset(out, engine="h5netcdf") as ds:
        assert ds.sizes["trajectory"] == N_TRAJ and ds.sizes["time"] == S
        e = ds["energy"].values
    assert np.all(np.isfinite(e)) and np.all(e > 0)
    # the run computed something: every trajectory's energy moved (whether six thermal
    # trajectories cool in 0.2 ms is a question of the seed, not of the run path; the cooling
    # itself is tested on ensembles elsewhere)
    assert np.all(np.abs(e[:, -1] / e[:, 0] - 1) > 1e-6)


def test_workers_2_gives_the_identical_file(tmp_path, config_file, reference):
    out = tmp_path / "res.nc"
    res, text = _cli("run", config_file, "-o", out, "--workers", 2, "--no-figures", "-q")
    assert res.exit_code == 0, text
    assert out.read_bytes() == reference.read_bytes()
    assert _beside(out) == ["res.nc"]


def test_resume_reuses_the_checkpoints(tmp_path, config_file, reference, monkeypatch):
    """A run stopped after its first chunk leaves that checkpoint; ``run --resume`` computes
    only the other chunks (counted at ensemble.chunk_result), writes the figures, leaves no
    checkpoint and gives the reference file byte for byte."""
    out = tmp_path / "res.nc"
    cfg = parse_config(tomllib.loads(config_file.read_text()), "t")

    class Stop(Exception):
        pass

    def stop_after_one(done, total):
        if done >= 2:
            raise Stop

    with pytest.raises(Stop):
        run_ensemble(cfg, out, workers=1, progress=stop_after_one)
    assert not out.exists() and (tmp_path / "res.nc.chunks").is_dir()

    computed = []
    real = ensemble.chunk_result

    def counting(config, idx, workers=1):
        computed.append(tuple(int(i) for i in idx))
        return real(config, idx, workers)

    monkeypatch.setattr(ensemble, "chunk_result", counting)
    res, text = _cli("run", config_file, "-o", out, "--resume", "--workers", 1)
    assert res.exit_code == 0, text
    assert computed == [(2, 3), (4, 5)]  # chunk 0 (trajectories 0, 1) came from its checkpoint
    assert out.read_bytes() == reference.read_bytes()
    _only_results_and_figures(out)

    # --resume on the finished file: kept as it is, nothing computed
    computed.clear()
    before = out.stat().st_mtime_ns
    res, text = _cli("run", config_file, "-o", out, "--resume", "--no-figures")
    assert res.exit_code == 0, text
    assert computed == [] and out.stat().st_mtime_ns == before

    # the results file removed: a finished run keeps no checkpoints, so --resume recomputes
    # every chunk, and gives the same bytes again
    out.unlink()
    res, text = _cli("run", config_file, "-o", out, "--resume", "--no-figures", "-q")
    assert res.exit_code == 0, text
    assert computed == [(0, 1), (2, 3), (4, 5)]
    assert out.read_bytes() == reference.read_bytes()
