"""A rich progress display for long runs: trajectories done, trajectories per second, time left,
and a note while numba compiles the kernels (the first run after an install).

:class:`TrajectoryProgress` is the callable ``progress(done, total)`` that
:func:`nanorotor.ensemble.run_ensemble` (and the sweeps, and :func:`nanorotor.simulate`) call
after each chunk; use it as a context manager. It draws on the given console when that is a
terminal, or a Jupyter notebook with ipywidgets (rich draws the bar with it, and without it only
warns), and not ``quiet``. While it is active it listens to numba's compile events, so that

* a first run says that it compiles the kernels, once per install, and how long that took
  (on a warm cache nothing is compiled and nothing is said), and
* the rate and the time left count the time spent integrating, not compiling.
"""

from __future__ import annotations

import time

__all__ = ["TrajectoryProgress", "CompileWatch", "format_duration"]

#: shown while numba compiles (the cache then keeps the kernels for later runs)
COMPILING = "compiling kernels (once per install) …"


def format_duration(seconds: float) -> str:
    """'42 s', '3 min 05 s', '1 h 02 min' (for the time left)."""
    s = max(0, int(round(seconds)))
    if s < 60:
        return f"{s} s"
    if s < 3600:
        return f"{s // 60} min {s % 60:02d} s"
    return f"{s // 3600} h {s % 3600 // 60:02d} min"


class CompileWatch:
    """Time spent compiling numba kernels in this process while installed (numba's
    ``numba:compile`` event; a kernel loaded from the cache fires none). ``on_start`` /
    ``on_end`` are called when the first compile begins and when the last nested one ends."""

    def __init__(self, on_start=None, on_end=None) -> None:
        self.on_start = on_start
        self.on_end = on_end
        self.seconds = 0.0  #: total compile time so far
        self.count = 0  #: top-level compiles so far
        self._depth = 0
        self._t0 = 0.0
        self._listener = None

    def running(self) -> float:
        """Compile time so far, including a compile in progress."""
        if self._depth:
            return self.seconds + time.perf_counter() - self._t0
        return self.seconds

    def install(self) -> CompileWatch:
        from numba.core import event

        watch = self

        class _Listener(event.Listener):
            def on_start(self, ev):
                if watch._depth == 0:
                    watch._t0 = time.perf_counter()
                    if watch.on_start:
                        watch.on_start()
                watch._depth += 1

            def on_end(self, ev):
                watch._depth -= 1
                if watch._depth == 0:
                    watch.seconds += time.perf_counter() - watch._t0
                    watch.count += 1
                    if watch.on_end:
                        watch.on_end()

        self._listener = _Listener()
        event.register("numba:compile", self._listener)
        return self

    def uninstall(self) -> None:
        if self._listener is not None:
            from numba.core import event

            event.unregister("numba:compile", self._listener)
            self._listener = None


def _jupyter_bar(console) -> bool:
    """Whether rich can draw a live bar in this Jupyter kernel (it needs ipywidgets, and
    warns without it: then no bar is drawn)."""
    if not console.is_jupyter:
        return False
    from importlib.util import find_spec

    return find_spec("ipywidgets") is not None


class TrajectoryProgress:
    """Callable ``progress(done, total)`` that drives a progress bar (use as a context).

    ``console``: a :class:`rich.console.Console` (default: a new one on stderr); ``total``:
    trajectories expected (each call's ``total`` replaces it); ``duration_ms``: simulated time
    per trajectory (for the trajectory-ms rate); ``quiet``: draw and say nothing. Works outside
    the command line, e.g. in a notebook::

        with TrajectoryProgress(total=1000, duration_ms=1.0) as prog:
            run_ensemble(cfg, "out.nc", progress=prog)
    """

    def __init__(
        self,
        console=None,
        total: int = 0,
        duration_ms: float = 0.0,
        quiet: bool = False,
        label: str = "trajectories",
    ) -> None:
        from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn

        if console is None:
            from rich.console import Console

            console = Console(stderr=True)
        self.console = console
        self.duration_ms = duration_ms
        self.quiet = quiet
        self.label = label
        self.enabled = not quiet and (console.is_terminal or _jupyter_bar(console))
        self.start = time.perf_counter()
        self.first: int | None = None
        self.compile_start = 0.0  #: compile seconds already spent at the first call
        self.bar = Progress(
            TextColumn("[bold]{task.description}"),
            BarColumn(),
            MofNCompleteColumn(),
            TextColumn("{task.fields[rate]}"),
            TextColumn("{task.fields[eta]}"),
            console=console,
            disable=not self.enabled,
        )
        self.task = self.bar.add_task(label, total=total, rate="", eta="")
        self.watch = CompileWatch(self._compiling, self._compiled)

    def __enter__(self):
        self.bar.__enter__()
        if not self.quiet:
            try:
                self.watch.install()
            except ImportError:  # pragma: no cover - numba is a dependency
                pass
        return self

    def __exit__(self, *exc):
        self.watch.uninstall()
        self.bar.__exit__(*exc)

    # -- compile notes -------------------------------------------------------------------
    def _compiling(self) -> None:
        if self.enabled:  # the bar's label says it for as long as numba compiles
            self.bar.update(self.task, description=f"[yellow]{COMPILING}")
        elif not self.watch.count:  # a log or a pipe: one line, once
            self.console.print(COMPILING, highlight=False)

    def _compiled(self) -> None:
        self.bar.update(self.task, description=f"[bold]{self.label}")

    def compile_note(self) -> str | None:
        """'compiled kernels in 14.2 s (…)' if this run compiled anything, else None."""
        if not self.watch.count:
            return None
        return (
            f"compiled kernels in {self.watch.seconds:.1f} s "
            "(once per install: later runs load them from numba's cache)"
        )

    # -- progress ------------------------------------------------------------------------
    def integration_seconds(self) -> float:
        """Seconds since the first call, less the time spent compiling since then."""
        elapsed = time.perf_counter() - self.start
        return max(0.0, elapsed - (self.watch.running() - self.compile_start))

    def fields(self, done: int, total: int) -> tuple[str, str]:
        """(rate, time left) as shown: trajectories per second of integration (and
        trajectory-ms per second), and the time left at that rate."""
        seconds = self.integration_seconds()
        n = done - (self.first or 0)
        if n <= 0 or seconds <= 0:
            return "", ""
        tps = n / seconds
        rate = f"{tps:,.1f} traj/s" if tps < 100 else f"{tps:,.0f} traj/s"
        if self.duration_ms:
            rate += f" ({tps * self.duration_ms:,.0f} traj·ms/s)"
        left = max(0, total - done)
        eta = f"{format_duration(left / tps)} left" if left else "done"
        return rate, eta

    def __call__(self, done: int, total: int) -> None:
        if self.first is None:
            self.first = done
            self.start = time.perf_counter()
            self.compile_start = self.watch.running()
        rate, eta = self.fields(done, total)
        self.bar.update(self.task, completed=done, total=total, rate=rate, eta=eta)
