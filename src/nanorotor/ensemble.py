"""Ensembles: chunks of trajectories, seeds, workers, checkpoints and progress.

Data flow: config -> System -> initial states of chunk k -> integrator -> observables ->
chunk file -> (all chunks) -> results file. Trajectory k's initial state depends only on
(seed, k) and each trajectory is integrated independently, so the results do not depend on
``workers`` or ``chunk_size``.
"""

from __future__ import annotations

import json
import math
import multiprocessing
import os
from collections.abc import Callable
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from pathlib import Path

import numpy as np

from ._version import __version__
from .config import Config
from .io import (
    ChunkStore,
    chunks_bytes,
    ensure_space,
    fill_results,
    planned_bytes,
    results_file_bytes,
    write_results,
)
from .observables import observables, rigid_observables
from .outputs.wiring import chunk_outputs, size_kwargs
from .rigid_system import RigidSystem
from .safety import (
    OutputLock,
    SignalGuard,
    finished_results,
    ignore_interrupts,
    shrink_hint,
    write_failure,
)
from .system import System
from .thermal import EulerStates, fixed_states, thermal_states
from .variables import LOOP_VARIABLES, TRAJECTORY_VARIABLES

__all__ = [
    "run_ensemble",
    "initial_states",
    "integrate_states",
    "default_workers",
    "run_identity",
    "simulate_ensemble",
]

ProgressFn = Callable[[int, int], None]


def default_workers() -> int:
    """All cores this process may use."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - not Linux
        return os.cpu_count() or 1


def initial_states(config: Config, system, indices):
    """Initial states of trajectories ``indices``: thermal (seeded) or the fixed [initial].

    A symmetric top gets :class:`~nanorotor.thermal.EulerStates`, a general body (q, pi)
    arrays (N, 4), (N, 3) (unit quaternions body -> lab, body angular momenta)."""
    idx = np.atleast_1d(np.asarray(indices))
    i = config.initial
    if isinstance(system, RigidSystem):
        from .models import rigid

        if i is None:
            return rigid.thermal_states(system.rotor, idx, config.run.seed, system.temperature)
        q0, w0 = i.orientation_and_rates()
        q = np.tile(np.array(q0), (len(idx), 1))
        pi = np.tile(system.rotor.inertia * np.array(w0), (len(idx), 1))
        return q, pi
    if i is not None:
        if i.by_quaternion:
            return euler_states_from_quaternion(
                len(idx), i.unit_quaternion(), i.body_rates(), system
            )
        return fixed_states(len(idx), *i.euler())
    return thermal_states(system, idx, config.run.seed)


def euler_states_from_quaternion(count: int, q, body_rates, system: System) -> EulerStates:
    """``count`` copies of the symmetric-top state of orientation q (body -> lab; the symmetry
    axis is body z) and body angular velocity (rad/s): the z-y'-z'' Euler angles of R(q) and
    their rates (inverse of paper Eqs. A7-A9)."""
    from .models.rigid import rotation_matrix
    from .state import angle_rates_from_body

    R = rotation_matrix(np.asarray(q, dtype=float))
    # beta = 0 or pi (singular Euler angles) is refused by the config (Config._shape_fits)
    beta = float(np.arccos(np.clip(R[2, 2], -1.0, 1.0)))
    alpha = float(np.arctan2(R[1, 2], R[0, 2]))
    gamma = float(np.arctan2(R[2, 1], -R[2, 0]))
    w1, w2, w3 = (float(w) for w in body_rates)
    alpha_dot, beta_dot = angle_rates_from_body(beta, gamma, w1, w2)
    return fixed_states(count, alpha, beta, gamma, float(alpha_dot), float(beta_dot), w3)


def integrate_states(
    config: Config,
    system: System,
    states: EulerStates,
    times: np.ndarray,
    workers: int = 1,
    indices=None,
) -> tuple[np.ndarray, np.ndarray]:
    """(n, L) samples (N, S, 3) of ``states`` with the config's method.

    With noise, trajectory ``indices`` (default 0..N-1) select the random streams.
    """
    if isinstance(system, RigidSystem):
        return integrate_rigid_states(config, system, states, times, workers, indices)
    idx = np.arange(len(states)) if indices is None else np.atleast_1d(indices)
    noisy = system.environment.active or (
        system.feedback.active and system.feedback.detection_noise > 0
    )
    if config.run.method == "reference":
        if noisy:
            from .integrators.reference_sde import integrate_reference_sde

            n0, L0 = states.to_vector(system)
            return integrate_reference_sde(system, n0, L0, times, seed=config.run.seed, indices=idx)
        from .integrators.reference import integrate_reference

        return integrate_reference(system, states, times)
    from .integrators.fast import integrate_fast
    from .streams import noise_rng_states

    rng = noise_rng_states(config.run.seed, idx) if noisy else None
    return integrate_fast(
        system,
        states,
        times,
        steps_per_period=config.run.steps_per_period,
        workers=workers,
        rng_state=rng,
        integrator=config.run.integrator,
    )


def com_states(config: Config, system: RigidSystem, indices) -> np.ndarray:
    """(N, 6) initial positions (m) and velocities (m/s) of the centre of mass
    (trap.beam = "gaussian"; nanorotor.focus.FocusMotion): thermal about the equilibrium at the
    run's temperature from trajectory k's own stream (streams.com_generator), or at rest at the
    equilibrium with a fixed [initial] orientation."""
    from .streams import com_generator

    idx = np.atleast_1d(np.asarray(indices))
    motion = system.focus
    if config.initial is not None:
        return motion.at_rest(len(idx))
    gens = [com_generator(config.run.seed, k) for k in idx]
    return motion.thermal_states(system.temperature, gens)


def integrate_rigid_states(
    config: Config,
    system: RigidSystem,
    states: tuple[np.ndarray, np.ndarray],
    times: np.ndarray,
    workers: int = 1,
    indices=None,
    loop_out: np.ndarray | None = None,
    com_out: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """(q, pi) samples (N, S, 4), (N, S, 3) of a general body's states (q0, pi0); a measured
    loop's record and estimates into ``loop_out`` (N, S, 9) when given; with the centre of mass
    in the focus (system.focus), its positions and velocities into ``com_out`` (N, S, 6)
    (required then), from :func:`com_states`."""
    q0, pi0 = states
    idx = np.arange(len(q0)) if indices is None else np.atleast_1d(indices)
    motion = getattr(system, "focus", None)
    com = {}
    if motion is not None:
        if com_out is None:
            raise ValueError("a run in the Gaussian focus needs com_out (N, S, 6)")
        com = {
            "com": np.array(motion.kernel),
            "com0": com_states(config, system, idx),
            "com_out": com_out,
        }
    noisy = system.environment.active
    detected = system.feedback.active and system.feedback.detection_noise > 0
    if config.run.method == "reference":  # (detection noise and delay: the config refuses)
        if noisy:  # RK4 + Gaussian increments (the SDE reference)
            from .integrators.reference_rigid_sde import integrate_rigid_sde

            return integrate_rigid_sde(system, q0, pi0, times, seed=config.run.seed, indices=idx)
        from .integrators.reference_rigid import integrate_rigid

        return integrate_rigid(system.rotor, q0, pi0, times, system.feedback)
    from .integrators.fast_rigid import integrate_rigid_fast
    from .streams import noise_rng_states

    loop = getattr(system, "loop", None)
    rng = noise_rng_states(config.run.seed, idx) if noisy or detected or loop else None
    return integrate_rigid_fast(
        system.rotor,
        system.feedback,
        q0,
        pi0,
        times,
        steps_per_period=config.run.steps_per_period,
        temperature=system.temperature,
        workers=workers,
        rng_state=rng,
        noise=system.noise if noisy else None,
        integrator=config.run.integrator,
        kinetic=rigid_kinetic(config),
        max_rate=rigid_max_rate(config, system),
        loop=loop,
        loop_out=loop_out,
        **com,
    )


def rigid_max_rate(config: Config, system: RigidSystem) -> float | None:
    """The step rule's rotation-rate bound (rad/s) of the config's whole ensemble (the same for
    every chunk, so chunking changes no number; fast_rigid.rigid_rate_bound): from the eps of
    the fixed [initial] state, or for thermal states the energy all run.trajectories of them
    stay below (step_rule.thermal_energy_bound), with the noise's heating over the run; None
    when run.steps_per_period overrides the rule; 0 (the rate rule off: the libration rule
    alone) unless run.step_rule = "any-state"."""
    from . import constants as sc
    from .integrators.fast_rigid import rigid_rate_bound, thermal_dof
    from .integrators.step_rule import thermal_energy_bound
    from .models import rigid

    if config.run.steps_per_period:
        return None
    if config.run.step_rule != "any-state":
        return 0.0
    rotor = system.rotor
    n = config.run.trajectories
    if config.initial is not None:
        q, pi = initial_states(config, system, [0])
        e = float(rigid.energy(rotor, q, pi)[0]) * sc.k
    else:
        e = thermal_energy_bound(system.temperature, n, thermal_dof(rotor))
    noise = system.noise if system.environment.active else None
    return rigid_rate_bound(rotor, e, config.run.duration, noise, n)


def rigid_kinetic(config: Config) -> str | None:
    """The general-body engine's ``kinetic`` for the config's run.kinetic: "exact" ->
    fast_rigid.EXACT, "split" or unset -> None (the default splitting, casimir-balanced)."""
    from .integrators.fast_rigid import EXACT

    return EXACT if config.run.kinetic == "exact" else None


def trajectory_observables(
    config: Config, indices: np.ndarray, workers: int = 1
) -> dict[str, np.ndarray]:
    """Observables of trajectories ``indices`` (a pure function of config and indices), for
    either kind of body."""
    system = config.system()
    times = config.sample_times()
    a, b, extra = _samples(config, system, times, indices, workers)
    if isinstance(system, RigidSystem):
        return rigid_observables(a, b, system, times, config.output.variables, **extra)
    return observables(a, b, system, times, config.output.variables)


def _samples(config: Config, system, times: np.ndarray, indices, workers: int):
    """(a, b, extra) of trajectories ``indices``: the state samples of .integrate_states, and in
    ``extra`` the measured loop's (N, S, 9) record and estimates when the config writes any
    ("loop") and the centre of mass's (N, S, 6) samples in the Gaussian focus ("com")."""
    states = initial_states(config, system, indices)
    extra = {}
    if isinstance(system, RigidSystem):
        n = len(states[0])
        if set(LOOP_VARIABLES) & set(config.output.variables):
            extra["loop"] = np.empty((n, times.size, 9))
        if getattr(system, "focus", None) is not None:
            extra["com"] = np.empty((n, times.size, 6))
    if extra:
        a, b = integrate_rigid_states(
            config, system, states, times, workers, indices,
            loop_out=extra.get("loop"), com_out=extra.get("com"),
        )  # fmt: skip
        return a, b, extra
    a, b = integrate_states(config, system, states, times, workers=workers, indices=indices)
    return a, b, extra


def chunk_result(config: Config, indices: np.ndarray, workers: int = 1) -> dict[str, np.ndarray]:
    """Observables of trajectories ``indices`` (a pure function of config and indices), with
    the partials of the ``[output]`` reductions when the config asks for any
    (:func:`nanorotor.outputs.wiring.chunk_outputs`)."""
    out = config.output
    if not (out.reduces or out.precision or {"p45", "px"} & set(out.variables)):
        return trajectory_observables(config, indices, workers)
    system = config.system()
    times = config.sample_times()
    a, b, extra = _samples(config, system, times, indices, workers)
    return chunk_outputs(config, system, a, b, times, np.atleast_1d(indices), **extra)


def file_attrs(config: Config) -> dict:
    """Global attributes of a results file (no timestamps: reruns give identical files)."""
    return {
        "title": "nanorotor ensemble",
        "nanorotor_version": __version__,
        "config": json.dumps(config.to_toml_dict(), sort_keys=True),
        "conventions": "SI units; energies in kelvin (E/k_B); Euler angles z-y'-z''",
        "reference": "Seberson & Robicheaux, Phys. Rev. A 99, 013821 (2019)",
    }


def run_identity(config: Config, chunk_size: int) -> dict:
    """What a run's checkpoints are results of (stored in, and compared with, the manifest)."""
    return {
        "kind": "run",
        "config": config.to_toml_dict(),
        "chunk_size": chunk_size,
    }


def run_ensemble(
    config: Config,
    output: str | Path,
    *,
    workers: int | None = None,
    chunk_size: int | None = None,
    resume: bool = False,
    overwrite: bool = True,
    progress: ProgressFn | None = None,
    notify: Callable[[str], None] | None = None,
) -> Path:
    """Run the ensemble the config describes and write ``output`` (netCDF).

    Finished chunks are checkpointed beside the output (with their checksums); with ``resume``
    the intact ones are reused and damaged ones recomputed. ``chunk_size`` and ``workers``
    change neither the numbers nor the file.

    Existing results: with ``resume``, a finished ``output`` of the same config is kept and
    returned at once. Without ``overwrite`` an existing ``output`` (or the checkpoints of
    another run) is refused with :class:`~nanorotor.safety.RunRefused`; with it (the default
    of this function; the command line defaults to refusing) it is replaced once the new file
    is complete. A second run on the same output is refused while the first holds
    ``<output>.lock``.

    Faults: a full disk (or any write error) raises :class:`~nanorotor.safety.WriteFailed`
    with the finished checkpoints kept; SIGINT/SIGTERM (in the main thread) stop after the
    chunk in flight with :class:`~nanorotor.safety.Interrupted`. ``notify`` receives the
    reports (damaged checkpoints, "already finished", a signal received); default: the
    ``nanorotor`` logger.
    """
    output = Path(output)
    workers = workers or default_workers()
    size = chunk_size or config.run.chunk_size
    N = config.run.trajectories
    try:
        output.parent.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise write_failure(output, 0, exc, "", "") from None
    with OutputLock(output), SignalGuard(notify) as guard:
        done_already = finished_results(
            output, {"config": config.to_toml_dict()}, resume=resume, overwrite=overwrite
        )
        if done_already:
            (notify or _log)(done_already)
            ChunkStore.discard_redundant(output, config.to_toml_dict())
            return output
        store = ChunkStore(
            output,
            run_identity(config, size),
            resume=resume,
            overwrite=overwrite,
            total=N,
            hint=shrink_hint(config),
            notify=notify,
        )
        with store.lifetime():
            S, names = config.n_samples, config.output.variables
            kw = size_kwargs(config)
            results_bytes = results_file_bytes([*names, *TRAJECTORY_VARIABLES], N, S, **kw)
            if not store.chunks:  # by arithmetic, before a list of chunks is even made
                ensure_space(store, [chunks_bytes(names, N, S, size, **kw)], output, results_bytes)
            bounds = chunk_bounds(N, size)
            pending = [(k, idx) for k, idx in bounds if not store.done(k)]
            done = N - sum(len(idx) for _, idx in pending)
            if store.chunks:  # resuming: what is left
                ensure_space(
                    store,
                    [planned_bytes(names, len(idx), S, **kw) for _, idx in pending],
                    output,
                    results_bytes,
                )
            done = compute_chunks(config, store, pending, workers, done, progress, guard)
            guard.check(done, N)
            write_results(
                store,
                output,
                **results_layout(config, bounds),
                check=lambda: guard.check(done, N),
            )
    return output


def chunk_bounds(n_traj: int, size: int) -> list[tuple[int, np.ndarray]]:
    """The chunks of a run: (k, trajectory indices of chunk k), ``size`` trajectories each
    (the last may be shorter)."""
    return [
        (k, np.arange(k * size, min(n_traj, (k + 1) * size)))
        for k in range(math.ceil(n_traj / size))
    ]


def compute_chunks(
    config: Config,
    store,
    pending: list[tuple[int, np.ndarray]],
    workers: int,
    done: int,
    progress: ProgressFn | None,
    guard,
) -> int:
    """Compute the ``pending`` chunks and hand each to ``store.write`` as it finishes (on a
    process pool for the reference route with several workers, else one chunk at a time on
    ``workers`` kernel threads); ``progress(done, total)`` after each. Returns the number of
    trajectories done. ``guard`` (a :class:`~nanorotor.safety.SignalGuard`) stops the work
    between chunks after a signal."""
    N = config.run.trajectories

    def record(k: int, idx: np.ndarray, arrays: dict[str, np.ndarray]) -> None:
        nonlocal done
        store.write(k, int(idx[0]), arrays)
        done += len(idx)
        if progress:
            progress(done, N)

    if progress:
        progress(done, N)
    if config.run.method == "reference" and workers > 1 and len(pending) > 1:
        _run_pool(config, pending, workers, record, guard)
    else:
        for k, idx in pending:
            guard.check(done, N)
            record(k, idx, chunk_result(config, idx, workers))
    return done


def results_layout(config: Config, bounds: list[tuple[int, np.ndarray]]) -> dict:
    """The keyword arguments of :func:`nanorotor.io.write_results` / ``fill_results`` that
    describe one run's results (variables, times, trajectories, chunk bounds, attributes,
    reductions, precision)."""
    return {
        "variables": config.output.variables,
        "times": config.sample_times(),
        "n_traj": config.run.trajectories,
        "bounds": [(int(idx[0]), int(idx[-1]) + 1) for _, idx in bounds],
        "attrs": file_attrs(config),
        "reductions": size_kwargs(config)["reductions"],
        "series_dtype": config.output.series_dtype,
    }


class _Unguarded:
    """The guard of a run in memory: no signal handlers (Ctrl-C interrupts at once; nothing
    is kept that could be resumed)."""

    stopping = False

    def check(self, done: int, total: int) -> None:
        return None


def simulate_ensemble(
    config: Config,
    *,
    workers: int | None = None,
    chunk_size: int | None = None,
    progress: ProgressFn | None = None,
):
    """Run the ensemble the config describes in memory and return the results as an
    ``xarray.Dataset``: the same chunks, reductions and assembly as :func:`run_ensemble`, so
    the Dataset equals ``xarray.open_dataset`` of the file that it writes (tested); nothing is
    written to disk. Memory: the per-trajectory series twice at the end (the chunks and the
    assembled arrays)."""
    from .inmemory import MemoryFile, MemoryStore

    workers = workers or default_workers()
    bounds = chunk_bounds(config.run.trajectories, chunk_size or config.run.chunk_size)
    store = MemoryStore()
    compute_chunks(config, store, bounds, workers, 0, progress, _Unguarded())
    f = MemoryFile()
    fill_results(f, store, **results_layout(config, bounds))
    return f.to_dataset()


def _run_pool(config: Config, pending, workers: int, record, guard: SignalGuard) -> None:
    """Chunks on a process pool; a signal cancels the chunks not started, and the chunks
    running are finished and written (a worker that died with the signal is dropped)."""
    # spawn, not fork: forking a process whose numba kernels already started OpenMP
    # threads is unsafe (libgomp aborts the child)
    ctx = multiprocessing.get_context("spawn")
    with ProcessPoolExecutor(
        max_workers=workers, mp_context=ctx, initializer=ignore_interrupts
    ) as pool:
        futures = {pool.submit(chunk_result, config, idx, 1): (k, idx) for k, idx in pending}
        waiting = set(futures)
        cancelled = False
        while waiting:
            if guard.stopping and not cancelled:
                for fut in waiting:
                    fut.cancel()
                cancelled = True
            finished, waiting = wait(waiting, timeout=0.2, return_when=FIRST_COMPLETED)
            for fut in sorted(finished, key=lambda f: futures[f][0]):
                if fut.cancelled():
                    continue
                try:
                    arrays = fut.result()
                except BrokenProcessPool:
                    if guard.stopping:
                        continue
                    raise
                record(*futures[fut], arrays)


def _log(message: str) -> None:
    import logging

    logging.getLogger("nanorotor").warning(message)
