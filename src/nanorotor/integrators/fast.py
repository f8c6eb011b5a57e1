"""The fast route: the compiled splitting kernel of :mod:`.splitting` over (n, L) states."""

from __future__ import annotations

import math

import numpy as np
import scipy.constants as sc

from ..feedback import SIGNAL_CODES
from ..system import System
from ..thermal import EulerStates

__all__ = ["integrate_fast", "integrate_vector", "feedback_scale", "default_steps_per_period"]


def integrate_fast(
    system: System,
    states: EulerStates,
    times: np.ndarray,
    *,
    steps_per_period: float | None = None,
    workers: int | None = None,
    rng_state: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """(n, L) samples (N, S, 3) at equally spaced ``times`` (s), times[0] the initial time.

    With gas or shot noise, ``rng_state`` ((N, 4) uint64, see :func:`noise_rng_states`) holds
    each trajectory's random stream; it is advanced in place.
    """
    n0, L0 = states.to_vector(system)
    return integrate_vector(
        system,
        n0,
        L0,
        times,
        steps_per_period=steps_per_period,
        workers=workers,
        rng_state=rng_state,
    )


def noise_rng_states(seed: int, indices) -> np.ndarray:
    """(N, 4) uint64 xoshiro256+ states: trajectory k's stream depends only on (seed, k)."""
    from ..integrators.reference_sde import STREAM_NOISE

    return np.array(
        [
            np.random.SeedSequence((int(seed), STREAM_NOISE, int(k))).generate_state(4, np.uint64)
            for k in np.atleast_1d(indices)
        ],
        dtype=np.uint64,
    ).reshape(-1, 4)


def noise_parameters(system: System) -> dict:
    """Keyword arguments of the kernel for the system's gas and shot noise."""
    import math

    from scipy import constants as sc

    env = system.environment
    out: dict = {"gas_damping": system.gas_damping, "gas_kT": sc.k * system.gas_temperature}
    if env.shot_noise:
        from ..noise import effective_field_amplitude

        p, tr = system.particle, system.trap
        k = 2 * math.pi / tr.wavelength
        K = sc.hbar * k**3 / (24 * math.pi * sc.epsilon_0)
        E0 = effective_field_amplitude(p, tr)
        out["shot_noise"] = (
            math.sqrt(2 * K) * p.polarizability_anisotropy,
            E0 * math.cos(tr.ellipticity),
            E0 * math.sin(tr.ellipticity),
        )
    return out


def feedback_scale(system: System) -> float:
    """kappa = chi_max R^2 k_B T / (I_x omega): the feedback's modulation depth for thermal
    states at the system's temperature (0 without feedback); sets the default step."""
    fb = system.feedback
    if not fb.active:
        return 0.0
    chi_max = float(np.max(fb.strength_table()[1]))
    return (
        chi_max
        * system.feedback_length**2
        * sc.k
        * system.temperature
        / (system.inertia_perp * system.omega)
    )


def default_steps_per_period(system: System) -> int:
    """The default steps per libration period of the fast engine for this system: set by the
    feedback scale (splitting.steps_per_period_for), and, with a feedback delay, at least
    enough steps that the delay spans the history the interpolation needs."""
    from . import splitting

    spp = splitting.steps_per_period_for(feedback_scale(system))
    fb = system.feedback
    if fb.active and fb.delay > 0:
        need = splitting.min_delay_steps(splitting.DEFAULT_METHOD) * system.period / fb.delay
        spp = max(spp, math.ceil(need * (1.0 + 1e-9)))
    return spp


def integrate_vector(
    system: System,
    n0: np.ndarray,
    L0: np.ndarray,
    times: np.ndarray,
    *,
    steps_per_period: float | None = None,
    workers: int | None = None,
    rng_state: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """As :func:`integrate_fast` from initial axes n0 (N, 3) and angular momenta L0 (N, 3)."""
    import numba

    from . import splitting

    times = np.asarray(times, dtype=float)
    interval = float(times[1] - times[0])
    spp = steps_per_period or default_steps_per_period(system)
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
        modulation_bounds=fb.clip_bounds(),
        detection_noise=fb.detection_noise if fb.active else 0.0,
        delay=fb.delay if fb.active else 0.0,
        detector_form=fb.detector_form if fb.active else None,
        rng_state=rng_state,
        **(noise_parameters(system) if system.environment.active else {}),
    )
