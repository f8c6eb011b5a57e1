"""The unclipped feedback modulation (``Feedback(clip_modulation=False)``,
``[feedback] clip_modulation = false``): m = 1 + chi R^2 q q' is allowed below 0.

Checked against DOP853 on the plain vector-form equations with m unclipped, written here (it
shares no code with the kernel's exact kicks), against the closed form of the kick at fixed
orientation, whose negative-s branch the clipped kernel never takes, and the reference route
(run.method = "reference") against the same DOP853.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from nanorotor import parse_config
from nanorotor.feedback import Feedback
from nanorotor.integrators.fast import integrate_vector
from nanorotor.integrators.flows import kick_exact
from nanorotor.integrators.reference import integrate_reference
from nanorotor.state import energy_vector
from nanorotor.system import System
from nanorotor.thermal import thermal_states
from nanorotor.trap import Trap

OMEGA = 2.19e6


def _system(fb):
    return System(trap=Trap(angular_frequency=OMEGA), feedback=fb)


def _dop853_unclipped(s, chi, n0, L0, times):
    """DOP853 (rtol 1e-12) of the vector form, p_y signal, m = 1 + chi R^2 q q' unclipped."""
    I_x, A, R2 = s.inertia_perp, s.depth, s.feedback_length**2

    def f(_t, y):
        y = y.reshape(-1, 6)
        n, L = y[:, :3], y[:, 3:]
        nd = np.cross(L, n) / I_x
        q = n[:, 0] * n[:, 1]
        qd = nd[:, 0] * n[:, 1] + n[:, 0] * nd[:, 1]
        m = 1.0 + chi * R2 * q * qd
        F = np.stack([2 * A * n[:, 0], 0 * n[:, 1], 0 * n[:, 2]], 1)
        return np.concatenate([nd, m[:, None] * np.cross(n, F)], 1).ravel()

    y0 = np.concatenate([n0, L0], 1).ravel()
    sol = solve_ivp(f, (times[0], times[-1]), y0, method="DOP853", rtol=1e-12, atol=1e-16,
                    t_eval=times)  # fmt: skip
    out = sol.y.T.reshape(len(times), -1, 6).transpose(1, 0, 2)
    return out[:, :, :3], out[:, :, 3:], f


def test_unclipped_kernel_matches_dop853():
    """p_y feedback at chi = 3e10 s/m^2 (feedback depth 4), 4 thermal states, 50 us: with m
    allowed below 0 the kernel agrees with the unclipped DOP853 to 1e-6 in energy (measured
    2e-11 at 128 steps per period), while the clipped kernel differs from it by 13 % (the option
    is live: m < 0 does occur here)."""
    chi = 3e10
    s = _system(Feedback("py", chi, clip_modulation=False))
    clipped = _system(Feedback("py", chi))
    n0, L0 = thermal_states(s, range(4), 21).to_vector(s)
    t = np.linspace(0.0, 0.05e-3, 9)
    spp = 128  # the same fixed step for both kernels
    n, L = integrate_vector(s, n0, L0, t, steps_per_period=spp)
    nc, Lc = integrate_vector(clipped, n0, L0, t, steps_per_period=spp)
    rn, rL, f = _dop853_unclipped(s, chi, n0, L0, t)
    # the requested modulation went negative along the reference trajectories
    fine = np.linspace(0.0, t[-1], 2001)
    m_min = np.inf
    sol = solve_ivp(f, (0.0, t[-1]), np.concatenate([n0, L0], 1).ravel(), method="DOP853",
                    rtol=1e-10, atol=1e-16, t_eval=fine)  # fmt: skip
    for y in sol.y.T:
        y = y.reshape(-1, 6)
        n_, L_ = y[:, :3], y[:, 3:]
        nd = np.cross(L_, n_) / s.inertia_perp
        qqd = n_[:, 0] * n_[:, 1] * (nd[:, 0] * n_[:, 1] + n_[:, 0] * nd[:, 1])
        m_min = min(m_min, float(np.min(1 + chi * s.feedback_length**2 * qqd)))
    assert m_min < -0.1
    e = energy_vector(n, L, s.inertia_perp, s.depth, 0.0)
    ec = energy_vector(nc, Lc, s.inertia_perp, s.depth, 0.0)
    er = energy_vector(rn, rL, s.inertia_perp, s.depth, 0.0)
    assert np.max(np.abs(e / er - 1)) < 1e-6
    assert np.max(np.abs(ec / er - 1)) > 0.05


def test_negative_kick_matches_its_linear_ode():
    """kick_exact with s0 < 0 and no clip: with n fixed, L' = s(L) tau with s = 1 + c.L affine,
    a linear ODE, solved here by DOP853. Clipped at 0 the same kick applies no torque."""
    n = np.array([0.95, 0.25, 0.18])
    n /= np.linalg.norm(n)
    A2 = 2.0 * 5.0e-21  # 2A (J)
    tau = np.cross(n, np.array([A2 * n[0], 0.0, 0.0]))
    g = np.array([0.0, n[1], 0.0])  # the xi signal: g = (0, w_xi n_y, 0) with w_xi = 1
    w = np.cross(n, g)
    L0 = np.array([1.0e-25, -2.0e-25, 0.5e-25])
    tk = 3.0e-7
    shift = 0.0
    gain = -1.3 / float(w @ L0)  # so that s0 = 1 + gain w.L0 = -0.3
    assert 1.0 + gain * float(w @ L0) < 0
    x = gain * float(w @ tau) * tk
    assert abs(x) > 1e-2  # the exact (not the series) branch is the one that matters here

    def rhs(_t, L):
        return (1.0 + shift + gain * float(w @ L)) * tau

    ref = solve_ivp(rhs, (0.0, tk), L0, method="DOP853", rtol=1e-13, atol=1e-40).y[:, -1]
    det = np.zeros(11)  # no detector form: the ideal weights apply
    out = kick_exact(*n, *L0, tk, A2, 0.0, gain, 0.0, 0.0, 1.0, 0.0, -math.inf, math.inf,
                     shift, det)  # fmt: skip
    np.testing.assert_allclose(out, ref, rtol=1e-10, atol=1e-12 * np.linalg.norm(L0))
    clipped = kick_exact(*n, *L0, tk, A2, 0.0, gain, 0.0, 0.0, 1.0, 0.0, 0.0, math.inf,
                         shift, det)  # fmt: skip
    np.testing.assert_array_equal(clipped, L0)


def test_config_key_reaches_the_feedback():
    """``[feedback] clip_modulation = false`` builds an unclipped Feedback; the default clips."""
    base = {"run": {"trajectories": 1}, "feedback": {"signal": "py", "strength": "1e7 s/m^2"}}
    on = parse_config(base).system().feedback
    off_cfg = {**base, "feedback": {**base["feedback"], "clip_modulation": False}}
    off = parse_config(off_cfg).system().feedback
    assert on.clip_bounds() == (0.0, math.inf)
    assert off.clip_bounds() == (-math.inf, math.inf)
    assert Feedback("py", 1e7, max_modulation=2.0, clip_modulation=False).clip_bounds() == (
        -1.0,
        3.0,
    )


@pytest.mark.parametrize("form", ["vector", "euler"])
def test_reference_route_honours_the_option(form):
    """run.method = "reference" (scipy on the vector or Euler-angle form) with the modulation
    unclipped agrees with the unclipped DOP853 above to 1e-7 in energy, and differs from the
    clipped reference route (same states, chi = 3e10, 50 us) by > 5 %."""
    chi = 3e10
    s = _system(Feedback("py", chi, clip_modulation=False))
    clipped = _system(Feedback("py", chi))
    states = thermal_states(s, range(2), 21)
    n0, L0 = states.to_vector(s)
    t = np.linspace(0.0, 0.05e-3, 5)
    n, L = integrate_reference(s, states, t, form=form)
    nc, Lc = integrate_reference(clipped, states, t, form=form)
    rn, rL, _ = _dop853_unclipped(s, chi, n0, L0, t)
    e = energy_vector(n, L, s.inertia_perp, s.depth, 0.0)
    ec = energy_vector(nc, Lc, s.inertia_perp, s.depth, 0.0)
    er = energy_vector(rn, rL, s.inertia_perp, s.depth, 0.0)
    assert np.max(np.abs(e / er - 1)) < 1e-7
    assert np.max(np.abs(ec / er - 1)) > 0.05
