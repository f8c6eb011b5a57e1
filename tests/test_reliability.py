"""Runs that survive the real world: a full disk, SIGINT/SIGTERM, existing results, damaged
checkpoints and a second run on the same output (docs/reliability.md).

Every test asserts the exit status, the message, the files left and, where a resume follows,
bitwise equality with an uninterrupted run. The disk-full and signal tests run a real
``nanorotor run`` in a subprocess (a crash, such as HDF5's segfault on ENOSPC, shows there as
exit status 139).
"""

from __future__ import annotations

import errno
import json
import os
import signal
import subprocess
import sys
import textwrap
import time
import tomllib
from pathlib import Path

import numpy as np
import pytest
import xarray as xr
from typer.testing import CliRunner

from nanorotor import safety
from nanorotor.cli import app
from nanorotor.config import parse_config
from nanorotor.ensemble import run_ensemble
from nanorotor.io import chunk_file_bytes, planned_bytes, read_chunk_file, results_file_bytes

CONFIG = """
[feedback]
signal = "py"
strength = "1e9 s/m^2"
[run]
trajectories = 120
duration = "1 ms"
seed = 5
chunk_size = 6
[output]
sample_interval = "10 us"
"""
N_TRAJ, CHUNK, N_CHUNKS, S = 120, 6, 20, 101
VARIABLES = ["alpha", "beta", "energy", "p_y", "p_z", "tip_y", "tip_z"]
MESSAGE = "interrupted after {} of 120 trajectories; run the same command with --resume to continue"


def _text(result) -> str:
    """A CliRunner result's stdout and stderr (click mixes them in ``output``), one line."""
    return " ".join(result.output.split())


def _cli(*args: str):
    return CliRunner().invoke(app, list(args))


@pytest.fixture(scope="module")
def config_file(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("cfg") / "run.toml"
    path.write_text(CONFIG)
    return path


@pytest.fixture(scope="module")
def reference(tmp_path_factory, config_file) -> Path:
    """The uninterrupted run, through the command line."""
    out = tmp_path_factory.mktemp("ref") / "ref.nc"
    res = _cli("run", str(config_file), "-o", str(out), "-q", "--no-figures")
    assert res.exit_code == 0, _text(res)
    return out


def _left(out: Path) -> list[str]:
    """Names of the files beside ``out`` that belong to it (chunks listed inside)."""
    names = sorted(p.name for p in out.parent.glob(out.name + "*"))
    chunks = out.with_name(out.name + ".chunks")
    if chunks.exists():
        names += sorted(f"chunks/{p.name}" for p in chunks.iterdir())
    return names


def _chunk_names(n: int) -> list[str]:
    return [f"chunks/chunk_{k:06d}.ckpt" for k in range(n)]


def _resume_is_bitwise(config_file: Path, out: Path, reference: Path) -> str:
    res = _cli("run", str(config_file), "-o", str(out), "-q", "--no-figures", "--resume")
    assert res.exit_code == 0, _text(res)
    assert out.read_bytes() == reference.read_bytes()
    assert _left(out) == [out.name]  # checkpoints, lock and partial file all gone
    return _text(res)


def _interrupted_run(tmp_path: Path, config_file: Path, out: Path, stop_after: int = 2) -> None:
    """A run stopped (in-process) after ``stop_after`` chunks: its checkpoints are left."""
    cfg = parse_config(tomllib.loads(config_file.read_text()), "t")

    class Stop(Exception):
        pass

    def progress(done, total):
        if done >= stop_after * CHUNK:
            raise Stop

    with pytest.raises(Stop):
        run_ensemble(cfg, out, progress=progress)
    assert _left(out) == [f"{out.name}.chunks", *_chunk_names(stop_after), "chunks/manifest.json"]


# ---------------------------------------------------------------------------------------------
# 1. A full disk
# ---------------------------------------------------------------------------------------------

#: a `nanorotor run` whose writes fail with ENOSPC after a byte budget (or on a real small
#: tmpfs: budget -1); the free-space query says "plenty" and nothing is reserved, so that the
#: failure reaches the HDF5 writer itself, as on a disk that fills up during the write
FAULTY = textwrap.dedent("""
    import errno, sys
    from nanorotor import safety
    from nanorotor.io import guarded
    budget = int(sys.argv[1])
    written = [0]
    real = guarded._GuardedFile._pwrite
    def pwrite(self, view, offset):
        if budget >= 0 and written[0] + len(view) > budget:
            raise OSError(errno.ENOSPC, "No space left on device")
        written[0] += len(view)
        return real(self, view, offset)
    def no_reservation(self, size):
        raise OSError(errno.EOPNOTSUPP, "not supported")
    guarded._GuardedFile._pwrite = pwrite
    guarded._GuardedFile._reserve = no_reservation
    safety.free_bytes = lambda path: 10**12
    from nanorotor.cli import app
    app(sys.argv[2:], prog_name="nanorotor")
""")


def _faulty_run(budget: int, config_file: Path, out: Path) -> subprocess.CompletedProcess:
    args = ["run", str(config_file), "-o", str(out), "-q", "--no-figures"]
    return subprocess.run(
        [sys.executable, "-c", FAULTY, str(budget), *args],
        capture_output=True,
        text=True,
        timeout=300,
    )


def _assert_disk_full_message(text: str, file: Path, kept: int | None) -> None:
    text = " ".join(text.split())
    assert "Traceback" not in text and text.count("error:") == 1, text
    assert f"cannot write {file}: no space left on the device" in text, text
    assert "needs about" in text and "free" in text
    assert "[output] sample_interval" in text and "[output] variables" in text
    if kept:
        assert f"({kept} of 120 trajectories)" in text and "--resume" in text, text


def _chunk_bytes(tmp_path: Path, reference: Path) -> int:
    """The real size of one chunk file of this config."""
    from nanorotor.io import ChunkStore

    store = ChunkStore(tmp_path / "size.nc", {}, resume=False, total=CHUNK)
    with xr.open_dataset(reference) as ds:
        store.write(0, 0, {v: ds[v].values[:CHUNK] for v in [*VARIABLES, "omega3", "clip_count"]})
    size = store.path(0).stat().st_size
    store.remove()
    return size


@pytest.mark.parametrize("where", ["chunk", "assembly"])
def test_disk_full_inside_the_writer_then_resume(tmp_path, config_file, reference, where):
    """ENOSPC inside HDF5's writes (a chunk checkpoint, or the final assembly): exit 1 with one
    message, no crash, no partial file; the finished checkpoints are kept and --resume gives
    the uninterrupted file."""
    out = tmp_path / "r.nc"
    chunk = _chunk_bytes(tmp_path, reference)
    if where == "chunk":  # the third chunk does not fit
        budget, kept = int(2.5 * chunk), 2 * CHUNK
    else:  # every chunk fits, the results file does not
        budget, kept = N_CHUNKS * chunk + reference.stat().st_size // 2, N_TRAJ
    proc = _faulty_run(budget, config_file, out)
    assert proc.returncode == 1, proc.stderr[-3000:]
    text = " ".join(proc.stderr.split())
    file = out.with_name(out.name + ".chunks") / "chunk_000002.ckpt" if where == "chunk" else out
    _assert_disk_full_message(text, file, kept)
    assert _left(out) == [
        f"{out.name}.chunks",
        *_chunk_names(kept // CHUNK),
        "chunks/manifest.json",
    ]
    _resume_is_bitwise(config_file, out, reference)


def _mount_tmpfs(path: Path, size: str) -> bool:
    path.mkdir()
    if os.geteuid() != 0:
        return False
    proc = subprocess.run(
        ["mount", "-t", "tmpfs", "-o", f"size={size}", "tmpfs", str(path)], capture_output=True
    )
    return proc.returncode == 0


def test_disk_full_on_a_real_small_tmpfs_then_resume(tmp_path, config_file, reference):
    """The issue's case on a real file system (root only), a 400 kB tmpfs: the run is refused
    at once; with the free-space check and the reservation switched off, ENOSPC from the
    device while the run writes its checkpoints; then the disk is enlarged and --resume
    completes bitwise."""
    disk = tmp_path / "disk"
    if not _mount_tmpfs(disk, "400k"):
        pytest.skip("cannot mount a tmpfs here (needs root); the patched writer covers this")
    try:
        out = disk / "r.nc"
        # unpatched: the free-space check refuses the run before any computation
        res = _cli("run", str(config_file), "-o", str(out), "-q", "--no-figures")
        assert res.exit_code == 2  # refused before any work
        _assert_disk_full_message(_text(res), out, None)
        assert f"free on {disk}" in _text(res) and _left(out) == []
        # the check and the reservation switched off: ENOSPC inside HDF5's writes
        proc = _faulty_run(-1, config_file, out)
        assert proc.returncode == 1, proc.stderr[-3000:]
        text = " ".join(proc.stderr.split())
        assert "Traceback" not in text and text.count("error:") == 1, text
        assert "no space left on the device" in text and "[output] sample_interval" in text
        left = _left(out)
        assert not any(n.endswith((".partial", ".tmp", ".lock")) for n in left), left
        done = json.loads((disk / "r.nc.chunks" / "manifest.json").read_text())["chunks"]
        assert done and f"({len(done) * CHUNK} of 120 trajectories)" in text
        subprocess.run(["mount", "-o", "remount,size=8m", str(disk)], check=True)
        _resume_is_bitwise(config_file, out, reference)
    finally:
        subprocess.run(["umount", "-l", str(disk)], capture_output=True)


def test_a_run_that_cannot_fit_is_refused_before_any_work(tmp_path, config_file, monkeypatch):
    out = tmp_path / "r.nc"
    monkeypatch.setattr(safety, "free_bytes", lambda path: 100_000)
    res = _cli("run", str(config_file), "-o", str(out), "-q", "--no-figures")
    assert res.exit_code == 2  # a refusal before any work, like every other one
    text = _text(res)
    _assert_disk_full_message(text, out, None)
    assert "100 kB free" in text and "checkpoints" in text and "results file" in text
    assert "No checkpoint was finished" in text
    assert _left(out) == []


@pytest.mark.parametrize(
    "run_table",
    ['duration = "1e9 s"', "trajectories = 1000000000000"],
    ids=["duration 1e9 s", "1e12 trajectories"],
)
def test_an_absurdly_large_run_is_refused_at_once(tmp_path, run_table):
    """A new user's typos: 1e9 s of 1 us samples, or 1e12 trajectories. Both are refused
    within seconds (exit 2), before any list of chunks or array of sample times is made (the
    size comes from arithmetic), leaving no file behind; before, the first died with a
    MemoryError traceback and left a chunk folder, the second started a petabyte run."""
    cfg = tmp_path / "big.toml"
    cfg.write_text(f"[run]\n{run_table}\n")
    out = tmp_path / "big.nc"
    res = _cli("run", str(cfg), "-o", str(out), "-q", "--no-figures")
    assert res.exit_code == 2, _text(res)
    text = _text(res)
    _assert_disk_full_message(text, out, None)
    assert " TB" in text
    assert _left(out) == []


def test_space_that_runs_out_during_the_run_then_resume(
    tmp_path, config_file, reference, monkeypatch
):
    """The free-space check before each chunk: enough at the start, then another program takes
    the space: exit 1 naming the chunk file, the checkpoints kept, and --resume completes."""
    out = tmp_path / "r.nc"
    calls = []

    def free(path):
        calls.append(path)
        return 10**12 if len(calls) <= 3 else 500  # start, chunk 0, chunk 1; then full

    monkeypatch.setattr(safety, "free_bytes", free)
    res = _cli("run", str(config_file), "-o", str(out), "-q", "--no-figures")
    assert res.exit_code == 1
    _assert_disk_full_message(_text(res), out.parent / "r.nc.chunks" / "chunk_000002.ckpt", 12)
    assert "500 B free" in _text(res)
    assert _left(out) == ["r.nc.chunks", *_chunk_names(2), "chunks/manifest.json"]
    monkeypatch.undo()
    _resume_is_bitwise(config_file, out, reference)


def test_size_estimates_bound_the_files(tmp_path, reference):
    """The space check uses estimates: they must not be below the real sizes (nor far above)."""
    size = reference.stat().st_size
    est = results_file_bytes(VARIABLES, N_TRAJ, S)
    assert size <= est <= 1.1 * size + 50_000, (size, est)
    cfg = parse_config(tomllib.loads(CONFIG), "t")
    from nanorotor.io import ChunkStore

    store = ChunkStore(tmp_path / "x.nc", {"k": 1}, resume=False, total=6)
    with xr.open_dataset(reference) as ds:
        arrays = {v: ds[v].values[:CHUNK] for v in [*VARIABLES, "omega3", "clip_count"]}
    store.write(0, 0, arrays)
    actual = store.path(0).stat().st_size
    assert actual <= chunk_file_bytes(arrays) <= actual + 60_000
    assert chunk_file_bytes(arrays) <= planned_bytes(cfg.output.variables, CHUNK, S)


# ---------------------------------------------------------------------------------------------
# 2. SIGINT and SIGTERM
# ---------------------------------------------------------------------------------------------


def _start_paused(
    config_file: Path, out: Path, *extra: str, command: str = "run"
) -> subprocess.Popen:
    """A real `nanorotor run` (or sweep), stopped (SIGSTOP) once its first checkpoint is
    recorded."""
    proc = subprocess.Popen(
        [sys.executable, "-m", "nanorotor.cli", command, str(config_file), "-o", str(out)]
        + ["-q", *(["--no-figures"] if command == "run" else []), *extra],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    manifest = out.with_name(out.name + ".chunks") / "manifest.json"
    deadline = time.monotonic() + 240
    while time.monotonic() < deadline:
        try:
            if json.loads(manifest.read_text())["chunks"]:
                break
        except (OSError, ValueError, KeyError):
            pass
        assert proc.poll() is None, proc.communicate()
        time.sleep(0.002)
    else:
        raise AssertionError("no checkpoint was written")
    os.kill(proc.pid, signal.SIGSTOP)
    return proc


@pytest.mark.parametrize(
    "sig, code", [(signal.SIGINT, 130), (signal.SIGTERM, 143)], ids=["SIGINT", "SIGTERM"]
)
def test_signal_stops_cleanly_and_resume_is_bitwise(tmp_path, config_file, reference, sig, code):
    out = tmp_path / "r.nc"
    proc = _start_paused(config_file, out)
    os.kill(proc.pid, sig)
    os.kill(proc.pid, signal.SIGCONT)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == code, err[-3000:]
    text = " ".join(err.split())
    assert "Traceback" not in text
    done = json.loads((tmp_path / "r.nc.chunks" / "manifest.json").read_text())["chunks"]
    n = len(done) * CHUNK
    assert 0 < n < N_TRAJ
    assert MESSAGE.format(n) in text, text
    assert f"{signal.Signals(sig).name} received" in text
    assert _left(out) == ["r.nc.chunks", *_chunk_names(len(done)), "chunks/manifest.json"]
    note = _resume_is_bitwise(config_file, out, reference)
    assert "damaged" not in note


def test_sigterm_stops_a_sweep_cleanly_and_resume_is_bitwise(tmp_path):
    """The sweep client (a real `nanorotor sweep` on a local Dask cluster) on SIGTERM: the
    finished chunks are written, the rest cancelled, exit 143; --resume gives the same file."""
    cfg = tmp_path / "sweep.toml"
    cfg.write_text(SWEEP.replace("trajectories = 4", "trajectories = 30"))
    ref = tmp_path / "ref.nc"
    res = _cli("sweep", str(cfg), "-o", str(ref), "-q", "--workers", "1")
    assert res.exit_code == 0, _text(res)
    out = tmp_path / "s.nc"
    proc = _start_paused(cfg, out, "--workers", "1", command="sweep")
    os.kill(proc.pid, signal.SIGTERM)
    os.kill(proc.pid, signal.SIGCONT)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 143, err[-3000:]
    text = " ".join(err.split())
    done = json.loads((tmp_path / "s.nc.chunks" / "manifest.json").read_text())["chunks"]
    assert "Traceback" not in text and "SIGTERM received" in text
    assert f"interrupted after {2 * len(done)} of 60 trajectories; run the same command" in text
    assert not out.exists() and not (tmp_path / "s.nc.lock").exists()
    res = _cli("sweep", str(cfg), "-o", str(out), "-q", "--workers", "1", "--resume")
    assert res.exit_code == 0, _text(res)
    assert out.read_bytes() == ref.read_bytes() and _left(out) == ["s.nc"]


# ---------------------------------------------------------------------------------------------
# 3. Existing output
# ---------------------------------------------------------------------------------------------


def test_existing_results_are_refused_kept_or_replaced(tmp_path, config_file, reference):
    out = tmp_path / "r.nc"
    out.write_bytes(reference.read_bytes())
    before = out.stat().st_mtime_ns
    res = _cli("run", str(config_file), "-o", str(out), "-q", "--no-figures")
    assert res.exit_code == 2
    assert f"{out} exists: a finished run of this config" in _text(res)
    assert "--overwrite" in _text(res) and "--resume" in _text(res)
    # --resume on the finished file of this config: at once, untouched
    res = _cli("run", str(config_file), "-o", str(out), "-q", "--no-figures", "--resume")
    assert res.exit_code == 0, _text(res)
    assert f"{out} is already finished with this config: nothing to do" in _text(res)
    assert out.stat().st_mtime_ns == before and _left(out) == ["r.nc"]
    # another config: refused, naming the first key that differs
    other = tmp_path / "other.toml"
    other.write_text(CONFIG.replace("seed = 5", "seed = 6"))
    for flags in ([], ["--resume"]):
        res = _cli("run", str(other), "-o", str(out), "-q", "--no-figures", *flags)
        assert res.exit_code == 2
        assert "the first key that differs is run.seed (the results file: 5, this config: 6)" in (
            _text(res)
        )
        assert out.read_bytes() == reference.read_bytes()
    # --overwrite replaces it
    res = _cli("run", str(other), "-o", str(out), "-q", "--no-figures", "--overwrite")
    assert res.exit_code == 0, _text(res)
    with xr.open_dataset(out) as ds:
        assert json.loads(ds.attrs["config"])["run"]["seed"] == 6
    assert _left(out) == ["r.nc"]
    # a file that is not a results file
    junk = tmp_path / "junk.nc"
    junk.write_text("not netCDF")
    res = _cli("run", str(config_file), "-o", str(junk), "-q", "--resume")
    assert res.exit_code == 2 and "not a readable nanorotor results file" in _text(res)
    assert junk.read_text() == "not netCDF"


SWEEP = (
    CONFIG.replace("trajectories = 120", "trajectories = 4").replace(
        "chunk_size = 6", "chunk_size = 2"
    )
    + '[sweep]\nfeedback.strength = ["1e8 s/m^2", "1e9 s/m^2"]\n'
)


def test_sweep_refuses_existing_output_and_resume_of_a_finished_sweep_returns(tmp_path, reference):
    cfg = tmp_path / "sweep.toml"
    cfg.write_text(SWEEP)
    out = tmp_path / "s.nc"
    res = _cli("sweep", str(cfg), "-o", str(out), "-q", "--workers", "1")
    assert res.exit_code == 0, _text(res)
    first = out.read_bytes()
    res = _cli("sweep", str(cfg), "-o", str(out), "-q", "--workers", "1")
    assert res.exit_code == 2 and f"{out} exists: a finished run of this config" in _text(res)
    res = _cli("sweep", str(cfg), "-o", str(out), "-q", "--resume", "--scheduler", "tcp://x:1")
    assert res.exit_code == 0, _text(res)  # no cluster contacted: the file is finished
    assert "already finished with this config: nothing to do" in _text(res)
    other = tmp_path / "other.toml"
    other.write_text(SWEEP.replace('"1e8 s/m^2", ', '"1e7 s/m^2", '))
    res = _cli("sweep", str(other), "-o", str(out), "-q", "--resume", "--scheduler", "tcp://x:1")
    assert res.exit_code == 2 and "the first key that differs is sweep." in _text(res)
    # a run's results file under a sweep's name: another config
    res = _cli("sweep", str(cfg), "-o", str(reference), "-q", "--scheduler", "tcp://x:1")
    assert res.exit_code == 2 and "results of another config" in _text(res)
    assert out.read_bytes() == first and _left(out) == ["s.nc"]


# ---------------------------------------------------------------------------------------------
# 4. Damaged checkpoints
# ---------------------------------------------------------------------------------------------


def test_chunk_file_round_trip_and_refusals(tmp_path):
    """The raw checkpoint format gives back every array exactly (dtype, shape, bytes), its
    digest is the SHA-256 of the file, and a file that is not one is refused (ValueError)."""
    import hashlib

    from nanorotor.io import write_chunk_file

    rng = np.random.default_rng(0)
    arrays = {
        "energy": rng.normal(size=(3, 5)),
        "quaternion": rng.normal(size=(3, 5, 4)),
        "clip_count": np.arange(3, dtype=np.int64),
        "partial__x__kind": np.frombuffer(b"moments", dtype=np.uint8),
        "flags": np.array([True, False, True]),
        "empty": np.zeros((0, 0)),
        "strided": rng.normal(size=(4, 6))[:, ::2],
    }
    path = tmp_path / "c.ckpt"

    def failure(p, n, cause):
        raise AssertionError(cause)

    digest = write_chunk_file(path, 42, arrays, failure)
    assert digest == hashlib.sha256(path.read_bytes()).hexdigest()
    start, back, digest2 = read_chunk_file(path)
    assert (start, digest2) == (42, digest) and list(back) == list(arrays)
    for name, a in arrays.items():
        assert back[name].dtype == a.dtype and back[name].shape == a.shape, name
        assert np.array_equal(back[name], a), name
    data = path.read_bytes()
    for bad in (b"NOTACHNK" + data[8:], data[:20], data[:-200]):
        path.write_bytes(bad)
        with pytest.raises(ValueError):
            read_chunk_file(path)
    with pytest.raises(TypeError, match="plain numbers"):
        write_chunk_file(path, 0, {"s": np.array(["a"], dtype=object)}, failure)


def test_chunk_files_are_read_whole_through_short_reads(tmp_path, monkeypatch):
    """One read returns at most ~2 GiB on Linux: the reader loops until the file is read."""
    from nanorotor.io import chunkfile

    def failure(p, n, cause):
        raise AssertionError(cause)

    arrays = {"energy": np.random.default_rng(1).normal(size=(7, 300))}
    path = tmp_path / "c.ckpt"
    digest = chunkfile.write_chunk_file(path, 3, arrays, failure)
    real_open = open

    class Short:
        def __init__(self, f):
            self.f = f

        def readinto(self, view):
            return self.f.readinto(view[:1000])

        def __enter__(self):
            return self

        def __exit__(self, *exc):
            self.f.close()

    # the reader's module (nanorotor.io.chunkfile) is where the builtin open is looked up
    monkeypatch.setattr(chunkfile, "open", lambda *a, **k: Short(real_open(*a, **k)), raising=False)
    start, back, digest2 = chunkfile.read_chunk_file(path)
    assert (start, digest2) == (3, digest) and np.array_equal(back["energy"], arrays["energy"])


def test_partials_read_from_a_file_do_not_hold_its_series(tmp_path):
    """A chunk read back from its file (one with series) gives partials of their own memory:
    the merge keeps them, and views would keep the whole file's buffer alive."""
    from nanorotor.io import ChunkStore

    store = ChunkStore(tmp_path / "x.nc", {"k": 1}, resume=False, total=4)
    series = np.random.default_rng(2).normal(size=(4, 500))
    store.write(0, 0, {"energy": series, "partial__e__quantile__rows": series[:, :10].copy()})
    _, arrays = store.read(0)  # a series: not kept, read from the file
    assert not np.shares_memory(arrays["partial__e__quantile__rows"], arrays["energy"])
    assert np.array_equal(arrays["energy"], series)


@pytest.mark.parametrize("resume, overwrite", [(False, False), (True, False), (True, True)])
def test_checkpoints_of_an_older_format_are_refused_not_removed(tmp_path, resume, overwrite):
    """netCDF chunk files of checkpoint format 2 (the same version number): refused with the
    format named, unless --overwrite discards them; never removed silently."""
    from nanorotor import __version__
    from nanorotor.io import ChunkStore
    from nanorotor.safety import RunRefused

    d = tmp_path / "r.nc.chunks"
    d.mkdir()
    (d / "chunk_000000.nc").write_bytes(b"old")
    manifest = {
        "format": 2,
        "nanorotor_version": __version__,
        "identity": {"k": 1},
        "total": 6,
        "chunks": {"0": {"start": 0, "stop": 6, "bytes": 3, "sha256": "x"}},
    }
    (d / "manifest.json").write_text(json.dumps(manifest))
    if overwrite:
        store = ChunkStore(tmp_path / "r.nc", {"k": 1}, resume=resume, overwrite=True)
        assert store.chunks == {} and not (d / "chunk_000000.nc").exists()
        return
    with pytest.raises(RunRefused) as err:
        ChunkStore(tmp_path / "r.nc", {"k": 1}, resume=resume, overwrite=False)
    assert (d / "chunk_000000.nc").exists()
    if resume:
        assert "checkpoint format 2" in str(err.value) and "--overwrite" in str(err.value)


def test_damaged_checkpoints_are_recomputed_never_read(tmp_path, config_file, reference):
    out = tmp_path / "r.nc"
    _interrupted_run(tmp_path, config_file, out, stop_after=3)
    chunks = tmp_path / "r.nc.chunks"
    c0, c1 = chunks / "chunk_000000.ckpt", chunks / "chunk_000001.ckpt"
    c0.write_bytes(c0.read_bytes()[:1000])  # truncated
    data = bytearray(c1.read_bytes())  # same size, one number altered
    value = read_chunk_file(c1)[1]["energy"][0, 5].tobytes()
    at = bytes(data).index(value)
    data[at] ^= 0x01
    c1.write_bytes(bytes(data))
    # still a readable file: only the checksum tells
    assert read_chunk_file(c1)[1]["energy"][0, 5].tobytes() != value
    note = _resume_is_bitwise(config_file, out, reference)
    assert "checkpoint chunk_000000.ckpt is damaged (truncated: 1000 of" in note
    assert "recomputing trajectories 0..5" in note
    assert "checkpoint chunk_000001.ckpt is damaged (its checksum does not match" in note
    assert "recomputing trajectories 6..11" in note
    assert "chunk_000002.ckpt" not in note


def test_checkpoints_of_another_version_or_config_are_refused(tmp_path, config_file, reference):
    out = tmp_path / "r.nc"
    _interrupted_run(tmp_path, config_file, out)
    manifest = tmp_path / "r.nc.chunks" / "manifest.json"
    files = _left(out)
    # without --resume: neither reused nor silently discarded
    res = _cli("run", str(config_file), "-o", str(out), "-q", "--no-figures")
    assert res.exit_code == 2
    assert "holds checkpoints of an unfinished run (12 of 120 trajectories)" in _text(res)
    assert "--resume" in _text(res) and "--overwrite" in _text(res)
    # another config
    other = tmp_path / "other.toml"
    other.write_text(CONFIG.replace('strength = "1e9 s/m^2"', 'strength = "2e9 s/m^2"'))
    res = _cli("run", str(other), "-o", str(out), "-q", "--no-figures", "--resume")
    assert res.exit_code == 2
    assert "the first key that differs is feedback.strength (the checkpoints: 1000000000.0, " in (
        _text(res)
    )
    # another chunk size is another chunking
    res = _cli("run", str(config_file), "-o", str(out), "-q", "--resume", "--chunk-size", "4")
    assert res.exit_code == 2 and "chunk_size (the checkpoints: 6, this run: 4)" in _text(res)
    # another nanorotor version
    m = json.loads(manifest.read_text())
    m["nanorotor_version"] = "0.0.1"
    manifest.write_text(json.dumps(m))
    res = _cli("run", str(config_file), "-o", str(out), "-q", "--no-figures", "--resume")
    assert res.exit_code == 2
    assert "written by nanorotor 0.0.1; this is nanorotor" in _text(res)
    # a manifest that cannot be read: the chunks cannot be checked, so they are not used
    manifest.write_text('{"format": 2, "chunks": ')
    res = _cli("run", str(config_file), "-o", str(out), "-q", "--no-figures", "--resume")
    assert res.exit_code == 2 and "its manifest is missing or unreadable" in _text(res)
    assert _left(out) == files and not out.exists()
    # --overwrite discards them and starts over
    res = _cli("run", str(config_file), "-o", str(out), "-q", "--no-figures", "--overwrite")
    assert res.exit_code == 0, _text(res)
    assert out.read_bytes() == reference.read_bytes() and _left(out) == ["r.nc"]


# ---------------------------------------------------------------------------------------------
# 5. Two runs on one output
# ---------------------------------------------------------------------------------------------


def test_a_second_run_on_the_same_output_is_refused(tmp_path, config_file, reference):
    out = tmp_path / "r.nc"
    first = _start_paused(config_file, out)
    try:
        chunks_before = _left(out)
        res = _cli("run", str(config_file), "-o", str(out), "-q", "--no-figures", "--resume")
        assert res.exit_code == 2
        text = _text(res)
        assert f"another nanorotor run is writing {out} (pid {first.pid} on" in text, text
        assert "r.nc.lock" in text
        assert _left(out) == chunks_before  # nothing written, nothing removed
        # the sweep command takes the same lock
        sweep = tmp_path / "sweep.toml"
        sweep.write_text(SWEEP)
        res = _cli("sweep", str(sweep), "-o", str(out), "-q", "--scheduler", "tcp://x:1")
        assert res.exit_code == 2 and "another nanorotor run is writing" in _text(res)
    finally:
        os.kill(first.pid, signal.SIGCONT)
    _, err = first.communicate(timeout=120)
    assert first.returncode == 0, err[-3000:]
    assert out.read_bytes() == reference.read_bytes() and _left(out) == ["r.nc"]


def test_a_lock_file_left_by_a_killed_run_does_not_block(tmp_path, config_file, reference):
    out = tmp_path / "r.nc"
    (tmp_path / "r.nc.lock").write_text("pid 99999 on elsewhere\n")  # nobody holds it
    res = _cli("run", str(config_file), "-o", str(out), "-q", "--no-figures")
    assert res.exit_code == 0, _text(res)
    assert out.read_bytes() == reference.read_bytes() and _left(out) == ["r.nc"]


def test_write_errors_other_than_space_are_one_message(tmp_path, config_file, monkeypatch):
    """Any write error (here EIO from the device) is reported like a full disk: exit 1."""
    from nanorotor.io import guarded

    def eio(self, view, offset):
        raise OSError(errno.EIO, "Input/output error")

    monkeypatch.setattr(guarded._GuardedFile, "_pwrite", eio)
    out = tmp_path / "r.nc"
    res = _cli("run", str(config_file), "-o", str(out), "-q", "--no-figures")
    assert res.exit_code == 1
    text = _text(res)
    assert f"cannot write {tmp_path / 'r.nc.chunks' / 'chunk_000000.ckpt'}: Input/output error" in (
        text
    )
    assert "Traceback" not in text and _left(out) == []


def test_estimates_are_exact_for_the_reference_layout():
    """results_file_bytes follows the chunk grid: no padded edge chunks."""
    from nanorotor.io import chunk_shape

    assert chunk_shape(300, 1001) == (60, 1001)
    assert chunk_shape(12000, 10001) == (64, 3334)
    assert chunk_shape(1, 1) == (1, 1)
    assert np.prod(chunk_shape(130, 8193)) * 8 <= 64 * 4096 * 8
