"""The measured loop's cost (issue 23 item 7): a run with a Kalman estimator against the same
run with the ideal signal, per trajectory-ms.

    python benchmarks/bench_loop.py [--trajectories 1000] [--duration 1] [--repeats 3]
                                    [--workers 2] [--eta 0.1] [--quick]

Two bodies on the general engine (``run.engine = "general"``), shot noise on: the paper's
dumbbell at 1e-6 Pa, and the asymmetric example body (shape "rigid", elliptical trap, no gas:
a body given by its tensors has no gas model). Three laws each:

* ``parametric``: parametric feedback on the ideal signal, ``signal = "py+pz"``, chi = 1e7 s/m^2
  (the strength of the paper's Fig. 3 configs, nanorotor.reproduce.fig3);
* ``cold-damping``: cold damping on the Kalman estimate at ``measurement.efficiency = eta``,
  gamma_fb = 2.6e3 1/s (the paper's dumbbell example; the optimum 4 sqrt(Gamma_tot Gamma_meas)
  of Eq. F21 at eta = 0.1);
* ``lqg``: LQG (Kalman estimate, the optimal control cost).

Each at its own step rule (the parametric law's feedback depth asks for more steps per period
than a linear law's), and the linear laws again at the parametric case's steps per period (the
cost of the loop itself, step for step). The kernel is called through
nanorotor.integrators.fast_rigid.integrate_rigid_fast with the system's pieces
(nanorotor.ensemble.integrate_rigid_states): config parsing, the loop's design and the initial
states are outside the timing, and a short warm-up run of every case compiles first. The cases
alternate within each repeat; the table gives the median and range over the repeats of the
wall time, per trajectory-ms and per step (one trajectory's step), and the ratio to the
parametric case of the same body (of the medians, and of the minima: the least disturbed runs
on a shared machine). Prints markdown (copy it
into docs/performance.md with the machine and its load average).
"""

from __future__ import annotations

import argparse
import math
import os
import statistics
import sys
import time

import numpy as np

from nanorotor.config import parse_config
from nanorotor.ensemble import initial_states, integrate_rigid_states
from nanorotor.modes import loop_sample_time

#: the paper's dumbbell (the default particle and trap) at 1e-6 Pa
DUMBBELL = {"environment": {"pressure": 1e-6}}
#: the asymmetric example body (docs/rigid_body.md), elliptical trap
ASYMMETRIC = {
    "particle": {
        "shape": "rigid",
        "moments_of_inertia": [1.0e-31, 0.8e-31, 0.3e-31],
        "polarizability": [3.0e-32, 3.3e-32, 4.3e-32],
        "mass": "2.06e-17 kg",
        "feedback_length": "85 nm",
    },
    "trap": {"field_amplitude": 1.4e7, "ellipticity": 0.39},
}
BODIES = {"dumbbell": DUMBBELL, "asymmetric": ASYMMETRIC}


def laws(eta: float) -> dict[str, dict]:
    """The sections of each law (the ideal signal, or [measurement] + a linear law)."""
    return {
        "parametric": {"feedback": {"signal": "py+pz", "strength": "1e7 s/m^2"}},
        "cold-damping": {
            "measurement": {"efficiency": eta},
            "feedback": {"law": "cold-damping", "estimator": "kalman", "damping": 2.6e3},
        },
        "lqg": {
            "measurement": {"efficiency": eta},
            "feedback": {"law": "lqg", "estimator": "kalman"},
        },
    }


def config(body: dict, law: dict, n: int, duration_ms: float, spp: float | None):
    data = {k: dict(v) for k, v in body.items()}
    for k, v in law.items():
        data.setdefault(k, {}).update(v)
    run = {"engine": "general", "trajectories": n, "duration": f"{duration_ms} ms", "seed": 1}
    if spp is not None:
        run["steps_per_period"] = spp
    data["run"] = run
    data["noise"] = {"shot_noise": True}
    data["output"] = {"sample_interval": "10 us", "variables": ["energy"]}
    return parse_config(data, "(bench_loop)")


class Case:
    """One timed run: the config's system, initial states and times, prepared once."""

    def __init__(self, label: str, cfg, workers: int):
        self.label, self.cfg, self.workers = label, cfg, workers
        self.system = cfg.system()
        s = self.system
        self.states = initial_states(cfg, s, np.arange(cfg.run.trajectories))
        self.times = cfg.sample_times()
        dt = loop_sample_time(cfg, s)  # the kernel's step (fast_rigid.rigid_step), as a run's
        self.dt = dt
        self.spp = s.period / dt
        self.steps = cfg.run.trajectories * round(cfg.run.duration / dt)
        self.traj_ms = cfg.run.trajectories * cfg.run.duration * 1e3
        self.walls: list[float] = []

    def warm_up(self) -> None:
        q, pi = self.states
        integrate_rigid_states(
            self.cfg, self.system, (q[:2], pi[:2]), self.times[:3], workers=self.workers
        )

    def time_once(self) -> None:
        t = time.perf_counter()
        integrate_rigid_states(self.cfg, self.system, self.states, self.times, workers=self.workers)
        self.walls.append(time.perf_counter() - t)


def _stat(values: list[float], scale: float) -> str:
    v = [x * scale for x in values]
    return f"{statistics.median(v):.3g} ({min(v):.3g}–{max(v):.3g})"


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--trajectories", type=int, default=1000)
    ap.add_argument("--duration", type=float, default=1.0, help="ms")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--eta", type=float, default=0.1, help="measurement.efficiency")
    ap.add_argument("--quick", action="store_true", help="100 trajectories x 0.2 ms, 1 repeat")
    a = ap.parse_args(argv)
    if a.quick:
        a.trajectories, a.duration, a.repeats = 100, 0.2, 1
    print(
        f"machine: {len(os.sched_getaffinity(0))} cores, {os.uname().machine}, python "
        f"{sys.version.split()[0]}; load average before: {os.getloadavg()}",
        flush=True,
    )
    print(
        f"{a.trajectories} trajectories x {a.duration} ms, workers={a.workers}, eta={a.eta}, "
        f"{a.repeats} repeats (median (min–max))\n",
        flush=True,
    )
    cases: list[Case] = []
    for bname, body in BODIES.items():
        law_secs = laws(a.eta)
        own = {}
        for lname, law in law_secs.items():
            c = Case(
                f"{bname}, {lname}", config(body, law, a.trajectories, a.duration, None), a.workers
            )
            own[lname] = c
            cases.append(c)
        spp = own["parametric"].spp  # the linear laws at the parametric case's steps per period
        for lname in ("cold-damping", "lqg"):
            if abs(own[lname].spp - spp) < 1e-9 * spp:
                continue  # the same step already
            cfg = config(body, law_secs[lname], a.trajectories, a.duration, spp)
            cases.append(Case(f"{bname}, {lname} @ parametric's step", cfg, a.workers))
    for c in cases:
        c.warm_up()
    for _ in range(a.repeats):  # alternate the cases within each repeat
        for c in cases:
            c.time_once()
    ref = {c.label.split(",")[0]: c for c in cases if c.label.endswith("parametric")}
    print(
        "| case | steps/period | dt (ns) | wall (s) | wall per traj·ms (ms) | "
        "wall per traj·step (ns) | vs parametric, medians | vs parametric, minima |"
    )
    print("|---|---|---|---|---|---|---|---|")
    for c in cases:
        base = ref[c.label.split(",")[0]]
        ratio = statistics.median(c.walls) / statistics.median(base.walls)
        best = min(c.walls) / min(base.walls)  # the least disturbed runs of a shared machine
        print(
            f"| {c.label} | {c.spp:.2f} | {c.dt * 1e9:.4g} | {_stat(c.walls, 1.0)} | "
            f"{_stat(c.walls, 1e3 / c.traj_ms)} | {_stat(c.walls, 1e9 / c.steps)} | "
            f"{ratio:.2f}x | {best:.2f}x |"
        )
    print(f"\nload average after: {os.getloadavg()}")
    if not all(math.isfinite(w) for c in cases for w in c.walls):
        raise SystemExit("a timing was not finite")


if __name__ == "__main__":
    main()
