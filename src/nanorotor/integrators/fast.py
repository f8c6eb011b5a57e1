"""The fast route: the compiled splitting kernel of :mod:`.splitting` over (n, L) states."""

from __future__ import annotations

import numpy as np

from ..feedback import SIGNAL_CODES
from ..system import System
from ..thermal import EulerStates

__all__ = ["integrate_fast", "integrate_vector"]


def integrate_fast(
    system: System,
    states: EulerStates,
    times: np.ndarray,
    *,
    steps_per_period: float | None = None,
    workers: int | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """(n, L) samples (N, S, 3) at equally spaced ``times`` (s), times[0] the initial time."""
    n0, L0 = states.to_vector(system)
    return integrate_vector(
        system, n0, L0, times, steps_per_period=steps_per_period, workers=workers
    )


def integrate_vector(
    system: System,
    n0: np.ndarray,
    L0: np.ndarray,
    times: np.ndarray,
    *,
    steps_per_period: float | None = None,
    workers: int | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """As :func:`integrate_fast` from initial axes n0 (N, 3) and angular momenta L0 (N, 3)."""
    import numba

    from . import splitting

    times = np.asarray(times, dtype=float)
    interval = float(times[1] - times[0])
    spp = steps_per_period or splitting.default_steps_per_period
    dt, steps_per_sample = splitting.choose_step(system.omega, interval, spp)
    fb = system.feedback
    chi_times, chi_values = fb.strength_table()
    signal = SIGNAL_CODES[fb.signal] if fb.active else 0
    if workers:
        numba.set_num_threads(max(1, min(int(workers), numba.config.NUMBA_NUM_THREADS)))
    return splitting.integrate_ensemble(
        np.ascontiguousarray(n0),
        np.ascontiguousarray(L0),
        inertia_perp=system.inertia_perp,
        inertia_axial=system.inertia_axial,
        depth=system.depth,
        ellipticity=system.ellipticity,
        feedback_length=system.feedback_length,
        signal_code=signal,
        chi_times=chi_times,
        chi_values=chi_values,
        dt=dt,
        steps_per_sample=steps_per_sample,
        n_samples=times.size,
        t0=float(times[0]),
    )
