"""Reduced versions of the paper's results (issue 7), with stated statistical tolerances."""

import math

import numpy as np
import pytest

from nanorotor.ensemble import initial_states, integrate_states
from nanorotor.reproduce import checks, fig5
from nanorotor.reproduce.common import THETA_ELLIPTICAL, Summary, paper_config
from nanorotor.state import energy_vector


def _final_energies(cfg):
    sy = cfg.system()
    N = cfg.run.trajectories
    st = initial_states(cfg, sy, np.arange(N))
    n, L = integrate_states(cfg, sy, st, cfg.sample_times(), workers=2)
    return energy_vector(n, L, sy.inertia_perp, sy.depth, sy.ellipticity)


def test_linear_cooling_stalls_near_kT():
    """Small-angle theory: A-^2 - A+^2 is conserved (Eq. 24), so one mode survives; for thermal
    starts the survivor's energy |E+ - E-| of two iid exponentials is exponential with mean
    k_B T = 300 K (the paper: 312 K). chi = 1e8 s/m^2 completes the cooling in 20 ms (checked:
    the mean changes by < 1 % over the last 5 ms); the final state does not depend on chi."""
    cfg = paper_config(
        run={"trajectories": 300, "duration": "20 ms", "seed": 4},
        feedback={"strength": "1e8 s/m^2"},
        output={"sample_interval": "5 ms", "variables": ["energy"]},
    )
    e = _final_energies(cfg)
    assert e[:, -1].mean() == pytest.approx(e[:, -2].mean(), rel=0.01)  # plateau reached
    mean, sem = e[:, -1].mean(), e[:, -1].std(ddof=1) / math.sqrt(e.shape[0])
    # 4 standard errors plus 4 % for the anharmonic O(k_B T / A) corrections (A/k_B = 18,100 K)
    assert abs(mean - 300.0) < 4 * sem + 12.0, (mean, sem)
    # the initial ensemble was at twice that
    assert e[:, 0].mean() > 1.6 * mean


def test_elliptical_cooling_goes_far_below():
    """Appendix C: with omega_eta > omega_xi every combination in C5 is positive: both modes cool.
    Tolerance: a factor 30 below the 600 K start after 20 ms at chi = 1e8 s/m^2 (the 80 ms,
    1e7 s/m^2 run reaches ~5 K)."""
    cfg = paper_config(
        run={"trajectories": 100, "duration": "20 ms", "seed": 5},
        trap={"ellipticity": THETA_ELLIPTICAL},
        feedback={"signal": "xi+eta", "strength": "1e8 s/m^2"},
        output={"sample_interval": "10 ms", "variables": ["energy"]},
    )
    e = _final_energies(cfg)
    assert e[:, -1].mean() < e[:, 0].mean() / 30
    assert np.all(e[:, -1] < e[:, 0])


def test_analytic_cooling_powers_hold_in_the_full_model():
    """Eqs. 23, 29, 30, C5 against the full nonlinear model (controlled ensembles, see
    checks._analytic_rates). Tolerance 3 %: the energy changes by <= 0.9 % in the window, so the
    (A+ A-)^2-type powers change by <= 2 %; anharmonic terms at 0.01 rad are ~1e-4."""
    s = Summary("t")
    for label, sim, pred in checks._analytic_rates(s, workers=2):
        assert sim / pred == pytest.approx(1.0, abs=0.03), label


def test_Lx_is_conserved_under_linear_feedback():
    s = Summary("t")
    checks._eq24(s, trajectories=8, seed=2, workers=2)
    assert s.rows[0]["ours"] < 1e-12


def test_psd_peaks_at_normal_modes_and_linear_cooling_removes_one(tmp_path):
    """Fig. 5 target at full length (one trajectory): peaks within 4e-3 relative of the
    small-angle omega_pm -- one Welch bin is 2 pi / 2 ms = 3.1e3 rad/s (1.4e-3) and at 300 K the
    anharmonic shift is ~amplitude^2/4 ~ 2e-3 -- while the two peaks are 2e-2 apart; after
    linear cooling the weaker peak is gone (> 1e4 lower), after elliptical cooling both shrink."""
    s, _ = fig5.run(tmp_path, trajectories=1, seed=1, workers=2)
    rows = {r["quantity"]: r for r in s.rows}
    for name in ("linear", "elliptical"):
        for mode in ("omega_-", "omega_+"):
            r = rows[f"{name}: before (0-4 ms) peak near {mode}"]
            analytic = float(r["note"].split("=")[-1])
            assert abs(r["ours"] / analytic - 1) < 4e-3, (name, mode, r)

    def height(name, when, mode):
        return float(rows[f"{name}: {when} peak near {mode}"]["note"].split()[1])

    lin = [
        (height("linear", "before (0-4 ms)", m), height("linear", "after (76-80 ms)", m))
        for m in ("omega_-", "omega_+")
    ]
    weak = min(range(2), key=lambda i: lin[i][0])
    assert lin[weak][1] < 1e-4 * lin[weak][0]
    for m in ("omega_-", "omega_+"):
        assert height("elliptical", "after (76-80 ms)", m) < 0.5 * height(
            "elliptical", "before (0-4 ms)", m
        )


def test_single_signal_elliptical_feedback(tmp_path):
    """Sec. IV B claims xi xi' alone heats under elliptical polarisation. Found here: most
    thermal trajectories heat (and leave the trap) within 320 ms, a minority with a small (+)
    mode cools; trajectory by trajectory the slow flow of the per-mode powers (Eqs. 29-30)
    predicts which. Asserted on 24 trajectories: heating fraction > 1/2 (binomial error at
    0.8: 0.08), and full model and slow flow agree on >= 90 % of them."""
    s = Summary("t")
    checks._single_signal(tmp_path, 24, 1, 2, s, "xi")
    rows = {r["quantity"]: r["ours"] for r in s.rows}
    assert rows["xi alone: fraction hotter than at t = 0 at 320 ms"] > 0.5
    assert rows["xi alone: trajectories where full model and slow flow agree (heat/cool)"] >= 0.9
