"""The layout shared by results files, checkpoints and their size estimates: which variables
are per-trajectory series (and how many components a sample has), the order of a file's
variables, the HDF5 chunk of a series, and the prefix of the reductions' packed partials.
"""

from __future__ import annotations

import math

from ..variables import COMPONENTS, SERIES_VARIABLES, TRAJECTORY_VARIABLES

__all__ = ["chunk_shape"]

#: per-trajectory series a results file may hold: the results contract and the detector traces
_SERIES = (*SERIES_VARIABLES, "p45", "px")
#: checkpoint array names of the reductions' partials start with this (outputs.wiring)
_PARTIAL_PREFIX = "partial__"


def _even(n: int, most: int) -> int:
    """The largest chunk length <= ``most`` that splits ``n`` evenly (no padded edge)."""
    return math.ceil(n / math.ceil(n / most)) if n else 1


def chunk_shape(n_traj: int, n_times: int) -> tuple[int, int]:
    """HDF5 chunk of a (trajectory, time) variable: <= 64 x 4096, split evenly."""
    return _even(n_traj, 64), _even(n_times, 4096)


def _width(name: str) -> int:
    """Values per sample of a series variable (its trailing component dimension, or 1)."""
    return len(COMPONENTS[name][1]) if name in COMPONENTS else 1


def _result_names(variables) -> list[str]:
    """The variables of a results file: the written series, then the per-trajectory values."""
    return [v for v in _SERIES if v in variables] + list(TRAJECTORY_VARIABLES)
