"""The peer benchmark (issue 26): nanorotor's fast engine against diffrax at matched accuracy.

    pip install -e ".[bench]"          # jax and diffrax: for this script only
    python benchmarks/peer_diffrax.py [--quick] [--body example|dumbbell|both] [--n N]
        [--t-end MS] [--n-ref K] [--steps default,13,20,30] [--dopri8 RTOLS] [--tsit5 RTOLS]
        [--devices D] [--pcoeff P] [--repeat R] [--cold-numba] [--json PATH]
    python benchmarks/peer_diffrax.py --report PATH     # the tables of a --json file again

Two bodies, no noise, no feedback, the same thermal states (300 K) for every code:

* ``example``: the asymmetric example body ``nanorotor.models.rigid.EXAMPLE_BODY`` (theta =
  0.39), states from ``models.rigid.thermal_states`` (the run layer's sampler for a general
  body), state (q, pi) (docs/rigid_body.md Eqs. R3-R4). nanorotor: ``integrate_rigid_fast``;
  yardstick: ``integrate_rigid`` (DOP853).
* ``dumbbell``: the paper's symmetric top (omega = 2.19e6 rad/s, theta = 4 pi/32), states from
  ``nanorotor.thermal.thermal_states``, the vector form (n, L) of ``models.vector``. nanorotor:
  ``integrate_vector``; yardstick: ``integrate_reference(form="vector")`` (DOP853).

The diffrax right-hand side is the same equations written in jax (x64); it is first checked
against nanorotor's (``models.rigid.rhs``, ``models.vector.rhs``) at random states, and the worst
relative difference is printed (the benchmark stops above 1e-12). diffrax integrates the state
with the angular momentum in thermal units (pi / sqrt(k_B 300 K I_max), L / sqrt(k_B 300 K I_x);
the same equations, rescaled so that every component is O(1)) with ``PIDController(rtol,
atol=rtol)`` (diffrax's defaults otherwise: an I controller, RMS norm, ``dt0=None``), saving the
end state only; ``jax.vmap`` over the trajectories, ``jax.jit``, and the batch split over D
XLA host devices (``--xla_force_host_platform_device_count``, ``jax.shard_map``), one per core.
nanorotor runs with numba's threads (all cores).

Per setting it prints, at the end time against DOP853 at rtol 1e-13 on the first K states: the
max abs rotation-matrix error (the dumbbell: axis n), the max relative energy error, the max
relative error of the body angular momentum pi (the dumbbell: lab L); the steps per trajectory
(diffrax: mean accepted, mean rejected, and the most one trajectory took: under vmap every lane
steps until the last one is done); the compile time (first call: nanorotor's numba compile or
cache load, once; diffrax's lower + compile, per setting) and the run time, each without the
other; trajectory.ms per second of run time; the 1-minute load average read after the run.
Then, for each nanorotor setting, the cheapest diffrax setting whose errors are all at most
nanorotor's (as accurate or better: per solver the loosest such rung, between the solvers the
faster) and the ratio of throughputs, with the next looser rung of the same solver (not as
accurate on some error) as the other end of the bracket; and the same matched on rotation and
energy error alone. Timings of a shared machine scatter (see the load column): a tighter rung
can be measured faster than a looser one, so the bracket's ends need not be ordered.

Defaults: 1,000 states x 1 ms, K = 20. ``--quick``: 40 states x 0.1 ms, K = 4, a short ladder.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import sys
import time
from dataclasses import dataclass, field

import numpy as np
from scipy import constants as sc

T_KELVIN = 300.0
SEED = 26
DOPRI8_RTOLS = (1e-6, 3e-7, 1e-7, 3e-8, 1e-8, 3e-9, 1e-9, 3e-10, 1e-10, 3e-11, 1e-11)
TSIT5_RTOLS = (1e-6, 1e-7, 1e-8, 1e-9, 1e-10, 1e-11)
RHS_TOLERANCE = 1e-12


def loadavg() -> str:
    try:
        with open("/proc/loadavg") as f:
            return " ".join(f.read().split()[:3])
    except OSError:
        return "n/a"


def load1() -> float:
    try:
        return float(loadavg().split()[0])
    except ValueError:
        return math.nan


def parse_args(argv):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--quick", action="store_true", help="40 states x 0.1 ms, K = 4, short ladder")
    p.add_argument("--body", default="both", choices=("example", "dumbbell", "both"))
    p.add_argument("--n", type=int, help="trajectories (default 1000; quick 40)")
    p.add_argument("--t-end", type=float, help="duration in ms (default 1; quick 0.1)")
    p.add_argument("--n-ref", type=int, help="states with a DOP853 yardstick (default 20; quick 4)")
    p.add_argument("--steps", help="nanorotor steps per period, 'default' for the step rule")
    p.add_argument("--dopri8", help="comma-separated rtols for diffrax Dopri8 ('' for none)")
    p.add_argument("--tsit5", help="comma-separated rtols for diffrax Tsit5 ('' for none)")
    p.add_argument("--devices", type=int, default=len(os.sched_getaffinity(0)))
    p.add_argument(
        "--pcoeff", type=float, default=0.0, help="PIDController pcoeff (diffrax default 0)"
    )
    p.add_argument("--repeat", type=int, default=1, help="timed runs per setting (best of)")
    p.add_argument(
        "--cold-numba",
        action="store_true",
        help="a new, empty NUMBA_CACHE_DIR: the first call compiles",
    )
    p.add_argument("--json", help="write the results to this file")
    p.add_argument("--report", help="print the tables of a --json file again (no runs)")
    a = p.parse_args(argv)
    q = a.quick
    a.n = a.n or (40 if q else 1000)
    a.t_end = (a.t_end or (0.1 if q else 1.0)) * 1e-3
    a.n_ref = min(a.n_ref or (4 if q else 20), a.n)
    a.steps = [
        None if s == "default" else float(s)
        for s in (a.steps or ("default,20" if q else "default,13,20,30")).split(",")
    ]

    def rtols(text, default, quick):
        if text is None:
            return list(quick if q else default)
        return [float(x) for x in text.split(",") if x]

    # loose to tight (the matched table's "next looser rung" is the one before)
    a.dopri8 = sorted(rtols(a.dopri8, DOPRI8_RTOLS, (1e-7, 1e-9, 1e-11)), reverse=True)
    a.tsit5 = sorted(rtols(a.tsit5, TSIT5_RTOLS, (1e-7, 1e-9)), reverse=True)
    a.n -= a.n % a.devices  # the batch is split evenly over the devices
    return a


# --------------------------------------------------------------------------------------------
# The two problems: states, nanorotor, the DOP853 yardstick, the jax right-hand side, errors
# --------------------------------------------------------------------------------------------


@dataclass
class Problem:
    name: str
    title: str
    y0: np.ndarray  # (N, d) SI state
    scale: np.ndarray  # (d,) the jax state is y / scale
    omega: float  # the fastest libration (rad/s): steps per period
    error_names: tuple[str, str, str]
    extra: dict = field(default_factory=dict)


def example_problem(n: int):
    from nanorotor.models import rigid as rg

    rotor = rg.RigidRotor(**rg.EXAMPLE_BODY)
    q0, pi0 = rg.thermal_states(rotor, range(n), SEED, T_KELVIN)
    P = math.sqrt(sc.k * T_KELVIN * max(rotor.inertia))
    prob = Problem(
        "example",
        "asymmetric example body (models.rigid.EXAMPLE_BODY, theta = 0.39)",
        np.concatenate([q0, pi0], axis=1),
        np.array([1.0] * 4 + [P] * 3),
        float(max(rg.libration_frequencies(rotor))),
        ("max abs dR", "rel. energy err", "rel. pi err"),
        {"rotor": rotor},
    )
    return prob


def dumbbell_problem(n: int):
    from nanorotor.system import System
    from nanorotor.thermal import thermal_states
    from nanorotor.trap import Trap

    system = System(trap=Trap(angular_frequency=2.19e6, ellipticity=4 * math.pi / 32))
    st = thermal_states(system, range(n), SEED)
    n0, L0 = st.to_vector(system)
    Ls = math.sqrt(sc.k * T_KELVIN * system.inertia_perp)
    return Problem(
        "dumbbell",
        "the paper's dumbbell (symmetric top, omega = 2.19e6 rad/s, theta = 4 pi/32)",
        np.concatenate([n0, L0], axis=1),
        np.array([1.0] * 3 + [Ls] * 3),
        float(system.omega),
        ("max abs dn", "rel. energy err", "rel. L err"),
        {"system": system, "states": st},
    )


def np_rhs(prob: Problem, y: np.ndarray) -> np.ndarray:
    """nanorotor's own right-hand side (SI) at one state."""
    if prob.name == "example":
        from nanorotor.models import rigid as rg

        return rg.rhs(0.0, y, prob.extra["rotor"], None)
    from nanorotor.models import vector

    return vector.rhs(0.0, y, prob.extra["system"])


def nanorotor_run(prob: Problem, y0: np.ndarray, times: np.ndarray, spp, workers: int):
    """End states (N, d) SI of nanorotor's fast engine; and its step (s)."""
    if prob.name == "example":
        from nanorotor.integrators.fast_rigid import integrate_rigid_fast, rigid_step

        rotor = prob.extra["rotor"]
        q, pi = integrate_rigid_fast(
            rotor, None, y0[:, :4], y0[:, 4:], times, steps_per_period=spp, workers=workers
        )
        dt, _ = rigid_step(rotor, None, times[1] - times[0], steps_per_period=spp)
        return np.concatenate([q[:, -1], pi[:, -1]], axis=1), dt
    from nanorotor.integrators.fast import integrate_vector
    from nanorotor.integrators.step_rule import choose_step, default_steps_per_period

    system = prob.extra["system"]
    n, L = integrate_vector(
        system, y0[:, :3], y0[:, 3:], times, steps_per_period=spp, workers=workers
    )
    dt, _ = choose_step(system.omega, times[1] - times[0], spp or default_steps_per_period(system))
    return np.concatenate([n[:, -1], L[:, -1]], axis=1), dt


def reference_run(prob: Problem, k: int, times: np.ndarray) -> np.ndarray:
    """End states (k, d) SI of DOP853 at rtol 1e-13 for the first k states."""
    if prob.name == "example":
        from nanorotor.integrators.reference_rigid import integrate_rigid

        y0 = prob.y0[:k]
        q, pi = integrate_rigid(prob.extra["rotor"], y0[:, :4], y0[:, 4:], times, rtol=1e-13)
        return np.concatenate([q[:, -1], pi[:, -1]], axis=1)
    from nanorotor.integrators.reference import integrate_reference

    st = prob.extra["states"].select(slice(0, k))
    n, L = integrate_reference(prob.extra["system"], st, times, form="vector", rtol=1e-13)
    return np.concatenate([n[:, -1], L[:, -1]], axis=1)


def errors(prob: Problem, y: np.ndarray, ref: np.ndarray) -> tuple[float, float, float]:
    """(orientation, energy, angular momentum) errors, each the max over the states."""
    if prob.name == "example":
        from nanorotor.models import rigid as rg

        rotor = prob.extra["rotor"]
        q, pi, qr, pr = y[:, :4], y[:, 4:], ref[:, :4], ref[:, 4:]
        dR = np.max(np.abs(rg.rotation_matrix(q) - rg.rotation_matrix(qr)))
        e, er = rg.energy(rotor, q, pi), rg.energy(rotor, qr, pr)
    else:
        from nanorotor.state import energy_vector

        sy = prob.extra["system"]
        q, pi, qr, pr = y[:, :3], y[:, 3:], ref[:, :3], ref[:, 3:]
        dR = np.max(np.abs(q - qr))
        args = (sy.inertia_perp, sy.depth, sy.ellipticity)
        e, er = energy_vector(q, pi, *args), energy_vector(qr, pr, *args)
    de = np.max(np.abs(e - er) / er)
    dp = np.max(np.linalg.norm(pi - pr, axis=1) / np.linalg.norm(pr, axis=1))
    return float(dR), float(de), float(dp)


def jax_rhs(prob: Problem):
    """f(t, y, args) in jax on the scaled state y / prob.scale (the same equations)."""
    import jax.numpy as jnp

    if prob.name == "example":
        rotor = prob.extra["rotor"]
        I1, I2, I3 = rotor.moments_of_inertia
        a = rotor.polarizability_tensor
        axx, axy, axz, ayy, ayz, azz = (
            float(a[i, j]) for i, j in ((0, 0), (0, 1), (0, 2), (1, 1), (1, 2), (2, 2))
        )
        wx, wy = (float(x) for x in rotor.field_weights)
        P = float(prob.scale[4])

        def f(t, y, args):
            w, x, yq, z = y[0], y[1], y[2], y[3]
            p1, p2, p3 = P * y[4], P * y[5], P * y[6]
            o1, o2, o3 = p1 / I1, p2 / I2, p3 / I3
            # q' = 1/2 q (x) (0, Omega)  (Eq. R3)
            dw = 0.5 * (-x * o1 - yq * o2 - z * o3)
            dx = 0.5 * (w * o1 + yq * o3 - z * o2)
            dy = 0.5 * (w * o2 + z * o1 - x * o3)
            dz = 0.5 * (w * o3 + x * o2 - yq * o1)
            # R(q / |q|): its first two rows are lab x and lab y in the body frame
            s = 1.0 / (w * w + x * x + yq * yq + z * z)
            w2, x2, y2, z2 = w * w * s, x * x * s, yq * yq * s, z * z * s
            xy, xz, yz = x * yq * s, x * z * s, yq * z * s
            wxq, wyq, wzq = w * x * s, w * yq * s, w * z * s
            u0, u1, u2 = w2 + x2 - y2 - z2, 2 * (xy - wzq), 2 * (xz + wyq)
            v0, v1, v2 = 2 * (xy + wzq), w2 - x2 + y2 - z2, 2 * (yz - wxq)
            au0 = axx * u0 + axy * u1 + axz * u2
            au1 = axy * u0 + ayy * u1 + ayz * u2
            au2 = axz * u0 + ayz * u1 + azz * u2
            av0 = axx * v0 + axy * v1 + axz * v2
            av1 = axy * v0 + ayy * v1 + ayz * v2
            av2 = axz * v0 + ayz * v1 + azz * v2
            # body torque R^T tau = 2 w_x (alpha u) x u + 2 w_y (alpha v) x v  (Eq. R2)
            t1 = 2.0 * (wx * (au1 * u2 - au2 * u1) + wy * (av1 * v2 - av2 * v1))
            t2 = 2.0 * (wx * (au2 * u0 - au0 * u2) + wy * (av2 * v0 - av0 * v2))
            t3 = 2.0 * (wx * (au0 * u1 - au1 * u0) + wy * (av0 * v1 - av1 * v0))
            # pi' = pi x Omega + tau_body (no feedback: m = 1)
            return jnp.stack(
                [
                    dw,
                    dx,
                    dy,
                    dz,
                    (p2 * o3 - p3 * o2 + t1) / P,
                    (p3 * o1 - p1 * o3 + t2) / P,
                    (p1 * o2 - p2 * o1 + t3) / P,
                ]
            )

        return f
    sy = prob.extra["system"]
    I_x, A = sy.inertia_perp, sy.depth
    c2, s2 = math.cos(sy.ellipticity) ** 2, math.sin(sy.ellipticity) ** 2
    Ls = float(prob.scale[3])

    def f(t, y, args):
        nx, ny, nz = y[0], y[1], y[2]
        Lx, Ly, Lz = Ls * y[3], Ls * y[4], Ls * y[5]
        # n' = (L x n) / I_x, L' = n x F, F = 2A (cos^2 th n_x, sin^2 th n_y, 0)
        Fx, Fy = 2 * A * c2 * nx, 2 * A * s2 * ny
        return jnp.stack(
            [
                (Ly * nz - Lz * ny) / I_x,
                (Lz * nx - Lx * nz) / I_x,
                (Lx * ny - Ly * nx) / I_x,
                -nz * Fy / Ls,
                nz * Fx / Ls,
                (nx * Fy - ny * Fx) / Ls,
            ]
        )

    return f


def check_rhs(prob: Problem, f, count: int = 200) -> float:
    """The worst relative difference (per block: orientation rate, torque) between the jax
    right-hand side and nanorotor's at random states: thermal states with the angular momentum
    scaled by 1..10 and the orientation part of length 0.5..2 (the flows are written on an
    unnormalised q or n)."""
    import jax

    rng = np.random.default_rng(1)
    k = min(count, prob.y0.shape[0])
    fj = jax.jit(f)
    worst = 0.0
    nq = 4 if prob.name == "example" else 3
    for j in range(count):
        y = prob.y0[j % k].copy()
        if prob.name == "example":
            g = rng.standard_normal(4)
            y[:4] = g / np.linalg.norm(g) * rng.uniform(0.5, 2.0)
        else:
            y[:3] *= rng.uniform(0.5, 2.0)
        y[nq:] *= rng.uniform(1.0, 10.0) * rng.choice([-1.0, 1.0], size=y.size - nq)
        ref = np_rhs(prob, y)
        got = np.asarray(fj(0.0, y / prob.scale, None)) * prob.scale
        for sl in (slice(0, nq), slice(nq, None)):
            rel = np.linalg.norm(got[sl] - ref[sl]) / np.linalg.norm(ref[sl])
            worst = max(worst, float(rel))
    return worst


# --------------------------------------------------------------------------------------------
# Runs
# --------------------------------------------------------------------------------------------


def nanorotor_ladder(prob, args, times, ref, workers):
    rows = []
    y0 = prob.y0
    t_ms = (times[-1] - times[0]) * 1e3
    from nanorotor.progress import CompileWatch

    watch = CompileWatch().install()
    t = time.perf_counter()
    nanorotor_run(prob, y0[:2], times, args.steps[0], workers)  # numba compile or cache load
    compile_s = time.perf_counter() - t
    watch.uninstall()
    # a full-size call over a short span (untimed): the threads and the output buffers warm
    nanorotor_run(prob, y0, times * 0.02, args.steps[0], workers)
    print(
        f"(nanorotor's first call, 2 states: {compile_s:.2f} s, of which numba compiled for "
        f"{watch.seconds:.2f} s: " + ("a cold cache)" if watch.count else "loaded from its cache)"),
        flush=True,
    )
    for spp in args.steps:
        best, out = math.inf, None
        for _ in range(args.repeat):
            t = time.perf_counter()
            out, dt = nanorotor_run(prob, y0, times, spp, workers)
            best = min(best, time.perf_counter() - t)
        err = errors(prob, out[: ref.shape[0]], ref)
        rows.append(
            {
                "code": "nanorotor",
                "setting": "default" if spp is None else f"{spp:g}",
                "steps_per_period": 2 * math.pi / (prob.omega * dt),
                "steps": (times[-1] - times[0]) / dt,
                "rejected": 0.0,
                "errors": err,
                "compile_s": compile_s if not rows else math.nan,
                "run_s": best,
                "throughput": y0.shape[0] * t_ms / best,
                "load": load1(),
            }
        )
        print_row(rows[-1])
    return rows


def diffrax_ladder(prob, args, times, ref, solver_name, rtols):
    import diffrax
    import jax
    import jax.numpy as jnp
    from jax.sharding import NamedSharding
    from jax.sharding import PartitionSpec as PS

    f = jax_rhs(prob)
    term = diffrax.ODETerm(f)
    solver = getattr(diffrax, solver_name)()
    t0, t1 = float(times[0]), float(times[-1])
    mesh = jax.make_mesh((args.devices,), ("b",))
    y0 = jax.device_put(jnp.asarray(prob.y0 / prob.scale), NamedSharding(mesh, PS("b")))
    t_ms = (t1 - t0) * 1e3
    rows = []
    for rtol in rtols:
        controller = diffrax.PIDController(rtol=rtol, atol=rtol, pcoeff=args.pcoeff)

        def one(y, controller=controller):
            sol = diffrax.diffeqsolve(
                term,
                solver,
                t0,
                t1,
                None,
                y,
                stepsize_controller=controller,
                saveat=diffrax.SaveAt(t1=True),
                max_steps=1_000_000,
            )
            return sol.ys[-1], sol.stats["num_accepted_steps"], sol.stats["num_rejected_steps"]

        batched = jax.shard_map(
            jax.vmap(one), mesh=mesh, in_specs=PS("b"), out_specs=PS("b"), check_vma=False
        )
        t = time.perf_counter()
        compiled = jax.jit(batched).lower(y0).compile()
        compile_s = time.perf_counter() - t
        best, out = math.inf, None
        for _ in range(args.repeat):
            t = time.perf_counter()
            out = jax.block_until_ready(compiled(y0))
            best = min(best, time.perf_counter() - t)
        ys, acc, rej = (np.asarray(o) for o in out)
        ys = ys * prob.scale
        err = errors(prob, ys[: ref.shape[0]], ref)
        steps = float(np.mean(acc))
        rows.append(
            {
                "code": solver_name,
                "setting": f"{rtol:.0e}",
                "steps_per_period": steps / ((t1 - t0) * prob.omega / (2 * math.pi)),
                "steps": steps,
                "rejected": float(np.mean(rej)),
                "max_steps": int(np.max(acc + rej)),
                "errors": err,
                "compile_s": compile_s,
                "run_s": best,
                "throughput": prob.y0.shape[0] * t_ms / best,
                "load": load1(),
            }
        )
        print_row(rows[-1])
    return rows


def header(names):
    a, b, c = names
    print(
        f"| code | setting | steps/period | steps (+rejected, max of a lane) | {a} | {b} | {c} | "
        "compile (s) | run (s) | traj·ms/s | load |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|---|")


def print_row(r):
    e = r["errors"]
    comp = "-" if math.isnan(r["compile_s"]) else f"{r['compile_s']:.2f}"
    rej = f" (+{r['rejected']:.0f}, max {r['max_steps']})" if r["code"] != "nanorotor" else ""
    setting = r["setting"] if r["code"] == "nanorotor" else f"rtol {r['setting']}"
    print(
        f"| {r['code']} | {setting} | {r['steps_per_period']:.1f} | {r['steps']:.0f}{rej} | "
        f"{e[0]:.2g} | {e[1]:.2g} | {e[2]:.2g} | {comp} | {r['run_s']:.3g} | "
        f"{r['throughput']:,.1f} | {r['load']:.2f} |",
        flush=True,
    )


def matched(nano_rows, peer_rows, which=(0, 1, 2)):
    """For each nanorotor row: the cheapest peer setting with every error in ``which`` at most
    nanorotor's, and the next looser rung of the same solver (the bracket's other end).

    Within a solver the cheapest is the loosest rung that qualifies (a tighter rtol takes more
    steps: the ladder's step counts grow monotonically, while the timings of a shared machine
    need not), and between solvers the one of higher measured throughput."""
    out = []
    for r in nano_rows:
        best = looser = None
        for code in dict.fromkeys(p["code"] for p in peer_rows):
            same = [p for p in peer_rows if p["code"] == code]  # loose to tight
            ok = [
                k
                for k, p in enumerate(same)
                if all(p["errors"][i] <= r["errors"][i] for i in which)
            ]
            if ok and (best is None or same[ok[0]]["throughput"] > best["throughput"]):
                best = same[ok[0]]
                looser = same[ok[0] - 1] if ok[0] > 0 else None
        out.append((r, best, looser))
    return out


def print_matched(rows, title):
    print(f"\n{title}")
    print(
        "| nanorotor | errors | traj·ms/s | cheapest diffrax at least as accurate | errors | "
        "traj·ms/s | ratio | next looser rung (errors) | ratio |"
    )
    print("|---|---|---|---|---|---|---|---|---|")
    for r, best, looser in rows:
        fmt = ", ".join(f"{x:.2g}" for x in r["errors"])
        if best is None:
            print(
                f"| {r['setting']} | {fmt} | {r['throughput']:,.0f} | none on the ladder | "
                "- | - | - | - | - |"
            )
            continue
        bf = ", ".join(f"{x:.2g}" for x in best["errors"])
        lo = "-"
        lr = "-"
        if looser is not None:
            lo = (
                f"rtol {looser['setting']} ("
                + ", ".join(f"{x:.2g}" for x in looser["errors"])
                + ")"
            )
            lr = f"{r['throughput'] / looser['throughput']:.0f}×"
        print(
            f"| {r['setting']} | {fmt} | {r['throughput']:,.0f} | {best['code']} rtol "
            f"{best['setting']} | {bf} | {best['throughput']:,.1f} | "
            f"{r['throughput'] / best['throughput']:.0f}× | {lo} | {lr} |",
            flush=True,
        )


def run_body(prob, args):
    import numba

    workers = numba.config.NUMBA_NUM_THREADS
    times = np.array([0.0, args.t_end])
    print(f"\n## {prob.title}")
    print(
        f"{prob.y0.shape[0]} thermal states at {T_KELVIN:g} K (seed {SEED}) x "
        f"{args.t_end * 1e3:g} ms, no noise, no feedback; fastest libration "
        f"{prob.omega:.4g} rad/s ({args.t_end * prob.omega / (2 * math.pi):.0f} periods)",
        flush=True,
    )
    f = jax_rhs(prob)
    worst = check_rhs(prob, f)
    print(
        f"right-hand side check, jax against nanorotor at 200 random states: worst relative "
        f"difference {worst:.2g} (limit {RHS_TOLERANCE:g})",
        flush=True,
    )
    if not worst <= RHS_TOLERANCE:
        raise SystemExit("the jax right-hand side differs from nanorotor's")
    t = time.perf_counter()
    ref = reference_run(prob, args.n_ref, times)
    print(
        f"yardstick: DOP853 rtol 1e-13 for the first {args.n_ref} states, "
        f"{time.perf_counter() - t:.1f} s; load {loadavg()}\n",
        flush=True,
    )
    header(prob.error_names)
    nano = nanorotor_ladder(prob, args, times, ref, workers)
    peers = []
    for name, rtols in (("Dopri8", args.dopri8), ("Tsit5", args.tsit5)):
        if rtols:
            peers += diffrax_ladder(prob, args, times, ref, name, rtols)
    print(f"(load after the ladder: {loadavg()})")
    report_matched(nano + peers)
    return {
        "body": prob.name,
        "title": prob.title,
        "error_names": prob.error_names,
        "rhs_check": worst,
        "rows": nano + peers,
    }


def report_matched(rows):
    nano = [r for r in rows if r["code"] == "nanorotor"]
    peers = [r for r in rows if r["code"] != "nanorotor"]
    print_matched(
        matched(nano, peers),
        "matched accuracy: every error (orientation, energy, angular momentum) at most nanorotor's",
    )
    print_matched(matched(nano, peers, (0, 1)), "matched on orientation and energy error only")


def report(path):
    """The tables again from a --json file."""
    with open(path) as fh:
        res = json.load(fh)
    v = res["versions"]
    print(
        f"# {path}: {res['date']}, nanorotor {v['nanorotor']}, diffrax {v['diffrax']}, jax "
        f"{v['jax']}, numba {v['numba']}; {res['n']} states x {res['t_end'] * 1e3:g} ms, "
        f"errors on {res['n_ref']}"
    )
    names = {
        "example": ("max abs dR", "rel. energy err", "rel. pi err"),
        "dumbbell": ("max abs dn", "rel. energy err", "rel. L err"),
    }
    for body in res["bodies"]:
        print(f"\n## {body.get('title', body['body'])} (rhs check {body['rhs_check']:.2g})\n")
        header(body.get("error_names", names[body["body"]]))
        for r in body["rows"]:
            r.setdefault("max_steps", 0)
            print_row(r)
        report_matched(body["rows"])


def main(argv=None):
    args = parse_args(sys.argv[1:] if argv is None else argv)
    if args.report:
        report(args.report)
        return
    if args.cold_numba:
        import tempfile

        os.environ["NUMBA_CACHE_DIR"] = tempfile.mkdtemp(prefix="peer-numba-")
    flags = os.environ.get("XLA_FLAGS", "")
    os.environ["XLA_FLAGS"] = f"{flags} --xla_force_host_platform_device_count={args.devices}"
    import jax

    jax.config.update("jax_enable_x64", True)
    import diffrax
    import numba

    import nanorotor

    print(
        f"# peer benchmark: nanorotor {nanorotor.__version__} against diffrax {diffrax.__version__}"
        f" (jax {jax.__version__}, x64), numba {numba.__version__}, numpy {np.__version__}"
    )
    print(
        f"{time.strftime('%Y-%m-%d %H:%M:%S %Z')}; {platform.processor() or platform.machine()}, "
        f"{len(os.sched_getaffinity(0))} cores; numba threads {numba.config.NUMBA_NUM_THREADS}, "
        f"jax devices {len(jax.devices())}; python {sys.version.split()[0]}; load {loadavg()}"
    )
    results = {
        "date": time.strftime("%Y-%m-%d %H:%M:%S %Z"),
        "versions": {
            "nanorotor": nanorotor.__version__,
            "jax": jax.__version__,
            "diffrax": diffrax.__version__,
            "numba": numba.__version__,
        },
        "n": args.n,
        "t_end": args.t_end,
        "n_ref": args.n_ref,
        "bodies": [],
    }
    t = time.perf_counter()
    for name in ("example", "dumbbell") if args.body == "both" else (args.body,):
        prob = (example_problem if name == "example" else dumbbell_problem)(args.n)
        results["bodies"].append(run_body(prob, args))
    print(f"\ntotal {time.perf_counter() - t:.0f} s; load {loadavg()}")
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(results, fh, indent=1)


if __name__ == "__main__":
    main()
