"""What a long run needs to survive the real world, shared by ``run`` and ``sweep``.

* :func:`free_bytes` — the one free-space query (tests patch it);
* :class:`WriteFailed` — a write that failed (disk full or any other error), with one message
  naming the file, the space needed and free, what was kept and how to shrink the output;
* :class:`RunRefused` — existing results, foreign checkpoints or a locked output (exit 2);
* :class:`Interrupted` — SIGINT/SIGTERM turned into a clean stop at the next safe point;
* :class:`OutputLock` — one run per output (an ``flock`` on ``<output>.lock``);
* :class:`SignalGuard` — the handlers that turn the first signal into :class:`Interrupted`;
* :func:`first_difference` and :func:`finished_results` — compare what is on disk with what is
  asked for;
* :func:`cli_errors` — the command line's translation of all of these into one message and an
  exit status (2 refusal, 1 I/O failure, 130/143 signal).

No physics here.
"""

from __future__ import annotations

import errno
import json
import os
import shutil
import signal
import socket
import threading
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

try:  # POSIX; elsewhere runs are not locked
    import fcntl
except ImportError:  # pragma: no cover - Windows
    fcntl = None  # type: ignore[assignment]

__all__ = [
    "RunRefused",
    "WriteFailed",
    "Interrupted",
    "OutputLock",
    "SignalGuard",
    "free_bytes",
    "format_bytes",
    "first_difference",
    "finished_results",
    "shrink_hint",
    "cli_errors",
]

Notify = Callable[[str], None]

#: errno values that mean "no room": the message then talks about space
SPACE_ERRNOS = (errno.ENOSPC, errno.EDQUOT, errno.EFBIG)


class RunRefused(Exception):
    """The run will not start: it would replace or mix up existing results (exit status 2)."""

    exit_code = 2


class WriteFailed(Exception):
    """A results or checkpoint file could not be written (exit status 1).

    ``path``: the file; ``needed``/``free``: bytes; ``cause``: the OSError.
    """

    exit_code = 1

    def __init__(
        self, message: str, path: Path, needed: int, free: int, cause: BaseException
    ) -> None:
        super().__init__(message)
        self.path, self.needed, self.free, self.cause = Path(path), needed, free, cause


class WillNotFit(WriteFailed):
    """The run's files would not fit in the free space: refused before any work (exit status
    2, like any other refusal); the message is that of :func:`write_failure`."""

    exit_code = 2


class Interrupted(KeyboardInterrupt):
    """The run stopped on SIGINT or SIGTERM after the work in flight; checkpoints are kept."""

    def __init__(self, done: int, total: int, signum: int) -> None:
        super().__init__(done, total, signum)
        self.done, self.total, self.signum = done, total, signum

    @property
    def exit_code(self) -> int:
        """128 + the signal number: 130 for SIGINT, 143 for SIGTERM."""
        return 128 + self.signum

    def __str__(self) -> str:
        return f"interrupted after {self.done} of {self.total} trajectories; {RESUME}"


# ---------------------------------------------------------------------------------------------
# Disk space
# ---------------------------------------------------------------------------------------------


def _existing(path: Path) -> Path:
    p = Path(os.path.abspath(path))
    while not p.exists() and p != p.parent:
        p = p.parent
    return p


def free_bytes(path: str | Path) -> int:
    """Bytes free to this user on the filesystem that holds (or will hold) ``path``."""
    return shutil.disk_usage(_existing(Path(path))).free


def mount_point(path: str | Path) -> Path:
    """The mount point of the filesystem that holds (or will hold) ``path``."""
    p = _existing(Path(path))
    while not os.path.ismount(p):
        p = p.parent
    return p


def format_bytes(n: float) -> str:
    """``14.4 MB``: decimal units, three significant digits."""
    for unit in ("B", "kB", "MB", "GB", "TB"):
        if abs(n) < 1000 or unit == "TB":
            return f"{n:.0f} {unit}" if unit == "B" else f"{n:.3g} {unit}"
        n /= 1000
    return f"{n:.3g} TB"  # pragma: no cover


def write_failure(
    path: Path,
    needed: int,
    cause: BaseException,
    kept: str,
    hint: str,
    detail: str = "",
    kind: type[WriteFailed] = WriteFailed,
) -> WriteFailed:
    """The one message for a failed write: the file, the space needed and free, what is kept
    and how to make the output smaller (``detail``: what the needed bytes are made of)."""
    try:
        free = free_bytes(path)
    except OSError:
        free = -1
    code = getattr(cause, "errno", None)
    if code in SPACE_ERRNOS:
        why = "no space left on the device"
    else:
        why = getattr(cause, "strerror", None) or str(cause) or type(cause).__name__
    where = f"on {mount_point(path)}" if free >= 0 else ""
    free_text = f"{format_bytes(free)} free {where}".strip() if free >= 0 else "free space unknown"
    parts = [
        f"cannot write {path}: {why} (it needs about {format_bytes(needed)}{detail}, {free_text})."
    ]
    if kept:
        parts.append(kept)
    if hint:
        parts.append(hint)
    return kind(" ".join(parts), path, needed, free, cause)


def shrink_hint(config) -> str:
    """How the ``[output]`` keys of ``config`` (a :class:`~nanorotor.config.Config`) shrink the
    files: the series take trajectories x samples x variables x 8 bytes (4 with
    ``precision = "float32"``); the exact quantiles of each ``statistics`` variable keep the
    same per variable in the checkpoints; final values and PSDs are small."""
    out = config.output
    dt, variables = out.sample_interval, out.variables
    parts = [
        f"To make the files smaller, raise [output] sample_interval (now {dt:g} s; doubling it "
        "halves them)",
        f"record fewer [output] variables (now {len(variables)}: "
        f"{', '.join(variables) or 'none'}; [] writes none and keeps the reductions)",
    ]
    if variables and out.series_dtype == "float64":
        parts.append('set [output] precision = "float32" (halves the series)')
    if out.statistics:
        parts.append(
            f"or name fewer [output] statistics (now {', '.join(out.statistics)}: their "
            "exact quantiles keep every trajectory's series in the checkpoints)"
        )
    else:
        parts[-1] = "or " + parts[-1]
    return ", ".join(parts) + "."


# ---------------------------------------------------------------------------------------------
# Comparing what is on disk with what is asked for
# ---------------------------------------------------------------------------------------------


def first_difference(old: Any, new: Any, prefix: str = "") -> tuple[str, Any, Any] | None:
    """The first dotted key (in ``new``'s order, then ``old``'s) whose values differ, with the
    two values (``None`` for a missing key); ``None`` if the two are equal."""
    if isinstance(old, dict) and isinstance(new, dict):
        for key in list(new) + [k for k in old if k not in new]:
            name = f"{prefix}.{key}" if prefix else str(key)
            if key not in old or key not in new:
                return name, old.get(key), new.get(key)
            found = first_difference(old[key], new[key], name)
            if found:
                return found
        return None
    return None if old == new else (prefix or "(value)", old, new)


def describe_difference(diff: tuple[str, Any, Any], old_label: str, new_label: str) -> str:
    """``run.seed (the results file: 1, this config: 2)``."""
    key, old, new = diff
    key = key.removeprefix("config.")

    def show(v: Any) -> str:
        return "absent" if v is None else json.dumps(v)

    return f"{key} ({old_label}: {show(old)}, {new_label}: {show(new)})"


def _comparable(config: dict) -> dict:
    """A resolved config without the keys that do not change the results (chunking)."""
    out = json.loads(json.dumps(config))
    out.get("run", {}).pop("chunk_size", None)
    return out


def results_identity(path: Path) -> dict | None:
    """What a finished results file holds: ``{"config": ..., "sweep": ...}`` from its attrs,
    plus ``nanorotor_version``; ``None`` if it is not a readable nanorotor results file."""
    import h5netcdf

    try:
        with h5netcdf.File(path, "r") as f:
            attrs = dict(f.attrs)
    except (OSError, ValueError, KeyError):
        return None
    if "config" not in attrs:
        return None
    try:
        ident: dict = {"config": _comparable(json.loads(attrs["config"]))}
        if "sweep" in attrs:
            ident["sweep"] = json.loads(attrs["sweep"])
    except (TypeError, ValueError):
        return None
    ident["nanorotor_version"] = str(attrs.get("nanorotor_version", "unknown"))
    return ident


def finished_results(output: Path, expected: dict, *, resume: bool, overwrite: bool) -> str | None:
    """Decide what to do with an existing ``output``; the caller holds the output's lock.

    ``expected``: ``{"config": resolved config, "sweep": description (sweeps only)}``.
    Returns a message when ``output`` is a finished file of this config and ``resume`` is set
    (nothing to do); ``None`` when the run should go ahead (no file, or ``overwrite``: it is
    replaced atomically once the new one is complete). Raises :class:`RunRefused` otherwise,
    naming the first key that differs.
    """
    output = Path(output)
    if not output.exists():
        return None
    held = results_identity(output)
    want = {k: (_comparable(v) if k == "config" else v) for k, v in expected.items()}
    if held is None:
        if overwrite:
            return None
        raise RunRefused(
            f"{output} exists and is not a readable nanorotor results file; give --overwrite "
            "to replace it, or choose another --output"
        )
    version = held.pop("nanorotor_version")
    diff = first_difference(held, want)
    if diff is None and resume:
        from ._version import __version__

        by = "" if version == __version__ else f" (written by nanorotor {version})"
        return f"{output} is already finished with this config{by}: nothing to do"
    if overwrite:
        return None
    if diff is None:
        raise RunRefused(
            f"{output} exists: a finished run of this config. Give --resume to keep it, "
            "--overwrite to compute it again, or choose another --output"
        )
    what = describe_difference(diff, "the results file", "this config")
    if resume:
        raise RunRefused(
            f"{output} holds the results of another config; the first key that differs is "
            f"{what}. Give --overwrite to replace it, or choose another --output"
        )
    raise RunRefused(
        f"{output} exists (results of another config; the first key that differs is {what}). "
        "Give --overwrite to replace it, or choose another --output"
    )


# ---------------------------------------------------------------------------------------------
# One run per output
# ---------------------------------------------------------------------------------------------


class OutputLock:
    """An exclusive lock on ``<output>.lock`` for the whole run (context manager).

    ``flock`` is released by the kernel when the process dies, so a lock file left by a killed
    run does not block the next one. A second run on the same output is refused
    (:class:`RunRefused`) with the holder's pid and host.
    """

    def __init__(self, output: str | Path) -> None:
        output = Path(output)
        self.path = output.with_name(output.name + ".lock")
        self.output = output
        self.fd: int | None = None

    def __enter__(self) -> OutputLock:
        if fcntl is None:  # pragma: no cover - Windows
            return self
        while True:
            try:
                fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o644)
            except OSError as exc:
                raise write_failure(self.path, 0, exc, "", "") from None
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                try:
                    holder = os.pread(fd, 200, 0).decode(errors="replace").strip()
                finally:
                    os.close(fd)
                holder = holder or "another process"
                raise RunRefused(
                    f"another nanorotor run is writing {self.output} ({holder}; lock "
                    f"{self.path}); wait for it to finish, or choose another --output"
                ) from None
            try:  # the holder we waited for may have removed the file: lock the one in place
                same = os.stat(self.path).st_ino == os.fstat(fd).st_ino
            except FileNotFoundError:
                same = False
            if same:
                break
            os.close(fd)
        self.fd = fd
        stamp = time.strftime("%Y-%m-%d %H:%M:%S UTC", time.gmtime())
        try:
            os.ftruncate(fd, 0)
            os.pwrite(
                fd, f"pid {os.getpid()} on {socket.gethostname()} since {stamp}\n".encode(), 0
            )
        except OSError:  # a full disk: the lock holds without the note
            pass
        return self

    def __exit__(self, *exc) -> None:
        if self.fd is None:
            return
        try:
            os.unlink(self.path)
        except OSError:
            pass
        os.close(self.fd)
        self.fd = None


# ---------------------------------------------------------------------------------------------
# Signals
# ---------------------------------------------------------------------------------------------

SIGNALS = (signal.SIGINT, signal.SIGTERM)


class SignalGuard:
    """SIGINT/SIGTERM -> stop at the next safe point (context manager).

    The first signal only sets :attr:`signum` (and says so through ``notify``); the run checks
    :meth:`check` between chunks and raises :class:`Interrupted` there, so that the chunk in
    flight is finished and written (or dropped) and the checkpoints stay consistent. The
    default action is restored at once, so a second signal stops the process immediately
    (finished checkpoints are still intact: every file is written under a temporary name).
    Outside the main thread (no signal handlers there) the guard does nothing.
    """

    def __init__(self, notify: Notify | None = None) -> None:
        self.notify = notify
        self.signum: int | None = None
        self._old: dict[int, Any] = {}

    @property
    def stopping(self) -> bool:
        return self.signum is not None

    def __enter__(self) -> SignalGuard:
        if threading.current_thread() is threading.main_thread():
            for s in SIGNALS:
                self._old[s] = signal.getsignal(s)
                signal.signal(s, self._handle)
        return self

    def _handle(self, signum: int, frame) -> None:
        if self.signum is None:
            self.signum = signum
        for s in SIGNALS:  # a second signal acts at once
            signal.signal(s, signal.SIG_DFL)
        if self.notify is not None:
            name = signal.Signals(signum).name
            self.notify(
                f"{name} received: stopping after the work in flight (send it again to stop "
                "at once; finished checkpoints are kept either way)"
            )

    def __exit__(self, *exc) -> None:
        for s, old in self._old.items():
            signal.signal(s, old if old is not None else signal.SIG_DFL)
        self._old.clear()

    def check(self, done: int, total: int) -> None:
        """Raise :class:`Interrupted` if a signal came."""
        if self.signum is not None:
            raise Interrupted(done, total, self.signum)


def ignore_interrupts() -> None:
    """Initializer of worker processes: Ctrl-C goes to the parent, which decides."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)


# ---------------------------------------------------------------------------------------------
# The command line's side
# ---------------------------------------------------------------------------------------------


RESUME = "run the same command with --resume to continue"


@contextmanager
def cli_errors(console, again: str = RESUME) -> Iterator[None]:
    """Turn the errors of a run into one message on ``console`` and an exit status.

    ``again``: how to continue after an interrupt (``reproduce`` resumes without a flag).
    """
    import typer
    from rich.markup import escape

    def fail(message: str, code: int, prefix: str = "[bold red]error:[/] "):
        console.print(f"{prefix}{escape(message)}", highlight=False, soft_wrap=True)
        raise typer.Exit(code=code)

    try:
        yield
    except Interrupted as exc:
        text = f"interrupted after {exc.done} of {exc.total} trajectories; {again}"
        fail(text, exc.exit_code, prefix="")
    except KeyboardInterrupt:
        fail(f"interrupted; {again}", 130, prefix="")
    except RunRefused as exc:
        fail(str(exc), exc.exit_code)
    except WriteFailed as exc:
        fail(str(exc), exc.exit_code)
    except OSError as exc:  # any other file-system failure: one line, no traceback
        fail(str(exc), 1)
