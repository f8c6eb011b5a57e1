"""The fast route: the compiled splitting kernel (.kernel) over the states of a System."""

from __future__ import annotations

import math

import numpy as np

from ..streams import noise_rng_states
from ..system import System
from ..thermal import EulerStates
from .compositions import Composition, composition
from .step_rule import choose_step, default_steps_per_period, feedback_depth

__all__ = [
    "integrate_fast",
    "integrate_vector",
    "noise_parameters",
    "noise_rng_states",
    "feedback_depth",
    "default_steps_per_period",
]


def integrate_fast(
    system: System, states: EulerStates, times: np.ndarray, **options
) -> tuple[np.ndarray, np.ndarray]:
    """(n, L) samples (N, S, 3) at equally spaced ``times`` (s), times[0] the initial time, from
    Euler-angle states; ``options`` as for :func:`integrate_vector`."""
    n0, L0 = states.to_vector(system)
    return integrate_vector(system, n0, L0, times, **options)


def noise_parameters(system: System) -> dict:
    """Keyword arguments of the kernel for the system's gas and shot noise."""
    from .. import constants as sc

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


def integrate_vector(
    system: System,
    n0: np.ndarray,
    L0: np.ndarray,
    times: np.ndarray,
    *,
    steps_per_period: float | None = None,
    workers: int | None = None,
    rng_state: np.ndarray | None = None,
    integrator: Composition | str | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """(n, L) samples (N, S, 3) at equally spaced ``times`` (s) from initial axes n0 (N, 3) and
    angular momenta L0 (N, 3) (kg m^2/s).

    ``steps_per_period``: overrides the step rule (.step_rule); ``workers``: numba threads;
    ``integrator``: a composition or its name (default blanes-moan-6). With gas, shot or
    detection noise, ``rng_state`` ((N, 4) uint64, :func:`nanorotor.streams.noise_rng_states`)
    holds each trajectory's random stream; it is advanced in place.
    """
    import numba

    from .kernel import integrate_ensemble

    method = composition(integrator)
    times = np.asarray(times, dtype=float)
    interval = float(times[1] - times[0])
    spp = steps_per_period or default_steps_per_period(system, method)
    dt, steps_per_sample = choose_step(system.omega, interval, spp)
    fb = system.feedback
    chi_times, chi_values = fb.strength_table()
    if workers:
        numba.set_num_threads(max(1, min(int(workers), numba.config.NUMBA_NUM_THREADS)))
    return integrate_ensemble(
        np.ascontiguousarray(n0),
        np.ascontiguousarray(L0),
        inertia_perp=system.inertia_perp,
        inertia_axial=system.inertia_axial,
        depth=system.depth,
        ellipticity=system.ellipticity,
        feedback_length=system.feedback_length,
        signal=fb.kernel_signal,
        chi_times=chi_times,
        chi_values=chi_values,
        dt=dt,
        steps_per_sample=steps_per_sample,
        n_samples=times.size,
        composition=method,
        t0=float(times[0]),
        modulation_bounds=fb.clip_bounds(),
        detection_noise=fb.detection_noise if fb.active else 0.0,
        delay=fb.delay if fb.active else 0.0,
        rng_state=rng_state,
        **(noise_parameters(system) if system.environment.active else {}),
    )
