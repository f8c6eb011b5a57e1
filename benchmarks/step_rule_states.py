"""The general engine's step rule on thermal, hot and fast-spinning states (issue 22, item 3).

    NUMBA_NUM_THREADS=1 python benchmarks/step_rule_states.py [--quick | --symmetric]

For each set of states: the worst rotation-matrix error (max |R entry| error at any sample) and
relative eps error over 0.5 ms against the DOP853 reference (integrators/reference_rigid.py,
rtol 1e-13), before (today's rule: steps per period of the fastest libration from the feedback
depth alone, ``max_rate=0``) and after (the libration rule and the rate rule,
``integrators/step_rule.py``), for the default split drift and the exact drift; and the cost per
trajectory-ms (256 states of the set's ensemble over 0.2 ms, one thread, before and after
alternated, best of 3).

Sets (no feedback, the issue's example body unless said):

* ``thermal``: 300 K, the 6 most energetic of 1000 canonical states plus 2 typical ones; the
  ensemble's rate bound is that of 1000 thermal states (what a config with 1000 trajectories
  gets, ensemble.rigid_max_rate).
* ``hot``: the same at 3000 K. States whose reference is itself ill-conditioned (DOP853 at rtol
  1e-12 and 1e-13 differ by more than 1e-7 in R: tumbling over the potential's saddles, where
  nearby orbits separate) are listed apart; their R error says nothing about the step.
* ``spin``: moments 1.0, 0.8, 0.3 x 1e-31 kg m^2, linear polarisation, tilted 0.44 rad from
  equilibrium about three axes, body rates (8e5, -6e5, 1e6) rad/s (|Omega| = 1.41e6 rad/s);
  the rate bound from these states (integrate_rigid_fast's default).
* ``tilt``: the example tilted 0.2 rad (about two thermal widths at 300 K), at rest, over 1 ms.
"""

from __future__ import annotations

import math
import os
import sys
import time

import numpy as np
from scipy import constants as sc
from scipy.spatial.transform import Rotation

from nanorotor.integrators.fast_rigid import (
    EXACT,
    integrate_rigid_fast,
    rigid_rate_bound,
    rigid_step,
    thermal_dof,
)
from nanorotor.integrators.reference_rigid import integrate_rigid
from nanorotor.integrators.step_rule import thermal_energy_bound
from nanorotor.models import rigid as rg

AXES = ([1.0, 2.0, 3.0], [-2.0, 1.0, 0.5], [0.3, -1.0, 2.0])


def errors(rotor, a, b):
    """Per trajectory: (max relative eps error, max |R entry| error) of run a against b."""
    ea, eb = rg.energy(rotor, *a), rg.energy(rotor, *b)
    de = np.max(np.abs(ea - eb) / eb, axis=1)
    dR = np.abs(rg.rotation_matrix(a[0]) - rg.rotation_matrix(b[0]))
    return de, np.max(dR.reshape(dR.shape[0], -1), axis=1)


def tilted(rotor, tilt, axis, rates):
    ax = np.asarray(axis, float) / np.linalg.norm(axis)
    R = Rotation.from_rotvec(tilt * ax).as_matrix() @ rg.equilibrium_rotations(rotor)[0]
    return rg.quaternion_from_matrix(R), rotor.inertia * np.asarray(rates, float)


def thermal_set(rotor, T, n_pool, quick):
    q, p = rg.thermal_states(rotor, range(n_pool), 5, T)
    eps = rg.energy(rotor, q, p)
    k = 3 if quick else 6
    pick = list(dict.fromkeys([*np.argsort(eps)[-k:].tolist(), 0, 1]))
    bound = thermal_energy_bound(T, n_pool, thermal_dof(rotor))
    max_rate = rigid_rate_bound(rotor, bound)
    # the cost ensemble: canonical states of the same temperature
    qc, pc = rg.thermal_states(rotor, range(n_pool, n_pool + 256), 6, T)
    return q[pick], p[pick], max_rate, (qc, pc)


def spin_set(quick):
    lin = rg.RigidRotor(**{**rg.EXAMPLE_BODY, "ellipticity": 0.0})
    axes = AXES[:1] if quick else AXES
    st = [tilted(lin, 0.44, ax, (8e5, -6e5, 1e6)) for ax in axes]
    q = np.array([s[0] for s in st])
    p = np.array([s[1] for s in st])
    e = float(np.max(rg.energy(lin, q, p))) * sc.k
    reps = 256 // len(q) + 1
    cost_states = (np.tile(q, (reps, 1))[:256], np.tile(p, (reps, 1))[:256])
    return lin, q, p, rigid_rate_bound(lin, e), cost_states


def cost(rotor, states, max_rate, kinetic, repeats=3):
    """Best-of-``repeats`` µs per trajectory-ms for 256 states over 0.2 ms (one thread)."""
    q, p = states
    times = np.linspace(0.0, 2e-4, 5)
    integrate_rigid_fast(rotor, None, q[:2], p[:2], times[:2], max_rate=max_rate, kinetic=kinetic)
    best = math.inf
    for _ in range(repeats):
        t = time.perf_counter()
        integrate_rigid_fast(rotor, None, q, p, times, max_rate=max_rate, kinetic=kinetic)
        best = min(best, time.perf_counter() - t)
    return best / (q.shape[0] * 0.2) * 1e6


def main(quick: bool = False) -> None:
    ex = rg.RigidRotor(**rg.EXAMPLE_BODY)
    sets = []
    for name, T in (("thermal", 300.0), ("hot", 3000.0)):
        q, p, mr, cs = thermal_set(ex, T, 1000, quick)
        sets.append((name, ex, q, p, mr, cs, 5e-4))
    lin, q, p, mr, cs = spin_set(quick)
    sets.append(("spin", lin, q, p, mr, cs, 5e-4))
    q, p = tilted(ex, 0.2, AXES[0], (0.0, 0.0, 0.0))
    e = float(rg.energy(ex, q[None], p[None])[0]) * sc.k
    cost_states = (np.tile(q, (256, 1)), np.tile(p, (256, 1)))
    sets.append(("tilt", ex, q[None], p[None], rigid_rate_bound(ex, e), cost_states, 1e-3))
    threads = os.environ.get("NUMBA_NUM_THREADS")
    print(f"load {open('/proc/loadavg').read().split()[:3]}, threads {threads}")
    print(
        "| set | states | rate bound (rad/s) | rule | kinetic | steps/period | worst ε err | "
        "worst R err | µs/traj-ms (1 thread) |"
    )
    print("|---|---|---|---|---|---|---|---|---|")
    for name, rotor, q0, p0, max_rate, cstates, T in sets:
        times = np.linspace(0.0, T, 26)
        ref = integrate_rigid(rotor, q0, p0, times)
        ok = np.ones(len(q0), dtype=bool)
        if name == "hot":
            loose = integrate_rigid(rotor, q0, p0, times, rtol=1e-12)
            ok = errors(rotor, loose, ref)[1] < 1e-7
        wl = max(rg.libration_frequencies(rotor))
        rows = []
        for rule, mr in (("before", 0.0), ("after", max_rate)):
            for kin in (None, EXACT):
                dt, _ = rigid_step(rotor, None, times[1] - times[0], max_rate=mr, kinetic=kin)
                out = integrate_rigid_fast(rotor, None, q0, p0, times, max_rate=mr, kinetic=kin)
                de, dR = errors(rotor, out, ref)
                rows.append((rule, kin, 2 * math.pi / (wl * dt), de, dR, mr))
        costs = {}
        for _ in range(2):  # before and after alternated
            for rule, kin, *_rest, mr in rows:
                c = cost(rotor, cstates, mr, kin)
                costs[(rule, kin)] = min(costs.get((rule, kin), math.inf), c)
        label = f"{ok.sum()} of {len(ok)}" if name == "hot" else str(len(ok))
        for rule, kin, spp, de, dR, _mr in rows:
            print(
                f"| {name} | {label} | {max_rate:.3g} | {rule} | {kin or 'split'} | {spp:.1f} | "
                f"{np.max(de[ok]):.2g} | {np.max(dR[ok]):.2g} | {costs[(rule, kin)]:.0f} |",
                flush=True,
            )
        if not ok.all():
            print(
                f"| {name}, ill-conditioned | {(~ok).sum()} | | after | split | | "
                f"{np.max(rows[2][3][~ok]):.2g} | {np.max(rows[2][4][~ok]):.2g} | |"
            )
    print(f"load {open('/proc/loadavg').read().split()[:3]}")


def symmetric_top() -> None:
    """The symmetric-top engine (integrate_vector, its own rule: 10 steps per period of omega
    without feedback) on the paper's dumbbell (omega = 2.19e6 rad/s, theta = 0.39): the axis
    error max |n - n_ref| over 0.5 ms against DOP853 (the general body's reference on
    RigidRotor.from_symmetric_top), for the fastest-tumbling and most energetic of 3000
    canonical states at 300 K and 3000 K, and tilted states spinning about the axis."""
    from nanorotor.integrators.fast import integrate_vector
    from nanorotor.state import energy_vector
    from nanorotor.system import System
    from nanorotor.thermal import thermal_states
    from nanorotor.trap import Trap

    theta = 0.39
    system = System(trap=Trap(angular_frequency=2.19e6, ellipticity=theta))
    I_x, I_z = system.inertia_perp, system.inertia_axial
    rotor = rg.RigidRotor.from_symmetric_top(I_x, I_z, system.depth, theta, system.feedback_length)

    def to_rigid(n0, L0):
        R0 = np.empty((len(n0), 3, 3))
        for k, n in enumerate(n0):
            a = np.cross(n, [1.0, 0.0, 0.0] if abs(n[0]) < 0.9 else [0.0, 1.0, 0.0])
            a /= np.linalg.norm(a)
            R0[k] = np.stack([a, np.cross(n, a), n], axis=1)
        return rg.quaternion_from_matrix(R0), np.einsum("kji,kj->ki", R0, L0)

    sets = []
    for T in (300.0, 3000.0):
        sT = system.replace(temperature=T)
        n0, L0 = thermal_states(sT, range(3000), 11).to_vector(sT)
        tumb = np.linalg.norm(np.cross(L0, n0), axis=1) / I_x
        eps = energy_vector(n0, L0, I_x, system.depth, theta)
        pick = [*np.argsort(tumb)[-4:].tolist(), *np.argsort(eps)[-3:].tolist(), 0, 1]
        pick = list(dict.fromkeys(pick))
        sets.append((f"{T:.0f} K", n0[pick], L0[pick]))
    R0 = Rotation.from_rotvec(0.44 * np.array(AXES[0]) / math.sqrt(14.0)).as_matrix()
    R0 = R0 @ rg.equilibrium_rotations(rotor)[0]
    rates = ((8e5, -6e5, 1e6), (2e5, -1e5, 3e6), (1e5, 1e5, 1e7), (8e5, -6e5, 0.0))
    sets.append(
        ("spin", np.array([R0[:, 2]] * 4), np.array([R0 @ (rotor.inertia * w) for w in rates]))
    )
    times = np.linspace(0.0, 5e-4, 26)
    print(
        "| states | ε (K) | tumbling |L⊥|/I_x (rad/s) | ω3 (rad/s) | n err, 10 | n err, 20 "
        "| n err, 40 |"
    )
    print("|---|---|---|---|---|---|---|---|")
    for name, n0, L0 in sets:
        q0, pi0 = to_rigid(n0, L0)
        nref = rg.rotation_matrix(integrate_rigid(rotor, q0, pi0, times)[0])[..., 2]
        err = {}
        for spp in (None, 20, 40):
            n_s, _ = integrate_vector(system, n0, L0, times, steps_per_period=spp)
            err[spp] = np.max(np.abs(n_s - nref).reshape(len(n0), -1), axis=1)
        eps = energy_vector(n0, L0, I_x, system.depth, theta)
        tumb = np.linalg.norm(np.cross(L0, n0), axis=1) / I_x
        w3 = np.sum(L0 * n0, axis=1) / I_z
        for j in range(len(n0)):
            print(
                f"| {name} | {eps[j]:.0f} | {tumb[j]:.2e} | {w3[j]:.2e} | {err[None][j]:.1e} | "
                f"{err[20][j]:.1e} | {err[40][j]:.1e} |",
                flush=True,
            )


if __name__ == "__main__":
    if "--symmetric" in sys.argv[1:]:
        symmetric_top()
    else:
        main("--quick" in sys.argv[1:])
