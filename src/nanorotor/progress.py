"""A rich progress bar for long runs: trajectories done, trajectory-ms per second, ETA.

Drawn on the given console only when it is a terminal (or a Jupyter notebook with ipywidgets,
which rich draws the bar with) and not ``quiet``.
"""

from __future__ import annotations

import time

__all__ = ["TrajectoryProgress"]


def _jupyter_bar(console) -> bool:
    """Whether rich can draw a live bar in this Jupyter kernel (it needs ipywidgets, and
    warns without it: then no bar is drawn)."""
    if not console.is_jupyter:
        return False
    from importlib.util import find_spec

    return find_spec("ipywidgets") is not None


class TrajectoryProgress:
    """Callable ``progress(done, total)`` that drives a progress bar (use as a context)."""

    def __init__(
        self, console, total: int, duration_ms: float, quiet: bool, label: str = "trajectories"
    ) -> None:
        from rich.progress import (
            BarColumn,
            MofNCompleteColumn,
            Progress,
            TextColumn,
            TimeElapsedColumn,
            TimeRemainingColumn,
        )

        self.duration_ms = duration_ms
        self.enabled = not quiet and (console.is_terminal or _jupyter_bar(console))
        self.start = time.perf_counter()
        self.first: int | None = None
        self.bar = Progress(
            TextColumn(f"[bold]{label}"),
            BarColumn(),
            MofNCompleteColumn(),
            TextColumn("{task.fields[rate]}"),
            TimeElapsedColumn(),
            TextColumn("ETA"),
            TimeRemainingColumn(),
            console=console,
            disable=not self.enabled,
        )
        self.task = self.bar.add_task("run", total=total, rate="")

    def __enter__(self):
        self.bar.__enter__()
        return self

    def __exit__(self, *exc):
        self.bar.__exit__(*exc)

    def __call__(self, done: int, total: int) -> None:
        if self.first is None:
            self.first = done
            self.start = time.perf_counter()
        elapsed = time.perf_counter() - self.start
        rate = (done - self.first) * self.duration_ms / elapsed if elapsed > 0 else 0.0
        self.bar.update(
            self.task, completed=done, total=total, rate=f"{rate:,.0f} traj·ms/s" if rate else ""
        )
