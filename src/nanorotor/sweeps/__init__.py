"""Parameter sweeps: a base config plus a ``[sweep]`` table, run on Dask.

:mod:`.plan` validates the sweep (the spec language, every point's config) before any work;
:mod:`.run` runs the points' chunks on a Dask client and assembles them into one results file
(:func:`run_sweep`, ``nanorotor sweep``) or into memory (:func:`sweep_dataset`, behind
:func:`nanorotor.sweep`). See docs/cluster.md.
"""

from .plan import SweepError, SweepParameter, SweepPlan, plan_sweep
from .run import run_sweep, sweep_dataset

__all__ = ["SweepError", "SweepParameter", "SweepPlan", "plan_sweep", "run_sweep", "sweep_dataset"]
