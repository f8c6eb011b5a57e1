"""Accuracy and cost of the general rigid body's fast engine, beside the symmetric top.

    python benchmarks/bench_rigid.py [N_speed] [N_accuracy] [--kinetic-only]

1. Kinetic splittings (the drift of the free asymmetric top, .rigid_flows) and the exact free
   rotation (kinetic="exact", .rigid_exact): for each at the default step, the worst relative
   energy error and rotation-matrix error against DOP853 (rtol 1e-13) over 0.5 ms (N_accuracy
   thermal 300 K states of the issue's example body, xi+eta+zeta at chi = 1e8), and the cost in
   ns per trajectory-step and per trajectory-ms (N_speed states, 2 ms, one thread and all
   threads). Then the default against the exact drift at other steps per period (accuracy and
   one-thread cost, min(N_speed, 256) states), and for fast-spinning states (the same states
   with pi scaled by 3, 10 and 30, no feedback, over 0.1 ms) at 13, 40 (and for the default 120)
   steps per period, with their one-thread cost.
   With one numba thread (NUMBA_NUM_THREADS=1) the all-threads column is not timed (nan).
2. Side by side (skipped with --kinetic-only), in one run: the asymmetric example body (default
   method) and the paper's symmetric-top dumbbell on its own kernel (default method, Fig. 3(d)
   signal xi+eta, chi = 1e7, theta = 4 pi/32), each with its accuracy against its reference
   route over 0.5 ms, and the cost per trajectory-ms and per trajectory-period. The ratio is the
   issue's <= 2x criterion.

Numba compile time is excluded (a tiny run first). Timings scatter on a shared machine: the
script prints `uptime` before and after.
"""

from __future__ import annotations

import math
import os
import subprocess
import sys
import time

import numpy as np

from nanorotor.feedback import Feedback
from nanorotor.integrators.fast import integrate_vector
from nanorotor.integrators.fast_rigid import (
    BALANCED,
    DEFAULT_KINETIC,
    EXACT,
    KINETIC_SPLITTINGS,
    integrate_rigid_fast,
    rigid_step,
)
from nanorotor.integrators.reference import integrate_reference
from nanorotor.integrators.reference_rigid import integrate_rigid
from nanorotor.integrators.step_rule import choose_step, default_steps_per_period
from nanorotor.models import rigid as rg
from nanorotor.state import energy_vector
from nanorotor.system import System
from nanorotor.thermal import thermal_states as sym_thermal_states
from nanorotor.trap import Trap

# the standard asymmetric example of issue 13 (long axis = body z, middle = body y)
EXAMPLE = rg.EXAMPLE_BODY
T_ACC = 5e-4
T_SPEED = 2e-3


def uptime() -> str:
    try:
        return subprocess.run(["uptime"], capture_output=True, text=True).stdout.strip()
    except OSError:
        return "uptime unavailable"


def timed(f, repeat=2):
    best = math.inf
    out = None
    for _ in range(repeat):
        t = time.perf_counter()
        out = f()
        best = min(best, time.perf_counter() - t)
    return best, out


def rigid_accuracy(rotor, fb, q0, pi0, ref, **kw):
    times = np.linspace(0.0, T_ACC, 26)
    q, pi = integrate_rigid_fast(rotor, fb, q0, pi0, times, **kw)
    e, er = rg.energy(rotor, q, pi), rg.energy(rotor, *ref)
    dR = np.max(np.abs(rg.rotation_matrix(q) - rg.rotation_matrix(ref[0])))
    return float(np.max(np.abs(e - er) / er)), float(dR)


def main():
    args = [a for a in sys.argv[1:] if not a.startswith("--")]
    kinetic_only = "--kinetic-only" in sys.argv
    n_speed = int(args[0]) if len(args) > 0 else 1024
    n_acc = int(args[1]) if len(args) > 1 else 4
    import numba

    threads = numba.config.NUMBA_NUM_THREADS
    print(f"{os.cpu_count()} CPUs, numba threads {threads}; {uptime()}", flush=True)
    rotor = rg.RigidRotor(**EXAMPLE)
    fb = rg.RigidFeedback("xi+eta+zeta", 1e8)
    wmax = max(rg.libration_frequencies(rotor))
    q0, pi0 = rg.thermal_states(rotor, range(n_acc), 41, 300.0)
    times_acc = np.linspace(0.0, T_ACC, 26)
    ref = integrate_rigid(rotor, q0, pi0, times_acc, fb)
    qs, ps = rg.thermal_states(rotor, range(n_speed), 42, 300.0)
    times_speed = np.linspace(0.0, T_SPEED, 21)
    integrate_rigid_fast(rotor, fb, qs[:2], ps[:2], times_speed[:2])  # compile / load
    dt, _ = rigid_step(rotor, fb, times_speed[1] - times_speed[0])
    steps_per_ms = 1e-3 / dt
    print(
        f"\nasymmetric example, xi+eta+zeta chi=1e8, omega_max {wmax:.4g} rad/s, "
        f"dt {dt:.4g} s ({2 * math.pi / (wmax * dt):.2f} steps/period)"
    )
    print(
        "| kinetic splitting | axis rotations per drift (mean) | worst eps err | worst R err | "
        "ns/traj-step (1 thread) | us/traj-ms (1 thread) | us/traj-ms (all threads) |"
    )
    print("|---|---|---|---|---|---|---|")
    from nanorotor.integrators.compositions import DEFAULT_COMPOSITION
    from nanorotor.integrators.fast_rigid import drift_plan

    for name in (*KINETIC_SPLITTINGS, BALANCED, EXACT):
        de, dR = rigid_accuracy(rotor, fb, q0, pi0, ref, kinetic=name)
        numba.set_num_threads(1)
        t1, _ = timed(
            lambda n=name: integrate_rigid_fast(rotor, fb, qs, ps, times_speed, kinetic=n)
        )
        numba.set_num_threads(threads)
        ta = math.nan
        if threads > 1:
            ta, _ = timed(
                lambda n=name: integrate_rigid_fast(rotor, fb, qs, ps, times_speed, kinetic=n)
            )
        per_ms1 = t1 / (n_speed * T_SPEED * 1e3)
        per_msa = ta / (n_speed * T_SPEED * 1e3)
        lens = drift_plan(rotor, name, DEFAULT_COMPOSITION)[3]
        nrot = f"{lens[np.array(DEFAULT_COMPOSITION.drift) != 0].sum() / 10:.1f}"
        nrot = "- (exact)" if name == EXACT else nrot
        mark = " (default)" if name == DEFAULT_KINETIC else ""
        print(
            f"| {name}{mark} | {nrot} | {de:.2g} | {dR:.2g} | {per_ms1 / steps_per_ms * 1e9:.0f} | "
            f"{per_ms1 * 1e6:.0f} | {per_msa * 1e6:.0f} |",
            flush=True,
        )

    # ---- default vs exact drift at other steps per period (accuracy; one-thread cost)
    n_spp = min(n_speed, 256)
    print(f"\n(steps per period: cost for {n_spp} states x {T_SPEED * 1e3:g} ms, best of 2)")
    print("| steps/period | kinetic | worst eps err | worst R err | us/traj-ms (1 thread) |")
    print("|---|---|---|---|---|")
    numba.set_num_threads(1)
    for spp in (6, 8, 13, 20):
        for name in (BALANCED, EXACT):
            de, dR = rigid_accuracy(rotor, fb, q0, pi0, ref, kinetic=name, steps_per_period=spp)
            t1, _ = timed(
                lambda n=name, s=spp: integrate_rigid_fast(
                    rotor, fb, qs[:n_spp], ps[:n_spp], times_speed, kinetic=n, steps_per_period=s
                )
            )
            per_ms1 = t1 / (n_spp * T_SPEED * 1e3)
            print(f"| {spp} | {name} | {de:.2g} | {dR:.2g} | {per_ms1 * 1e6:.0f} |", flush=True)
    numba.set_num_threads(threads)

    # ---- fast-spinning states: pi scaled (kinetic energy x scale^2), trap torque only (no
    # feedback: with chi = 1e8 such states are cooled within 0.1 ms, a different test), 0.1 ms;
    # cost for n_spp such states over 0.2 ms (lanes with large angles take the exact paths)
    t_spin = np.linspace(0.0, 1e-4, 6)
    t_cost = np.linspace(0.0, 2e-4, 3)
    print(f"\n(fast-spinning: the same states, pi x scale, no feedback, over 0.1 ms; cost {n_spp})")
    print(
        "| pi scale | mean eps (K) | rotation angle per step at 13 (mean) | steps/period | "
        "kinetic | worst eps err | worst R err | us/traj-ms (1 thread) |"
    )
    print("|---|---|---|---|---|---|---|---|")
    numba.set_num_threads(1)
    for scale in (3.0, 10.0, 30.0):
        ref_s = integrate_rigid(rotor, q0, scale * pi0, t_spin, None)
        e_ref = rg.energy(rotor, *ref_s)
        ang = float(np.mean(np.linalg.norm(scale * pi0 / rotor.inertia, axis=1)) * dt)
        for spp, name in (
            (13, BALANCED),
            (13, EXACT),
            (40, BALANCED),
            (40, EXACT),
            (120, BALANCED),
        ):
            q, pi = integrate_rigid_fast(
                rotor, None, q0, scale * pi0, t_spin, kinetic=name, steps_per_period=spp
            )
            de = float(np.max(np.abs(rg.energy(rotor, q, pi) - e_ref) / e_ref))
            dR = float(np.max(np.abs(rg.rotation_matrix(q) - rg.rotation_matrix(ref_s[0]))))
            t1, _ = timed(
                lambda n=name, s=spp, c=scale: integrate_rigid_fast(
                    rotor, None, qs[:n_spp], c * ps[:n_spp], t_cost, kinetic=n, steps_per_period=s
                )
            )
            per_ms1 = t1 / (n_spp * (t_cost[-1] - t_cost[0]) * 1e3)
            print(
                f"| {scale:g} | {np.mean(e_ref[:, 0]):.3g} | {ang:.2g} rad | {spp} | {name} | "
                f"{de:.2g} | {dR:.2g} | {per_ms1 * 1e6:.0f} |",
                flush=True,
            )
    numba.set_num_threads(threads)
    if kinetic_only:
        print(uptime())
        return

    # ---- side by side: the symmetric top on its own kernel
    theta = 4 * math.pi / 32
    system = System(
        trap=Trap(angular_frequency=2.19e6, ellipticity=theta), feedback=Feedback("xi+eta", 1e7)
    )
    st = sym_thermal_states(system, range(n_acc), 43)
    n0, L0 = st.to_vector(system)
    n_ref, L_ref = integrate_reference(system, st, times_acc, form="vector")
    n_f, L_f = integrate_vector(system, n0, L0, times_acc)
    e_f = energy_vector(n_f, L_f, system.inertia_perp, system.depth, theta)
    e_r = energy_vector(n_ref, L_ref, system.inertia_perp, system.depth, theta)
    sym_de = float(np.max(np.abs(e_f - e_r) / e_r))
    sym_dn = float(np.max(np.abs(n_f - n_ref)))
    sts = sym_thermal_states(system, range(n_speed), 44)
    ns0, Ls0 = sts.to_vector(system)
    integrate_vector(system, ns0[:2], Ls0[:2], times_speed[:2])
    spp = default_steps_per_period(system)
    sdt, _ = choose_step(system.omega, times_speed[1] - times_speed[0], spp)
    de, dR = rigid_accuracy(rotor, fb, q0, pi0, ref)
    # the dumbbell itself as a RigidRotor through the rigid engine (same omega, same states)
    sym_rotor = rg.RigidRotor.from_symmetric_top(
        system.inertia_perp, system.inertia_axial, system.depth, theta, system.feedback_length
    )
    sym_fb = rg.RigidFeedback("xi+eta", 1e7)
    R0 = np.empty((n_speed, 3, 3))
    for k, n in enumerate(ns0):
        a = np.cross(n, [1.0, 0.0, 0.0] if abs(n[0]) < 0.9 else [0.0, 1.0, 0.0])
        a /= np.linalg.norm(a)
        R0[k] = np.stack([a, np.cross(n, a), n], axis=1)
    sq0 = rg.quaternion_from_matrix(R0)
    spi0 = np.einsum("kji,kj->ki", R0, Ls0)
    integrate_rigid_fast(sym_rotor, sym_fb, sq0[:2], spi0[:2], times_speed[:2])
    rows = []
    for nthreads in (1, threads):
        numba.set_num_threads(nthreads)
        ts, _ = timed(lambda: integrate_vector(system, ns0, Ls0, times_speed))
        tr, _ = timed(lambda: integrate_rigid_fast(rotor, fb, qs, ps, times_speed))
        tq, _ = timed(lambda: integrate_rigid_fast(sym_rotor, sym_fb, sq0, spi0, times_speed))
        rows.append((nthreads, ts, tr, tq))
    numba.set_num_threads(threads)
    print(f"\nside by side ({n_speed} trajectories x {T_SPEED * 1e3:g} ms, best of 2):")
    print(
        "| workload | steps/period | worst eps err (0.5 ms) | worst axis/R err | threads | "
        "us/traj-ms | ns/traj-period | ratio (per traj-ms) |"
    )
    print("|---|---|---|---|---|---|---|---|")
    wsym = max(rg.libration_frequencies(sym_rotor))
    sym_dt, _ = rigid_step(sym_rotor, sym_fb, times_speed[1] - times_speed[0])
    for nthreads, ts, tr, tq in rows:
        s_ms = ts / (n_speed * T_SPEED * 1e3)
        r_ms = tr / (n_speed * T_SPEED * 1e3)
        s_per = ts / (n_speed * T_SPEED * system.omega / (2 * math.pi))
        r_per = tr / (n_speed * T_SPEED * wmax / (2 * math.pi))
        print(
            f"| symmetric top (dumbbell, xi+eta 1e7, theta 4pi/32) | {spp} | {sym_de:.2g} | "
            f"{sym_dn:.2g} | {nthreads} | {s_ms * 1e6:.0f} | {s_per * 1e9:.0f} | 1 |"
        )
        print(
            f"| asymmetric example (xi+eta+zeta 1e8) | "
            f"{2 * math.pi / (wmax * dt):.0f} | {de:.2g} | {dR:.2g} | {nthreads} | "
            f"{r_ms * 1e6:.0f} | {r_per * 1e9:.0f} | {r_ms / s_ms:.2f} |",
        )
        q_ms = tq / (n_speed * T_SPEED * 1e3)
        q_per = tq / (n_speed * T_SPEED * system.omega / (2 * math.pi))
        print(
            f"| the dumbbell as a RigidRotor, rigid engine (xi+eta 1e7) | "
            f"{2 * math.pi / (wsym * sym_dt):.0f} | - | - | {nthreads} | {q_ms * 1e6:.0f} | "
            f"{q_per * 1e9:.0f} | {q_ms / s_ms:.2f} |",
            flush=True,
        )
    print(f"(symmetric top dt {sdt:.4g} s, omega {system.omega:.4g} rad/s)")
    print(uptime())


if __name__ == "__main__":
    main()
