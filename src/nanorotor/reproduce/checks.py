"""Checks of the paper's analytic claims against the full nonlinear simulation.

* Eq. 23: the initial cooling power of linear feedback (signal xi) vs the ensemble's simulated
  initial energy-loss rate.
* Eq. 24: under linear polarisation the potential is symmetric about x, so L_x is exactly
  conserved even with feedback; to second order in the angles L_x / I_x is Eq. 24's
  xi eta' - eta xi' - (omega_c/2)(xi^2 + eta^2) (+ I_z omega3/I_x). Reported: the drift of L_x in
  the full model and of A_-^2 - A_+^2 from the normal-mode projection.
* Sec. IV B: "feeding back xi xi' alone (or eta eta' alone) under elliptical polarisation heats".
  An ensemble at theta = pi/8 over 80 ms and 4x longer, beside the slow-flow prediction of the
  per-mode powers of Eqs. 29-30 (docs/small_angle.md) from each trajectory's initial modes.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import xarray as xr
from scipy.integrate import solve_ivp

from .. import constants as sc
from ..ensemble import initial_states, integrate_states
from ..io import write_dataset_file
from ..models import small_angle as sa
from ..models.vector import axis_rate
from ..plots import plt
from ..state import energy_vector
from .common import Summary, paper_config

THETA_SINGLE = math.pi / 8


def _small_angle_state(n, L, inertia_perp):
    nd = axis_rate(n, L, inertia_perp)
    return n[..., 1], n[..., 2], nd[..., 1], nd[..., 2]


def _states_from_modes(sy, omega3, Ap, Am, dp, dm):
    """Full-model (n, L) whose small-angle projection has the given normal modes."""
    wc = sy.omega_c(omega3)
    xi, eta, xd, ed = sa.state_from_modes(Ap, Am, dp, dm, sy.omega_xi, sy.omega_eta, wc)
    nx = np.sqrt(1.0 - xi**2 - eta**2)
    n = np.stack([nx, xi, eta], axis=-1)
    nd = np.stack([-(xi * xd + eta * ed) / nx, xd, ed], axis=-1)
    L = sy.inertia_perp * np.cross(n, nd) + sy.inertia_axial * omega3 * n
    return n, L


CONTROLLED = {  # signal, theta, chi (s/m^2): the paper's chi, a < 1 % energy change in the window
    "Eq. 23 (linear, xi)": ("xi", 0.0, 1e7),
    "Eq. 29 (theta=pi/8, xi)": ("xi", THETA_SINGLE, 1e7),
    "Eq. 30 (theta=pi/8, eta)": ("eta", THETA_SINGLE, 1e7),
    "Eq. C5 (theta=pi/8, xi+eta)": ("xi+eta", THETA_SINGLE, 1e7),
}


def _analytic_rates(s: Summary, workers) -> list[tuple[str, float, float]]:
    """Cycle-averaged powers vs the full model, on controlled ensembles.

    Fixed mode amplitudes (A+ = 0.01, A- = 0.007 rad: anharmonic terms ~1e-4), fixed spin
    (omega3 = 1e6 rad/s: omega_c = 2.9e5 rad/s, a beat period of 22 us), and the 6 x 6 grid of
    mode phases that the cycle average assumes; the simulated power is the ensemble-mean energy
    change over 0.5 ms (23 beat periods) divided by the time.
    """
    from ..feedback import Feedback
    from ..integrators.fast import integrate_vector
    from ..system import System
    from ..trap import Trap

    Ap, Am, omega3, window = 0.01, 0.007, 1.0e6, 0.5e-3
    phases = np.linspace(0, 2 * np.pi, 6, endpoint=False)
    dp, dm = (a.ravel() for a in np.meshgrid(phases, phases))
    results = []
    for label, (signal, theta, chi) in CONTROLLED.items():
        sy = System(
            trap=Trap(angular_frequency=2.19e6, ellipticity=theta), feedback=Feedback(signal, chi)
        )
        n0, L0 = _states_from_modes(sy, omega3, np.full(dp.size, Ap), np.full(dp.size, Am), dp, dm)
        t = np.linspace(0.0, window, 101)
        n, L = integrate_vector(sy, n0, L0, t, workers=workers)
        e = energy_vector(n, L, sy.inertia_perp, sy.depth, theta) * sc.k
        sim = float((e[:, -1] - e[:, 0]).mean() / window)
        wc = sy.omega_c(omega3)
        if theta == 0:
            pred = float(
                sa.cooling_power_linear(
                    sy.inertia_perp, sy.omega, wc, chi, sy.feedback_length, Ap, Am, signal=signal
                )
            )
        else:
            pred = float(
                sa.cooling_power_elliptical(
                    signal,
                    sy.inertia_perp,
                    sy.omega_xi,
                    sy.omega_eta,
                    wc,
                    chi,
                    sy.feedback_length,
                    Ap,
                    Am,
                )
            )
        rel = abs(float((e[:, -1] - e[:, 0]).mean() / e[:, 0].mean()))
        s.add(
            f"{label}: full model / analytic power",
            sim / pred,
            note=f"analytic {pred:.4g} W; relative energy change in window {rel:.2g}",
        )
        results.append((label, sim, pred))
    return results


def eq24_mode_difference(workers=None) -> dict[str, np.ndarray]:
    """Eq. 24 on a controlled ensemble: p_y feedback at chi = 1e10 s/m^2 under linear light for
    2 ms from A+ = 0.01, A- = 0.007 rad (4 x 4 mode phases, omega3 = 1e6 rad/s). Returns the
    normal-mode amplitudes over time (trajectory, time): "A_plus", "A_minus", and
    D = A-^2 - A+^2 (conserved by Eq. 24) and S = A-^2 + A+^2 (cooled)."""
    from ..feedback import Feedback
    from ..integrators.fast import integrate_vector
    from ..system import System
    from ..trap import Trap

    sy = System(trap=Trap(angular_frequency=2.19e6), feedback=Feedback("py", 1e10))
    ph = np.linspace(0, 2 * np.pi, 4, endpoint=False)
    dp, dm = (a.ravel() for a in np.meshgrid(ph, ph))
    n0, L0 = _states_from_modes(sy, 1e6, np.full(dp.size, 0.01), np.full(dp.size, 0.007), dp, dm)
    n, L = integrate_vector(sy, n0, L0, np.linspace(0, 2e-3, 101), workers=workers)
    xi, eta, xd, ed = _small_angle_state(n, L, sy.inertia_perp)
    wc = sy.omega_c(1.0) * np.sum(L * n, -1) / sy.inertia_axial
    Ap, Am, _, _ = sa.mode_amplitudes(xi, eta, xd, ed, sy.omega_xi, sy.omega_eta, wc)
    return {"A_plus": Ap, "A_minus": Am, "D": Am**2 - Ap**2, "S": Am**2 + Ap**2}


def _eq24(s: Summary, trajectories, seed, workers):
    """Eq. 24: A-^2 - A+^2 is conserved under linear feedback while A-^2 + A+^2 is cooled."""
    r = eq24_mode_difference(workers)
    D, S = r["D"], r["S"]
    cooled = float(np.max(S[:, :1] - S))
    s.add(
        "Eq. 24: max |D(t) - D(0)| / max cooling of S, D = A-^2 - A+^2, S = A-^2 + A+^2, "
        "linear, py, chi=1e10, 2 ms",
        float(np.max(np.abs(D - D[:, :1]))) / cooled,
        note=f"S cooled by {cooled / float(S[0, 0]):.3g} of its start; 16 controlled states "
        "(A+ = 0.01, A- = 0.007 rad)",
    )


def _slow_flow(signal, sy, wc, Ap0, Am0, t_end, t_eval):
    """Integrate d(A_pm^2)/dt = P_pm / c_pm, the cycle-averaged Eqs. 29-30 per mode."""
    Ep, Em = sa.mode_energies(1.0, 1.0, sy.inertia_perp, sy.omega_xi, sy.omega_eta, wc)
    cp, cm = float(Ep), float(Em)  # E_pm = c_pm A_pm^2

    def f(_t, y):
        ap, am = math.sqrt(max(y[0], 0.0)), math.sqrt(max(y[1], 0.0))
        pp, pm = sa.mode_cooling_powers(
            signal,
            sy.inertia_perp,
            sy.omega_xi,
            sy.omega_eta,
            wc,
            sy.feedback.strength,
            sy.feedback_length,
            ap,
            am,
        )
        return [float(pp) / cp, float(pm) / cm]

    def blowup(_t, y):
        return 1.0 - (y[0] * cp + y[1] * cm) / (sc.k * 1e5)  # stop at 1e5 K

    blowup.terminal = True
    sol = solve_ivp(f, (0, t_end), [Ap0**2, Am0**2], t_eval=t_eval, rtol=1e-8, events=blowup)
    e = np.full(len(t_eval), np.inf)
    y = np.maximum(sol.y, 0.0)  # a mode amplitude that reaches 0 stays there
    e[: y.shape[1]] = (y[0] * cp + y[1] * cm) / sc.k
    return e


def _single_signal(out, trajectories, seed, workers, s: Summary, signal: str):
    long_ms = 320
    cfg = paper_config(
        run={"trajectories": trajectories, "seed": seed, "duration": f"{long_ms} ms"},
        trap={"ellipticity": THETA_SINGLE},
        feedback={"signal": signal},
        output={"sample_interval": "1 ms", "variables": ["energy"]},
    )
    sy = cfg.system()
    st = initial_states(cfg, sy, np.arange(trajectories))
    t = cfg.sample_times()
    n, L = integrate_states(cfg, sy, st, t, workers=workers)
    with np.errstate(over="ignore", invalid="ignore"):  # escaped trajectories run away
        e = energy_vector(n, L, sy.inertia_perp, sy.depth, sy.ellipticity)
    xi, eta, xd, ed = _small_angle_state(n[:, 0], L[:, 0], sy.inertia_perp)
    wc = sy.omega_c(1.0) * st.omega3
    pred = np.empty_like(e)
    for k in range(trajectories):
        Ap, Am, _, _ = sa.mode_amplitudes(
            xi[k], eta[k], xd[k], ed[k], sy.omega_xi, sy.omega_eta, wc[k]
        )
        pred[k] = _slow_flow(signal, sy, wc[k], Ap, Am, t[-1], t)
    i80 = int(np.argmin(np.abs(t - 80e-3)))
    # beyond the lowest barrier of the potential the particle is no longer librating; with an
    # unbounded modulation depth its energy then runs away (see [feedback] limits, issue 4)
    barrier = sy.depth * math.cos(2 * sy.ellipticity) / sc.k
    escaped = ~(e < barrier)  # NaN/inf count as escaped
    e_fin = np.where(escaped, np.inf, e)
    s.add(
        f"{signal} alone, theta=pi/8: median eps at t = 0",
        float(np.median(e[:, 0])),
        unit="K",
        note=f"{trajectories} thermal trajectories, chi = 1e7 s/m^2",
    )
    for i, label in ((i80, "80 ms"), (-1, f"{long_ms} ms")):
        s.add(
            f"{signal} alone: median eps at {label} (full model)",
            float(np.median(e_fin[:, i])),
            unit="K",
            paper="heats" if i == i80 else None,
        )
        s.add(
            f"{signal} alone: fraction hotter than at t = 0 at {label}",
            float(np.mean(e_fin[:, i] > e[:, 0])),
            note=f"escaped the trap (eps > {barrier:.3g} K): {np.mean(escaped[:, i]):.2f}",
        )
    pred_fin = np.where(np.isfinite(pred), pred, np.inf)
    s.add(
        f"{signal} alone: fraction hotter at {long_ms} ms, slow flow of Eqs. 29-30",
        float(np.mean(pred_fin[:, -1] > pred[:, 0])),
        note="per-mode cycle-averaged powers integrated from each initial state",
    )
    agree = np.mean((pred_fin[:, -1] > pred[:, 0]) == (e_fin[:, -1] > e[:, 0]))
    s.add(
        f"{signal} alone: trajectories where full model and slow flow agree (heat/cool)",
        float(agree),
    )
    ds = xr.Dataset(
        {"energy": (("trajectory", "time"), e), "energy_slow_flow": (("trajectory", "time"), pred)},
        coords={"time": t, "trajectory": np.arange(trajectories)},
        attrs={"description": f"signal {signal} alone, theta = pi/8, chi = 1e7 s/m^2"},
    )
    ds["energy"].attrs["units"] = "K"
    ds["energy_slow_flow"].attrs["units"] = "K"
    write_dataset_file(ds, out / f"checks_{signal}_alone.nc")
    return t, e, pred


#: K: energies at or above this (and non-finite ones: escaped trajectories) are left off the
#: single-signal figure, whose energy axis ends at 1e5 K
_PLOT_CEILING = 1e6


def _on_plot(x: np.ndarray) -> np.ndarray:
    """``x`` with the values the figure leaves off (non-finite, >= _PLOT_CEILING) as NaN."""
    return np.where(np.isfinite(x) & (x < _PLOT_CEILING), x, np.nan)


def run(out: Path, trajectories: int = 200, seed: int = 1, workers=None, progress=None):
    out.mkdir(parents=True, exist_ok=True)
    s = Summary("checks")
    _analytic_rates(s, workers)
    _eq24(s, trajectories, seed, workers)
    fig, axes = plt.subplots(1, 2, figsize=(11, 4))
    for ax, signal in zip(axes, ("xi", "eta"), strict=True):
        t, e, pred = _single_signal(out, trajectories, seed, workers, s, signal)
        shown, shown_pred = _on_plot(e), _on_plot(pred)
        for k in range(min(12, e.shape[0])):
            ax.semilogy(t * 1e3, shown[k], lw=0.7, color=f"C{k % 10}")
            ax.semilogy(t * 1e3, shown_pred[k], lw=0.7, ls="--", color=f"C{k % 10}")
        # escaped trajectories count as above every other in the median; where the median is
        # itself escaped it is off the plot too (a huge finite value would overflow the log
        # axis' autoscale before the limits below are set)
        median = np.median(np.where(np.isfinite(e), e, np.inf), axis=0)
        ax.semilogy(t * 1e3, _on_plot(median), "k", lw=2, label="ensemble median (full model)")
        ax.set_ylim(1e-2, 1e5)
        ax.axvline(80, color="0.5", ls=":")
        ax.set_xlabel("time (ms)")
        ax.set_ylabel(r"$\varepsilon$ (K)")
        ax.set_title(
            rf"{signal} alone, $\theta=\pi/8$: full model (solid), Eqs. 29-30 (dashed)", fontsize=9
        )
        ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out / "checks_single_signal.png", dpi=120)
    plt.close(fig)
    return s, ["checks_single_signal.png"]
