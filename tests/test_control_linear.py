"""The linear theory of a feedback-cooled libration mode (nanorotor.control.linear,
docs/feedback.md): each claim checked by a second route -- numerical quadrature, the analytic
propagator, the Riccati equation itself, a Monte-Carlo run of the sampled loop in numpy, the
continuous Lyapunov equation, and closed forms derived in docs/feedback.md -- with its
tolerance stated and the reason for it.

Numbers: the libration of a dumbbell-like body, omega = 2 pi x 100 kHz, J = 1e-31 kg m^2
(theta_zpf = 2.9e-5 rad), gas at 300 K with gamma = 1e-4 ... 1e-3 1/s (Gamma_th = 6e3 ... 6e4
phonons/s), backaction Gamma_ba = 1e2 ... 1e4 phonons/s, 10 and 200 (1000) samples per period.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import integrate

from nanorotor import constants as sc
from nanorotor.control import linear as cl

W = 2 * math.pi * 100e3  # rad/s
J = 1e-31  # kg m^2
PERIOD = 2 * math.pi / W


def _mode(
    eta: float,
    spp: int = 10,
    gamma: float = 1e-3,
    temperature: float = 300.0,
    backaction: float = 1e4,
) -> cl.ModeModel:
    """The test mode at efficiency eta, spp samples per period."""
    return cl.ModeModel.quantum_limited(W, J, gamma, temperature, backaction, eta, PERIOD / spp)


def _phonons(mode: cl.ModeModel, cov: np.ndarray) -> float:
    """(J/2)(cov_11 + omega^2 cov_00)/(hbar omega) - 1/2 of a 2x2 covariance of (theta, theta')."""
    e = 0.5 * mode.moment * (cov[1, 1] + mode.frequency**2 * cov[0, 0])
    return e / (sc.hbar * mode.frequency) - 0.5


def _scaled(mode: cl.ModeModel, m: np.ndarray) -> np.ndarray:
    """A 2x2 covariance in (theta, theta'/omega): its entries of one size, for atol checks."""
    s = np.array([1.0, 1.0 / mode.frequency])
    return m * np.outer(s, s)


# --------------------------------------------------------------------------------------------
# 1. the discretisation (Eqs. F9, F10)
# --------------------------------------------------------------------------------------------


def _propagator(w: float, g: float, t: float) -> np.ndarray:
    """expm(A_c t) of theta'' = -w^2 theta - g theta' in closed form (underdamped)."""
    w1 = math.sqrt(w * w - g * g / 4)
    c, s, e = math.cos(w1 * t), math.sin(w1 * t), math.exp(-g * t / 2)
    return e * np.array([[c + g / (2 * w1) * s, s / w1], [-w * w * s / w1, c - g / (2 * w1) * s]])


@pytest.mark.parametrize(("gamma", "spp"), [(1e-3, 10), (1e-3, 200), (0.1 * W, 10), (1e2, 3)])
def test_discretisation_by_quadrature_and_the_analytic_propagator(gamma, spp):
    """A_d = the damped oscillator's propagator (1e-12 in units of the entries' sizes: rounding);
    B_d = A_c^-1 (A_d - I)(0, 1/J) and = quad_vec of the propagator's column; Q_d = quad_vec
    of Phi(s) diag(0, 2D/J^2) Phi(s)^T with the analytic Phi (1e-10 relative: quad_vec's
    tolerance is 1e-12)."""
    mode = cl.ModeModel(W, J, gamma, 7.3e-55, 1e-18, PERIOD / spp)
    dt, D = mode.sample_time, mode.diffusion
    A_d, B_d, Q_d = mode.discrete()
    sc_ = np.array([1.0, 1.0 / W])  # (theta, theta'/omega): entries of one size
    ref = _propagator(W, gamma, dt)
    np.testing.assert_allclose(
        A_d * sc_[:, None] / sc_[None, :], ref * sc_[:, None] / sc_[None, :], rtol=0, atol=1e-12
    )
    Ac = np.array([[0.0, 1.0], [-(W**2), -gamma]])
    b_closed = np.linalg.solve(Ac, (A_d - np.eye(2)) @ np.array([0.0, 1.0 / J]))
    b_quad, _ = integrate.quad_vec(
        lambda s: _propagator(W, gamma, s)[:, 1] / J, 0, dt, epsabs=0, epsrel=1e-12
    )
    np.testing.assert_allclose(B_d, b_closed, rtol=1e-10)
    np.testing.assert_allclose(B_d, b_quad, rtol=1e-10)
    Qc = np.diag([0.0, 2 * D / J**2])
    q_quad, _ = integrate.quad_vec(
        lambda s: _propagator(W, gamma, s) @ Qc @ _propagator(W, gamma, s).T,
        0,
        dt,
        epsabs=0,
        epsrel=1e-12,
    )
    np.testing.assert_allclose(Q_d, q_quad, rtol=1e-10)
    assert np.allclose(Q_d, Q_d.T, rtol=0, atol=0)


# --------------------------------------------------------------------------------------------
# 2. the quantum limit and the measurement rate (Eqs. F6-F8)
# --------------------------------------------------------------------------------------------


@pytest.mark.parametrize("eta", [0.005, 0.1, 0.5, 1.0])
def test_measurement_rate_is_eta_times_backaction_rate_at_the_quantum_limit(eta):
    """Gamma_meas = theta_zpf^2/(4 S_imp) = eta Gamma_ba (Eq. F8) with S_imp S_ba = hbar^2/(4
    eta), S_ba = 2 D_ba (Eq. F6), D_ba = J hbar omega Gamma_ba; Gamma_tot = Gamma_th + Gamma_ba
    with Gamma_th = gamma k_B T/(hbar omega) (docs/modes.md Eq. M6). 1e-12: rounding."""
    g_ba, gamma, T = 3.7e3, 2e-3, 300.0
    mode = _mode(eta, gamma=gamma, temperature=T, backaction=g_ba)
    d_ba = J * sc.hbar * W * g_ba
    assert mode.imprecision * 2 * d_ba == pytest.approx(sc.hbar**2 / (4 * eta), rel=1e-12)
    assert mode.imprecision == pytest.approx(cl.imprecision_at_efficiency(d_ba, eta), rel=1e-15)
    assert mode.measurement_rate == pytest.approx(eta * g_ba, rel=1e-12)
    assert mode.theta_zpf == pytest.approx(math.sqrt(sc.hbar / (2 * J * W)), rel=1e-15)
    g_th = gamma * sc.k * T / (sc.hbar * W)
    assert mode.heating_rate == pytest.approx(g_th + g_ba, rel=1e-12)


# --------------------------------------------------------------------------------------------
# 3. the Kalman filter and the closed loop (Eqs. F12, F16, F17)
# --------------------------------------------------------------------------------------------


@pytest.mark.parametrize("eta", [0.005, 0.1, 1.0])
@pytest.mark.parametrize("spp", [10, 200])
def test_kalman_error_covariance_from_the_closed_loop_is_the_filtered_covariance(eta, spp):
    """E[(x - est)(x - est)^T] from the closed-loop Lyapunov equation equals (I - K C)
    Sigma_minus for every law (separation: the filter knows the torque), and Sigma_minus solves
    the SI Riccati equation Sigma = A (Sigma - Sigma C^T (C Sigma C^T + R)^-1 C Sigma) A^T + Q
    (1e-9 relative in (theta, theta'/omega): the Lyapunov solve loses ~log10(1/(1 - rho^2))
    digits)."""
    mode = _mode(eta, spp)
    est = cl.kalman(mode)
    A, _, Q = mode.discrete()
    R = mode.record_variance
    S = est.predicted_covariance
    c = np.array([1.0, 0.0])
    riccati = A @ (S - np.outer(S @ c, c @ S) / (c @ S @ c + R)) @ A.T + Q
    np.testing.assert_allclose(_scaled(mode, riccati), _scaled(mode, S), rtol=1e-10)
    K = S[:, 0] / (S[0, 0] + R)
    np.testing.assert_allclose(est.k, K, rtol=1e-14)
    sigma = (np.eye(2) - np.outer(K, c)) @ S
    np.testing.assert_allclose(
        _scaled(mode, est.filtered_covariance),
        _scaled(mode, sigma),
        rtol=1e-12,
        atol=1e-12 * abs(sigma[0, 0]),
    )
    for gain in (np.zeros(2), cl.cold_damping_gain(mode, 0.05 * W), cl.lqr_gain(mode, 0.1)):
        err = cl.steady_state(mode, est, gain).error_covariance
        np.testing.assert_allclose(
            _scaled(mode, err), _scaled(mode, sigma), rtol=1e-9, atol=1e-9 * abs(sigma[0, 0])
        )


def _simulate(mode, est, gain, n_traj, n_steps, n_burn, seed, substeps=None):
    """Run x_(n+1) = A_d x_n + B_d T_n + w_n, y_n = theta_n + v_n, est_n = P s_n + k y_n, T_n =
    -L est_n, s_(n+1) = F s_n + G y_n + Bu T_n in numpy (component by component, noise drawn
    in blocks) from x = s = 0; after n_burn steps, each trajectory's mean energy at the sample
    instants (J) over n_steps samples. With ``substeps`` = (weights, [ModeModel over each
    piece]) also the weighted mean of the energy at the pieces' ends over each sample: the
    time average over the sample by that quadrature, the state propagated exactly piece by
    piece under the held torque."""
    A, B, Q = mode.discrete()
    c = np.linalg.cholesky(Q)
    sr = math.sqrt(mode.record_variance)
    rng = np.random.default_rng(seed)
    P, k, F, G, Bu = est.P, est.k, est.F, est.G, est.Bu
    L0, L1 = gain
    w2, half_j = mode.frequency**2, 0.5 * mode.moment
    pieces = []
    if substeps is not None:
        for wt, m in zip(*substeps, strict=True):
            a, b, q = m.discrete()
            pieces.append((wt, a, b, np.linalg.cholesky(q)))
    x0, x1, s0, s1 = (np.zeros(n_traj) for _ in range(4))
    acc, acc_avg = np.zeros(n_traj), np.zeros(n_traj)
    block = 128
    n_total = n_burn + n_steps
    for start in range(0, n_total, block):
        m = min(block, n_total - start)
        g = rng.standard_normal((m, 1 + 2 * max(1, len(pieces)), n_traj))
        for j in range(m):
            y = x0 + sr * g[j, 0]
            e0 = P[0, 0] * s0 + P[0, 1] * s1 + k[0] * y
            e1 = P[1, 0] * s0 + P[1, 1] * s1 + k[1] * y
            T = -(L0 * e0 + L1 * e1)
            measuring = start + j >= n_burn
            if measuring:
                acc += half_j * (x1 * x1 + w2 * x0 * x0)
            if pieces and measuring:
                for i, (wt, a, b, ch) in enumerate(pieces):  # exact pieces to the nodes
                    u0, u1 = g[j, 1 + 2 * i], g[j, 2 + 2 * i]
                    x0, x1 = (
                        a[0, 0] * x0 + a[0, 1] * x1 + b[0] * T + ch[0, 0] * u0,
                        a[1, 0] * x0 + a[1, 1] * x1 + b[1] * T + ch[1, 0] * u0 + ch[1, 1] * u1,
                    )
                    acc_avg += wt * half_j * (x1 * x1 + w2 * x0 * x0)
            else:
                u0, u1 = g[j, 1], g[j, 2]
                x0, x1 = (
                    A[0, 0] * x0 + A[0, 1] * x1 + B[0] * T + c[0, 0] * u0,
                    A[1, 0] * x0 + A[1, 1] * x1 + B[1] * T + c[1, 0] * u0 + c[1, 1] * u1,
                )
            s0, s1 = (
                F[0, 0] * s0 + F[0, 1] * s1 + G[0] * y + Bu[0] * T,
                F[1, 0] * s0 + F[1, 1] * s1 + G[1] * y + Bu[1] * T,
            )
    return acc / n_steps, acc_avg / n_steps


def _burn_in(ss: cl.SteadyState) -> int:
    """8 e-foldings of the slowest closed-loop amplitude (bias e^-16 in the energy)."""
    return int(8 / -math.log(ss.spectral_radius)) + 1


@pytest.mark.parametrize(
    ("eta", "law", "seed"),
    [
        (0.005, "cold", 11),
        (0.005, "lqg", 12),
        (0.1, "cold", 13),
        (0.1, "lqg", 14),
        (1.0, "cold", 15),
        (1.0, "lqg", 16),
        (0.1, "bandpass", 17),
    ],
)
def test_stationary_energy_by_monte_carlo(eta, law, seed):
    """The stationary <E> of steady_state against a Monte-Carlo run of the sampled loop
    (numpy, the same A_d, B_d, Q_d, 2000 trajectories x 2000 samples after 8 e-foldings of
    burn-in from rest, 10 samples per period): within 3 standard errors, the SE from the spread
    of the trajectories' time averages (0.2-1 % of <E> here; a false failure has
    probability 0.3 % per case). Cold damping gamma_fb = 0.05 omega, LQG rho = 0.1; the band-
    pass at its defaults with gamma_fb = 0.01 omega. Each case its own seed (a shared seed
    correlates the cases' errors)."""
    mode = _mode(eta)
    if law == "bandpass":
        est, gain = cl.bandpass(mode), cl.cold_damping_gain(mode, 0.01 * W)
    else:
        est = cl.kalman(mode)
        gain = cl.cold_damping_gain(mode, 0.05 * W) if law == "cold" else cl.lqr_gain(mode, 0.1)
    ss = cl.steady_state(mode, est, gain)
    burn = _burn_in(ss)
    assert burn < 4000
    e, _ = _simulate(mode, est, gain, 2000, 2000, burn, seed)
    mean, se = e.mean(), e.std(ddof=1) / math.sqrt(e.size)
    assert se < 0.015 * mean
    assert abs(mean - ss.energy) < 3 * se, (mean, se, ss.energy, (mean - ss.energy) / se)


def test_time_averaged_energy_by_monte_carlo():
    """energy_average (Gauss-Legendre over the sample, the inter-sample covariance of Eq. F19)
    against the same loop run in exact pieces to the quadrature nodes (LQG rho = 1e-3 at
    eta = 1, 10 samples per period, where the average is 0.7 % of n + 1/2 below the sampled
    value): the paired difference E_avg - E(t_n) per trajectory within 3 SE (SE 2 % of the
    difference), and the average itself within 3 SE."""
    mode = _mode(1.0)
    est, gain = cl.kalman(mode), cl.lqr_gain(mode, 1e-3)
    ss = cl.steady_state(mode, est, gain)
    t, wts = np.polynomial.legendre.leggauss(8)
    nodes = 0.5 * mode.sample_time * (1 + t)
    steps = np.diff(np.concatenate([[0.0], nodes, [mode.sample_time]]))
    models = [cl.ModeModel(W, J, mode.damping, mode.diffusion, mode.imprecision, h) for h in steps]
    weights = np.concatenate([0.5 * wts, [0.0]])  # the last piece only completes the sample
    e, e_avg = _simulate(mode, est, gain, 1000, 1000, _burn_in(ss), 21, (weights, models))
    diff = e_avg - e
    d_mean, d_se = diff.mean(), diff.std(ddof=1) / math.sqrt(diff.size)
    expected = ss.energy_average - ss.energy
    assert expected < 0 and abs(expected) > 10 * d_se
    assert abs(d_mean - expected) < 3 * d_se, (d_mean, d_se, expected)
    a_mean, a_se = e_avg.mean(), e_avg.std(ddof=1) / math.sqrt(e_avg.size)
    assert abs(a_mean - ss.energy_average) < 3 * a_se


# --------------------------------------------------------------------------------------------
# 4. no feedback: the thermal state (Eq. F4)
# --------------------------------------------------------------------------------------------


@pytest.mark.parametrize(("gamma", "spp"), [(1e-3, 10), (1e2, 200), (1e4, 10)])
def test_without_feedback_the_mode_is_thermal(gamma, spp):
    """Gain 0: the continuous Lyapunov equation A_c Z + Z A_c^T + diag(0, 2D/J^2) = 0 gives
    <theta'^2> = D/(J^2 gamma) = omega^2 <theta^2>, <theta theta'> = 0 (docs/feedback.md), so
    <E> = D/(J gamma) and n + 1/2 = Gamma_tot/gamma (Eq. F4; k_B T_gas for the gas alone),
    against the discrete closed loop; the time average over a sample is the same (the state is
    stationary in continuous time). Without feedback the record does not act on the mode: the
    same state under the band-pass estimator. 1e-7 relative: the discrete Lyapunov solve at
    1 - rho ~ gamma dt/2 = 5e-10 (measured ~1e-9)."""
    mode = _mode(0.1, spp, gamma=gamma)
    ss = cl.steady_state(mode, cl.kalman(mode), np.zeros(2))
    D = mode.diffusion
    assert ss.energy == pytest.approx(D / (J * gamma), rel=1e-7)
    assert ss.occupation + 0.5 == pytest.approx(mode.heating_rate / gamma, rel=1e-7)
    assert ss.energy_average == pytest.approx(ss.energy, rel=1e-7)
    Zc = np.diag([D / (J**2 * gamma * W**2), D / (J**2 * gamma)])
    np.testing.assert_allclose(
        _scaled(mode, ss.state_covariance), _scaled(mode, Zc), rtol=1e-7, atol=1e-7 * Zc[0, 0]
    )
    bp = cl.steady_state(mode, cl.bandpass(mode), np.zeros(2))
    np.testing.assert_allclose(
        _scaled(mode, bp.state_covariance), _scaled(mode, Zc), rtol=1e-7, atol=1e-7 * Zc[0, 0]
    )


# --------------------------------------------------------------------------------------------
# 5. cold damping in the high-Q limit and the weak-measurement limit (Eqs. F20-F24)
# --------------------------------------------------------------------------------------------

#: the weak-measurement regime: gamma = 1e-4 /s at 300 K and Gamma_ba = 1e3 /s, Gamma_tot =
#: 7.3e3 phonons/s = 0.012 omega
WEAK = {"gamma": 1e-4, "temperature": 300.0, "backaction": 1e3}


@pytest.mark.parametrize("eta", [0.1, 1.0])
def test_cold_damping_with_a_wide_bandpass_is_the_ideal_derivative_formula(eta):
    """n + 1/2 = (Gamma_tot + gamma_fb^2/(16 Gamma_meas))/(gamma + gamma_fb) (Eq. F20) against
    steady_state with the band-pass estimate (Delta = omega/3, 1000 samples per period) at
    gamma << gamma_fb = (0.3, 1, 3) gamma* << omega, gamma* = 4 sqrt(Gamma_tot Gamma_meas).
    Tolerance on (n + 1/2) relative: 1.5 gamma_fb/Delta + Delta dt, the first-order
    corrections (the band-pass's phase slope across the mode's line, O(gamma_fb/Delta), and
    the hold, O(Delta dt)); measured +0.4 ... +2.7 % against bounds 0.9 ... 23 %. The default
    Delta = omega/10 is checked to be further off (measured 3.2x the deviation at omega/3 at
    gamma*, as 1/Delta predicts)."""
    mode = _mode(eta, 1000, **WEAK)
    g_star = 4 * math.sqrt(mode.heating_rate * mode.measurement_rate)
    width = W / 3
    wide, default = cl.bandpass(mode, width=width), cl.bandpass(mode)
    for f in (0.3, 1.0, 3.0):
        g = f * g_star
        n = cl.steady_state(mode, wide, cl.cold_damping_gain(mode, g)).occupation
        formula = cl.cold_damping_high_q(mode, g)
        dev = (n + 0.5) / (formula + 0.5) - 1
        assert abs(dev) < 1.5 * g / width + width * mode.sample_time, (f, dev)
        if f == 1.0:
            n10 = cl.steady_state(mode, default, cl.cold_damping_gain(mode, g)).occupation
            dev10 = (n10 + 0.5) / (formula + 0.5) - 1
            assert dev10 > 2 * abs(dev)


@pytest.mark.parametrize("spp", [200, 1000])
def test_a_finite_difference_derivative_adds_a_velocity_jitter(spp):
    """theta'_hat = (y_n - y_(n-1))/dt, written in the one form (s = (y_(n-1), 0); its P is
    singular, so steady_state solves in (x, s)): at gamma_fb = gamma* it exceeds F20 by the
    jitter gamma_fb^2/(16 Gamma_meas omega^2 dt) phonons (docs/feedback.md, under Eq. F21).
    Tolerance 3 % of the excess (measured 0.7 % at 200, 0.01 % at 1000 samples per period;
    F20's own O(gamma_fb/omega) corrections)."""
    mode = _mode(0.1, spp, **WEAK)
    dt = mode.sample_time
    fd = cl.Estimator(
        "finite-difference",
        P=[[0.0, 0.0], [-1.0 / dt, 0.0]],
        k=[1.0, 1.0 / dt],
        F=np.zeros((2, 2)),
        G=[1.0, 0.0],
        Bu=[0.0, 0.0],
    )
    g = 4 * math.sqrt(mode.heating_rate * mode.measurement_rate)
    excess = cl.steady_state(mode, fd, cl.cold_damping_gain(mode, g)).occupation
    excess -= cl.cold_damping_high_q(mode, g)
    jitter = g**2 / (16 * mode.measurement_rate * W**2 * dt)
    assert excess == pytest.approx(jitter, rel=0.03)


@pytest.mark.parametrize(("eta", "spp"), [(0.1, 1000), (1.0, 1000), (0.1, 200)])
def test_cold_damping_on_the_kalman_estimate(eta, spp):
    """Cold damping on the Kalman estimate (Eq. F23): n = n_cond + Gamma_tot/Gamma + Gamma_tot
    Gamma/(2 omega^2), Gamma = gamma + gamma_fb, n_cond = weak_measurement_limit, derived in
    the weak-measurement limit (the innovations drive theta_hat only). Checked at gamma_fb/omega
    = 0.01 ... 3 (over-damped included) to 0.06 Gamma_tot/omega absolute (measured <= 0.012
    Gamma_tot/omega at 1000 and at 200 samples per period; the residual grows as gamma_fb
    falls below 0.01 omega at 200, a sampling effect); the optimum is at gamma_fb = sqrt(2)
    omega (optimal_damping within 5 %: measured 1.4143-1.4145 omega; 1.46-1.48 at 10
    samples per period)."""
    mode = _mode(eta, spp, **WEAK)
    est = cl.kalman(mode)
    G = mode.heating_rate
    n_cond = cl.weak_measurement_limit(mode)
    for f in (0.01, 0.1, 0.3, 1.0, 3.0):
        g = f * W + mode.damping
        n = cl.steady_state(mode, est, cl.cold_damping_gain(mode, f * W)).occupation
        assert abs(n - (n_cond + G / g + G * g / (2 * W**2))) < 0.06 * G / W, f
    g_opt = cl.optimal_damping(mode)
    assert g_opt / W == pytest.approx(math.sqrt(2), rel=0.05)


@pytest.mark.parametrize(("eta", "backaction"), [(0.1, 1e3), (1.0, 1e2), (1.0, 1e3)])
def test_the_minimum_approaches_the_weak_measurement_limit(eta, backaction):
    """At Gamma_meas, Gamma_tot << omega (200 samples per period, no gas: Gamma_tot = Gamma_ba),
    the optima approach n_cond = (sqrt(Gamma_tot/Gamma_meas) - 1)/2 (Eq. F22):

    * the Kalman filtered error itself: |n_err - n_cond| < 0.05 Gamma_tot/omega (measured
      -0.016);
    * LQG at optimal_control_cost: n = n_cond + Gamma_tot/omega (Eq. F24, the estimate
      relaxing at omega under cheap control) within 0.05 Gamma_tot/omega (measured
      +0.017 ... +0.026);
    * cold damping on the Kalman estimate at its optimum: n_cond + sqrt(2) Gamma_tot/omega
      (Eq. F23) within 0.05 Gamma_tot/omega (measured -0.007 ... -0.003);
    * cold damping with the default band-pass at its optimum: (n + 1/2)/(n_cond + 1/2) - 1 in
      [0, gamma*/Delta] (measured 0.51-0.75 gamma*/Delta: the band-pass's first-order
      correction, see above), the optimum gamma_fb within 5 % of gamma* (Eq. F21; measured
      0.998).

    occupation_minimum is the LQG value, the lowest of all."""
    mode = cl.ModeModel.quantum_limited(W, J, 0.0, 0.0, backaction, eta, PERIOD / 200)
    G, n_cond = mode.heating_rate, cl.weak_measurement_limit(mode)
    assert n_cond == pytest.approx(0.5 * (1 / math.sqrt(eta) - 1), abs=1e-12)
    est = cl.kalman(mode)
    assert abs(_phonons(mode, est.filtered_covariance) - n_cond) < 0.05 * G / W
    n_lqg = cl.steady_state(mode, est, cl.lqr_gain(mode, cl.optimal_control_cost(mode))).occupation
    assert abs(n_lqg - n_cond - G / W) < 0.05 * G / W
    g_k = cl.optimal_damping(mode)
    n_k = cl.steady_state(mode, est, cl.cold_damping_gain(mode, g_k)).occupation
    assert abs(n_k - n_cond - math.sqrt(2) * G / W) < 0.05 * G / W
    g_bp = cl.optimal_damping(mode, "bandpass")
    n_bp = cl.steady_state(mode, cl.bandpass(mode), cl.cold_damping_gain(mode, g_bp)).occupation
    g_star = 4 * math.sqrt(G * mode.measurement_rate)
    assert 0 <= (n_bp + 0.5) / (n_cond + 0.5) - 1 < g_star / (W / 10)
    assert g_bp == pytest.approx(g_star, rel=0.05)
    assert cl.occupation_minimum(mode) == pytest.approx(n_lqg, abs=1e-6 * (n_lqg + 0.5))
    assert n_lqg < n_k < n_bp


# --------------------------------------------------------------------------------------------
# 6. LQG against cold damping (Eq. F24)
# --------------------------------------------------------------------------------------------


#: docs/feedback.md's table at 10 samples per period, Gamma_ba = 1e4, gamma = 1e-3 at 300 K:
#: eta -> (n_cond, n LQG, (n, gamma_fb/omega) Kalman cold damping, (n, gamma_fb/omega) band-pass)
DOC_TABLE = {
    0.005: (18.541, 18.689, (18.693, 1.46), (25.505, 0.011)),
    0.1: (3.758, 3.909, (3.913, 1.47), (7.554, 0.041)),
    1.0: (0.846, 1.005, (1.009, 1.48), (4.521, 0.074)),
}


@pytest.mark.parametrize("eta", [0.005, 0.1, 1.0])
def test_lqg_is_no_worse_than_cold_damping_at_their_optima(eta):
    """At equal eta (10 samples per period, Gamma_tot = 7e4 phonons/s), LQG at
    optimal_control_cost <= cold damping at optimal_damping, with the Kalman and the band-pass
    estimate (LQG is the optimal controller of the sampled energy as rho -> 0). The optima are
    minima: n at 0.8x and 1.25x the optimal gamma_fb is not lower; n(rho) never falls as rho
    rises (a log grid, 1e-9 relative for rounding). The numbers of docs/feedback.md's table
    (DOC_TABLE) to their printed digits."""
    mode = _mode(eta)
    doc = DOC_TABLE[eta]
    assert cl.weak_measurement_limit(mode) == pytest.approx(doc[0], abs=6e-4)
    est = cl.kalman(mode)
    rho = cl.optimal_control_cost(mode)
    n_lqg = cl.steady_state(mode, est, cl.lqr_gain(mode, rho)).occupation
    assert n_lqg == pytest.approx(doc[1], abs=6e-4)
    for (name, e), (n_doc, g_doc) in zip(
        (("kalman", est), ("bandpass", cl.bandpass(mode))), doc[2:], strict=True
    ):
        g = cl.optimal_damping(mode, name)
        n_cd = cl.steady_state(mode, e, cl.cold_damping_gain(mode, g)).occupation
        assert n_lqg <= n_cd, (name, n_lqg, n_cd)
        assert n_cd == pytest.approx(n_doc, abs=6e-4)
        assert g / W == pytest.approx(g_doc, rel=0.01, abs=6e-4)
        for f in (0.8, 1.25):
            n_f = cl.steady_state(mode, e, cl.cold_damping_gain(mode, f * g)).occupation
            assert n_f >= n_cd
    ns = [
        cl.steady_state(mode, est, cl.lqr_gain(mode, r)).occupation
        for r in 10.0 ** np.arange(-6, 5)
    ]
    assert all(b >= a * (1 - 1e-9) for a, b in zip(ns, ns[1:], strict=False))
    assert ns[-1] > ns[0]
    assert cl.occupation_minimum(mode) == pytest.approx(n_lqg, abs=1e-6 * (n_lqg + 0.5))


def test_unstable_gain_is_refused():
    """A cold-damping gain far past the sampled loop's stability edge (gamma_fb dt = 60) raises
    ValueError naming the instability; optimal_damping's search stays inside the stable region."""
    mode = _mode(0.1)
    with pytest.raises(ValueError, match="unstable at these gains"):
        cl.steady_state(mode, cl.kalman(mode), cl.cold_damping_gain(mode, 60 / mode.sample_time))
    g = cl.optimal_damping(mode)
    assert cl.steady_state(mode, cl.kalman(mode), cl.cold_damping_gain(mode, g)).spectral_radius < 1


# --------------------------------------------------------------------------------------------
# 7. bad input
# --------------------------------------------------------------------------------------------

GOOD = {
    "frequency": W,
    "moment": J,
    "damping": 1e-3,
    "diffusion": 1e-54,
    "imprecision": 1e-18,
    "sample_time": 1e-6,
}


@pytest.mark.parametrize(
    ("field", "value"),
    [
        ("imprecision", -1e-18),
        ("imprecision", 0.0),
        ("sample_time", 0.0),
        ("sample_time", -1e-6),
        ("damping", -1.0),
        ("frequency", 0.0),
        ("moment", -1e-31),
        ("diffusion", -1e-54),
        ("sample_time", math.inf),
        ("damping", math.nan),
    ],
)
def test_bad_mode_parameters_raise_naming_them(field, value):
    with pytest.raises(ValueError, match=f"{field} must be .*{value!r}"):
        cl.ModeModel(**{**GOOD, field: value})


@pytest.mark.parametrize("eta", [0.0, -0.1, 1.5, math.nan])
def test_efficiency_outside_0_1_raises(eta):
    with pytest.raises(ValueError, match="efficiency"):
        cl.imprecision_at_efficiency(1e-54, eta)
    with pytest.raises(ValueError, match="efficiency"):
        cl.ModeModel.quantum_limited(W, J, 1e-3, 300.0, 1e4, eta, 1e-6)


def test_bad_gains_and_names_raise():
    mode = cl.ModeModel(**GOOD)
    for rho in (0.0, -1.0):
        with pytest.raises(ValueError, match=f"control_cost must be .*{rho!r}"):
            cl.lqr_gain(mode, rho)
    with pytest.raises(ValueError, match="damping must be .*-5.0"):
        cl.cold_damping_gain(mode, -5.0)
    with pytest.raises(ValueError, match="estimator_name"):
        cl.optimal_damping(mode, "wiener")
    with pytest.raises(ValueError, match="width must be"):
        cl.bandpass(mode, width=-1.0)
    with pytest.raises(ValueError, match="gain must be"):
        cl.steady_state(mode, cl.kalman(mode), np.zeros(3))
    with pytest.raises(ValueError, match="backaction_diffusion"):
        cl.imprecision_at_efficiency(0.0, 0.5)


def test_arrays_are_read_only_and_in_the_one_form():
    """The Estimator's arrays are read-only (frozen), of the shapes of Eq. F11; the band-pass
    has unit gain at omega_c: theta_hat/y = Delta s/(s^2 + Delta s + omega_c^2) = 1 there (the
    continuous filter)."""
    mode = _mode(0.1, 200)
    for est in (cl.kalman(mode), cl.bandpass(mode)):
        assert est.P.shape == (2, 2) and est.k.shape == (2,) and est.F.shape == (2, 2)
        with pytest.raises(ValueError):
            est.P[0, 0] = 1.0
    bp = cl.bandpass(mode)
    wc, d = W, W / 10
    np.testing.assert_allclose(bp.P, [[0, 1], [-(wc**2), -d]])
    np.testing.assert_allclose(bp.k, [0, d])
    s = 1j * wc
    assert abs(d * s / (s * s + d * s + wc * wc) - 1) < 1e-12


def test_delayed_occupation_against_a_monte_carlo_of_the_sampled_loop():
    """delayed_occupation (Eq. F25) by a second route: the delayed sampled loop simulated in
    numpy (the command buffered d = 3 samples, the estimator's prediction using the applied
    torque), 2,000 trajectories started thermal at the predicted occupation, the second half of
    40,000 samples (1.6 ms after 1.6 ms, 1/gamma_fb = 0.4 ms) averaged per trajectory; within
    3 SE. d = 0 is steady_state's occupation exactly."""
    w = 2e6
    m = cl.ModeModel.quantum_limited(
        frequency=w, moment=1e-31, damping=1e-4, gas_temperature=300.0,
        backaction_rate=1.7e3, efficiency=0.1, sample_time=2 * math.pi / w / 40,
    )  # fmt: skip
    est = cl.kalman(m)
    L = cl.cold_damping_gain(m, 2.6e3)
    assert cl.delayed_occupation(m, est, L, 0) == cl.steady_state(m, est, L).occupation
    d, N, steps = 3, 2000, 40000
    A, B, Q = m.discrete()
    R = m.record_variance
    rng = np.random.default_rng(7)
    theory = cl.delayed_occupation(m, est, L, d)
    e_start = (theory + 0.5) * sc.hbar * w  # J, the predicted steady state
    x = rng.standard_normal((N, 2)) * np.sqrt([e_start / (m.moment * w**2), e_start / m.moment])
    s = np.zeros((N, 2))
    buf = np.zeros((d, N))
    chol = np.linalg.cholesky(Q)
    acc = np.zeros(N)
    count = 0
    for n in range(steps):
        y = x[:, 0] + math.sqrt(R) * rng.standard_normal(N)
        e = s @ est.P.T + np.outer(y, est.k)
        U = buf[n % d].copy()
        buf[n % d] = -(e @ L)
        s = s @ est.F.T + np.outer(y, est.G) + np.outer(U, est.Bu)
        x = x @ A.T + np.outer(U, B) + rng.standard_normal((N, 2)) @ chol.T
        if n >= steps // 2:
            acc += 0.5 * m.moment * (x[:, 1] ** 2 + w**2 * x[:, 0] ** 2)
            count += 1
    per = acc / count / (sc.hbar * w) - 0.5
    assert abs(per.mean() - theory) < 3.0 * per.std(ddof=1) / math.sqrt(N)
    assert theory > cl.steady_state(m, est, L).occupation  # the delay costs cooling
