"""The reference route: scipy's DOP853 at tight tolerances on the paper's Euler-angle equations.

Slow (Python right-hand side) but accurate: the energy of an uncooled trajectory drifts by
< 1e-9 relative over 1 ms (tested). It integrates each trajectory separately, piecewise between
the breakpoints of the chi schedule so that no step straddles a jump of chi. The fast engine is
checked against this route. ``form="vector"`` integrates the vector form instead (a second route
with different equations and no 1/sin(beta)).
"""

from __future__ import annotations

import numpy as np
from scipy.integrate import solve_ivp

from ..models import euler as euler_model
from ..models import vector as vector_model
from ..state import euler_to_vector
from ..system import System
from ..thermal import EulerStates

__all__ = ["integrate_reference", "DEFAULT_RTOL"]

DEFAULT_RTOL = 1e-12


def _segments(
    times: np.ndarray, breakpoints: tuple[float, ...]
) -> list[tuple[float, float, np.ndarray]]:
    """Split [t0, t_end] at breakpoints; each segment with its sample times."""
    t0, t1 = float(times[0]), float(times[-1])
    cuts = [t0] + [b for b in breakpoints if t0 < b < t1] + [t1]
    segs = []
    for a, b in zip(cuts[:-1], cuts[1:], strict=True):
        last = b == t1
        sel = times[(times >= a) & ((times <= b) if last else (times < b))]
        segs.append((a, b, sel))
    return segs


def _solve(f, y0, times, breakpoints, rtol, atol):
    out = np.empty((len(times), len(y0)))
    y = np.asarray(y0, dtype=float)
    k = 0
    for a, b, sel in _segments(times, breakpoints):
        if b <= a:
            continue
        sol = solve_ivp(f, (a, b), y, method="DOP853", rtol=rtol, atol=atol, dense_output=True)
        if not sol.success:
            raise RuntimeError(
                f"reference integration failed at t={sol.t[-1]:.6g} s: {sol.message}"
            )
        if sel.size:
            out[k : k + sel.size] = sol.sol(sel).T
            k += sel.size
        y = sol.y[:, -1]
    # the last sample is the end of the last step: use it exactly rather than interpolated
    out[-1] = y
    return out


def integrate_reference(
    system: System,
    states: EulerStates,
    times: np.ndarray,
    *,
    form: str = "euler",
    rtol: float = DEFAULT_RTOL,
) -> tuple[np.ndarray, np.ndarray]:
    """Integrate each state; return (n, L) samples, each (N, len(times), 3).

    ``times`` (s) must start at the initial time and increase.
    """
    times = np.asarray(times, dtype=float)
    if times.ndim != 1 or times.size < 2 or np.any(np.diff(times) <= 0):
        raise ValueError("times must be an increasing 1-D array with at least two entries")
    N, S = len(states), times.size
    n_out = np.empty((N, S, 3))
    L_out = np.empty((N, S, 3))
    I_x, I_z = system.inertia_perp, system.inertia_axial
    w = system.omega
    bps = system.feedback.breakpoints if system.feedback.active else ()
    for j in range(N):
        s = states.select(j)
        if form == "euler":
            f = euler_model.make_rhs(system, float(s.omega3))
            y0 = [s.alpha, s.beta, s.gamma, s.alpha_dot, s.beta_dot]
            atol = np.array([1e-15, 1e-15, 1e-15, 1e-15 * w, 1e-15 * w])
            y = _solve(f, y0, times, bps, rtol, atol)
            n, L = euler_to_vector(
                y[:, 0], y[:, 1], y[:, 3], y[:, 4], np.full(S, float(s.omega3)), I_x, I_z
            )
        elif form == "vector":
            f = vector_model.make_rhs(system)
            n0, L0 = s.to_vector(system)
            y0 = np.concatenate([n0, L0])
            Lscale = I_x * w
            atol = np.array([1e-15] * 3 + [1e-15 * Lscale] * 3)
            y = _solve(f, y0, times, bps, rtol, atol)
            n, L = y[:, :3], y[:, 3:]
        else:
            raise ValueError(f"form must be 'euler' or 'vector', got {form!r}")
        n_out[j], L_out[j] = n, L
    return n_out, L_out
