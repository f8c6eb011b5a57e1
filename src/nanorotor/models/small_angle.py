"""Small-angle model of a librating, precessing nanodumbbell (paper Eqs. 4-9, 20-30, App. C).

Near the polarisation axis the tip of the dumbbell's long axis sits at (1, xi, eta) in the lab frame
(xi ~ n_y, eta ~ n_z). To first order in the angles, with feedback (Eqs. 20-21, 27-28 and the
Appendix C equations),

    xi''  = -omega_xi^2  (1 + chi R^2 q q') xi  - omega_c eta',
    eta'' = -omega_eta^2 (1 + chi R^2 q q') eta + omega_c xi',

with omega_xi^2 = omega^2 (cos^2 theta - sin^2 theta), omega_eta^2 = omega^2 cos^2 theta
(theta = 0: linear polarisation, omega_xi = omega_eta = omega), omega_c = (I_z/I_x) omega_3 the
gyroscopic coupling, chi (s/m^2) the feedback strength, R (m) the feedback length and q q' (1/s)
the measured signal: xi xi', eta eta' or their sum.

Normal modes (Appendix C, with the kappa labels corrected, see below): for chi = 0

    xi  = A+ cos(w+ t + d+)            + A- cos(w- t + d-),
    eta = A+ kappa1 sin(w+ t + d+)     - A- kappa2 sin(w- t + d-),

w+^2, w-^2 = (omega_xi^2 + omega_eta^2 + omega_c^2 +- Q)/2, with
Q^2 = 4 omega_eta^2 omega_c^2 + (omega_c^2 + omega_xi^2 - omega_eta^2)^2, and

    kappa1 = (w+^2 - omega_xi^2)/(omega_c w+) = omega_c w+ / (w+^2 - omega_eta^2)
           = 2 w+ omega_c / (Q + omega_c^2 + omega_xi^2 - omega_eta^2),
    kappa2 = (omega_xi^2 - w-^2)/(omega_c w-) = omega_c w- / (omega_eta^2 - w-^2)
           = 2 w- omega_c / (Q - omega_c^2 - omega_xi^2 + omega_eta^2).

The formulas for kappa1, kappa2 are the paper's, but the paper's Appendix C attaches kappa2 to the
(+) mode and kappa1 to the (-) mode. Substitution shows the reverse: kappa1 belongs to the (+) mode
and kappa2 to the (-) mode (the paper's own coefficients C6, C7 use the pairs (w+, kappa1) and
(w-, kappa2), consistent with this). With omega_xi = omega_eta = omega both kappas are 1 and the
modes reduce to Eqs. (8)-(9) with w+- = (Omega +- omega_c)/2, Omega = sqrt(4 omega^2 + omega_c^2).

Cycle-averaged feedback powers (slowly varying A+-; derivation in docs/small_angle.md). With
K = I_x chi R^2 and a = omega_xi^2, b = omega_eta^2, c = omega_c^2,

    <P>_xi  =  y1 A+^4 - y2 A-^4 - y3 (A+ A-)^2                                   (Eq. 29)
    <P>_eta = -z1 A+^4 + z2 A-^4 - z3 (A+ A-)^2                                   (Eq. 30)

    y1 = K w+^2 (b kappa1^2 - a)/8            z1 = kappa1^2 y1
    y2 = K w-^2 (a - b kappa2^2)/8            z2 = kappa2^2 y2
    y3 = K a (a + 3b + c)/4                   z3 = K a (3a + b + c)/4

These reproduce Eq. (23) at theta = 0, but NOT the paper's printed combinations C6-C8: the paper's
(z1 - y1) and (y2 - z2) are twice ours, and its (y3 + z3) = (K a/2)(4a + c) holds only for a = b;
ours is (K a/2)(2a + 2b + c). The tests decide between them with a direct simulation.

Everything here is SI: angles in rad, frequencies in rad/s, chi in s/m^2, R in m, I_x in kg m^2,
energies in J and powers in W. Feedback is not clipped (the modulation 1 + chi R^2 q q' may go
negative in principle; in the small-angle regime it stays close to 1).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..feedback.signals import parse_signal

__all__ = [
    "SIGNALS",
    "Signal",
    "CoolingCoefficients",
    "Trajectory",
    "elliptical_frequencies",
    "normal_mode_frequencies",
    "kappas",
    "feedback_signal",
    "rhs",
    "simulate",
    "state_from_modes",
    "mode_amplitudes",
    "mode_energies",
    "conserved_quantity",
    "energy",
    "cooling_power_linear",
    "cooling_coefficients",
    "cooling_power_elliptical",
    "mode_cooling_powers",
    "paper_appendix_c_combinations",
]

Signal = Literal["none", "xi", "eta", "xi+eta"]
SIGNALS: tuple[str, ...] = ("none", "xi", "eta", "xi+eta")
FloatArray = NDArray[np.float64]


def _check_signal(signal: str) -> None:
    if signal not in SIGNALS:
        raise ValueError(f"signal must be one of {', '.join(SIGNALS)}; got {signal!r}")


# --------------------------------------------------------------------------------------------
# Frequencies and mode shapes
# --------------------------------------------------------------------------------------------


def elliptical_frequencies(omega: float, theta: float) -> tuple[float, float]:
    """(omega_xi, omega_eta) in rad/s for libration frequency omega and ellipticity theta (rad).

    Eqs. (27)-(28): omega_xi^2 = omega^2 (cos^2 theta - sin^2 theta), omega_eta^2 = omega^2 cos^2
    theta. Needs |theta| < pi/4 (otherwise xi is not trapped).
    """
    cos2 = np.cos(2.0 * theta)
    if cos2 <= 0.0:
        raise ValueError("need |theta| < pi/4 for a trapped xi coordinate")
    return float(omega * np.sqrt(cos2)), float(omega * abs(np.cos(theta)))


def _mode_squares(
    omega_xi: ArrayLike, omega_eta: ArrayLike, omega_c: ArrayLike
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray, FloatArray, FloatArray]:
    """a, b, c, Q, w+^2, w-^2 (Appendix C), computed without cancellation."""
    a = np.square(np.asarray(omega_xi, dtype=float))
    b = np.square(np.asarray(omega_eta, dtype=float))
    c = np.square(np.asarray(omega_c, dtype=float))
    # Q^2 = 4 b c + (c + a - b)^2 = (a - b)^2 + c^2 + 2 c (a + b): a sum of non-negative terms
    q = np.sqrt((a - b) ** 2 + c * c + 2.0 * c * (a + b))
    wp2 = 0.5 * (a + b + c + q)
    wm2 = a * b / wp2  # w+^2 w-^2 = a b (product of the roots); avoids S - Q cancellation
    return a, b, c, q, wp2, wm2


def normal_mode_frequencies(
    omega_xi: ArrayLike, omega_eta: ArrayLike, omega_c: ArrayLike
) -> tuple[FloatArray, FloatArray]:
    """Normal-mode frequencies (omega_plus, omega_minus) in rad/s, omega_plus >= omega_minus.

    Appendix C: omega_pm = (1/sqrt 2)(omega_xi^2 + omega_eta^2 + omega_c^2 pm Q)^(1/2),
    Q = sqrt(4 omega_eta^2 omega_c^2 + (omega_c^2 + omega_xi^2 - omega_eta^2)^2).
    For omega_xi = omega_eta = omega this is (Omega pm |omega_c|)/2, Omega = sqrt(4 omega^2 +
    omega_c^2) (Eqs. 8-9). They are the positive roots of the characteristic polynomial
    (w^2 - omega_xi^2)(w^2 - omega_eta^2) = omega_c^2 w^2.
    """
    *_, wp2, wm2 = _mode_squares(omega_xi, omega_eta, omega_c)
    return np.sqrt(wp2), np.sqrt(wm2)


def kappas(
    omega_xi: ArrayLike, omega_eta: ArrayLike, omega_c: ArrayLike
) -> tuple[FloatArray, FloatArray]:
    """Mode-shape ratios (kappa1, kappa2), dimensionless (Appendix C).

    kappa1 is the eta/xi amplitude ratio of the (+) mode, kappa2 that of the (-) mode:
    xi = A+ cos(phi+) + A- cos(phi-), eta = A+ kappa1 sin(phi+) - A- kappa2 sin(phi-).
    (The paper's Appendix C writes kappa2 on the (+) mode and kappa1 on the (-) mode; that does not
    solve Eqs. (27)-(28). The formulas for kappa1, kappa2 themselves are the paper's.)

    kappa_i = 1 for omega_xi = omega_eta and omega_c > 0; kappa1^2 >= 1 >= kappa2^2 when
    omega_eta >= omega_xi. Both carry the sign of omega_c. Raises ValueError for omega_c = 0 with
    omega_xi != omega_eta (the modes are then pure xi and pure eta and the parametrisation is
    singular); for omega_c = 0 with omega_xi = omega_eta the limit 1 is returned.

    Evaluated in the cancellation-free forms (no difference of nearly equal numbers for small
    omega_c): for b >= a, kappa1 = (w+^2 - a)/(omega_c w+), kappa2 = omega_c w-/(b - w-^2);
    for b < a, kappa1 = omega_c w+/(w+^2 - b), kappa2 = (a - w-^2)/(omega_c w-).
    """
    a, b, c, q, wp2, wm2 = _mode_squares(omega_xi, omega_eta, omega_c)
    oc = np.asarray(omega_c, dtype=float)
    a, b, c, q, wp2, wm2, oc = np.broadcast_arrays(a, b, c, q, wp2, wm2, oc)
    wp, wm = np.sqrt(wp2), np.sqrt(wm2)
    zero = oc == 0.0
    if np.any(zero & (a != b)):
        raise ValueError("kappas are singular for omega_c = 0 with omega_xi != omega_eta")
    # q - c >= 0 without cancellation: (q^2 - c^2)/(q + c)
    q_minus_c = ((a - b) ** 2 + 2.0 * c * (a + b)) / np.where(q + c > 0, q + c, 1.0)
    with np.errstate(divide="ignore", invalid="ignore"):
        # b >= a branch
        k1_ge = 0.5 * (q + (b - a) + c) / (oc * wp)  # (w+^2 - a)/(omega_c w+)
        k2_ge = oc * wm / (0.5 * (q_minus_c + (b - a)))  # omega_c w- / (b - w-^2)
        # b < a branch
        k1_lt = oc * wp / (0.5 * (q + (a - b) + c))  # omega_c w+ / (w+^2 - b)
        k2_lt = 0.5 * (q_minus_c + (a - b)) / (oc * wm)  # (a - w-^2)/(omega_c w-)
    k1 = np.where(b >= a, k1_ge, k1_lt)
    k2 = np.where(b >= a, k2_ge, k2_lt)
    k1 = np.where(zero, 1.0, k1)
    k2 = np.where(zero, 1.0, k2)
    return k1[()], k2[()]


# --------------------------------------------------------------------------------------------
# Equations of motion
# --------------------------------------------------------------------------------------------


def feedback_signal(
    signal: str, xi: ArrayLike, eta: ArrayLike, xi_dot: ArrayLike, eta_dot: ArrayLike
) -> FloatArray:
    """The measured product q q' (rad^2/s): 0, xi xi', eta eta' or xi xi' + eta eta' -- the
    signal object's linearised product (nanorotor.feedback.signals)."""
    _check_signal(signal)
    return parse_signal(signal).small_angle_product(xi, eta, xi_dot, eta_dot)


def rhs(
    t: float,
    y: ArrayLike,
    omega_xi: float,
    omega_eta: float,
    omega_c: float,
    chi: float,
    R: float,
    signal: str,
) -> FloatArray:
    """Time derivative of y = (xi, eta, xi', eta') (rad, rad, rad/s, rad/s).

    Eqs. (20)-(21) and their elliptical form (Appendix C):
    xi'' = -omega_xi^2 (1 + chi R^2 q q') xi - omega_c eta',
    eta'' = -omega_eta^2 (1 + chi R^2 q q') eta + omega_c xi'.
    y may have shape (4,) or (4, ...) (a batch of independent trajectories); the result has the
    same shape. t is unused (the system is autonomous) and kept for solve_ivp.
    """
    y = np.asarray(y, dtype=float)
    xi, eta, xd, ed = y[0], y[1], y[2], y[3]
    m = 1.0 + chi * R * R * feedback_signal(signal, xi, eta, xd, ed)
    out = np.empty_like(y)
    out[0] = xd
    out[1] = ed
    out[2] = -(omega_xi * omega_xi) * m * xi - omega_c * ed
    out[3] = -(omega_eta * omega_eta) * m * eta + omega_c * xd
    return out


@dataclass(frozen=True)
class Trajectory:
    """Result of :func:`simulate`: times t (s, shape (nt,)) and states y (shape (4, ..., nt))."""

    t: FloatArray
    y: FloatArray
    nfev: int

    @property
    def xi(self) -> FloatArray:
        return self.y[0]

    @property
    def eta(self) -> FloatArray:
        return self.y[1]

    @property
    def xi_dot(self) -> FloatArray:
        return self.y[2]

    @property
    def eta_dot(self) -> FloatArray:
        return self.y[3]


def simulate(
    y0: ArrayLike,
    t_span: tuple[float, float],
    omega_xi: float,
    omega_eta: float,
    omega_c: float,
    chi: float = 0.0,
    R: float = 0.0,
    signal: str = "none",
    *,
    t_eval: ArrayLike | None = None,
    rtol: float = 1e-12,
    atol: float | None = None,
) -> Trajectory:
    """Integrate the small-angle equations (Eqs. 20-21 / App. C) with scipy's DOP853.

    y0 has shape (4,) or (4, N) (N independent trajectories integrated together, sharing the step
    size). Tolerances are tight by default: rtol = 1e-12 and an absolute tolerance of rtol times the
    state's scale (angles scaled by the largest initial amplitude, rates by that times w+), unless
    atol is given (applied to every component). Returns a :class:`Trajectory` whose y has shape
    (4, [N,] nt).
    """
    _check_signal(signal)
    y0 = np.asarray(y0, dtype=float)
    if y0.shape[0] != 4:
        raise ValueError("y0 must have shape (4,) or (4, N)")
    batch_shape = y0.shape[1:]
    wp, _ = normal_mode_frequencies(omega_xi, omega_eta, omega_c)
    wp = float(wp)
    if atol is None:
        scale = float(np.max(np.sqrt(y0[0] ** 2 + y0[1] ** 2 + (y0[2] ** 2 + y0[3] ** 2) / wp**2)))
        scale = scale if scale > 0 else 1.0
        atol_vec = np.empty_like(y0)
        atol_vec[:2] = rtol * scale
        atol_vec[2:] = rtol * scale * wp
        atol_arg: float | FloatArray = atol_vec.ravel()
    else:
        atol_arg = atol

    def f(t: float, yflat: FloatArray) -> FloatArray:
        return rhs(t, yflat.reshape(y0.shape), omega_xi, omega_eta, omega_c, chi, R, signal).ravel()

    from scipy.integrate import solve_ivp  # here: ~0.3 s to import, not needed by info

    sol = solve_ivp(
        f,
        t_span,
        y0.ravel(),
        method="DOP853",
        t_eval=None if t_eval is None else np.asarray(t_eval, dtype=float),
        rtol=rtol,
        atol=atol_arg,
    )
    if not sol.success:
        raise RuntimeError(f"solve_ivp failed: {sol.message}")
    y = sol.y.reshape((4, *batch_shape, sol.t.size))
    return Trajectory(t=sol.t, y=y, nfev=int(sol.nfev))


# --------------------------------------------------------------------------------------------
# Mode projection, conserved quantity and energy
# --------------------------------------------------------------------------------------------


def state_from_modes(
    A_plus: ArrayLike,
    A_minus: ArrayLike,
    delta_plus: ArrayLike,
    delta_minus: ArrayLike,
    omega_xi: float,
    omega_eta: float,
    omega_c: float,
    t: ArrayLike = 0.0,
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """(xi, eta, xi', eta') at time t (s) of the free motion with the given mode amplitudes (rad)
    and phases (rad): xi = A+ cos(phi+) + A- cos(phi-), eta = A+ kappa1 sin(phi+) - A- kappa2
    sin(phi-), phi_pm = w_pm t + delta_pm (Appendix C with the corrected kappa labels)."""
    wp, wm = normal_mode_frequencies(omega_xi, omega_eta, omega_c)
    k1, k2 = kappas(omega_xi, omega_eta, omega_c)
    Ap, Am = np.asarray(A_plus, dtype=float), np.asarray(A_minus, dtype=float)
    t = np.asarray(t, dtype=float)
    pp = wp * t + np.asarray(delta_plus, dtype=float)
    pm = wm * t + np.asarray(delta_minus, dtype=float)
    cp, sp, cm, sm = np.cos(pp), np.sin(pp), np.cos(pm), np.sin(pm)
    xi = Ap * cp + Am * cm
    eta = Ap * k1 * sp - Am * k2 * sm
    xi_dot = -Ap * wp * sp - Am * wm * sm
    eta_dot = Ap * k1 * wp * cp - Am * k2 * wm * cm
    return xi, eta, xi_dot, eta_dot


def mode_amplitudes(
    xi: ArrayLike,
    eta: ArrayLike,
    xi_dot: ArrayLike,
    eta_dot: ArrayLike,
    omega_xi: float,
    omega_eta: float,
    omega_c: float,
    t: ArrayLike = 0.0,
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """Project a state onto the normal modes: (A_plus, A_minus, delta_plus, delta_minus).

    Inverse of :func:`state_from_modes`: amplitudes in rad (>= 0), phases in rad such that the
    free motion through this state at time t (s) is xi = A+ cos(w+ t + d+) + A- cos(w- t + d-),
    eta = A+ kappa1 sin(w+ t + d+) - A- kappa2 sin(w- t + d-). Under feedback these are the
    osculating (instantaneous) amplitudes. With X = A cos(phi), Y = A sin(phi):
    X+ = (kappa2 w- xi + eta')/(kappa1 w+ + kappa2 w-),  X- = (kappa1 w+ xi - eta')/(same),
    Y+ = (w- eta - kappa2 xi')/(kappa2 w+ + kappa1 w-),  Y- = -(w+ eta + kappa1 xi')/(same).
    """
    wp, wm = normal_mode_frequencies(omega_xi, omega_eta, omega_c)
    k1, k2 = kappas(omega_xi, omega_eta, omega_c)
    xi, eta = np.asarray(xi, dtype=float), np.asarray(eta, dtype=float)
    xd, ed = np.asarray(xi_dot, dtype=float), np.asarray(eta_dot, dtype=float)
    d1 = k1 * wp + k2 * wm
    d2 = k2 * wp + k1 * wm
    xp = (k2 * wm * xi + ed) / d1
    xm = (k1 * wp * xi - ed) / d1
    yp = (wm * eta - k2 * xd) / d2
    ym = -(wp * eta + k1 * xd) / d2
    t = np.asarray(t, dtype=float)
    dp = np.arctan2(yp, xp) - wp * t
    dm = np.arctan2(ym, xm) - wm * t
    return np.hypot(xp, yp), np.hypot(xm, ym), dp, dm


def energy(
    xi: ArrayLike,
    eta: ArrayLike,
    xi_dot: ArrayLike,
    eta_dot: ArrayLike,
    inertia_perp: float,
    omega_xi: float,
    omega_eta: float,
) -> FloatArray:
    """E = (I_x/2)(xi'^2 + eta'^2 + omega_xi^2 xi^2 + omega_eta^2 eta^2) in J.

    The energy of the four cooled degrees of freedom in the small-angle limit (Eq. 22 with the
    elliptical frequencies); it is the small-angle form of the paper's epsilon (PHYSICS.md Sec. 2,
    k_B epsilon = E) and is exactly conserved by Eqs. (27)-(28) without feedback (the gyroscopic
    terms do no work). Under feedback dE/dt = -I_x chi R^2 q q' (omega_xi^2 xi xi' + omega_eta^2
    eta eta') exactly.
    """
    xi, eta = np.asarray(xi, dtype=float), np.asarray(eta, dtype=float)
    xd, ed = np.asarray(xi_dot, dtype=float), np.asarray(eta_dot, dtype=float)
    return (
        0.5 * inertia_perp * (xd * xd + ed * ed + omega_xi**2 * xi * xi + omega_eta**2 * eta * eta)
    )


def mode_energies(
    A_plus: ArrayLike,
    A_minus: ArrayLike,
    inertia_perp: float,
    omega_xi: float,
    omega_eta: float,
    omega_c: float,
) -> tuple[FloatArray, FloatArray]:
    """Energies (E_plus, E_minus) in J of the two modes: E_pm = (I_x/2) A_pm^2 (w_pm^2 +
    omega_eta^2 kappa_pm^2), kappa_+ = kappa1, kappa_- = kappa2. For free motion
    E = E_plus + E_minus exactly (the cross terms cancel identically)."""
    wp, wm = normal_mode_frequencies(omega_xi, omega_eta, omega_c)
    k1, k2 = kappas(omega_xi, omega_eta, omega_c)
    b = omega_eta**2
    Ap, Am = np.asarray(A_plus, dtype=float), np.asarray(A_minus, dtype=float)
    return (
        0.5 * inertia_perp * Ap**2 * (wp**2 + b * k1**2),
        0.5 * inertia_perp * Am**2 * (wm**2 + b * k2**2),
    )


def conserved_quantity(
    xi: ArrayLike, eta: ArrayLike, xi_dot: ArrayLike, eta_dot: ArrayLike, omega_c: float
) -> FloatArray:
    """L = xi eta' - eta xi' - (omega_c/2)(xi^2 + eta^2) in rad^2/s (Eq. 24).

    Conserved by Eqs. (20)-(21) for any feedback signal under linear polarisation: its derivative
    is (omega_xi^2 - omega_eta^2)(1 + chi R^2 q q') xi eta, zero when omega_xi = omega_eta. With the
    mode form (8)-(9), L = (Omega/2)(A+^2 - A-^2) exactly, so d/dt(A-^2 - A+^2) = 0.
    """
    xi, eta = np.asarray(xi, dtype=float), np.asarray(eta, dtype=float)
    xd, ed = np.asarray(xi_dot, dtype=float), np.asarray(eta_dot, dtype=float)
    return xi * ed - eta * xd - 0.5 * omega_c * (xi * xi + eta * eta)


# --------------------------------------------------------------------------------------------
# Cycle-averaged cooling powers
# --------------------------------------------------------------------------------------------


def cooling_power_linear(
    inertia_perp: float,
    omega: float,
    omega_c: float,
    chi: float,
    R: float,
    A_plus: ArrayLike,
    A_minus: ArrayLike,
    *,
    signal: str = "xi",
) -> FloatArray:
    """Cycle-averaged feedback power (W) under linear polarisation, Eq. (23):

    <P>_{xi xi'} = -(1/4) I_x omega^2 chi R^2 Omega^2 (A+ A-)^2,  Omega^2 = 4 omega^2 + omega_c^2.

    signal "eta" gives the same, "xi+eta" twice as much, "none" zero. A single mode (A+ A- = 0)
    is not cooled at all.
    """
    _check_signal(signal)
    factor = {"none": 0.0, "xi": 1.0, "eta": 1.0, "xi+eta": 2.0}[signal]
    big_omega2 = 4.0 * omega**2 + omega_c**2
    Ap, Am = np.asarray(A_plus, dtype=float), np.asarray(A_minus, dtype=float)
    return -factor * 0.25 * inertia_perp * omega**2 * chi * R**2 * big_omega2 * (Ap * Am) ** 2


@dataclass(frozen=True)
class CoolingCoefficients:
    """y_i, z_i of Eqs. (29)-(30) in W/rad^4 (all >= 0 for omega_eta >= omega_xi).

    y3p + y3m = y3 and z3p + z3m = z3 split the cross terms between the (+) and (-) modes (see
    :func:`mode_cooling_powers`).
    """

    y1: float
    y2: float
    y3: float
    z1: float
    z2: float
    z3: float
    y3p: float
    y3m: float
    z3p: float
    z3m: float


def cooling_coefficients(
    inertia_perp: float,
    omega_xi: float,
    omega_eta: float,
    omega_c: float,
    chi: float,
    R: float,
) -> CoolingCoefficients:
    """Coefficients y1..z3 of Eqs. (29)-(30), derived here (docs/small_angle.md).

    K = I_x chi R^2, a = omega_xi^2, b = omega_eta^2, c = omega_c^2:
    y1 = K w+^2 (b kappa1^2 - a)/8,  y2 = K w-^2 (a - b kappa2^2)/8,  y3 = K a (a + 3b + c)/4,
    z1 = kappa1^2 y1,                z2 = kappa2^2 y2,                z3 = K a (3a + b + c)/4.
    Mode split of the cross terms: y3p = K a (w+^2 + b)/4, y3m = K a (w-^2 + b)/4,
    z3p = K a (w+^2 + a)/4, z3m = K a (w-^2 + a)/4.
    (b kappa1^2 - a) = w+^2 (b - a)/(w+^2 - b) and (a - b kappa2^2) = w-^2 (b - a)/(b - w-^2) are
    evaluated in these cancellation-free forms.
    """
    a, b, c, _, wp2, wm2 = _mode_squares(omega_xi, omega_eta, omega_c)
    a, b, c, wp2, wm2 = (float(v) for v in (a, b, c, wp2, wm2))
    k1, k2 = (float(v) for v in kappas(omega_xi, omega_eta, omega_c))
    K = inertia_perp * chi * R**2
    if a == b:
        g1 = g2 = 0.0
    else:
        # w+^2 - b = omega_c w+ / kappa1 and b - w-^2 = omega_c w- / kappa2 (definitions of kappa)
        wp, wm, oc = np.sqrt(wp2), np.sqrt(wm2), float(omega_c)
        g1 = wp2 * (b - a) * k1 / (oc * wp)  # b kappa1^2 - a
        g2 = wm2 * (b - a) * k2 / (oc * wm)  # a - b kappa2^2
    y1 = float(K * wp2 * g1 / 8.0)
    y2 = float(K * wm2 * g2 / 8.0)
    return CoolingCoefficients(
        y1=y1,
        y2=y2,
        y3=K * a * (a + 3.0 * b + c) / 4.0,
        z1=k1**2 * y1,
        z2=k2**2 * y2,
        z3=K * a * (3.0 * a + b + c) / 4.0,
        y3p=K * a * (wp2 + b) / 4.0,
        y3m=K * a * (wm2 + b) / 4.0,
        z3p=K * a * (wp2 + a) / 4.0,
        z3m=K * a * (wm2 + a) / 4.0,
    )


def mode_cooling_powers(
    signal: str,
    inertia_perp: float,
    omega_xi: float,
    omega_eta: float,
    omega_c: float,
    chi: float,
    R: float,
    A_plus: ArrayLike,
    A_minus: ArrayLike,
) -> tuple[FloatArray, FloatArray]:
    """Cycle-averaged power (W) into each mode, (<dE+/dt>, <dE-/dt>); their sum is Eq. 29/30/C5.

    xi:  P+ =  y1 A+^4 - y3p (A+A-)^2,  P- = -y2 A-^4 - y3m (A+A-)^2
    eta: P+ = -z1 A+^4 - z3p (A+A-)^2,  P- =  z2 A-^4 - z3m (A+A-)^2
    With xi alone, the (-) mode always loses energy and the (+) mode gains once
    A-^2/A+^2 < y1/y3p; with eta alone the roles swap.
    """
    _check_signal(signal)
    co = cooling_coefficients(inertia_perp, omega_xi, omega_eta, omega_c, chi, R)
    Ap2 = np.asarray(A_plus, dtype=float) ** 2
    Am2 = np.asarray(A_minus, dtype=float) ** 2
    pp = np.zeros(np.broadcast(Ap2, Am2).shape)
    pm = np.zeros_like(pp)
    if signal in ("xi", "xi+eta"):
        pp = pp + co.y1 * Ap2**2 - co.y3p * Ap2 * Am2
        pm = pm - co.y2 * Am2**2 - co.y3m * Ap2 * Am2
    if signal in ("eta", "xi+eta"):
        pp = pp - co.z1 * Ap2**2 - co.z3p * Ap2 * Am2
        pm = pm + co.z2 * Am2**2 - co.z3m * Ap2 * Am2
    return pp, pm


def cooling_power_elliptical(
    signal: str,
    inertia_perp: float,
    omega_xi: float,
    omega_eta: float,
    omega_c: float,
    chi: float,
    R: float,
    A_plus: ArrayLike,
    A_minus: ArrayLike,
) -> FloatArray:
    """Cycle-averaged feedback power (W) for elliptical polarisation.

    "xi":     <P> =  y1 A+^4 - y2 A-^4 - y3 (A+A-)^2                    (Eq. 29)
    "eta":    <P> = -z1 A+^4 + z2 A-^4 - z3 (A+A-)^2                    (Eq. 30)
    "xi+eta": <P> = -(z1 - y1) A+^4 - (y2 - z2) A-^4 - (y3 + z3)(A+A-)^2 (Eq. C5)
    with the coefficients of :func:`cooling_coefficients` (not the paper's printed C6-C8).
    Reduces to Eq. (23) for omega_xi = omega_eta.
    """
    pp, pm = mode_cooling_powers(
        signal, inertia_perp, omega_xi, omega_eta, omega_c, chi, R, A_plus, A_minus
    )
    return pp + pm


def paper_appendix_c_combinations(
    inertia_perp: float,
    omega_xi: float,
    omega_eta: float,
    omega_c: float,
    chi: float,
    R: float,
) -> tuple[float, float, float]:
    """The paper's printed Eqs. (C6)-(C8): (z1 - y1), (y2 - z2), (y3 + z3) in W/rad^4.

    Kept only to compare with :func:`cooling_coefficients`; the tests show these disagree with a
    direct simulation (C6, C7 are twice too large; C8 uses 4 omega_xi^2 where 2 omega_xi^2 +
    2 omega_eta^2 belongs).
    """
    a, b, c, _, wp2, wm2 = _mode_squares(omega_xi, omega_eta, omega_c)
    k1, k2 = kappas(omega_xi, omega_eta, omega_c)
    K = inertia_perp * chi * R**2
    c6 = K * wp2 / 4.0 * (k1**2 - 1.0) * (b * k1**2 - a)
    c7 = K * wm2 / 4.0 * (1.0 - k2**2) * (a - b * k2**2)
    c8 = K * a / 2.0 * (4.0 * a + c)
    return float(c6), float(c7), float(c8)
