"""Accuracy and cost of the candidate integrators versus steps per libration period.

Prints, for each method and steps per period: the ensemble-mean energy drift without feedback,
the worst relative energy error against a tight scipy DOP853 solve (with feedback), and the
cost (ns per trajectory-period on this machine). Run:  python benchmarks/accuracy_vs_steps.py
"""

from __future__ import annotations

import math
import sys
import time

import numpy as np
from scipy.integrate import solve_ivp

from nanorotor.integrators.splitting import choose_step, integrate_ensemble
from nanorotor.state import energy_vector

IX, IZ, OMEGA, R = 1.041e-31, 2.974e-32, 2.19e6, 85e-9
A = 0.5 * IX * OMEGA**2
CODES = {"none": 0, "py": 1, "pz": 2, "py+pz": 3, "xi": 4, "eta": 5, "xi+eta": 6}


def thermal_states(N, T=300.0, theta=0.0, seed=0):
    """Thermal (n, L) from nanorotor.thermal (Sec. IV A sampling)."""
    from nanorotor.system import System
    from nanorotor.thermal import thermal_states as sample
    from nanorotor.trap import Trap

    s = System(trap=Trap(angular_frequency=OMEGA, ellipticity=theta), temperature=T)
    return sample(s, range(N), seed).to_vector(s)


def scipy_reference(n0, L0, t_eval, theta, codes, chis):
    """Tight DOP853 solve (rtol 1e-12) of the vector equations for K trajectories at once.

    n0, L0: (K, 3); codes, chis: per-trajectory signal code and chi. Dimensionless variables
    (tau = omega t, l = L / (I_x omega)) so that the tolerances mean the same for n and L.
    Returns n, L of shape (K, len(t_eval), 3).
    """
    c2, s2 = math.cos(theta) ** 2, math.sin(theta) ** 2
    n0, L0 = np.atleast_2d(n0), np.atleast_2d(L0)
    K = n0.shape[0]
    codes = np.broadcast_to(np.asarray(codes), (K,))
    chis = np.broadcast_to(np.asarray(chis, dtype=float), (K,))
    fbw = chis * R**2 * OMEGA
    py = np.isin(codes, (1, 3))
    pz = np.isin(codes, (2, 3))
    xi = np.isin(codes, (4, 6))
    eta = np.isin(codes, (5, 6))

    def rhs(t, y):
        y = y.reshape(K, 6)
        nx, ny, nz, lx, ly, lz = y.T
        dx = ly * nz - lz * ny
        dy = lz * nx - lx * nz
        dz = lx * ny - ly * nx
        qq = (
            py * (nx * ny) * (dx * ny + nx * dy)
            + pz * (nx * nz) * (dx * nz + nx * dz)
            + xi * ny * dy
            + eta * nz * dz
        )
        m = np.maximum(0.0, 1.0 + fbw * qq)
        fx, fy = c2 * nx, s2 * ny
        return np.stack(
            [dx, dy, dz, -nz * fy * m, nz * fx * m, (nx * fy - ny * fx) * m], axis=1
        ).ravel()

    y0 = np.concatenate([n0, L0 / (IX * OMEGA)], axis=1).ravel()
    tau = np.asarray(t_eval) * OMEGA
    sol = solve_ivp(rhs, (0.0, tau[-1]), y0, method="DOP853", rtol=1e-12, atol=1e-15, t_eval=tau)
    y = sol.y.reshape(K, 6, -1).transpose(0, 2, 1)
    return y[:, :, :3], y[:, :, 3:] * (IX * OMEGA)


def energy(n, L, theta):
    return energy_vector(n, L, IX, A, theta)


def run(method, spp, n0, L0, theta, code, chi, t_end, sample):
    dt, sps = choose_step(OMEGA, sample, spp)
    nsamp = int(round(t_end / sample)) + 1
    ns, Ls = integrate_ensemble(
        n0,
        L0,
        inertia_perp=IX,
        inertia_axial=IZ,
        depth=A,
        ellipticity=theta,
        feedback_length=R,
        signal_code=code,
        chi_times=np.array([0.0]),
        chi_values=np.array([chi]),
        dt=dt,
        steps_per_sample=sps,
        n_samples=nsamp,
        method=method,
    )
    return ns, Ls


def main():
    methods = (
        sys.argv[1].split(",")
        if len(sys.argv) > 1
        else ["strang", "yoshida4", "suzuki4", "bm4", "bm4k", "kl6", "kl8", "rk4"]
    )
    spps = [int(s) for s in sys.argv[2].split(",")] if len(sys.argv) > 2 else [6, 8, 12, 16, 24, 32]
    theta = 4 * math.pi / 32
    # reference trajectories with feedback (2 ms)
    t_end, sample = 2e-3, 1e-5
    tt = np.arange(0, int(round(t_end / sample)) + 1) * sample
    cases = []
    spec = [(6, 1e7), (1, 1e9), (6, 1e9)]
    n0s, L0s = thermal_states(len(spec), theta=theta, seed=1)
    t1 = time.perf_counter()
    rn, rL = scipy_reference(n0s, L0s, tt, theta, [c for c, _ in spec], [x for _, x in spec])
    print(f"# scipy reference: {time.perf_counter() - t1:.1f} s", flush=True)
    for i, (code, chi) in enumerate(spec):
        cases.append((n0s[i : i + 1], L0s[i : i + 1], code, chi, energy(rn[i], rL[i], theta)))
    # drift ensemble, no feedback
    Nd, t_d = 200, 10e-3
    nd0, Ld0 = thermal_states(Nd, theta=theta, seed=7)
    print(
        f"{'method':9s} {'spp':>4s} {'max rel err vs DOP853 (2 ms)':>28s} "
        f"{'mean-E drift/10ms (N=200)':>26s} {'ns/traj-period':>15s}"
    )
    for meth in methods:
        run(meth, 8, nd0[:2], Ld0[:2], theta, 6, 1e7, 1e-5, 1e-5)  # compile
        for spp in spps:
            errs = []
            for n0, L0, code, chi, eref in cases:
                ns, Ls = run(meth, spp, n0, L0, theta, code, chi, t_end, sample)
                e = energy(ns[0], Ls[0], theta)
                errs.append(np.max(np.abs(e - eref) / eref))
            t1 = time.perf_counter()
            ns, Ls = run(meth, spp, nd0, Ld0, theta, 0, 0.0, t_d, 1e-5)
            el = time.perf_counter() - t1
            E = energy(ns, Ls, theta).mean(axis=0)
            k = int(round(1e-3 / 1e-5))
            drift = (E[-k:].mean() - E[:k].mean()) / E[:k].mean()
            periods = Nd * t_d * OMEGA / (2 * math.pi)
            print(
                f"{meth:9s} {spp:4d} {max(errs):28.2e} {drift:26.2e} {el / periods * 1e9:15.1f}",
                flush=True,
            )


if __name__ == "__main__":
    main()
