"""Step halving on the Fig. 3(c) and 3(d) workloads (issue 3): the mean final energy after 80 ms
at the default step and at half of it.

    python benchmarks/step_halving.py [N]      (N trajectories, default 12000)

The same seeded states are integrated twice, so the difference has no sampling noise; a few
thousand trajectories show it as well as 12,000.
"""

from __future__ import annotations

import sys

import numpy as np

from nanorotor.ensemble import initial_states, integrate_states
from nanorotor.integrators.fast import default_steps_per_period
from nanorotor.reproduce.common import THETA_ELLIPTICAL, paper_config
from nanorotor.state import energy_vector


def final_energy(cfg) -> float:
    sy = cfg.system()
    st = initial_states(cfg, sy, np.arange(cfg.run.trajectories))
    n, L = integrate_states(cfg, sy, st, cfg.sample_times())
    e = energy_vector(n[:, -1], L[:, -1], sy.inertia_perp, sy.depth, sy.ellipticity)
    return float(e.mean())


def main() -> None:
    N = int(sys.argv[1]) if len(sys.argv) > 1 else 12000
    workloads = {
        "Fig. 3(c): linear, p_y, chi = 1e7": {},
        "Fig. 3(d): theta = 4 pi/32, xi+eta, chi = 1e7": {
            "trap": {"ellipticity": THETA_ELLIPTICAL},
            "feedback": {"signal": "xi+eta"},
        },
    }
    print(f"| workload ({N} x 80 ms) | steps/period | <eps> final (K) | half step (K) | change |")
    print("|---|---|---|---|---|")
    for name, extra in workloads.items():
        base = dict(run={"trajectories": N, "seed": 1}, output={"sample_interval": "1 ms"})
        cfg = paper_config(**base, **extra)
        spp = default_steps_per_period(cfg.system())
        half = paper_config(
            run={**base["run"], "steps_per_period": 2 * spp}, output=base["output"], **extra
        )
        e1, e2 = final_energy(cfg), final_energy(half)
        print(f"| {name} | {spp} | {e1:.4f} | {e2:.4f} | {e1 / e2 - 1:+.1e} |", flush=True)


if __name__ == "__main__":
    main()
