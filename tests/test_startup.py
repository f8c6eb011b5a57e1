"""The command line answers at once (issue 24): ``--version``; ``info`` imports none of the
heavy packages a run needs; the first run says that it compiles the kernels and how long that
took, a run on a warm cache says nothing of it; the progress line's rate and time left.

Timings are measured by ``benchmarks/bench_startup.py`` (docs/performance.md, "Start-up"), not
asserted here."""

from __future__ import annotations

import os
import re
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest
from rich.console import Console
from typer.testing import CliRunner

from nanorotor import __version__
from nanorotor.cli import app
from nanorotor.progress import COMPILING, CompileWatch, TrajectoryProgress, format_duration

SRC = str(Path(__file__).resolve().parents[1] / "src")


def _env(**extra) -> dict:
    """This tree's package first on the path, plus ``extra``."""
    path = os.pathsep.join(p for p in (SRC, os.environ.get("PYTHONPATH", "")) if p)
    return {**os.environ, "PYTHONPATH": path, **extra}


def test_version_option_prints_the_package_version():
    res = CliRunner().invoke(app, ["--version"])
    assert res.exit_code == 0, res.output
    assert res.output.strip() == f"nanorotor {__version__}"


def test_python_dash_m_nanorotor_runs_the_command_line():
    proc = subprocess.run(
        [sys.executable, "-m", "nanorotor", "--version"],
        env=_env(),
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip() == f"nanorotor {__version__}"


HEAVY = (
    "scipy.signal",
    "scipy.integrate",
    "scipy.special",
    "scipy.linalg",
    "scipy.constants",
    "matplotlib",
    "numba",
    "xarray",
    "h5netcdf",
)


@pytest.mark.parametrize("args", [["info"], ["info", "--json"]])
def test_info_does_not_import_the_heavy_packages(args):
    """``nanorotor info`` on the defaults estimates the file sizes by arithmetic: no
    scipy.signal (the PSDs), no matplotlib, numba, xarray or HDF5; and no scipy.special,
    scipy.linalg or scipy.constants (the dumbbell's polarizability reads its log-factorials
    from bodies.log_gamma, the constants come from nanorotor.constants)."""
    script = textwrap.dedent(
        f"""
        import sys
        from nanorotor.cli import app
        try:
            app({args!r})
        except SystemExit as exc:
            assert not exc.code, exc.code
        print("LOADED", [m for m in {HEAVY!r} if m in sys.modules])
        """
    )
    proc = subprocess.run(
        [sys.executable, "-c", script], env=_env(), capture_output=True, text=True, timeout=300
    )
    assert proc.returncode == 0, proc.stderr
    assert "results file (estimated)" in proc.stdout
    assert proc.stdout.strip().splitlines()[-1] == "LOADED []"


# -- the compile note ------------------------------------------------------------------------

KERNEL = """
from numba import njit

@njit(cache=True)
def twice(x):
    return 2.0 * x
"""

USE = """
import sys
from rich.console import Console
sys.path.insert(0, sys.argv[1])
from nanorotor.progress import TrajectoryProgress
console = Console(stderr=True, force_terminal=False)
with TrajectoryProgress(console, total=1, duration_ms=1.0) as prog:
    prog(0, 1)
    import tiny_kernel
    assert tiny_kernel.twice(2.0) == 4.0
    prog(1, 1)
print(prog.compile_note())
"""


def test_compile_note_only_when_the_cache_is_cold(tmp_path):
    """A kernel that numba compiles is reported (the line while compiling, then the note with
    the time); the same kernel loaded from the cache in a second process is not. A one-line
    kernel with its own NUMBA_CACHE_DIR: the package's kernels are left alone (the command
    line's own run is checked below)."""
    (tmp_path / "tiny_kernel.py").write_text(KERNEL)
    env = _env(NUMBA_CACHE_DIR=str(tmp_path / "cache"))
    runs = [
        subprocess.run(
            [sys.executable, "-c", USE, str(tmp_path)],
            env=env,
            capture_output=True,
            text=True,
            timeout=300,
        )
        for _ in range(2)
    ]
    for proc in runs:
        assert proc.returncode == 0, proc.stderr
    cold, warm = runs
    assert COMPILING in cold.stderr
    note = cold.stdout.strip()
    assert re.fullmatch(r"compiled kernels in \d+\.\d s \(once per install.*\)", note)
    assert COMPILING not in warm.stderr
    assert warm.stdout.strip() == "None"


RUN_CONFIG = """
[run]
trajectories = 2
duration = "20 us"
[output]
sample_interval = "2 us"
variables = ["energy"]
"""


def test_first_run_says_it_compiles_and_a_warm_run_does_not(tmp_path):
    """``nanorotor run`` twice with an empty NUMBA_CACHE_DIR: the first compiles the kernels of
    the defaults' features and says so, with the time; the second loads them and says nothing.
    This compiles the symmetric top's kernel once more (about 15-30 s on two cores)."""
    cfg = tmp_path / "small.toml"
    cfg.write_text(RUN_CONFIG)
    env = _env(NUMBA_CACHE_DIR=str(tmp_path / "cache"))
    cmd = [sys.executable, "-m", "nanorotor", "run", str(cfg), "--no-figures", "--overwrite"]
    cold, warm = (
        subprocess.run(
            [*cmd, "--output", str(tmp_path / f"{k}.nc")],
            env=env,
            cwd=tmp_path,
            capture_output=True,
            text=True,
            timeout=900,
        )
        for k in ("cold", "warm")
    )
    assert cold.returncode == 0 and warm.returncode == 0, cold.stderr + warm.stderr
    assert COMPILING in cold.stderr
    assert re.search(r"compiled kernels in \d+\.\d s \(once per install", cold.stderr)
    assert COMPILING not in warm.stderr and "compiled kernels" not in warm.stderr
    assert "wrote" in warm.stderr


# -- the progress line ------------------------------------------------------------------------


def test_progress_line_shows_trajectories_per_second_and_time_left():
    console = Console(file=open(os.devnull, "w"), force_terminal=True, width=200)
    prog = TrajectoryProgress(console, total=100, duration_ms=2.0)
    prog(0, 100)
    prog.start -= 10.0  # ten seconds of integration ago
    rate, eta = prog.fields(25, 100)
    assert rate.startswith("2.5 traj/s") and "(5 traj·ms/s)" in rate
    assert eta == "30 s left"  # 75 trajectories at 2.5/s
    assert prog.fields(100, 100)[1] == "done"


def test_progress_rate_leaves_out_the_compile_time():
    console = Console(file=open(os.devnull, "w"), force_terminal=True, width=200)
    prog = TrajectoryProgress(console, total=10, duration_ms=1.0)
    prog(0, 10)
    prog.start -= 12.0
    prog.watch.seconds = 10.0  # of which 10 s compiling: 2 s of integration
    rate, eta = prog.fields(4, 10)
    assert rate.startswith("2.0 traj/s")
    assert eta == "3 s left"


def test_progress_is_drawn_in_a_notebook_and_not_when_quiet():
    from importlib.util import find_spec

    jupyter = Console(force_jupyter=True, file=open(os.devnull, "w"))
    # rich draws a notebook's bar with ipywidgets (and only warns without it)
    assert TrajectoryProgress(jupyter, total=3).enabled == (find_spec("ipywidgets") is not None)
    assert not TrajectoryProgress(jupyter, total=3, quiet=True).enabled
    pipe = Console(file=open(os.devnull, "w"), force_terminal=False)
    assert not TrajectoryProgress(pipe, total=3).enabled


def test_compile_watch_counts_nested_compiles_once():
    from numba import njit

    @njit
    def inner(x):
        return x + 1.0

    @njit
    def outer(x):
        return inner(x) * 2.0

    starts = []
    watch = CompileWatch(on_start=lambda: starts.append(1)).install()
    try:
        assert outer(1.0) == 4.0
    finally:
        watch.uninstall()
    assert watch.count == 1 and starts == [1] and watch.seconds > 0


def test_format_duration():
    assert format_duration(42.4) == "42 s"
    assert format_duration(185) == "3 min 05 s"
    assert format_duration(3720) == "1 h 02 min"


# -- the units cache ----------------------------------------------------------------------


def test_units_cache_gives_pints_floats_exactly(tmp_path, monkeypatch):
    """A remembered conversion is the float pint gave (bitwise), read back from the file by a
    fresh memo; errors still come from pint and are not remembered."""
    from nanorotor import units

    monkeypatch.setenv(units.CACHE_ENV, str(tmp_path / "units.json"))
    units._memo.cache_clear()
    cases = [("85 nm", "m"), ("1e-3 Torr", "Pa"), ("1.5 us", "s"), ("3e9 s/m^2", "s/m^2")]
    try:
        direct = [units._pint_to_si(v, u) for v, u in cases]
        first = [units.to_si(v, u) for v, u in cases]  # pint, then remembered
        units._memo.cache_clear()
        again = [units.to_si(v, u) for v, u in cases]  # from the file
        assert len(units._memo()) == len(cases)
        assert [x.hex() for x in first] == [x.hex() for x in direct] == [x.hex() for x in again]
        with pytest.raises(ValueError, match="wrong unit"):
            units.to_si("85 nm", "s")
        assert "s|85 nm" not in units._memo()
        # a file of another pint or nanorotor version is ignored
        path = tmp_path / "units.json"
        path.write_text(path.read_text().replace("pint ", "pint 0.0 was "))
        units._memo.cache_clear()
        assert units._memo() == {}
    finally:
        units._memo.cache_clear()


def test_info_on_a_warm_units_cache_does_not_import_pint(tmp_path):
    script = textwrap.dedent(
        """
        import sys
        from nanorotor.cli import app
        try:
            app(["info", "--json"])
        except SystemExit as exc:
            assert not exc.code, exc.code
        print("PINT", "pint" in sys.modules)
        """
    )
    env = _env(NANOROTOR_UNITS_CACHE=str(tmp_path / "units.json"))
    first, second = (
        subprocess.run(
            [sys.executable, "-c", script], env=env, capture_output=True, text=True, timeout=300
        )
        for _ in range(2)
    )
    assert first.returncode == 0 and second.returncode == 0, first.stderr + second.stderr
    assert first.stdout.strip().endswith("PINT True")
    assert second.stdout.strip().endswith("PINT False")
    assert first.stdout.replace("PINT True", "") == second.stdout.replace("PINT False", "")


# -- the run's figures in a process of their own ------------------------------------------

SMALL_DEFAULTS = """
[run]
trajectories = 4
duration = "50 us"
"""


@pytest.mark.parametrize("child", ["1", "0"])
def test_run_draws_its_figures_in_a_process_of_their_own(tmp_path, child):
    """With a child process for the figures (NANOROTOR_FIGURE_PROCESS=1; by default only where
    a core is free) ``nanorotor run`` imports no matplotlib; without one (0) it draws them
    itself. Either way the PNGs are the bytes drawn in this process from the same file. The
    defaults' variables with fewer, shorter trajectories: the kernel of a default run."""
    from nanorotor.run_figures import PROCESS_ENV, FigureJob, draw

    cfg = tmp_path / "small.toml"
    cfg.write_text(SMALL_DEFAULTS)
    out = tmp_path / "r.nc"
    script = textwrap.dedent(
        f"""
        import sys
        from nanorotor.cli import app
        try:
            app(["run", {str(cfg)!r}, "-o", {str(out)!r}, "-q"])
        except SystemExit as exc:
            assert not exc.code, exc.code
        print("LOADED", [m for m in ("matplotlib", "PIL") if m in sys.modules])
        """
    )
    proc = subprocess.run(
        [sys.executable, "-c", script],
        env=_env(**{PROCESS_ENV: child}),
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert proc.returncode == 0, proc.stderr
    loaded = "[]" if child == "1" else "['matplotlib', 'PIL']"
    assert proc.stdout.strip().splitlines()[-1] == f"LOADED {loaded}"
    job = FigureJob(str(out), str(tmp_path / "here"), 300.0, trajectory=True)
    here = draw(job)
    assert [p.name for p in here] == ["here_energy.png", "here_trajectory0.png"]
    for mine, theirs in zip(here, ("r_energy.png", "r_trajectory0.png"), strict=True):
        assert mine.read_bytes() == (tmp_path / theirs).read_bytes(), theirs


def test_a_core_is_free_reads_the_running_count(monkeypatch):
    from nanorotor import run_figures

    assert isinstance(run_figures.a_core_is_free(), bool)
    monkeypatch.setenv(run_figures.PROCESS_ENV, "0")
    assert run_figures.FigureProcess()._proc is None  # draws in this process


def test_figure_process_without_a_job_ends_and_a_failed_one_raises(tmp_path, capfd, monkeypatch):
    """A child that got no job is ended on leaving the ``with`` block (the run failed); one
    that reads the end of its stdin exits without drawing; a failed job raises."""
    from nanorotor.run_figures import PROCESS_ENV, FigureJob, FigureProcess

    monkeypatch.setenv(PROCESS_ENV, "1")

    with FigureProcess() as idle:
        child = idle._proc
    assert child is not None and child.returncode is not None
    orphan = FigureProcess()._proc
    orphan.stdin.close()  # what the child sees when the parent dies
    assert orphan.wait(timeout=120) == 0 and orphan.stdout.read() == ""
    orphan.stdout.close()
    assert list(tmp_path.iterdir()) == []
    missing = FigureJob(str(tmp_path / "missing.nc"), str(tmp_path / "m"), 300.0, False)
    with pytest.raises(RuntimeError, match="drawing the figures of .*missing.nc failed"):
        FigureProcess().draw(missing)
    assert "missing.nc" in capfd.readouterr().err  # the child's traceback
    assert not (tmp_path / "m_energy.png").exists()
