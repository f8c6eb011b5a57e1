"""The random streams: one per trajectory and purpose, seeded by (seed, stream, trajectory).

Trajectory k's initial state is drawn from ``numpy.random.default_rng((seed, STREAM_INITIAL,
k))`` and its noise from ``(seed, STREAM_NOISE, k)`` -- by numpy's generator in the reference
routes, by the compiled xoshiro256+ generator of nanorotor.integrators.rng, seeded from the same
SeedSequence, in the fast kernel -- so results depend on neither the number of workers nor the
chunk size. This module owns the stream ids; nothing else seeds a generator.
"""

from __future__ import annotations

import numpy as np

__all__ = [
    "STREAM_INITIAL",
    "STREAM_NOISE",
    "STREAM_DETECTOR",
    "STREAM_COM",
    "initial_generator",
    "com_generator",
    "detector_generator",
    "noise_generator",
    "noise_rng_states",
]

STREAM_INITIAL = 0  #: stream id of the initial states
STREAM_NOISE = 1  #: stream id of the noise (gas, shot noise, detection noise)
STREAM_DETECTOR = 2  #: stream id of the noise added to computed detector traces (outputs)
STREAM_COM = 3  #: stream id of the centre of mass's initial state (trap.beam = "gaussian")


def initial_generator(seed: int, k: int) -> np.random.Generator:
    """numpy's generator of trajectory k's initial state."""
    return np.random.default_rng((int(seed), STREAM_INITIAL, int(k)))


def com_generator(seed: int, k: int) -> np.random.Generator:
    """numpy's generator of trajectory k's centre-of-mass initial state (its own stream, so the
    rotation's initial states are those of a run without the centre of mass)."""
    return np.random.default_rng((int(seed), STREAM_COM, int(k)))


def noise_generator(seed: int, k: int) -> np.random.Generator:
    """numpy's generator of trajectory k's noise (reference routes)."""
    return np.random.default_rng((int(seed), STREAM_NOISE, int(k)))


def detector_generator(seed: int, k: int) -> np.random.Generator:
    """numpy's generator of trajectory k's noise on the computed detector traces."""
    return np.random.default_rng((int(seed), STREAM_DETECTOR, int(k)))


def noise_rng_states(seed: int, indices) -> np.ndarray:
    """(N, 4) uint64 xoshiro256+ states of the fast kernel: trajectory k's stream depends only
    on (seed, k)."""
    return np.array(
        [
            np.random.SeedSequence((int(seed), STREAM_NOISE, int(k))).generate_state(4, np.uint64)
            for k in np.atleast_1d(indices)
        ],
        dtype=np.uint64,
    ).reshape(-1, 4)
