"""The delayed feedback signal of both kernels: the step-start history and its interpolation.

With ``feedback.delay`` tau > 0 each kick uses the measured q q' of tau before, read from a ring
buffer of the signal at step starts (``nhist`` rows, :func:`history_rows`) by 4-point Lagrange
interpolation through the rows i1 - 1, i1, i1 + 1, i1 + 2 around the wanted time
pos = step + offset - tau/dt (in steps; offset: the kick's time within the step,
:meth:`Composition.kick_offsets`). It needs no future row as long as tau/dt is at least the
composition's :meth:`~nanorotor.integrators.compositions.Composition.min_delay_steps`
(.step_rule.delay_in_steps refuses less, .step_rule.steps_per_period_for_delay refines the
default step to it); before the first delayed sample exists (i1 < 1) the
laser is unmodulated. The two kernels (.kernel, .rigid_kernel) call the same compiled function.
"""

from __future__ import annotations

import math

from numba import njit

from . import compile_target  # noqa: F401  (numba's CPU target, before any compile)

__all__ = ["delayed_weights", "history_rows"]


@njit(cache=True, inline="always")
def history_rows(delay_steps):
    """Rows of the ring buffer for a delay of ``delay_steps`` steps (1: no delay)."""
    return int(delay_steps) + 8 if delay_steps > 0.0 else 1


@njit(cache=True, inline="always")
def delayed_weights(pos, nhist):
    """(j0, j1, j2, j3, w0, w1, w2, w3, have): the ring-buffer rows and the 4-point Lagrange
    weights of the signal at ``pos`` steps (the delayed time); ``have``: the rows exist (else
    the laser is unmodulated)."""
    i1 = int(math.floor(pos))
    fr = pos - i1
    have = i1 - 1 >= 0
    w0 = -fr * (fr - 1.0) * (fr - 2.0) / 6.0
    w1 = (fr + 1.0) * (fr - 1.0) * (fr - 2.0) / 2.0
    w2 = -(fr + 1.0) * fr * (fr - 2.0) / 2.0
    w3 = (fr + 1.0) * fr * (fr - 1.0) / 6.0
    return (
        (i1 - 1) % nhist,
        i1 % nhist,
        (i1 + 1) % nhist,
        (i1 + 2) % nhist,
        w0,
        w1,
        w2,
        w3,
        have,
    )
