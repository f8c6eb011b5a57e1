"""Start-up cost of the command line: wall time of short commands in fresh processes.

    python benchmarks/bench_startup.py [--repeat 5] [--cold] [--cold-repeat 3] [--breakdown]

Each command runs in a fresh subprocess (``python -m nanorotor.cli ...``, the package this
interpreter imports, so ``PYTHONPATH=src`` measures a source tree), ``--repeat`` times; the
table gives the median, min and max wall time:

* ``--version``, ``info``, ``info --json``;
* ``run --output <tmp> --overwrite --quiet`` on the built-in defaults (100 trajectories x 1 ms,
  figures and netCDF file included), with the numba cache warm (one unmeasured run first);
* with ``--figure-process``: the same run twice more, its figures drawn by a child process
  always (``NANOROTOR_FIGURE_PROCESS=1``) and never (``0``, in the run's own process); without
  the variable a run starts the child only where a core is free (``nanorotor.run_figures``);
* with ``--cold``: the same run with an empty numba cache, ``NUMBA_CACHE_DIR`` pointing at a
  fresh temporary folder each time (the package's own cache is not touched; the units cache,
  ``NANOROTOR_UNITS_CACHE``, is a fresh file there too), and the compile time the run reports
  on stderr (without ``--quiet``).

Each row gives the wall time and the CPU time (user + system, from ``wait4``) of the child:
on a shared machine the wall time grows with the other work, the CPU time much less.

``--breakdown`` adds, in one fresh process each: the slowest imports of ``info`` and of ``run``
(``python -X importtime``, cumulative), the time each kernel of a default run takes to load
from the numba cache (``Cache.load_overload``, per kernel) or to compile, and the parts of a
default run (config, size estimate, ensemble, figures). From the tree whose run draws its
figures in a process of their own (``nanorotor.run_figures``): the wait for that process after
the file is written, then, for reference, the same figures drawn in the measuring process.

The header says whether ``PYTHONDONTWRITEBYTECODE`` is set: then the source tree's modules
have no ``.pyc`` files and are compiled at every start (a wheel install has them).

The machine is shared: the load average (``/proc/loadavg``) is printed beside each row.
"""

from __future__ import annotations

import argparse
import os
import re
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

CLI = [sys.executable, "-m", "nanorotor.cli"]


def loadavg() -> str:
    try:
        return Path("/proc/loadavg").read_text().split()[0]
    except OSError:  # pragma: no cover - not Linux
        return "?"


class Done:
    """What a finished subprocess left: exit status, stderr, CPU seconds (user + system)."""

    def __init__(self, returncode: int, stderr: str, cpu: float) -> None:
        self.returncode, self.stderr, self.cpu = returncode, stderr, cpu


def timed(cmd: list[str], env: dict | None = None, cwd: str | None = None):
    """(wall seconds, :class:`Done`) of one fresh subprocess; its CPU time from wait4, which
    the other work on a shared machine inflates much less than the wall time."""
    with tempfile.TemporaryFile("w+") as errf:
        t0 = time.perf_counter()
        proc = subprocess.Popen(cmd, env=env, cwd=cwd, stdout=subprocess.DEVNULL, stderr=errf)
        _, status, usage = os.wait4(proc.pid, 0)
        wall = time.perf_counter() - t0
        proc.returncode = os.waitstatus_to_exitcode(status)
        errf.seek(0)
        done = Done(proc.returncode, errf.read(), usage.ru_utime + usage.ru_stime)
    if done.returncode != 0:
        raise SystemExit(f"{' '.join(cmd)} failed ({done.returncode}):\n{done.stderr}")
    return wall, done


def row(name: str, walls: list[float], cpus: list[float], loads: list[str], extra="") -> str:
    med = statistics.median(walls)
    return (
        f"| {name} | {med:.2f} s | {min(walls):.2f}-{max(walls):.2f} s | "
        f"{statistics.median(cpus):.2f} s | {len(walls)} | {' '.join(loads)} |{extra}"
    )


def measure(name, cmd, repeat, env=None, cwd=None, parse=None):
    walls, cpus, loads, notes = [], [], [], []
    for _ in range(repeat):
        loads.append(loadavg())
        try:
            wall, proc = timed(cmd, env, cwd)
        except SystemExit as exc:  # e.g. --version before it existed
            print(f"| {name} | failed: {str(exc).splitlines()[0]} | | | | |", flush=True)
            return []
        walls.append(wall)
        cpus.append(proc.cpu)
        if parse:
            notes.append(parse(proc))
    extra = f" {' / '.join(n for n in notes if n)} |" if parse else ""
    line = row(name, walls, cpus, loads, extra)
    print(line, flush=True)
    return walls


_COMPILED = re.compile(r"compiled kernels in ([0-9.]+) s")


def compile_note(proc) -> str:
    m = _COMPILED.search(proc.stderr)
    return f"{m.group(1)} s" if m else "(no compile line)"


def breakdown(tmp: Path) -> None:
    env = dict(os.environ)
    for label, args in (
        ("info", ["info", "--json"]),
        ("run", ["run", "--output", str(tmp / "b.nc"), "--overwrite", "--quiet"]),
    ):
        proc = subprocess.run(
            [sys.executable, "-X", "importtime", "-m", "nanorotor.cli", *args],
            env=env,
            cwd=tmp,
            capture_output=True,
            text=True,
        )
        rows = []
        for line in proc.stderr.splitlines():
            m = re.match(r"import time:\s+(\d+) \|\s+(\d+) \|( *)(\S+)", line)
            if m:
                rows.append((int(m.group(2)), len(m.group(3)), m.group(4)))
        top = [r for r in rows if r[1] <= 3]  # top-level and their first children
        top.sort(reverse=True)
        print(f"\nslowest imports of `{label}` (cumulative, -X importtime):")
        for us, depth, mod in top[:12]:
            print(f"  {us / 1e6:6.3f} s  {'  ' * (depth // 2)}{mod}")
    print("\nparts of a default run (one fresh process, warm cache):")
    proc = subprocess.run(
        [sys.executable, "-c", _PARTS, str(tmp / "p.nc")],
        env=env,
        cwd=tmp,
        capture_output=True,
        text=True,
    )
    print(proc.stdout + proc.stderr)


#: the parts of a default run, timed in one process, and each kernel's cache load or compile
_PARTS = r"""
import sys, time
T = {}
t = time.perf_counter()
import numba.core.caching as caching
T['import numba'] = time.perf_counter() - t
loads = []
_orig = caching.Cache.load_overload
def load_overload(self, sig, target_context):
    t = time.perf_counter()
    res = _orig(self, sig, target_context)
    loads.append((self._name, time.perf_counter() - t, res is not None))
    return res
caching.Cache.load_overload = load_overload
from numba.core import event
compiles = []
class Rec(event.Listener):
    def on_start(self, ev):
        self.t = time.perf_counter()
    def on_end(self, ev):
        compiles.append((ev.data['dispatcher'].py_func.__qualname__, time.perf_counter() - self.t))
event.register('numba:compile', Rec())
out = sys.argv[1]
t = time.perf_counter()
from nanorotor.config import load_config
cfg = load_config(None)
T['import config + load defaults'] = time.perf_counter() - t
t = time.perf_counter()
from nanorotor import cli
T['import cli'] = time.perf_counter() - t
t = time.perf_counter()
cli._file_sizes(cfg)
T['size estimate'] = time.perf_counter() - t
try:  # the figures in a process of their own, started with the run (as `nanorotor run`)
    from nanorotor.run_figures import FigureJob, FigureProcess
    painter = FigureProcess()
except ImportError:  # the trees before: the figures drawn in this process, below
    painter = None
t = time.perf_counter()
from nanorotor.ensemble import run_ensemble
T['import ensemble'] = time.perf_counter() - t
t = time.perf_counter()
run_ensemble(cfg, out)
T['run_ensemble (kernels, chunks, netCDF)'] = time.perf_counter() - t
if painter is not None:
    child = painter._proc is not None  # started where a core was free (or as told)
    t = time.perf_counter()
    painter.draw(FigureJob(out, out[:-3], cfg.environment.temperature, True))
    what = 'wait for their process' if child else 'drawn here (no child: no core was free)'
    T[f'figures: {what} (the run ends here)'] = time.perf_counter() - t
t = time.perf_counter()
try:  # the figures read the file with h5netcdf
    from nanorotor.plots import open_results, plot_run_summary, plot_single_trajectory
    label = 'import plots (matplotlib)'
except ImportError:  # the trees before: with xarray
    import xarray as xr
    from nanorotor.plots import plot_run_summary, plot_single_trajectory
    open_results = lambda p: xr.open_dataset(p, engine='h5netcdf')
    label = 'import xarray + plots (matplotlib)'
T[label] = time.perf_counter() - t
t = time.perf_counter()
with open_results(out) as ds:
    plot_run_summary(ds, out[:-3] + '_energy.png', cfg.environment.temperature)
    T['figure 1 (energy)'] = time.perf_counter() - t
    t = time.perf_counter()
    plot_single_trajectory(ds, out[:-3] + '_trajectory0.png')
    T['figure 2 (trajectory 0)'] = time.perf_counter() - t
for k, v in T.items():
    print(f'  {v:6.3f} s  {k}')
    if k.startswith('figures: '):
        print('  for reference, the same figures drawn in this process:')
for name, dt, hit in loads:
    print(f'  {dt:6.3f} s  cache {"load" if hit else "miss"}: {name}')
for name, dt in compiles:
    print(f'  {dt:6.3f} s  compile: {name}')
"""


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--repeat", type=int, default=5, help="runs per command (median)")
    ap.add_argument("--cold", action="store_true", help="also the first run, empty numba cache")
    ap.add_argument("--cold-repeat", type=int, default=None, help="cold runs (default --repeat)")
    ap.add_argument("--breakdown", action="store_true", help="imports, cache loads, run parts")
    ap.add_argument(
        "--figure-process", action="store_true", help="also the run with its figures' child on/off"
    )
    ap.add_argument("--skip-warm", action="store_true", help="only --cold / --breakdown")
    args = ap.parse_args()
    import nanorotor

    with open("/proc/cpuinfo") if Path("/proc/cpuinfo").exists() else open(os.devnull) as f:
        cpu = next((ln.split(":", 1)[1].strip() for ln in f if ln.startswith("model name")), "?")
    print(
        f"nanorotor {nanorotor.__version__} from {Path(nanorotor.__file__).parent}; "
        f"python {sys.version.split()[0]}; {os.cpu_count()} cores ({cpu}); "
        f"{time.strftime('%Y-%m-%d %H:%M:%S UTC', time.gmtime())}"
    )
    if os.environ.get("PYTHONDONTWRITEBYTECODE"):
        print("PYTHONDONTWRITEBYTECODE is set: modules without a .pyc are compiled at each start")
    with tempfile.TemporaryDirectory(prefix="bench_startup_") as d:
        tmp = Path(d)
        out = str(tmp / "r.nc")
        run = [*CLI, "run", "--output", out, "--overwrite", "--quiet"]
        head = "| command | wall, median | wall, min-max | CPU, median | runs | load before each |"
        print(f"\n{head}")
        print("|---|---|---|---|---|---|")
        if not args.skip_warm:
            timed(run, cwd=d)  # warm the numba cache (and the OS's file cache)
            measure("`nanorotor --version`", [*CLI, "--version"], args.repeat, cwd=d)
            measure("`nanorotor info`", [*CLI, "info"], args.repeat, cwd=d)
            measure("`nanorotor info --json`", [*CLI, "info", "--json"], args.repeat, cwd=d)
            measure("`nanorotor run` (defaults, warm cache)", run, args.repeat, cwd=d)
            if args.figure_process:
                for value, how in (("1", "in a child process"), ("0", "in the run's process")):
                    env = {**os.environ, "NANOROTOR_FIGURE_PROCESS": value}
                    measure(f"`nanorotor run`, figures {how}", run, args.repeat, env=env, cwd=d)
        if args.cold:
            walls, cpus, loads, notes = [], [], [], []
            for _ in range(args.cold_repeat or args.repeat):
                with tempfile.TemporaryDirectory(prefix="numba_cache_") as cache:
                    env = {  # the first run after an install: no kernels, no unit strings
                        **os.environ,
                        "NUMBA_CACHE_DIR": cache,
                        "NANOROTOR_UNITS_CACHE": str(Path(cache) / "units-cache.json"),
                    }
                    loads.append(loadavg())
                    cmd = [*CLI, "run", "--output", out, "--overwrite"]
                    wall, proc = timed(cmd, env=env, cwd=d)
                    walls.append(wall)
                    cpus.append(proc.cpu)
                    notes.append(compile_note(proc))
            print(
                row(
                    "`nanorotor run` (defaults, empty numba cache)",
                    walls,
                    cpus,
                    loads,
                    f" compile reported: {', '.join(notes)} |",
                )
            )
        if args.breakdown:
            breakdown(tmp)


if __name__ == "__main__":
    main()
