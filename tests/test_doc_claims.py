"""Claims of docs/reproduction.md, docs/physics.md and docs/small_angle.md, each checked by a
route that could disagree with it.

The ensemble claims are re-measured on reduced ensembles of *other* trajectories than the ones
behind the documented numbers: the docs' runs use seed 1, trajectories 0 ... N-1, and a
trajectory's initial state depends only on (seed, index), so trajectories N, N+1, ... of seed 1
are an independent sample of the same thermal ensemble. The band is four combined standard
errors (the docs' stated SE and this sample's), so a false failure has probability ~6e-5 per
check, while a documented number off by more than that band (a wrong value, or a model
change that moves it) fails.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import constants as sc

from nanorotor.ensemble import chunk_result
from nanorotor.models import small_angle as sa
from nanorotor.reproduce.common import THETA_ELLIPTICAL, paper_config
from nanorotor.reproduce.fig4 import ramp_schedule
from nanorotor.state import energy_vector
from nanorotor.system import System
from nanorotor.trap import Trap

OMEGA = 2.19e6


def _energies(cfg, first: int, count: int) -> np.ndarray:
    """(count, S) energies (K) of trajectories first ... first + count - 1 of cfg."""
    return chunk_result(cfg, np.arange(first, first + count), workers=1)["energy"]


def _mean_se(x) -> tuple[float, float]:
    x = np.asarray(x, dtype=float)
    return float(x.mean()), float(x.std(ddof=1) / math.sqrt(x.size))


def _within(value: float, se: float, documented: float, documented_se: float, k: float = 4.0):
    band = k * math.hypot(se, documented_se)
    assert abs(value - documented) < band, (value, se, documented, documented_se, band)


# ------------------------------------------------------------------------------------------
# docs/physics.md: epsilon keeps full relative precision at 1e-9 K
# ------------------------------------------------------------------------------------------


def test_energy_has_full_relative_precision_at_1e_9_kelvin():
    """States of exactly known energy ~1e-9 K: a pure tilt delta about z (L = 0) has
    eps = A sin^2(delta)/k_B under linear light, a pure rotation rate has eps = |L|^2/(2 I_x k_B)
    at n = x. energy_vector agrees to 1e-13 relative (docs/physics.md: "computed to full relative
    precision"), where the textbook form A (1 - n_x^2) loses digits to cancellation (it is
    checked here to be off by > 1e-5 relative, so the states do probe the cancellation)."""
    s = System(trap=Trap(angular_frequency=OMEGA))
    A, I_x = s.depth, s.inertia_perp
    target = 1e-9  # K
    delta = math.asin(math.sqrt(target * sc.k / A))  # tilt giving eps = 1e-9 K exactly
    for phi in (0.0, 0.7, math.pi / 2):  # tilt towards y, mixed, towards z
        n = np.array(
            [[math.cos(delta), math.sin(delta) * math.cos(phi), math.sin(delta) * math.sin(phi)]]
        )
        n_exact_sq = math.sin(delta) ** 2  # 1 - n_x^2, without rounding of n_x
        exact = A * n_exact_sq / sc.k
        got = float(energy_vector(n, np.zeros((1, 3)), I_x, A, 0.0)[0])
        assert got == pytest.approx(exact, rel=1e-13)
        naive = A * (1.0 - n[0, 0] ** 2) / sc.k
        assert abs(naive / exact - 1) > 1e-5  # measured 5e-4 at phi = 0
    # kinetic: |L x n|^2 / (2 I_x) at n = x with L = (0, Ly, 0)
    Ly = math.sqrt(2 * I_x * target * sc.k)
    got = float(energy_vector(np.array([[1.0, 0, 0]]), np.array([[0.0, Ly, 0.0]]), I_x, A, 0.0)[0])
    assert got == pytest.approx(target, rel=1e-13)


# ------------------------------------------------------------------------------------------
# docs/small_angle.md: y2 - z2 > 0 for every omega_c
# ------------------------------------------------------------------------------------------


def _minus_mode(a: float, b: float, oc: float) -> tuple[float, float]:
    """(w-, kappa2) of xi'' = -a xi - oc eta', eta'' = -b eta + oc xi' from the eigenvalues and
    eigenvectors of its 4x4 first-order matrix (numpy.linalg, not the closed forms)."""
    M = np.array([[0, 0, 1, 0], [0, 0, 0, 1], [-a, 0, 0, -oc], [0, -b, oc, 0]], dtype=float)
    vals, vecs = np.linalg.eig(M)
    k = int(np.argmin(np.where(vals.imag > 0, vals.imag, np.inf)))  # the slowest mode, +i w-
    w, v = vals[k].imag, vecs[:, k]
    # xi = Re(v0 e^{i w t}), eta = Re(v1 e^{i w t}): |eta/xi| amplitude ratio
    return w, abs(v[1]) / abs(v[0])


@pytest.mark.parametrize("theta", [math.pi / 32, math.pi / 8, 7 * math.pi / 32])
def test_y2_minus_z2_is_positive_for_every_omega_c(theta):
    """From the (-) mode's equations, a - w-^2 = oc w- kappa2 and b - w-^2 = oc w-/kappa2, so
    a - b kappa2^2 = w-^2 (1 - kappa2^2) and y2 - z2 = (K w-^4/8)(1 - kappa2^2)^2 >= 0 for any
    omega_c (zero only for a = b): docs/small_angle.md's "y2 - z2 > 0 for all omega_c". Checked
    over omega_c/omega = 1e-3 ... 1e7 (the paper's "turns negative near 1e5" included) with
    w- and kappa2 from a numerical eigen-decomposition: the package's y2 - z2 is positive and
    equals that square form to 1e-6."""
    wx, we = sa.elliptical_frequencies(OMEGA, theta)
    a, b = wx**2, we**2
    I_x, chi, R = 1.0e-31, 1e7, 85e-9
    K = I_x * chi * R**2
    for ratio in np.logspace(-3, 7, 41):
        oc = ratio * OMEGA
        co = sa.cooling_coefficients(I_x, wx, we, oc, chi, R)
        diff = co.y2 - co.z2
        wm, k2 = _minus_mode(a, b, oc)
        square = K * wm**4 / 8 * (1 - k2**2) ** 2
        assert diff > 0, (theta, ratio)
        assert diff == pytest.approx(square, rel=1e-6), (theta, ratio)


# ------------------------------------------------------------------------------------------
# docs/reproduction.md: Fig. 3(d) and the Fig. 4(b) plateau
# ------------------------------------------------------------------------------------------


def _elliptical(theta: float):
    return paper_config(
        run={"trajectories": 20000, "seed": 1},
        trap={"ellipticity": theta},
        feedback={"signal": "xi+eta"},
    )


@pytest.fixture(scope="module")
def fig3d_final():
    """Final energies (80 ms) of 288 trajectories (12000 ... 12287, not among the docs' 12,000)
    at theta = 4 pi/32, xi xi' + eta eta', chi = 1e7 s/m^2."""
    return _energies(_elliptical(THETA_ELLIPTICAL), 12000, 288)[:, -1]


def test_fig3d_mean_final_energy(fig3d_final):
    """docs/reproduction.md: <eps> = 4.604 +- 0.007 K at 80 ms (Fig. 3(d), 12,000 trajectories).
    288 other trajectories: spread ~0.8 K, SE ~0.05 K; band 4 combined SE = +-0.2 K (4 %), far
    inside the factor between 4.6 K and the ~300 K of linear cooling or a chi off by 2x."""
    m, se = _mean_se(fig3d_final)
    _within(m, se, 4.604, 0.0073)


# (theta / (pi/32), documented mean, documented SE), docs/figures/summary_full_run.md
FIG4B = [(3, 5.87, 0.106), (5, 4.636, 0.0151), (6, 4.80, 0.0130), (7, 4.934, 0.0105)]


def test_fig4b_plateau_from_4pi_over_32(fig3d_final):
    """docs/reproduction.md, Fig. 4(b): <eps> at theta = 3pi/32 ... 7pi/32 = 5.87, 4.59, 4.64,
    4.80, 4.93 K, "a plateau from theta ~ 4pi/32". 192 other trajectories per angle (1000 ...
    1191; 4pi/32 from the Fig. 3(d) sample above): each mean within 4 combined SE of the
    documented one (SE ~0.25 K at 3pi/32, ~0.03 K on the plateau), and the shape: from 4pi/32
    on the means stay within 10 % of each other (documented 7 %), while 3pi/32 lies above
    4pi/32 by more than 10 % (documented 28 %), each at 3 SE."""
    means = {4: _mean_se(fig3d_final)}
    for k, doc, doc_se in FIG4B:
        e = _energies(_elliptical(k * math.pi / 32), 1000, 192)[:, -1]
        means[k] = _mean_se(e)
        _within(*means[k], doc, doc_se)
    plateau = [means[k][0] for k in (4, 5, 6, 7)]
    se_plateau = max(means[k][1] for k in (4, 5, 6, 7))
    assert max(plateau) - min(plateau) < 0.10 * min(plateau) - 3 * se_plateau, means
    m3, se3 = means[3]
    m4, se4 = means[4]
    assert m3 - 1.10 * m4 > 3 * math.hypot(se3, 1.1 * se4), means


# ------------------------------------------------------------------------------------------
# docs/reproduction.md: eta eta' alone heats
# ------------------------------------------------------------------------------------------


def test_eta_alone_heats():
    """docs/reproduction.md: eta eta' alone at theta = pi/8 (chi = 1e7 s/m^2): fraction of
    trajectories hotter than at t = 0 is 0.57 after 80 ms and 0.79 after 320 ms (200
    trajectories), i.e. it heats, as the paper says. 64 other trajectories (200 ... 263, two
    blocks of the kernel's 32 lanes): each fraction within 4 combined binomial SE of the
    documented one (+-0.29 and +-0.24), and at 320 ms more than half are hotter:
    P(<= 32 of 64 | p = 0.79) ~ 3e-7, while a signal that
    cooled (as xi xi' + eta eta' does) would give ~0."""
    cfg = paper_config(
        run={"trajectories": 20000, "seed": 1, "duration": "320 ms"},
        trap={"ellipticity": math.pi / 8},
        feedback={"signal": "eta"},
        output={"sample_interval": "1 ms"},
    )
    N = 64
    with np.errstate(over="ignore", invalid="ignore"):
        e = _energies(cfg, 200, N)
        # a trajectory that left the trap may run away to inf/NaN: it counts as hotter
        hotter80 = float(np.mean(~(e[:, 80] <= e[:, 0])))
        hotter320 = float(np.mean(~(e[:, -1] <= e[:, 0])))
    for got, doc in ((hotter80, 0.565), (hotter320, 0.79)):
        band = 4 * math.sqrt(doc * (1 - doc) * (1 / N + 1 / 200))
        assert abs(got - doc) < band, (got, doc, band)
    assert hotter320 > 0.5


# ------------------------------------------------------------------------------------------
# docs/reproduction.md: Sec. V (gas + shot noise)
# ------------------------------------------------------------------------------------------


def test_1e_3_torr_mean_is_below_the_noiseless_one():
    """docs/reproduction.md: at 1e-3 Torr (gas + shot noise, linear, p_y, chi = 1e7, 80 ms)
    <eps> = 235 +- 9 K, below the noiseless 313 +- 10 K (the gas breaks the L_x conservation
    that limits linear cooling). 320 other trajectories (1000 ... 1319), each run with and
    without noise from the same initial state: the mean within 4 combined SE of 235 K (SE
    ~15 K, band +-68 K), and the paired difference noisy - noiseless negative by more than
    4 SE (measured -85 +- 13 K on 400), which gas damping off (or 100x too weak) would not give."""
    base = {"run": {"trajectories": 20000, "seed": 1}}
    noisy = paper_config(**base, environment={"pressure": "1e-3 Torr"}, noise={"shot_noise": True})
    e = _energies(noisy, 1000, 320)[:, -1]
    e0 = _energies(paper_config(**base), 1000, 320)[:, -1]
    m, se = _mean_se(e)
    _within(m, se, 234.9, 8.7)
    d, dse = _mean_se(e - e0)
    assert d < -4 * dse, (d, dse)


def test_no_escape_at_760_torr_up_to_chi_1e11():
    """docs/reproduction.md: at 760 Torr (gas + shot noise, p_y) none of the particles escapes by
    2 ms for chi up to 1e11 s/m^2 (an earlier version reported 5 % at 1e11). chi = 1e11, the
    deepest modulation (feedback depth 13), 96 other trajectories (1000 ... 1095): none above the
    barrier A/k_B at 2 ms. With a 5 % escape probability, 0 of 96 has probability 0.007. The
    trapped mean over 1-2 ms is within 4 combined SE of the documented 440 +- 9 K (and below the
    thermal 602.5 K: the clipped feedback does not heat there)."""
    cfg = paper_config(
        run={"trajectories": 20000, "seed": 1, "duration": "2 ms"},
        environment={"pressure": "760 Torr"},
        noise={"shot_noise": True},
        feedback={"strength": 1e11},
        output={"sample_interval": "0.1 ms", "variables": ["energy"]},
    )
    e = _energies(cfg, 1000, 96)
    barrier = cfg.system().depth / sc.k
    assert np.all(np.isfinite(e)) and np.all(e < barrier)
    late = e[:, 10:]
    # samples 0.1 ms apart are independent here (the gas relaxes in 1/Gamma = 0.3 us)
    m, se = _mean_se(late.ravel())
    _within(m, se, 440.4, 9.1)
    assert m < 602.5 - 4 * se


# ------------------------------------------------------------------------------------------
# docs/reproduction.md: Fig. 4(a), the chi ramp
# ------------------------------------------------------------------------------------------


def test_fig4a_final_energies_follow_the_late_time_law():
    """docs/reproduction.md, Fig. 4(a): trajectory 0 after 80 ms of the ramp (x10 every ms from
    3 ms) stopped at 1e12 s/m^2 (last step at 7 ms) is at 5.4e-5 K (5.365e-5), "cooling slows to
    eps ~ 1/t"; continued to 1e18 s/m^2 (last step at 13 ms) it is at 5.8e-11 K (5.845e-11).

    Second route: once chi is constant the cycle-averaged powers (Eqs. 29-30) are quadratic in
    the mode energies and proportional to chi, so on the flow's attracting ray
    eps(t) -> 1/(c chi (t - t_end)), whatever the state at the ramp's end. Hence, on every
    trajectory, eps(40 ms)/eps(80 ms) = (80 - t_end)/(40 - t_end) (2.212 and 2.481) and
    eps_1e18(80 ms)/eps_1e12(80 ms) = 1e-6 x 73/67. Checked on 8 other trajectories (1 ... 8):
    the time ratio to 5 % each and 0.5 % in the median (an eps ~ 1/t from t = 0 would give 2.0,
    10 % off; measured: 7 within 0.2 %, one at 2.7 %, still approaching the ray at 1e12), the
    chi ratio to 10 % each and 0.5 % in the median (measured: 7 within 0.15 %, the same one at
    6.7 %), and the documented pair against the same chi ratio (1 %).
    The documented 5.365e-5 K is one trajectory's value: it must lie within 4 standard
    deviations of the 8 trajectories' values (spread ~10 %, measured 4.4-5.7e-5 K). Run at 64
    steps per period instead of the schedule's default 256 (a quarter of the time): the final
    energies agree with the default step's to 5e-5 relative (measured on trajectories 1-4)."""
    finals = {}
    for stop, t_end in ((1e12, 7.0), (1e18, 13.0)):
        cfg = paper_config(
            run={"trajectories": 20000, "seed": 1, "steps_per_period": 64},
            trap={"ellipticity": THETA_ELLIPTICAL},
            feedback={"signal": "xi+eta", "schedule": ramp_schedule(stop=stop)},
            output={"sample_interval": "10 ms", "variables": ["energy"]},
        )
        e = _energies(cfg, 1, 8)  # samples at 0, 10, ..., 80 ms
        ratio, law_t = e[:, 4] / e[:, 8], (80 - t_end) / (40 - t_end)
        np.testing.assert_allclose(ratio, law_t, rtol=0.05)
        assert np.median(ratio) == pytest.approx(law_t, rel=0.005)
        finals[stop] = e[:, 8]
    law = 1e-6 * (80 - 7.0) / (80 - 13.0)
    chi_ratio = finals[1e18] / finals[1e12]
    np.testing.assert_allclose(chi_ratio, law, rtol=0.1)
    assert np.median(chi_ratio) == pytest.approx(law, rel=0.005)
    assert 5.845e-11 / 5.365e-5 == pytest.approx(law, rel=0.01)
    for stop, doc in ((1e12, 5.365e-5), (1e18, 5.845e-11)):
        f = finals[stop]
        assert abs(doc - f.mean()) < 4 * f.std(ddof=1), (stop, doc, f)
