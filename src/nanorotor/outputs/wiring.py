"""The ``[output]`` keys of a config -> what a chunk computes, checkpoints and reduces.

:func:`output_plan` is the :class:`~.results.OutputPlan` of a config (None without
``statistics``, ``final`` or ``psd``); :func:`chunk_outputs` turns a chunk's samples (n, L)
into the arrays of its checkpoint: the written series (``variables``, in ``precision``), the
per-trajectory variables, and the chunk's partials under :data:`PARTIAL_PREFIX` (reduced from
the float64 series, before any float32 cast). A config without the new keys gives exactly the
arrays of before (the observables of ``variables``).
"""

from __future__ import annotations

import numpy as np

from ..system import System
from ..variables import SERIES_VARIABLES
from .detector import DETECTOR_SIGNALS, detector_model, detector_traces
from .results import OutputPlan

__all__ = [
    "PARTIAL_PREFIX",
    "output_plan",
    "chunk_outputs",
    "trace_noise_psd",
    "size_kwargs",
    "written_series",
]

#: checkpoint keys of the partials: PARTIAL_PREFIX + ChunkPartials.to_arrays() key (the same
#: prefix as ``nanorotor.io.layout._PARTIAL_PREFIX``, which packs them into one variable)
PARTIAL_PREFIX = "partial__"


def output_plan(config) -> OutputPlan | None:
    """The reductions of ``config`` (a :class:`~nanorotor.config.Config`), None if none."""
    out = config.output
    if not out.reduces:
        return None
    return OutputPlan(
        config.run.trajectories,
        out.sample_interval,
        config.n_samples,
        statistics=tuple(out.statistics or ()),
        final=tuple(out.final or ()),
        psd=tuple(out.psd or ()),
        psd_window=out.psd_window,
        psd_samples=out.psd_sample_range(config.n_samples) if out.psd else None,
    )


def size_kwargs(config) -> dict:
    """Keyword arguments of the ``nanorotor.io`` size estimates for ``config``'s
    ``[output]``: ``reductions`` (the plan, or None) and ``itemsize`` of the series."""
    return {
        "reductions": output_plan(config),
        "itemsize": np.dtype(config.output.series_dtype).itemsize,
    }


def written_series(config) -> tuple[str, ...]:
    """The per-trajectory series the results file holds, in file order."""
    names = config.output.variables
    return tuple(v for v in (*SERIES_VARIABLES, *DETECTOR_SIGNALS) if v in names)


def trace_noise_psd(system: System, model) -> dict[str, float]:
    """White noise (W^2/Hz, one-sided) on the detector traces for the config's
    ``feedback.detection_noise`` S (s^-2/Hz, on the measured q q'): S_P = (S / omega^2) k^2,
    k the detector's calibration slope dP/dq (W), omega the libration frequency
    (docs/outputs.md, "Detection noise on the traces"). Zero without detection noise, and for
    a general body (its engine has no detection noise: ``engines.FEATURES``)."""
    from ..rigid_system import RigidSystem

    if isinstance(system, RigidSystem):
        return dict.fromkeys(DETECTOR_SIGNALS, 0.0)
    fb = system.feedback
    S = float(fb.detection_noise) if fb.active else 0.0
    if S <= 0:
        return dict.fromkeys(DETECTOR_SIGNALS, 0.0)
    if model.forms is None:
        raise ValueError("detection noise on the detector traces needs linear polarisation")
    return {
        name: S / system.omega**2 * (1.0 / form[-1]) ** 2 for name, (form, _) in model.forms.items()
    }


def chunk_outputs(
    config,
    system: System,
    n: np.ndarray,
    L: np.ndarray,
    times: np.ndarray,
    indices: np.ndarray,
    loop: np.ndarray | None = None,
    com: np.ndarray | None = None,
) -> dict[str, np.ndarray]:
    """The checkpoint arrays of trajectories ``indices`` (contiguous) from their samples: (n, L)
    of a symmetric top, (q, pi) of a general body (``nanorotor.rigid_system.RigidSystem``);
    ``loop``: a measured loop's record and estimates (N, S, 9), for its variables; ``com``: the
    centre of mass's samples (N, S, 6) in the Gaussian focus, for its variables."""
    from ..observables import observables, rigid_observables
    from ..rigid_system import RigidSystem

    if isinstance(system, RigidSystem):

        def observe(a, b, system, times, names):
            return rigid_observables(a, b, system, times, names, loop=loop, com=com)
    else:
        observe = observables
    out_cfg = config.output
    plan = output_plan(config)
    written = written_series(config)
    needed = [v for v in SERIES_VARIABLES if v in written or (plan and v in plan.variables)]
    traces = [v for v in DETECTOR_SIGNALS if v in written or (plan and v in plan.variables)]
    if plan is None and not traces:  # the route without reductions, unchanged
        arrays = observe(n, L, system, times, out_cfg.variables)
    else:
        arrays = observe(n, L, system, times, needed)
    if traces:
        model = detector_model(system)
        arrays.update(
            detector_traces(
                n,
                model,
                names=traces,
                noise_psd=trace_noise_psd(system, model),
                sample_interval=out_cfg.sample_interval,
                seed=config.run.seed,
                indices=indices,
            )
        )
    if plan is not None:
        parts = plan.chunk(int(np.atleast_1d(indices)[0]), arrays)
        partial_arrays = {PARTIAL_PREFIX + k: v for k, v in parts.to_arrays().items()}
    else:
        partial_arrays = {}
    result = {}
    for name, arr in arrays.items():
        if name in SERIES_VARIABLES or name in DETECTOR_SIGNALS:
            if name not in written:
                continue
            if out_cfg.series_dtype != "float64":
                arr = arr.astype(out_cfg.series_dtype)
        result[name] = arr
    result.update(partial_arrays)
    return result
