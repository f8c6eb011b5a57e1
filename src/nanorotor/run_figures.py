"""The summary figures of ``nanorotor run``, drawn by a process of their own.

Importing matplotlib and the file's reader (0.35-0.5 s) and drawing the two PNGs (0.15-0.2 s
each, two AMD EPYC cores) take about as long as the default run's ensemble.
:class:`FigureProcess` starts ``python -m nanorotor.run_figures`` when the run starts: the child
imports matplotlib, the file's reader and :mod:`nanorotor.plots` while the parent integrates,
then waits for one line on its stdin, a :class:`FigureJob` as JSON, written once the results
file is complete. It draws the job's figures with :func:`draw` (the same function a single
process uses), prints their paths as one JSON line and exits. The PNGs are the bytes the parent
would draw (tests/test_startup.py).

The child is started only where a core is free for it (:func:`a_core_is_free`): on a machine
whose cores are all busy its imports slow the run down by more than they save, and the parent
draws the figures itself after the run. ``NANOROTOR_FIGURE_PROCESS=1`` starts it always, ``0``
never. A child that gets no job (the run failed, was interrupted or found its file finished) is
terminated, and one that reads the end of its stdin (the parent died) exits without drawing; it
ignores SIGINT, which the parent handles for both.
"""

from __future__ import annotations

import json
import os
import signal
import site
import subprocess
import sys
from dataclasses import asdict, dataclass
from pathlib import Path

__all__ = ["FigureJob", "FigureProcess", "PROCESS_ENV", "a_core_is_free", "draw"]


@dataclass(frozen=True)
class FigureJob:
    """The figures of one results file: ``<stem>_energy.png`` always (mean energy and the
    histograms beside the Boltzmann law at ``temperature``, K), ``<stem>_trajectory0.png`` if
    ``trajectory`` (the file has ``tip_y`` and ``tip_z``)."""

    results: str
    stem: str
    temperature: float
    trajectory: bool

    def paths(self) -> list[Path]:
        """The PNG files the job writes, in order."""
        names = ["energy", "trajectory0"] if self.trajectory else ["energy"]
        return [Path(f"{self.stem}_{n}.png") for n in names]


def draw(job: FigureJob) -> list[Path]:
    """Draw the figures of ``job`` in this process; their paths."""
    from .plots import open_results, plot_run_summary, plot_single_trajectory

    paths = job.paths()
    with open_results(job.results) as ds:
        made = [plot_run_summary(ds, paths[0], job.temperature)]
        if job.trajectory:
            made.append(plot_single_trajectory(ds, paths[1]))
    return made


def _child_env() -> dict[str, str]:
    """This process's environment, with this package's folder first on PYTHONPATH unless it
    is a site folder (a source tree, a test session): the child imports this nanorotor."""
    root = Path(__file__).resolve().parents[1]
    env = dict(os.environ)
    if root not in {Path(p).resolve() for p in site.getsitepackages()}:
        env["PYTHONPATH"] = os.pathsep.join(p for p in (str(root), env.get("PYTHONPATH")) if p)
    return env


#: environment variable: "1" always draws in a child process, "0" never; unset: when a core is
#: free (:func:`a_core_is_free`)
PROCESS_ENV = "NANOROTOR_FIGURE_PROCESS"


def a_core_is_free() -> bool:
    """Whether a child process would find a core of its own now: fewer runnable tasks than
    usable cores (the running count of ``/proc/loadavg``, this process included). Where all
    cores are busy the child's imports slow the run down by more than they save (measured on
    two cores: docs/performance.md, Start-up). True where the count cannot be read."""
    try:
        running = int(Path("/proc/loadavg").read_text().split()[3].split("/")[0])
    except (OSError, ValueError, IndexError):  # not Linux
        return True
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    return running < (cores or 1)


class FigureProcess:
    """A child process that imports the figure modules at once and draws one
    :class:`FigureJob` when it is given; started where a core is free (or as
    ``NANOROTOR_FIGURE_PROCESS`` says), else ``draw`` draws in this process.

    ``draw(job)`` hands it the job and waits for the figures (``RuntimeError`` if the child
    failed; its traceback went to stderr); ``close()``, also on leaving a ``with`` block,
    terminates a child that got no job."""

    def __init__(self) -> None:
        self._proc: subprocess.Popen | None = None
        wanted = os.environ.get(PROCESS_ENV, "")
        if wanted == "0" or (wanted != "1" and not a_core_is_free()):
            return
        if not sys.executable:  # pragma: no cover - an embedded interpreter
            return
        try:
            self._proc = subprocess.Popen(
                [sys.executable, "-m", __name__],
                stdin=subprocess.PIPE,
                stdout=subprocess.PIPE,
                env=_child_env(),
                text=True,
            )
        except OSError:  # pragma: no cover - no interpreter to start
            self._proc = None

    def draw(self, job: FigureJob) -> list[Path]:
        """The figures of ``job``, drawn by the child (or here, without one)."""
        proc, self._proc = self._proc, None
        if proc is None:
            return draw(job)
        out, _ = proc.communicate(json.dumps(asdict(job)) + "\n")
        if proc.returncode != 0:
            raise RuntimeError(
                f"drawing the figures of {job.results} failed (exit status {proc.returncode}; "
                "the error is above)"
            )
        return [Path(p) for p in json.loads(out)]

    def close(self) -> None:
        """End a child that got no job at once (SIGTERM; it has written nothing)."""
        proc, self._proc = self._proc, None
        if proc is not None:
            proc.terminate()
            proc.communicate()

    def __enter__(self) -> FigureProcess:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def _import_the_drawing() -> None:
    """Import what drawing the figures imports, before the job comes: matplotlib with its Agg
    canvas and PNG writer, the file's reader, the bands' module."""
    import h5netcdf  # noqa: F401
    from matplotlib.backends import backend_agg  # noqa: F401
    from PIL import Image

    from . import plots  # noqa: F401
    from .outputs import statistics  # noqa: F401

    Image.preinit()


def main() -> int:
    """The child: import the figure modules, read one job from stdin, draw it, print the paths."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the parent handles Ctrl-C for both
    _import_the_drawing()
    line = sys.stdin.readline()
    if not line.strip():
        return 0
    made = draw(FigureJob(**json.loads(line)))
    print(json.dumps([str(p) for p in made]), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
