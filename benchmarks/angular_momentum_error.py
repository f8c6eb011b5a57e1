"""The body angular momentum's error at the default step, and what it does to the observables
(issue 26, item 3; docs/integrator.md, "Accuracy of the angular momentum").

    python benchmarks/angular_momentum_error.py [--quick] [--n-ref K] [--t-end MS]
        [--steps default,13,20,40] [--ref-steps 160] [--dop853] [--rk RTOLS] [--n-obs N]
        [--json PATH]

The example body ``nanorotor.models.rigid.EXAMPLE_BODY`` (theta = 0.39), thermal states at
300 K (``models.rigid.thermal_states``, seed 26, the peer benchmark's), no noise, no feedback,
``integrate_rigid_fast``. The yardstick is the same kernel at ``--ref-steps`` steps per period
(default 160: 16x the default's 10; its end state agrees with DOP853 at rtol 1e-13 to ~1e-9,
``--dop853`` measures that, ~3 min for 20 states on 2 cores).

Part 1, errors at t_end (max over the K states), from 235 samples per ms (25 default steps
each) for each state's rms over the run:

* ``max|dR|``: max abs entry of R - R_ref (the peer benchmark's orientation error);
* ``angle``: the rotation angle of R R_ref^T (rad); ``angle/phi_rms``: over the rms over the
  run of the libration angle |phi| (models.rigid.small_rotation);
* ``|dpi|/|pi|``: the peer benchmark's relative pi error, |pi(t_end)| in the denominator;
  ``|dpi|/pi_rms``: over the rms of |pi| over the run;
* ``mode angle``, ``mode rate``: per libration mode k (models.rigid.libration_modes, the
  coordinates of models.rigid.mode_energies: a = V^-1 phi, a' = V^-1 R0 Omega), max over the
  modes of |da_k| / A_k and |da'_k| / (omega_k A_k), A_k the rms over the run of
  |a_k + i a'_k / omega_k|;
* the ratios pi error / rotation error under the three definitions (issue's, rms-normalised,
  per mode); the relative energy error.

Part 2, how the error grows: |dpi|/pi_rms and angle/phi_rms after 1, 10, 100 steps and at t_end.

Part 3, the observables (``--n-obs`` states, samples every 3 default steps): mode energies
(max |dE_k| in K at any sample, the ensemble mean's relative error), total energy, and the
ensemble-mean PSD of the signals xi, eta, zeta (reproduce.asymmetric.signal_psd, one Hann
segment over the run): the peak frequency (parabola through the log-PSD), the peak height, the
largest relative difference where the PSD exceeds 1e-3 of its peak; at the default step and
at 4x finer, against the yardstick.

``--rk 1e-9,1e-10``: besides, rows of scipy's DOP853 at those rtols (a non-splitting method: its
error is not a phase error of a symplectic map, see the ratios).

``--quick``: 8 states x 0.2 ms, 40 observables states (seconds with a warm numba cache).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import time

import numpy as np
from scipy import constants as sc

from nanorotor.integrators.fast_rigid import integrate_rigid_fast, rigid_step
from nanorotor.models import rigid as rg
from nanorotor.models.rigid_modes import _FLIPS, _nearest_equilibrium
from nanorotor.reproduce.asymmetric import _peak, signal_psd

SEED = 26
T_KELVIN = 300.0
SAMPLES_PER_MS = 235  # 25 default steps per sample: the default step is the 1-sample run's
COLUMNS = (
    "max|dR|",
    "angle",
    "angle/phi_rms",
    "|dpi|/|pi|",
    "|dpi|/pi_rms",
    "mode angle",
    "mode rate",
    "energy",
    "ratio issue",
    "ratio rms",
    "ratio mode",
)


def parse_args(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--quick", action="store_true", help="8 states x 0.2 ms, 40 for observables")
    p.add_argument("--n-ref", type=int, help="states for part 1-2 (default 20; quick 8)")
    p.add_argument("--t-end", type=float, help="duration in ms (default 1; quick 0.2)")
    p.add_argument("--steps", default="default,13,20,40", help="steps per period ('default')")
    p.add_argument("--ref-steps", type=float, default=160.0, help="the yardstick's steps/period")
    p.add_argument("--dop853", action="store_true", help="check the yardstick against DOP853")
    p.add_argument(
        "--rk", default="", help="comma-separated rtols: rows of scipy DOP853 (slow: ~1-3 min each)"
    )
    p.add_argument("--n-obs", type=int, help="states for part 3 (default 200; quick 40)")
    p.add_argument("--json", help="write the results to this file")
    a = p.parse_args(argv)
    a.n_ref = a.n_ref or (8 if a.quick else 20)
    a.n_obs = a.n_obs or (40 if a.quick else 200)
    a.t_end = (a.t_end or (0.2 if a.quick else 1.0)) * 1e-3
    a.steps = [None if s == "default" else float(s) for s in a.steps.split(",")]
    a.rk = [float(x) for x in a.rk.split(",") if x]
    return a


def states(rotor, n):
    q0, pi0 = rg.thermal_states(rotor, range(1000), SEED, T_KELVIN)
    return q0[:n], pi0[:n]


def mode_coordinates(rotor, q, pi):
    """(phi (..., 3) rad, a (..., 3) rad, a'/omega (..., 3) rad): the lab libration angle and
    the mode coordinates of models.rigid.mode_energies (the state mapped to the principal
    equilibrium)."""
    w, V = rg.libration_modes(rotor)
    Vi = np.linalg.inv(V)
    e, phi = _nearest_equilibrium(rotor, rg.rotation_matrix(q))
    phi = phi * np.diagonal(_FLIPS[e], axis1=-2, axis2=-1)
    R0 = rg.equilibrium_rotations(rotor)[0]
    om = (np.asarray(pi) / rotor.inertia) @ R0.T
    return phi, phi @ Vi.T, (om @ Vi.T) / w


def rotation_angle(qa, qb):
    """The angle (rad) of R(qa) R(qb)^T, robust at small angles."""
    s = np.sign(np.sum(qa * qb, axis=-1))[..., None]
    c = np.linalg.norm(qa - s * qb, axis=-1)  # = 2 sin(angle/4)
    return 4.0 * np.arcsin(np.clip(0.5 * c, 0.0, 1.0))


def error_table(rotor, q, pi, qr, pr, k=-1):
    """Part 1's errors at sample k (max over the states) and the ratios."""
    phi_r, a_r, b_r = mode_coordinates(rotor, qr, pr)
    _, a, b = mode_coordinates(rotor, q[:, k], pi[:, k])
    phi_rms = np.sqrt(np.mean(np.sum(phi_r**2, -1), axis=1))
    pi_rms = np.sqrt(np.mean(np.sum(pr**2, -1), axis=1))
    amp = np.sqrt(np.mean(a_r**2 + b_r**2, axis=1))  # (N, 3)
    dR = np.max(np.abs(rg.rotation_matrix(q[:, k]) - rg.rotation_matrix(qr[:, k])))
    ang = rotation_angle(q[:, k], qr[:, k])
    dpi = np.linalg.norm(pi[:, k] - pr[:, k], axis=-1)
    e, er = rg.energy(rotor, q[:, k], pi[:, k]), rg.energy(rotor, qr[:, k], pr[:, k])
    out = {
        "max|dR|": float(dR),
        "angle": float(np.max(ang)),
        "angle/phi_rms": float(np.max(ang / phi_rms)),
        "|dpi|/|pi|": float(np.max(dpi / np.linalg.norm(pr[:, k], axis=-1))),
        "|dpi|/pi_rms": float(np.max(dpi / pi_rms)),
        "mode angle": float(np.max(np.abs(a - a_r[:, k]) / amp)),
        "mode rate": float(np.max(np.abs(b - b_r[:, k]) / amp)),
        "energy": float(np.max(np.abs(e - er) / er)),
    }
    out["ratio issue"] = out["|dpi|/|pi|"] / out["max|dR|"]
    out["ratio rms"] = out["|dpi|/pi_rms"] / out["angle/phi_rms"]
    out["ratio mode"] = out["mode rate"] / out["mode angle"]
    return out


def part1(rotor, args, res):
    q0, pi0 = states(rotor, args.n_ref)
    S = max(1, round(SAMPLES_PER_MS * args.t_end / 1e-3))
    times = np.arange(S + 1) * (args.t_end / S)
    t = time.perf_counter()
    qr, pr = integrate_rigid_fast(rotor, None, q0, pi0, times, steps_per_period=args.ref_steps)
    print(
        f"yardstick: {args.ref_steps:g} steps per period, {args.n_ref} states x "
        f"{args.t_end * 1e3:g} ms, {S} samples ({time.perf_counter() - t:.1f} s)"
    )
    if args.dop853:
        from nanorotor.integrators.reference_rigid import integrate_rigid

        t = time.perf_counter()
        qd, pd = integrate_rigid(rotor, q0, pi0, times[[0, -1]], rtol=1e-13)
        d = error_table(rotor, qr[:, [0, -1]], pr[:, [0, -1]], qd, pd)
        print(
            f"  the yardstick against DOP853 rtol 1e-13 at t_end ({time.perf_counter() - t:.0f}"
            f" s): max|dR| {d['max|dR|']:.2g}, |dpi|/|pi| {d['|dpi|/|pi|']:.2g}, "
            f"energy {d['energy']:.2g}"
        )
        res["dop853"] = d
    cols = list(COLUMNS)
    print("\n| steps/period | " + " | ".join(cols) + " |")
    print("|---" * (len(cols) + 1) + "|")
    rows = []
    for spp in args.steps:
        dt, sps = rigid_step(rotor, None, times[1] - times[0], steps_per_period=spp)
        q, pi = integrate_rigid_fast(rotor, None, q0, pi0, times, steps_per_period=spp)
        r = error_table(rotor, q, pi, qr, pr)
        r["steps_per_period"] = 2 * math.pi / (max(rg.libration_frequencies(rotor)) * dt)
        r["setting"] = "default" if spp is None else f"{spp:g}"
        rows.append(r)
        print(
            f"| {r['steps_per_period']:.1f} ({r['setting']}) | "
            + " | ".join(f"{r[c]:.2g}" for c in cols)
            + " |"
        )
    for rtol in args.rk:  # a non-splitting method for comparison (its steps are adaptive)
        from nanorotor.integrators.reference_rigid import integrate_rigid

        q, pi = integrate_rigid(rotor, q0, pi0, times, rtol=rtol)
        r = error_table(rotor, q, pi, qr, pr)
        r["steps_per_period"] = math.nan
        r["setting"] = f"DOP853 rtol {rtol:g}"
        rows.append(r)
        print(f"| ({r['setting']}) | " + " | ".join(f"{r[c]:.2g}" for c in cols) + " |")
    res["part1"] = rows
    return q0, pi0, qr, pr


def part2(rotor, args, q0, pi0, qr_rms, pr_rms, res):
    dt, _ = rigid_step(rotor, None, args.t_end)  # the default step of the 1-sample run
    ref_sub = int(round(args.ref_steps / 10.0))
    n_end = int(round(args.t_end / dt))
    print("\nhow the error grows (default step; max over the states):")
    print("| steps | time (us) | |dpi|/pi_rms | angle/phi_rms |")
    print("|---|---|---|---|")
    rows = []
    phi_r = mode_coordinates(rotor, qr_rms, pr_rms)[0]
    phi_rms = np.sqrt(np.mean(np.sum(phi_r**2, -1), axis=1))
    pi_rms = np.sqrt(np.mean(np.sum(pr_rms**2, -1), axis=1))
    for n in sorted({1, 10, 100, n_end}):
        if n > n_end:
            continue
        times = np.array([0.0, n * dt])
        q, pi = integrate_rigid_fast(rotor, None, q0, pi0, times, steps_per_period=10.0)
        qr, pr = integrate_rigid_fast(rotor, None, q0, pi0, times, steps_per_period=10.0 * ref_sub)
        e_pi = float(np.max(np.linalg.norm(pi[:, -1] - pr[:, -1], axis=-1) / pi_rms))
        e_r = float(np.max(rotation_angle(q[:, -1], qr[:, -1]) / phi_rms))
        rows.append({"steps": n, "time": n * dt, "pi": e_pi, "angle": e_r})
        print(f"| {n} | {n * dt * 1e6:.3g} | {e_pi:.2g} | {e_r:.2g} |")
    res["part2"] = rows


def part3(rotor, args, res):
    q0, pi0 = states(rotor, args.n_obs)
    dt0, _ = rigid_step(rotor, None, 1e-3)
    iv = 3 * dt0
    S = int(args.t_end / iv)
    times = np.arange(S + 1) * iv
    wx, wy, wz = rg.libration_frequencies(rotor)
    near = {"xi": wz, "eta": wy, "zeta": wx}

    def observe(spp):
        q, pi = integrate_rigid_fast(rotor, None, q0, pi0, times, steps_per_period=spp)
        n, m = rg.axes(rotor, rg.rotation_matrix(q))
        sig = {"xi": n[..., 1], "eta": n[..., 2], "zeta": m[..., 2]}
        return (
            rg.mode_energies(rotor, q, pi),
            rg.energy(rotor, q, pi),
            {k: signal_psd(v, iv) for k, v in sig.items()},
        )

    Er, er, psr = observe(args.ref_steps)
    print(
        f"\nobservables: {args.n_obs} states x {args.t_end * 1e3:g} ms, {S + 1} samples every "
        f"{iv * 1e6:.3g} us, against the yardstick"
    )
    print(
        "| steps/period | max|dE_k| (K) | ensemble-mean E_k rel. | energy rel. | "
        "xi: peak shift (Hz), height rel. | eta | zeta | PSD max rel. diff |"
    )
    print("|---|---|---|---|---|---|---|---|")
    rows = []
    for spp in (None, 40.0):
        E, e, ps = observe(spp)
        r = {
            "setting": "default" if spp is None else f"{spp:g}",
            "mode_energy_abs": float(np.max(np.abs(E - Er))),
            "mode_energy_mean_rel": float(np.max(np.abs(E.mean(0) - Er.mean(0)) / Er.mean(0))),
            "energy_rel": float(np.max(np.abs(e - er) / er)),
        }
        worst = 0.0
        for k in ("xi", "eta", "zeta"):
            f, P = ps[k]
            fr, Pr = psr[k]
            f0 = near[k] / (2 * math.pi)
            pk, pkr = _peak(f, P, f0), _peak(fr, Pr, f0)
            sel = np.abs(fr - f0) < 0.2 * f0
            i = int(np.flatnonzero(sel)[np.argmax(Pr[sel])])
            big = Pr > 1e-3 * Pr[i]
            worst = max(worst, float(np.max(np.abs(P - Pr)[big] / Pr[big])))
            r[k] = {"peak_hz": pkr, "shift_hz": pk - pkr, "height_rel": (P[i] - Pr[i]) / Pr[i]}
        r["psd_max_rel"] = worst
        rows.append(r)
        cells = " | ".join(
            f"{r[k]['shift_hz']:.2g} ({r[k]['shift_hz'] / r[k]['peak_hz']:.1g} rel.), "
            f"{r[k]['height_rel']:.2g}"
            for k in ("xi", "eta", "zeta")
        )
        print(
            f"| {r['setting']} | {r['mode_energy_abs']:.2g} | {r['mode_energy_mean_rel']:.2g} | "
            f"{r['energy_rel']:.2g} | {cells} | {worst:.2g} |"
        )
    res["part3"] = rows


def main(argv=None):
    args = parse_args(argv)
    rotor = rg.RigidRotor(**rg.EXAMPLE_BODY)
    stamp = time.strftime("%Y-%m-%d %H:%M:%S %Z")
    print(
        f"# angular-momentum error, EXAMPLE_BODY, {T_KELVIN:g} K, no noise or feedback; {stamp}; "
        f"{platform.processor() or platform.machine()}, {len(os.sched_getaffinity(0))} cores"
    )
    print(
        f"thermal scale: phi {np.sqrt(sc.k * T_KELVIN / np.diag(rg.potential_hessian(rotor)))}"
        f" rad per lab axis, pi {np.sqrt(sc.k * T_KELVIN * rotor.inertia)} kg m^2/s per body axis"
    )
    t = time.perf_counter()
    res = {"date": stamp, "args": {k: v for k, v in vars(args).items() if k != "steps"}}
    q0, pi0, qr, pr = part1(rotor, args, res)
    part2(rotor, args, q0, pi0, qr, pr, res)
    part3(rotor, args, res)
    print(f"\ntotal {time.perf_counter() - t:.0f} s")
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(res, fh, indent=1)


if __name__ == "__main__":
    main()
