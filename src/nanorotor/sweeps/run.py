"""Sweeps on Dask: the chunks of every point, their assembly into one results file (or into
memory), and ``nanorotor sweep CONFIG --output F.nc [--scheduler ADDRESS]``.

Data flow: plan (all points validated) -> chunks of trajectories of every point, each a pure
function of (point config, trajectory indices) -> Dask futures (local cluster or a remote
scheduler; ``retries`` and Dask's rescheduling of a lost worker's tasks) -> each finished chunk
written atomically, on the client, to ``<output>.chunks/`` -> all chunks assembled in a fixed
order into ``<output>.partial`` -> renamed to ``<output>``. The file therefore does not depend on
the scheduler, the number of workers or the order in which chunks finish, and a killed client
continues with ``resume=True`` from the chunks it had written.
"""

from __future__ import annotations

import json
import math
import threading
import uuid
import warnings
from collections.abc import Callable, Mapping
from pathlib import Path

import numpy as np

from .._version import __version__
from ..config import Config, parse_config
from ..io import (
    ChunkStore,
    Coordinate,
    PointGrid,
    chunks_bytes,
    config_fingerprint,
    ensure_space,
    fill_results,
    planned_bytes,
    results_file_bytes,
    write_results,
)
from ..outputs.wiring import output_plan, size_kwargs
from ..safety import OutputLock, SignalGuard, finished_results, shrink_hint, write_failure
from ..variables import TRAJECTORY_VARIABLES
from .plan import SweepError, SweepPlan, plan_sweep

__all__ = ["run_sweep", "sweep_dataset", "SUMMARY_ATTRS"]

ProgressFn = Callable[[int, int], None]

SUMMARY_ATTRS: dict[str, dict[str, str]] = {
    "final_energy_mean": {
        "units": "K",
        "long_name": "mean over trajectories of energy at the last sample (t = run.duration)",
    },
    "final_energy_sem": {
        "units": "K",
        "long_name": "standard error of final_energy_mean: std (ddof = 1) / sqrt(trajectories); "
        "NaN for a single trajectory",
    },
    "initial_energy_mean": {"units": "K", "long_name": "mean over trajectories of energy at t = 0"},
    "initial_energy_sem": {
        "units": "K",
        "long_name": "standard error of initial_energy_mean (ddof = 1); NaN for one trajectory",
    },
    "energy_mean": {"units": "K", "long_name": "mean over trajectories of energy, per sample"},
    "clip_count_total": {
        "units": "1",
        "long_name": "sum over trajectories of clip_count (samples with 1 + chi R^2 q q' < 0)",
    },
    "clipped_trajectories": {
        "units": "1",
        "long_name": "number of trajectories with clip_count > 0",
    },
}

# ---------------------------------------------------------------------------------------------
# Work: one chunk of one point (runs on a Dask worker)
# ---------------------------------------------------------------------------------------------

_KERNEL_LOCK = threading.Lock()


def _chunk_task(resolved: dict, start: int, stop: int, version: str) -> dict[str, np.ndarray]:
    """Observables of trajectories start..stop of the point config ``resolved`` (pure)."""
    if version != __version__:
        raise RuntimeError(
            f"nanorotor version mismatch: the client runs {version}, this worker "
            f"{__version__}; install the same version everywhere"
        )
    import numba

    from ..ensemble import chunk_result

    cfg = parse_config(resolved, "(sweep chunk)")
    idx = np.arange(start, stop)
    try:
        layer = numba.threading_layer()
    except ValueError:  # no parallel kernel has run yet in this process
        layer = None
    if layer in (None, "workqueue"):  # workqueue is not thread-safe: one kernel at a time
        with _KERNEL_LOCK:
            return chunk_result(cfg, idx, workers=1)
    return chunk_result(cfg, idx, workers=1)


# ---------------------------------------------------------------------------------------------
# Assembly: chunk files -> one results file, in a fixed order
# ---------------------------------------------------------------------------------------------


def _coordinate_data(values: tuple) -> np.ndarray:
    if all(isinstance(v, str) for v in values):
        return np.array(values, dtype=object)
    if all(isinstance(v, int) for v in values):
        return np.array(values, dtype=np.int64)
    return np.array(values, dtype=np.float64)


def _sem(x: np.ndarray) -> float:
    return float(x.std(ddof=1) / math.sqrt(x.size)) if x.size > 1 else math.nan


def _grid(plan: SweepPlan) -> tuple[PointGrid, tuple[str, ...]]:
    """The sweep's leading dimensions and parameter coordinates (and, in zip mode, the names
    the other per-point variables list in their "coordinates" attribute)."""
    coords = []
    if plan.mode != "grid":
        coords.append(
            Coordinate(
                "point",
                ("point",),
                np.arange(plan.shape[0], dtype=np.int64),
                {"long_name": "sweep point (zip mode)"},
            )
        )
    for p in plan.parameters:
        attrs = {"units": p.units} if p.units is not None else {}
        attrs |= {"long_name": f"swept config key {p.name}", "config_key": p.name}
        dims = (p.name,) if plan.mode == "grid" else ("point",)
        coords.append(Coordinate(p.name, dims, _coordinate_data(p.values), attrs))
    zipped = tuple(p.name for p in plan.parameters) if plan.mode != "grid" else ()
    return PointGrid(plan.dims, plan.shape, tuple(coords)), zipped


class _PointSummaries:
    """Per-point ensemble summaries of a sweep, accumulated chunk by chunk in the writer's
    fixed order (so they do not depend on chunking): final/initial energy mean and SEM, the
    mean energy over time, clip counts."""

    def __init__(self, plan: SweepPlan) -> None:
        base = plan.base
        self.N, self.S, self.shape = base.run.trajectories, base.n_samples, plan.shape
        self.has_energy = "energy" in base.output.variables
        names = (
            ["final_energy_mean", "final_energy_sem", "initial_energy_mean", "initial_energy_sem"]
            if self.has_energy
            else []
        ) + ["clip_count_total", "clipped_trajectories"]
        self.data = {
            n: np.zeros(self.shape, dtype=np.int64 if n.startswith("clip") else np.float64)
            for n in names
        }
        self.energy_mean = np.zeros((*self.shape, self.S)) if self.has_energy else None
        self._point = -1

    def _start(self, i: int) -> None:
        self._point = i
        self.first, self.last = np.empty(self.N), np.empty(self.N)
        self.acc = np.zeros(self.S)
        self.clips = np.empty(self.N, dtype=np.int64)

    def _close(self, idx: tuple[int, ...]) -> None:
        if self.has_energy:
            self.data["final_energy_mean"][idx] = self.last.mean()
            self.data["final_energy_sem"][idx] = _sem(self.last)
            self.data["initial_energy_mean"][idx] = self.first.mean()
            self.data["initial_energy_sem"][idx] = _sem(self.first)
            self.energy_mean[idx] = self.acc / self.N
        self.data["clip_count_total"][idx] = self.clips.sum()
        self.data["clipped_trajectories"][idx] = np.count_nonzero(self.clips)

    def add(self, i: int, idx: tuple[int, ...], start: int, arrays: dict) -> None:
        if i != self._point:
            self._start(i)
        stop = start + arrays["clip_count"].shape[0]
        self.clips[start:stop] = arrays["clip_count"]
        if self.has_energy:
            e = arrays["energy"]
            self.first[start:stop] = e[:, 0]
            self.last[start:stop] = e[:, -1]
            for row in e:  # trajectory order: the sum does not depend on chunking
                self.acc += row
        if stop == self.N:
            self._close(idx)

    def write(self, f, dims: tuple[str, ...], zipped: tuple[str, ...]) -> None:
        for name, data in self.data.items():
            v = f.create_variable(name, dims, data=data)
            for key, val in SUMMARY_ATTRS[name].items():
                v.attrs[key] = val
        # with [output] statistics = ["energy"] the file has energy_mean of the reductions
        if self.has_energy and "energy_mean" not in f.variables:
            v = f.create_variable("energy_mean", dims + ("time",), data=self.energy_mean)
            for key, val in SUMMARY_ATTRS["energy_mean"].items():
                v.attrs[key] = val
        if zipped:
            for v in f.variables.values():
                if v.dimensions and v.dimensions[0] == "point" and v.name not in zipped:
                    if v.name != "point":
                        v.attrs["coordinates"] = " ".join(zipped)


def _assemble(
    plan: SweepPlan,
    store: ChunkStore,
    bounds: list[tuple[int, int]],
    output: Path,
    attrs: dict,
    check: Callable[[], None] | None = None,
) -> None:
    """The sweep's results file: the per-trajectory series of every point (io.write_results),
    the per-point summaries and, with ``[output]`` reductions, their statistics per point."""
    write_results(store, output, **_layout(plan, bounds, attrs), check=check)


def _layout(plan: SweepPlan, bounds: list[tuple[int, int]], attrs: dict) -> dict:
    """The keyword arguments of ``io.write_results`` / ``io.fill_results`` for a sweep: the
    base config's variables and times, the grid of points, the per-point summaries (filled
    chunk by chunk, written at the end) and the reductions."""
    grid, zipped = _grid(plan)
    summaries = _PointSummaries(plan)
    return {
        "variables": plan.base.output.variables,
        "times": plan.base.sample_times(),
        "n_traj": plan.base.run.trajectories,
        "bounds": bounds,
        "attrs": attrs,
        "grid": grid,
        "on_chunk": summaries.add,
        "finish": lambda f: summaries.write(f, plan.dims, zipped),
        "reductions": output_plan(plan.base),
        "series_dtype": plan.base.output.series_dtype,
    }


# ---------------------------------------------------------------------------------------------
# Run
# ---------------------------------------------------------------------------------------------


def _file_attrs(plan: SweepPlan) -> dict:
    from ..ensemble import file_attrs

    attrs = file_attrs(plan.base)
    attrs["title"] = "nanorotor sweep"
    attrs["sweep_mode"] = plan.mode
    attrs["sweep"] = json.dumps(plan.description(), sort_keys=True)
    return attrs


def _check_versions(client) -> None:
    """Refuse a cluster whose workers run another nanorotor (or none)."""
    import importlib.metadata

    try:
        found = client.run(importlib.metadata.version, "nanorotor")
    except Exception as exc:  # PackageNotFoundError, or a worker that cannot run it
        raise SweepError(
            f"a Dask worker has no nanorotor installed ({exc!r}); install nanorotor "
            f"{__version__} in every worker's environment"
        ) from None
    bad = {w: v for w, v in found.items() if v != __version__}
    if bad:
        w, v = next(iter(bad.items()))
        raise SweepError(
            f"Dask worker {w} runs nanorotor {v}, this client {__version__}; "
            "install the same version everywhere"
        )


def _checked_size(plan: SweepPlan, client, scheduler, workers, retries: int, chunk_size) -> int:
    """The chunk size of a sweep, after refusing contradictory execution arguments."""
    if client is not None and scheduler is not None:
        raise SweepError("give either client or scheduler, not both")
    if workers is not None:
        if client is not None or scheduler is not None:
            raise SweepError(
                "workers sizes the local cluster only; size a remote cluster with "
                "`dask worker --nworkers N --nthreads 1`"
            )
        if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
            raise SweepError(f"workers must be an integer >= 1, got {workers!r}")
    if retries < 0:
        raise SweepError(f"retries must be >= 0, got {retries}")
    size = chunk_size or plan.base.run.chunk_size
    if size < 1:
        raise SweepError(f"chunk_size must be >= 1, got {size}")
    return size


def _tasks(plan: SweepPlan, size: int):
    """(trajectory bounds of one point's chunks, every chunk of the sweep as (k, point,
    bounds)); chunk k = point * len(bounds) + c."""
    N = plan.base.run.trajectories
    bounds = [(s, min(N, s + size)) for s in range(0, N, size)]
    tasks = [
        (i * len(bounds) + c, i, b) for i in range(len(plan.points)) for c, b in enumerate(bounds)
    ]
    return bounds, tasks


def _fingerprint(plan: SweepPlan, resolved: list[dict], size: int) -> str:
    return config_fingerprint(
        {"sweep": plan.description(), "points": resolved, "_chunk": size, "_version": __version__}
    )


def sweep_dataset(
    plan: SweepPlan,
    *,
    client=None,
    scheduler: str | None = None,
    workers: int | None = None,
    chunk_size: int | None = None,
    retries: int = 2,
    progress: ProgressFn | None = None,
):
    """Run the sweep ``plan`` (:func:`plan_sweep`) in memory and return its results as an
    ``xarray.Dataset``: the same chunks (on the same Dask client, scheduler or local cluster
    as :func:`run_sweep`) and the same assembly, into memory instead of a file, so the
    Dataset equals ``xarray.open_dataset`` of the file ``run_sweep`` writes (tested)."""
    from ..ensemble import _Unguarded
    from ..inmemory import MemoryFile, MemoryStore

    size = _checked_size(plan, client, scheduler, workers, retries, chunk_size)
    resolved = [p.to_toml_dict() for p in plan.points]
    bounds, tasks = _tasks(plan, size)
    total = len(plan.points) * plan.base.run.trajectories
    store = MemoryStore()
    if progress:
        progress(0, total)
    with _connect(client, scheduler, workers) as cl:
        _check_versions(cl)
        _execute(
            cl,
            plan,
            resolved,
            tasks,
            store,
            _fingerprint(plan, resolved, size),
            retries,
            0,
            total,
            progress,
            _Unguarded(),
        )
    f = MemoryFile()
    fill_results(f, store, **_layout(plan, bounds, _file_attrs(plan)))
    return f.to_dataset()


def run_sweep(
    base: Config | Mapping | str | Path,
    sweep_spec: Mapping | None,
    output: str | Path,
    *,
    client=None,
    scheduler: str | None = None,
    workers: int | None = None,
    resume: bool = False,
    progress: ProgressFn | None = None,
    chunk_size: int | None = None,
    retries: int = 2,
    overwrite: bool = True,
    notify: Callable[[str], None] | None = None,
) -> Path:
    """Run a sweep and write ``output`` (netCDF); return its path.

    ``base``: a :class:`Config`, a TOML-like dict or a TOML path (its ``[sweep]`` table is used
    when ``sweep_spec`` is None). Work goes to ``client`` (a ``distributed.Client``, left open),
    or to the scheduler at ``scheduler`` ("tcp://host:8786"), or else to a local cluster of
    ``workers`` processes (default: all cores). Every finished chunk is checkpointed in
    ``<output>.chunks/``; ``resume`` reuses the chunks of an interrupted identical sweep.
    ``progress(done, total)`` is called with trajectories (over all points) done. The file does
    not depend on the scheduler, the workers, ``chunk_size`` or completion order.
    Raises :class:`SweepError` (before any work is submitted) for a malformed sweep. The local
    cluster starts worker processes by spawning: call this under ``if __name__ == "__main__":``
    in a script.

    Existing results, a second run on the same output, a full disk and SIGINT/SIGTERM behave
    as in :func:`~nanorotor.ensemble.run_ensemble` (``overwrite``, ``notify``; a signal
    cancels the chunks not yet finished and keeps the written ones).
    """
    plan = plan_sweep(base, sweep_spec)
    output = Path(output)
    if output.suffix != ".nc":
        raise SweepError(f"output must end in .nc, got {output}")
    size = _checked_size(plan, client, scheduler, workers, retries, chunk_size)
    N = plan.base.run.trajectories
    resolved = [p.to_toml_dict() for p in plan.points]
    fingerprint = _fingerprint(plan, resolved, size)
    try:
        output.parent.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise write_failure(output, 0, exc, "", "") from None
    expected = {"config": plan.base.to_toml_dict(), "sweep": plan.description()}
    with OutputLock(output), SignalGuard(notify) as guard:
        note = finished_results(output, expected, resume=resume, overwrite=overwrite)
        if note:
            (notify or _log)(note)
            return output
        total = len(plan.points) * N
        store = ChunkStore(
            output,
            {"kind": "sweep", **expected, "chunk_size": size},
            resume=resume,
            overwrite=overwrite,
            total=total,
            hint=shrink_hint(plan.base),
            notify=notify,
        )
        S, names = plan.base.n_samples, plan.base.output.variables
        kw = size_kwargs(plan.base)
        results_bytes = results_file_bytes([*names, *TRAJECTORY_VARIABLES], N, S, plan.shape, **kw)
        if not store.chunks:  # by arithmetic, before any list of chunks is made
            try:
                ensure_space(
                    store,
                    [chunks_bytes(names, N, S, size, copies=len(plan.points), **kw)],
                    output,
                    results_bytes,
                )
            except BaseException:
                store.remove()
                raise
        bounds, tasks = _tasks(plan, size)
        pending = [t for t in tasks if not store.done(t[0])]
        done = total - sum(b[1] - b[0] for _, _, b in pending)
        with store.lifetime():
            if store.chunks:  # resuming: what is left
                ensure_space(
                    store,
                    [planned_bytes(names, b[1] - b[0], S, **kw) for _, _, b in pending],
                    output,
                    results_bytes,
                )
            if progress:
                progress(done, total)
            if pending:
                with _connect(client, scheduler, workers) as cl:
                    _check_versions(cl)
                    done = _execute(
                        cl,
                        plan,
                        resolved,
                        pending,
                        store,
                        fingerprint,
                        retries,
                        done,
                        total,
                        progress,
                        guard,
                    )
            guard.check(done, total)
            _assemble(
                plan, store, bounds, output, _file_attrs(plan), lambda: guard.check(done, total)
            )
    return output


def _log(message: str) -> None:
    import logging

    logging.getLogger("nanorotor").warning(message)


class _connect:
    """The client to submit to: the given one (left open), a remote one, or a local cluster."""

    def __init__(self, client, scheduler, workers) -> None:
        self.client, self.scheduler, self.workers = client, scheduler, workers
        self.owned: list = []

    def __enter__(self):
        if self.client is not None:
            return self.client
        from distributed import Client, LocalCluster

        if self.scheduler is not None:
            try:
                c = Client(self.scheduler, timeout="20s")
            except (OSError, TimeoutError, ValueError) as exc:
                raise SweepError(
                    f"cannot connect to the Dask scheduler {self.scheduler!r}: {exc}"
                ) from None
            self.owned.append(c)
            return c
        from ..ensemble import default_workers

        with warnings.catch_warnings():  # the HTTP server moves off a taken port 8787: fine
            warnings.filterwarnings("ignore", message="Port 8787 is already in use")
            cluster = LocalCluster(
                n_workers=self.workers or default_workers(),
                threads_per_worker=1,
                processes=True,
                host="127.0.0.1",
                dashboard_address=None,
            )
        self.owned.append(cluster)
        c = Client(cluster)
        self.owned.append(c)
        return c

    def __exit__(self, *exc) -> None:
        for obj in reversed(self.owned):
            try:
                obj.close()
            except Exception:  # noqa: BLE001 - closing must not hide the real error
                pass


def _execute(
    client, plan, resolved, pending, store, fingerprint, retries, done, total, progress, guard
) -> int:
    """Submit the pending chunks and write each as it finishes; return trajectories done.

    After a signal (``guard``) the chunks already finished are written and the rest are
    cancelled."""
    import time

    from distributed import as_completed

    token = uuid.uuid4().hex[:8]
    meta = {}
    futures = []
    for k, i, (start, stop) in pending:
        fut = client.submit(
            _chunk_task,
            resolved[i],
            start,
            stop,
            __version__,
            key=f"nanorotor-sweep-{fingerprint}-{token}-{k:06d}",
            retries=retries,
        )
        meta[fut.key] = (k, i, start, stop)
        futures.append(fut)
    left = len(futures)
    try:
        ready = as_completed(futures)
        while left:
            stopping = guard.stopping  # after a signal: write what has finished, then stop
            batch = ready.next_batch(block=False)
            if stopping and not batch:
                break
            if not batch:
                time.sleep(0.05)  # poll, so that a signal is seen while waiting
                continue
            if stopping:
                left = len(batch)  # this batch is the last
            for fut in batch:
                left -= 1
                k, i, start, stop = meta[fut.key]
                try:
                    arrays = fut.result()
                except Exception as exc:
                    shown = ", ".join(f"{n} = {v!r}" for n, v in plan.point_values(i).items())
                    raise RuntimeError(
                        f"sweep point {shown}, trajectories {start}..{stop - 1} failed: {exc!r}"
                    ) from exc
                store.write(k, start, arrays)
                fut.release()
                done += stop - start
                if progress:
                    progress(done, total)
    finally:
        client.cancel([f for f in futures if not f.done()])
    return done
