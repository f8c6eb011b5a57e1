"""Accuracy and cost of the candidate integrators versus steps per libration period.

For each method and steps per period, prints
* the worst relative energy error over 2 ms against a tight scipy DOP853 solve (rtol 1e-12), over
  8 thermal (300 K) states for each of 7 cases: signals p_y and xi+eta, theta = 0 and 4 pi/32,
  chi = 1e7 and 1e9 s/m^2 (p_y at 4 pi/32 only at 1e7: at 1e9 it is unstable); worst of the
  weak-feedback cases (chi = 1e7) and of the strong ones (chi = 1e9) separately;
* the same without feedback at 3 K (the linear regime: the splitting error of the harmonic
  libration alone);
* the ensemble-mean energy drift without feedback (200 trajectories, 10 ms);
* the cost (ns per trajectory-period, 2048 trajectories, xi+eta, this machine).

    python benchmarks/accuracy_vs_steps.py [METHODS] [STEPS]
    e.g.  python benchmarks/accuracy_vs_steps.py bm6k,kl8 8,10,13,16
"""

from __future__ import annotations

import math
import sys
import time

import numpy as np
from scipy.integrate import solve_ivp

from nanorotor.integrators.splitting import choose_step, integrate_ensemble
from nanorotor.state import energy_vector
from nanorotor.system import System
from nanorotor.thermal import thermal_states as sample
from nanorotor.trap import Trap

IX, IZ, OMEGA, R = 1.041e-31, 2.974e-32, 2.19e6, 85e-9
A = 0.5 * IX * OMEGA**2
TH = 4 * math.pi / 32
CASES = [
    (0.0, 1, 1e7),
    (0.0, 1, 1e9),
    (0.0, 6, 1e7),
    (0.0, 6, 1e9),
    (TH, 1, 1e7),
    (TH, 6, 1e7),
    (TH, 6, 1e9),
]  # (theta, signal code: 1 p_y, 6 xi+eta, chi)
K = 8  # states per case


def thermal_states(N, T=300.0, theta=0.0, seed=0):
    s = System(trap=Trap(angular_frequency=OMEGA, ellipticity=theta), temperature=T)
    return sample(s, range(N), seed).to_vector(s)


def scipy_reference(n0, L0, t_eval, theta, codes, chis):
    """Tight DOP853 (rtol 1e-12) of the vector equations, K trajectories at once, in
    dimensionless variables (tau = omega t, l = L / (I_x omega)). Returns n, L (K, S, 3)."""
    c2, s2 = math.cos(theta) ** 2, math.sin(theta) ** 2
    Kn = n0.shape[0]
    codes = np.broadcast_to(np.asarray(codes), (Kn,))
    fbw = np.broadcast_to(np.asarray(chis, dtype=float), (Kn,)) * R**2 * OMEGA
    py, xi = np.isin(codes, (1, 3)), np.isin(codes, (4, 6))
    pz, eta = np.isin(codes, (2, 3)), np.isin(codes, (5, 6))

    def rhs(t, y):
        nx, ny, nz, lx, ly, lz = y.reshape(Kn, 6).T
        dx, dy, dz = ly * nz - lz * ny, lz * nx - lx * nz, lx * ny - ly * nx
        qq = (
            py * nx * ny * (dx * ny + nx * dy)
            + pz * nx * nz * (dx * nz + nx * dz)
            + xi * ny * dy
            + eta * nz * dz
        )
        m = np.maximum(0.0, 1.0 + fbw * qq)
        fx, fy = c2 * nx, s2 * ny
        return np.stack([dx, dy, dz, -nz * fy * m, nz * fx * m, (nx * fy - ny * fx) * m], 1).ravel()

    y0 = np.concatenate([n0, L0 / (IX * OMEGA)], axis=1).ravel()
    tau = np.asarray(t_eval) * OMEGA
    sol = solve_ivp(rhs, (0, tau[-1]), y0, method="DOP853", rtol=1e-12, atol=1e-15, t_eval=tau)
    y = sol.y.reshape(Kn, 6, -1).transpose(0, 2, 1)
    return y[:, :, :3], y[:, :, 3:] * IX * OMEGA


def run(method, spp, n0, L0, theta, code, chi, t_end, sample_dt):
    dt, sps = choose_step(OMEGA, sample_dt, spp)
    return integrate_ensemble(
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
        n_samples=int(round(t_end / sample_dt)) + 1,
        method=method,
    )


def main():
    methods = sys.argv[1].split(",") if len(sys.argv) > 1 else ["bm6k", "bm6", "rkn6", "kl8"]
    spps = [float(s) for s in sys.argv[2].split(",")] if len(sys.argv) > 2 else [8, 10, 13, 16]
    t = np.arange(0, 201) * 1e-5
    t1 = time.perf_counter()
    refs = []
    for k, (theta, code, chi) in enumerate(CASES):
        n0, L0 = thermal_states(K, theta=theta, seed=100 + k)
        rn, rL = scipy_reference(n0, L0, t, theta, code, chi)
        refs.append((n0, L0, energy_vector(rn, rL, IX, A, theta)))
    cold = []
    for theta in (0.0, TH):
        n0, L0 = thermal_states(4, T=3.0, theta=theta, seed=3)
        rn, rL = scipy_reference(n0, L0, t[:41], theta, 0, 0.0)
        cold.append((theta, n0, L0, energy_vector(rn, rL, IX, A, theta)))
    print(f"# scipy references: {time.perf_counter() - t1:.0f} s", flush=True)
    nd0, Ld0 = thermal_states(200, theta=TH, seed=7)
    nc0, Lc0 = thermal_states(2048, theta=TH, seed=4)
    print(
        "| method | steps/period | worst, chi = 1e7 | worst, chi = 1e9 | linear (3 K) | "
        "drift/10 ms | ns per traj-period |"
    )
    print("|---|---|---|---|---|---|---|")
    for meth in methods:
        run(meth, 8, nd0[:2], Ld0[:2], TH, 6, 1e7, 1e-5, 1e-5)  # compile / load the cache
        for spp in spps:
            weak, strong = 0.0, 0.0
            for (theta, code, chi), (n0, L0, eref) in zip(CASES, refs, strict=True):
                ns, Ls = run(meth, spp, n0, L0, theta, code, chi, 2e-3, 1e-5)
                err = np.max(np.abs(energy_vector(ns, Ls, IX, A, theta) / eref - 1))
                if chi < 1e8:
                    weak = max(weak, err)
                else:
                    strong = max(strong, err)
            lin = 0.0
            for theta, n0, L0, eref in cold:
                ns, Ls = run(meth, spp, n0, L0, theta, 0, 0.0, 4e-4, 1e-5)
                lin = max(lin, np.max(np.abs(energy_vector(ns, Ls, IX, A, theta) / eref - 1)))
            ns, Ls = run(meth, spp, nd0, Ld0, TH, 0, 0.0, 10e-3, 1e-5)
            E = energy_vector(ns, Ls, IX, A, TH).mean(axis=0)
            drift = (E[-100:].mean() - E[:100].mean()) / E[:100].mean()
            best = math.inf
            for _ in range(3):
                t1 = time.perf_counter()
                run(meth, spp, nc0, Lc0, TH, 6, 1e7, 5e-3, 1e-5)
                best = min(best, time.perf_counter() - t1)
            periods = 2048 * 5e-3 * OMEGA / (2 * math.pi)
            print(
                f"| {meth} | {spp:g} | {weak:.1e} | {strong:.1e} | {lin:.1e} | {drift:.1e} | "
                f"{best / periods * 1e9:.0f} |",
                flush=True,
            )


if __name__ == "__main__":
    main()
