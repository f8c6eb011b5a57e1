"""The linear theory of one feedback-cooled libration mode (docs/feedback.md, Eqs. F1-F24).

Pure functions, SI units, no numba. One mode of frequency omega (rad/s), effective moment J
(kg m^2) and gas damping gamma (1/s, the energy decay rate) is driven by white torque noise of
diffusion D (kg^2 m^4 s^-3, <dL^2> = 2 D dt; D = D_th + D_ba), its angle is sampled every dt
(s) with white imprecision S_imp (rad^2/Hz, two-sided), and a torque T_n = -L est_n (N m) is
held over each sample (zero-order hold). Every estimator has the one form (Eq. F11)

    est_n = P s_n + k y_n,    T_n = -L est_n,    s_(n+1) = F s_n + G y_n + Bu T_n,

which a compiled loop runs with exactly these arrays (:class:`Estimator`). The stationary
covariance of the closed loop (x, s) is one discrete Lyapunov equation (Eqs. F16, F17,
:func:`steady_state`); it gives the mode energy <E> = (J/2)(<theta'^2> + omega^2 <theta^2>) at
the sample instants and the occupation n = <E>/(hbar omega) - 1/2 (Eq. F18: the classical model
with quantum-limited noise gives symmetrised moments).

Internally the Riccati and Lyapunov equations are solved in zero-point units (theta/theta_zpf,
theta'/(omega theta_zpf)), where the covariances are O(phonons) rather than spanning 1e-10 rad^2
to 1 rad^2/s^2; every array handed back is SI.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import cached_property, lru_cache

import numpy as np
from scipy import linalg
from scipy.optimize import minimize_scalar

from .. import constants as sc

__all__ = [
    "ModeModel",
    "imprecision_at_efficiency",
    "Estimator",
    "kalman",
    "bandpass",
    "cold_damping_gain",
    "lqr_gain",
    "SteadyState",
    "steady_state",
    "optimal_damping",
    "optimal_control_cost",
    "occupation_minimum",
    "weak_measurement_limit",
    "cold_damping_high_q",
    "ESTIMATORS",
    "DAMPING_BRACKET",
    "CONTROL_COST_BRACKET",
]

#: the estimators :func:`optimal_damping` accepts by name
ESTIMATORS: tuple[str, ...] = ("kalman", "bandpass")

#: the search range of :func:`optimal_damping`, gamma_fb / omega (cut at the stability edge)
DAMPING_BRACKET: tuple[float, float] = (1e-6, 10.0)

#: the search range of :func:`optimal_control_cost`, rho (dimensionless)
CONTROL_COST_BRACKET: tuple[float, float] = (1e-12, 1e6)

_C = np.array([1.0, 0.0])

#: Gauss-Legendre nodes of the time average over a sample (SteadyState.energy_average)
_NODES = 8


def _check(name: str, value: float, *, zero: bool = False) -> float:
    """value as a float; ValueError naming ``name`` unless finite and > 0 (>= 0 with zero)."""
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a number, got {value!r}") from None
    ok = math.isfinite(v) and (v >= 0.0 if zero else v > 0.0)
    if not ok:
        what = "non-negative" if zero else "positive"
        raise ValueError(f"{name} must be finite and {what}, got {value!r}")
    return v


def _readonly(a) -> np.ndarray:
    out = np.array(a, dtype=float)
    out.setflags(write=False)
    return out


# --------------------------------------------------------------------------------------------
# the mode and its exact discretisation
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class ModeModel:
    """One libration mode under measurement (docs/feedback.md, Eqs. F1-F8).

    :param frequency: omega (rad/s), > 0
    :param moment: effective moment J (kg m^2), > 0 (``modes.Mode.moment``)
    :param damping: gamma (1/s), the energy decay rate of the gas, >= 0
    :param diffusion: D = D_th + D_ba (kg^2 m^4 s^-3), >= 0: white torque noise with
        <dL^2> = 2 D dt (two-sided torque PSD 2 D); D_th = J gamma k_B T_gas, D_ba = J hbar
        omega Gamma_ba
    :param imprecision: S_imp (rad^2/Hz, two-sided), > 0: the record y_n = theta(t_n) + v_n
        has var(v_n) = S_imp / dt (Eq. F5)
    :param sample_time: dt (s), > 0: the loop's sample and hold interval
    """

    frequency: float
    moment: float
    damping: float
    diffusion: float
    imprecision: float
    sample_time: float

    def __post_init__(self) -> None:
        for name in ("frequency", "moment", "imprecision", "sample_time"):
            object.__setattr__(self, name, _check(name, getattr(self, name)))
        for name in ("damping", "diffusion"):
            object.__setattr__(self, name, _check(name, getattr(self, name), zero=True))

    @classmethod
    def quantum_limited(
        cls,
        frequency: float,
        moment: float,
        damping: float,
        gas_temperature: float,
        backaction_rate: float,
        efficiency: float,
        sample_time: float,
    ) -> ModeModel:
        """The mode with D = J gamma k_B T_gas + J hbar omega Gamma_ba (Eq. F2) and the record
        at the quantum limit of efficiency eta (Eq. F6, :func:`imprecision_at_efficiency`).

        :param gas_temperature: T_gas (K), >= 0
        :param backaction_rate: Gamma_ba (phonons/s), > 0
        :param efficiency: eta, 0 < eta <= 1
        """
        J = _check("moment", moment)
        w = _check("frequency", frequency)
        g = _check("damping", damping, zero=True)
        T = _check("gas_temperature", gas_temperature, zero=True)
        d_ba = J * sc.hbar * w * _check("backaction_rate", backaction_rate)
        return cls(
            frequency=w,
            moment=J,
            damping=g,
            diffusion=J * g * sc.k * T + d_ba,
            imprecision=imprecision_at_efficiency(d_ba, efficiency),
            sample_time=sample_time,
        )

    @property
    def theta_zpf(self) -> float:
        """theta_zpf = sqrt(hbar / (2 J omega)) (rad) (docs/modes.md Eq. M2)."""
        return math.sqrt(sc.hbar / (2.0 * self.moment * self.frequency))

    @property
    def measurement_rate(self) -> float:
        """Gamma_meas = theta_zpf^2 / (4 S_imp) (phonons/s) (Eq. F7); eta Gamma_ba at the
        quantum limit (Eq. F8)."""
        return self.theta_zpf**2 / (4.0 * self.imprecision)

    @property
    def heating_rate(self) -> float:
        """Gamma_tot = D / (J hbar omega) (phonons/s) (Eq. F3): the heating of the mode by all
        its torque noise, gas and backaction."""
        return self.diffusion / (self.moment * sc.hbar * self.frequency)

    @property
    def record_variance(self) -> float:
        """R = S_imp / dt (rad^2): the variance of one sample's imprecision v_n (Eq. F5)."""
        return self.imprecision / self.sample_time

    @cached_property
    def _unit(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """:func:`_unit_discrete` over one sample (cached; the mode is frozen)."""
        return tuple(map(_readonly, _unit_discrete(self.frequency, self.damping, self.sample_time)))

    @cached_property
    def _substeps(self) -> tuple[np.ndarray, tuple[tuple[np.ndarray, ...], ...]]:
        """Gauss-Legendre weights (summing to 1) and (A(tau), B(tau), Q(tau)) (SI, as
        :meth:`discrete`) at the nodes tau_j of (0, dt): the propagation over part of a sample,
        for the time average of the energy over a sample."""
        t, wts = np.polynomial.legendre.leggauss(_NODES)
        dt = self.sample_time
        mats = tuple(
            self._si(*_unit_discrete(self.frequency, self.damping, 0.5 * dt * (1.0 + tj)))
            for tj in t
        )
        return 0.5 * wts, mats

    def discrete(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(A_d (2x2), B_d (2,), Q_d (2x2)) of x_(n+1) = A_d x_n + B_d T_n + w_n, cov(w_n) =
        Q_d, for x = (theta (rad), theta' (rad/s)) and T (N m) held over the sample (Eqs. F9,
        F10): A_d = expm(A_c dt), B_d = int_0^dt expm(A_c s) ds (0, 1/J), Q_d = int_0^dt
        expm(A_c s) diag(0, 2 D/J^2) expm(A_c s)^T ds (Van Loan: one expm of a 4x4 block)."""
        return self._si(*self._unit)

    def _si(self, A: np.ndarray, b: np.ndarray, q1: np.ndarray):
        """(A_d, B_d, Q_d) in SI from :func:`_unit_discrete`'s (A, b, Q1)."""
        w, J = self.frequency, self.moment
        s = np.array([1.0, w])  # x = diag(1, omega) u
        A_d = A * s[:, None] / s[None, :]
        B_d = s * b / (J * w)
        Q_d = (2.0 * self.diffusion / (J * w) ** 2) * q1 * np.outer(s, s)
        return A_d, B_d, Q_d

    # zero-point units: x~ = (theta/theta_zpf, theta'/(omega theta_zpf)), T~ = T/(J omega^2
    # theta_zpf), y~ = y/theta_zpf

    def _x_scale(self) -> np.ndarray:
        """diag of x = X x~ (rad, rad/s)."""
        z = self.theta_zpf
        return np.array([z, self.frequency * z])

    def _torque_scale(self) -> float:
        """T = tau0 T~: J omega^2 theta_zpf (N m)."""
        return self.moment * self.frequency**2 * self.theta_zpf

    def _zpf_discrete(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
        """(A~, B~, Q~, R~) in zero-point units: x~_(n+1) = A~ x~ + B~ T~ + w~, var(v~) = R~."""
        A, b, q1 = self._unit
        w, J, z = self.frequency, self.moment, self.theta_zpf
        B = b * w  # T/(J omega) = T~ omega theta_zpf, divided by theta_zpf
        Q = (2.0 * self.diffusion / (J * w * z) ** 2) * q1
        return A, B, Q, self.record_variance / z**2


def _unit_discrete(w: float, gamma: float, dt: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(A, b, Q1) over a time dt in u = (theta, theta'/omega): u(t + dt) = A u + b T/(J omega) +
    w with cov(w) = (2 D/(J omega)^2) Q1 for a torque T held over dt (Eqs. F9, F10; the
    exponentials are taken in the dimensionless time omega t)."""
    h = w * dt
    a = np.array([[0.0, 1.0], [-1.0, -gamma / w]])  # A_c/omega in u
    # B: expm([[a, e2], [0, 0]] h) = [[A, int_0^h e^(a s) ds e2], [0, 1]]
    m3 = np.zeros((3, 3))
    m3[:2, :2] = a * h
    m3[1, 2] = h
    e3 = linalg.expm(m3)
    A = e3[:2, :2]
    b = e3[:2, 2] / w  # int_0^dt e^(A_c s) ds e2 in u, time back in s
    # Van Loan: expm([[-a, E], [0, a^T]] h) = [[., M12], [0, M22]], Q = M22^T M12
    m4 = np.zeros((4, 4))
    m4[:2, :2] = -a * h
    m4[1, 3] = h  # E = e2 e2^T (unit diffusion, scaled by the caller)
    m4[2:, 2:] = a.T * h
    e4 = linalg.expm(m4)
    q1 = e4[2:, 2:].T @ e4[:2, 2:] / w  # int_0^dt e^(A_c s) E e^(A_c^T s) ds in u
    return A, b, 0.5 * (q1 + q1.T)


def imprecision_at_efficiency(backaction_diffusion: float, efficiency: float) -> float:
    """S_imp = hbar^2 / (4 eta S_ba), S_ba = 2 D_ba (rad^2/Hz): the imprecision of a record at
    the quantum limit S_imp S_ba = hbar^2/(4 eta) (Eq. F6).

    :param backaction_diffusion: D_ba (kg^2 m^4 s^-3), > 0: the backaction part of D
    :param efficiency: eta, 0 < eta <= 1 (the fraction of the scattered information recorded)
    """
    d = _check("backaction_diffusion", backaction_diffusion)
    try:
        eta = float(efficiency)
    except (TypeError, ValueError):
        raise ValueError(f"efficiency must be a number in (0, 1], got {efficiency!r}") from None
    if not (0.0 < eta <= 1.0):
        raise ValueError(f"efficiency must be in (0, 1], got {efficiency!r}")
    return sc.hbar**2 / (4.0 * eta * 2.0 * d)


# --------------------------------------------------------------------------------------------
# estimators in the one form (Eq. F11)
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class Estimator:
    """A linear estimator in the one form of Eq. (F11), arrays SI and read-only:
    est_n = P s_n + k y_n (est = (theta_hat (rad), theta'_hat (rad/s)), y in rad),
    s_(n+1) = F s_n + G y_n + Bu T_n (T in N m).

    :param name: a label: ``"kalman"`` and ``"bandpass"`` for the two built here (any
        estimator in this form runs, e.g. a finite difference, docs/feedback.md)
    :param P: (2x2) estimate per state
    :param k: (2,) estimate per sample y_n
    :param F: (2x2) state transition
    :param G: (2,) state per sample
    :param Bu: (2,) state per torque
    :param predicted_covariance: Kalman only, Sigma_minus = cov(x_n - x_hat(n|n-1)) (SI,
        Eq. F12); None otherwise
    :param filtered_covariance: Kalman only, Sigma = (I - K C) Sigma_minus = cov(x_n - est_n)
        (SI, Eq. F12); None otherwise
    """

    name: str
    P: np.ndarray
    k: np.ndarray
    F: np.ndarray
    G: np.ndarray
    Bu: np.ndarray
    predicted_covariance: np.ndarray | None = field(default=None, repr=False)
    filtered_covariance: np.ndarray | None = field(default=None, repr=False)

    def __post_init__(self) -> None:
        shapes = {"P": (2, 2), "k": (2,), "F": (2, 2), "G": (2,), "Bu": (2,)}
        for key, shape in shapes.items():
            a = _readonly(getattr(self, key))
            if a.shape != shape or not np.all(np.isfinite(a)):
                raise ValueError(f"Estimator.{key} must be a finite array of shape {shape}")
            object.__setattr__(self, key, a)
        for key in ("predicted_covariance", "filtered_covariance"):
            if getattr(self, key) is not None:
                object.__setattr__(self, key, _readonly(getattr(self, key)))


@lru_cache(maxsize=256)
def kalman(mode: ModeModel) -> Estimator:
    """The stationary Kalman filter in current-estimate form (Eq. F12): Sigma_minus from
    solve_discrete_are(A_d^T, C^T, Q_d, R), R = S_imp/dt, K = Sigma_minus C^T/(C Sigma_minus
    C^T + R); s_n = x_hat(n|n-1), P = I - K C, k = K, F = A_d (I - K C), G = A_d K, Bu = B_d.
    The filtered covariance is Sigma = (I - K C) Sigma_minus. Memoised per mode (the mode and
    the estimator are frozen)."""
    A, _, Q, R = mode._zpf_discrete()
    S = linalg.solve_discrete_are(A.T, _C[:, None], Q, np.array([[R]]))
    S = 0.5 * (S + S.T)
    X = mode._x_scale()
    sigma_minus = S * np.outer(X, X)  # SI
    A_d, B_d, _ = mode.discrete()
    K = sigma_minus[:, 0] / (sigma_minus[0, 0] + mode.record_variance)
    IKC = np.eye(2) - np.outer(K, _C)
    sigma = IKC @ sigma_minus
    return Estimator(
        name="kalman",
        P=IKC,
        k=K,
        F=A_d @ IKC,
        G=A_d @ K,
        Bu=B_d,
        predicted_covariance=sigma_minus,
        filtered_covariance=0.5 * (sigma + sigma.T),
    )


def bandpass(mode: ModeModel, center: float | None = None, width: float | None = None) -> Estimator:
    """The analog lab loop (Eq. F13): z'' + Delta z' + omega_c^2 z = Delta y, s = (z (rad s),
    z' (rad)), y held over a sample (exact ZOH: F, G from one expm); theta_hat = z' (unit gain
    at omega_c), theta'_hat = z'' = -omega_c^2 z - Delta z' + Delta y, i.e. P = [[0, 1],
    [-omega_c^2, -Delta]], k = (0, Delta), Bu = 0.

    :param center: omega_c (rad/s), default the mode's omega
    :param width: Delta (rad/s), default omega/10 (the full width of the pass band)
    """
    wc = mode.frequency if center is None else _check("center", center)
    d = mode.frequency / 10.0 if width is None else _check("width", width)
    h = wc * mode.sample_time
    # q = (omega_c z, z'), time in 1/omega_c: q' = [[0, 1], [-1, -d/wc]] q + (0, d/wc) y
    m3 = np.zeros((3, 3))
    m3[0, 1] = h
    m3[1, 0] = -h
    m3[1, 1] = -d / wc * h
    m3[1, 2] = d / wc * h
    e3 = linalg.expm(m3)
    s = np.array([1.0 / wc, 1.0])  # s = diag(1/omega_c, 1) q
    return Estimator(
        name="bandpass",
        P=np.array([[0.0, 1.0], [-(wc**2), -d]]),
        k=np.array([0.0, d]),
        F=e3[:2, :2] * s[:, None] / s[None, :],
        G=s * e3[:2, 2],
        Bu=np.zeros(2),
    )


# --------------------------------------------------------------------------------------------
# feedback laws T_n = -L est_n
# --------------------------------------------------------------------------------------------


def cold_damping_gain(mode: ModeModel, damping: float) -> np.ndarray:
    """L = (0, J gamma_fb) (N m s): cold damping, T = -J gamma_fb theta'_hat (Eq. F14).

    :param damping: gamma_fb (1/s), >= 0: the energy decay rate the feedback adds
    """
    return np.array([0.0, mode.moment * _check("damping", damping, zero=True)])


def lqr_gain(mode: ModeModel, control_cost: float) -> np.ndarray:
    """The discrete LQR gain L (N m, N m s) of Eq. (F15): cost sum_n (x_n^T Qx x_n + r T_n^2),
    Qx = diag(J omega^2/2, J/2) (the mode energy), r = rho/(J omega^2); X =
    solve_discrete_are(A_d, B_d, Qx, r), L = (r + B_d^T X B_d)^-1 B_d^T X A_d.

    :param control_cost: rho (dimensionless), > 0
    """
    return _lqr_gain(mode, _check("control_cost", control_cost)).copy()


@lru_cache(maxsize=1024)
def _lqr_gain(mode: ModeModel, rho: float) -> np.ndarray:
    """:func:`lqr_gain` (read-only, memoised: the searches of the optima revisit gains)."""
    A, B, _, _ = mode._zpf_discrete()
    # in zero-point units x^T Qx x = (hbar omega/4) |x~|^2, r T^2 = (hbar omega/4) 2 rho T~^2
    r = 2.0 * rho
    X = linalg.solve_discrete_are(A, B[:, None], np.eye(2), np.array([[r]]))
    X = 0.5 * (X + X.T)
    Lz = (B @ X @ A) / (r + B @ X @ B)  # T~ = -Lz x~
    return _readonly(mode._torque_scale() * Lz / mode._x_scale())


# --------------------------------------------------------------------------------------------
# the closed loop
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class SteadyState:
    """The stationary closed loop at the sample instants t_n (Eqs. F16-F19), SI.

    :param covariance: (4x4) E[z z^T] of z = (theta, theta', s_1, s_2)
    :param energy: <E> = (J/2)(<theta'^2> + omega^2 <theta^2>) (J)
    :param occupation: n = <E>/(hbar omega) - 1/2 (phonons; symmetrised, Eq. F18)
    :param error_covariance: (2x2) E[(x - est)(x - est)^T] (rad^2, rad^2/s, rad^2/s^2)
    :param torque_variance: <T_n^2> (N^2 m^2)
    :param spectral_radius: of the closed-loop transition matrix (< 1)

    ``energy_average`` and ``occupation_average`` (the time average over a sample, Eq. F19)
    are computed on first use. Built by :func:`steady_state`.
    """

    covariance: np.ndarray
    energy: float
    occupation: float
    error_covariance: np.ndarray
    torque_variance: float
    spectral_radius: float
    #: (mode, covariance of (x, xi), torque row T = N q - (L k) v, L k) for the time average
    _average_inputs: tuple = field(repr=False, default=())

    @property
    def state_covariance(self) -> np.ndarray:
        """(2x2) E[x x^T] of x = (theta, theta')."""
        return self.covariance[:2, :2]

    @cached_property
    def energy_average(self) -> float:
        """<E> averaged over the continuous time of a sample interval (J) (Eq. F19): what a
        record at arbitrary times sees; equal to ``energy`` as dt -> 0 and without feedback.
        x(t_n + tau) = A(tau) x_n + B(tau) T_n + w(tau), 8-point Gauss-Legendre in tau."""
        mode, Zq, Nq, lk = self._average_inputs
        R, J, w = mode.record_variance, mode.moment, mode.frequency
        weights, mats = mode._substeps
        avg = 0.0
        for wt, (A_t, B_t, Q_t) in zip(weights, mats, strict=True):
            Mt = np.outer(B_t, Nq)
            Mt[:, :2] += A_t
            Y = Mt @ Zq @ Mt.T + Q_t + R * lk**2 * np.outer(B_t, B_t)
            avg += wt * 0.5 * J * (Y[1, 1] + w**2 * Y[0, 0])
        return float(avg)

    @property
    def occupation_average(self) -> float:
        """energy_average/(hbar omega) - 1/2 (phonons)."""
        w = self._average_inputs[0].frequency
        return self.energy_average / (sc.hbar * w) - 0.5


def _closed_loop(
    mode: ModeModel, est: Estimator, L: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(A_cl (4x4), Q_cl (4x4), b_v (4,)) of z_(n+1) = A_cl z_n + (w_n, 0) + b_v v_n (Eq. F16)."""
    A_d, B_d, Q_d = mode.discrete()
    P, k, F, G, Bu = est.P, est.k, est.F, est.G, est.Bu
    lk = float(L @ k)
    lp = L @ P
    Acl = np.block(
        [
            [A_d - lk * np.outer(B_d, _C), -np.outer(B_d, lp)],
            [np.outer(G, _C) - lk * np.outer(Bu, _C), F - np.outer(Bu, lp)],
        ]
    )
    Qcl = np.zeros((4, 4))
    Qcl[:2, :2] = Q_d
    bv = np.concatenate([-lk * B_d, G - lk * Bu])
    return Acl, Qcl, bv


def _state_scale(mode: ModeModel, est: Estimator) -> np.ndarray:
    """diag of z = D z~ with z~ in zero-point units: x by theta_zpf (omega theta_zpf), each
    component of s by the size of the estimate it makes (1 / |X^-1 P e_j|)."""
    X = mode._x_scale()
    cols = np.linalg.norm(est.P / X[:, None], axis=0)
    s = np.where(cols > 0, 1.0 / np.where(cols > 0, cols, 1.0), 1.0)
    return np.concatenate([X, s])


def _lyapunov(A: np.ndarray, Q: np.ndarray) -> np.ndarray:
    """Z = A Z A^T + Q (scipy's solve_discrete_lyapunov), with one step of refinement."""
    Z = linalg.solve_discrete_lyapunov(A, Q)
    Z = 0.5 * (Z + Z.T)
    res = Q + A @ Z @ A.T - Z
    dZ = linalg.solve_discrete_lyapunov(A, 0.5 * (res + res.T))
    Z = Z + 0.5 * (dZ + dZ.T)
    return Z


def steady_state(mode: ModeModel, estimator: Estimator, gain: np.ndarray) -> SteadyState:
    """The stationary covariance of the closed loop z = (x, s) (Eqs. F16-F19): T_n = -L(P s_n
    + k (C x_n + v_n)),

        x' = (A_d - B_d L k C) x - B_d L P s + w - B_d L k v
        s' = (G C - Bu L k C) x + (F - Bu L P) s + (G - Bu L k) v,

    Z = A_cl Z A_cl^T + Q_cl (discrete Lyapunov). Moments at the sample instants t_n.

    :param estimator: an :class:`Estimator` (:func:`kalman`, :func:`bandpass`)
    :param gain: L (2,) (N m, N m s): :func:`cold_damping_gain`, :func:`lqr_gain`, or zeros
    :raises ValueError: if the loop is unstable at these gains (spectral radius >= 1)
    """
    L = np.asarray(gain, dtype=float)
    if L.shape != (2,) or not np.all(np.isfinite(L)):
        raise ValueError(f"gain must be a finite array of shape (2,), got {gain!r}")
    Acl, Qcl, bv = _closed_loop(mode, estimator, L)
    rho = float(np.max(np.abs(np.linalg.eigvals(Acl))))
    if not rho < 1.0:
        raise ValueError(
            f"the closed loop is unstable at these gains: spectral radius {rho:.9g} >= 1 "
            f"(gain {L.tolist()}, estimator {estimator.name!r})"
        )
    R = mode.record_variance
    P, k = estimator.P, estimator.k
    lk = float(L @ k)
    X = mode._x_scale()
    D = _state_scale(mode, estimator)
    Az = Acl * D[None, :] / D[:, None]  # zero-point units
    Qz = (Qcl + R * np.outer(bv, bv)) / np.outer(D, D)
    # solve in q = (x, xi), xi = (I - k C) x - P s (x - est = xi - k v): the error is then a
    # block of the solution, not a difference of the large moments of x and s (a 1e-7
    # cancellation for a Kalman filter without feedback)
    M = np.hstack([np.eye(2) - np.outer(k, _C), -P])
    Ts = np.vstack([np.eye(2, 4), M * D[None, :] / X[:, None]])
    if np.linalg.cond(Ts) < 1e8:
        Ti = np.linalg.inv(Ts)
        Zq = _lyapunov(Ts @ Az @ Ti, Ts @ Qz @ Ts.T)
        Z = (Ti @ Zq @ Ti.T) * np.outer(D, D)
        Xq = np.concatenate([X, X])
        Zq = Zq * np.outer(Xq, Xq)
    else:  # P singular: solve in (x, s) itself
        Z = _lyapunov(Az, Qz) * np.outer(D, D)
        Tm = np.vstack([np.eye(2, 4), M])
        Zq = Tm @ Z @ Tm.T
    Nq = -np.concatenate([L, -L])  # T = -L (x - xi) - (L k) v
    Z = 0.5 * (Z + Z.T)
    Zq = 0.5 * (Zq + Zq.T)
    J, w = mode.moment, mode.frequency
    energy = 0.5 * J * (Zq[1, 1] + w**2 * Zq[0, 0])
    err = Zq[2:, 2:] + R * np.outer(k, k)
    torque = float(Nq @ Zq @ Nq + R * lk**2)
    return SteadyState(
        covariance=_readonly(Z),
        energy=float(energy),
        occupation=float(energy / (sc.hbar * w) - 0.5),
        error_covariance=_readonly(0.5 * (err + err.T)),
        torque_variance=torque,
        spectral_radius=rho,
        _average_inputs=(mode, _readonly(Zq), _readonly(Nq), lk),
    )


# --------------------------------------------------------------------------------------------
# optima and limits
# --------------------------------------------------------------------------------------------


def _occupation_or_inf(mode: ModeModel, est: Estimator, L: np.ndarray) -> float:
    try:
        return steady_state(mode, est, L).occupation
    except (ValueError, np.linalg.LinAlgError):
        return math.inf


def _grid_then_bounded(f, lo: float, hi: float, points: int, what: str) -> float:
    """argmin of f over [lo, hi] (log-variables): a grid, then a bounded Brent search between
    the best grid point's neighbours. ValueError naming ``what`` if no gain is stable."""
    xs = np.linspace(lo, hi, points)
    fs = np.array([f(x) for x in xs])
    if not np.any(np.isfinite(fs)):
        raise ValueError(f"{what}: the closed loop is unstable at every gain of the search range")
    i = int(np.argmin(fs))
    a, b = xs[max(i - 1, 0)], xs[min(i + 1, points - 1)]
    res = minimize_scalar(f, bounds=(a, b), method="bounded", options={"xatol": 1e-6})
    return float(res.x) if res.fun <= fs[i] else float(xs[i])


@lru_cache(maxsize=256)
def optimal_damping(mode: ModeModel, estimator_name: str = "kalman") -> float:
    """gamma_fb (1/s) minimising the occupation n under cold damping with the named estimator
    (``"kalman"`` or ``"bandpass"`` at its defaults): a log grid over gamma_fb/omega in
    :data:`DAMPING_BRACKET` (unstable gains count as n = inf, so the search stays inside the
    stable region), then a bounded scalar search on log gamma_fb between the best grid point's
    neighbours (docs/feedback.md, Eqs. F21, F23). Memoised per (mode, estimator_name): the
    mode is frozen."""
    if estimator_name not in ESTIMATORS:
        raise ValueError(f"estimator_name must be one of {ESTIMATORS}, got {estimator_name!r}")
    est = kalman(mode) if estimator_name == "kalman" else bandpass(mode)
    w = mode.frequency

    def f(x: float) -> float:
        return _occupation_or_inf(mode, est, cold_damping_gain(mode, math.exp(x)))

    lo, hi = (math.log(b * w) for b in DAMPING_BRACKET)
    what = f"cold damping on the {estimator_name!r} estimate (DAMPING_BRACKET {DAMPING_BRACKET})"
    return math.exp(_grid_then_bounded(f, lo, hi, 57, what))


@lru_cache(maxsize=256)
def optimal_control_cost(mode: ModeModel, rtol: float = 1e-6) -> float:
    """rho for LQG (Kalman estimate, :func:`lqr_gain`) at the minimum occupation (Eq. F24):
    the largest rho in :data:`CONTROL_COST_BRACKET` whose n + 1/2 is within ``rtol``
    (relative) of the least n + 1/2 over the bracket.

    n(rho) never rises as rho falls (LQG at each rho is the optimal controller of its own cost,
    so the sampled energy can only fall as the torque gets cheaper; docs/feedback.md), and it
    converges as rho -> 0: the minimiser is rho -> 0+, a plateau rather than a point. The
    largest rho on the plateau is the cheapest control that reaches it. Found by a log grid
    (two decades), a bounded scalar search on log rho about the best grid point where that is
    inside the bracket, then a bisection on log rho for the plateau's edge. Memoised per
    (mode, rtol).

    :param rtol: the plateau's width in n + 1/2 (relative), > 0
    """
    tol = _check("rtol", rtol)
    est = kalman(mode)

    def f(x: float) -> float:
        try:
            L = lqr_gain(mode, math.exp(x))
        except (ValueError, np.linalg.LinAlgError):
            return math.inf
        return _occupation_or_inf(mode, est, L)

    lo, hi = (math.log(b) for b in CONTROL_COST_BRACKET)
    xs = np.linspace(lo, hi, 10)
    fs = np.array([f(x) for x in xs])
    if not np.any(np.isfinite(fs)):
        raise ValueError("no stable LQG gain in CONTROL_COST_BRACKET")
    i = int(np.argmin(fs))
    best = float(fs[i])
    if 0 < i < xs.size - 1:  # an interior minimum (not the plateau at small rho)
        res = minimize_scalar(
            f, bounds=(xs[i - 1], xs[i + 1]), method="bounded", options={"xatol": 1e-3}
        )
        if res.fun < best:
            best = float(res.fun)
            if not np.any(fs <= best + tol * abs(best + 0.5)):
                return math.exp(float(res.x))  # narrower than the grid step
    target = best + tol * abs(best + 0.5)
    j = int(np.flatnonzero(fs <= target)[-1])
    if j == xs.size - 1:
        return math.exp(float(xs[j]))
    a, b = float(xs[j]), float(xs[j + 1])  # f(a) <= target < f(b)
    for _ in range(8):  # the edge to 1 % in rho
        c = 0.5 * (a + b)
        if f(c) <= target:
            a = c
        else:
            b = c
    return math.exp(a)


def occupation_minimum(mode: ModeModel) -> float:
    """The lower of the occupations (phonons) of cold damping (Kalman estimate) at
    :func:`optimal_damping` and of LQG at :func:`optimal_control_cost`, at these parameters."""
    est = kalman(mode)
    n_cd = steady_state(mode, est, cold_damping_gain(mode, optimal_damping(mode))).occupation
    n_lqg = steady_state(mode, est, lqr_gain(mode, optimal_control_cost(mode))).occupation
    return min(n_cd, n_lqg)


def weak_measurement_limit(mode: ModeModel) -> float:
    """n = (sqrt(Gamma_tot/Gamma_meas) - 1)/2 (phonons) (Eq. F22): the occupation of the
    conditional state of a high-Q mode measured at Gamma_meas << omega, which cold damping at
    its optimum gamma_fb = 4 sqrt(Gamma_tot Gamma_meas) reaches with an ideal derivative
    (Eq. F21); 0 at eta = 1 without gas."""
    return 0.5 * (math.sqrt(mode.heating_rate / mode.measurement_rate) - 1.0)


def cold_damping_high_q(mode: ModeModel, damping: float) -> float:
    """n = (Gamma_tot + gamma_fb^2/(16 Gamma_meas))/(gamma + gamma_fb) - 1/2 (phonons)
    (Eq. F20): cold damping with an ideal derivative of the record in the high-Q limit
    gamma, gamma_fb << omega; Gamma_tot/gamma_fb + gamma_fb/(16 Gamma_meas) - 1/2 for
    gamma << gamma_fb.

    :param damping: gamma_fb (1/s), >= 0
    """
    g = _check("damping", damping, zero=True)
    heat = mode.heating_rate + g**2 / (16.0 * mode.measurement_rate)
    return heat / (mode.damping + g) - 0.5


# --------------------------------------------------------------------------------------------
# a delayed loop
# --------------------------------------------------------------------------------------------


def delayed_occupation(
    mode: ModeModel, estimator: Estimator, gain: np.ndarray, delay_steps: int
) -> float:
    """The steady occupation (phonons, Eq. F18) of the loop whose torque acts ``delay_steps``
    samples after the estimate that commands it (Eq. F25, docs/feedback.md): the command
    C_n = -L est_n enters a buffer b = (C_(n-1), ..., C_(n-d)) and the applied torque is
    U_n = C_(n-d), which the estimator's prediction uses (s' = F s + G y + Bu U). With
    z = (x, s, b):

        x' = A_d x + B_d b_d + w,   s' = G C x + F s + Bu b_d + G v,
        b_1' = -(L k) C x - L P s - (L k) v,   b_j' = b_(j-1) (j >= 2),

    and Z = A_cl Z A_cl^T + Q_cl. ``delay_steps`` = 0 is :func:`steady_state`'s occupation.
    Raises ValueError if the delayed loop is unstable."""
    d = int(delay_steps)
    if d < 0:
        raise ValueError(f"delay_steps must be >= 0, got {delay_steps!r}")
    L = np.asarray(gain, dtype=float)
    if d == 0:
        return steady_state(mode, estimator, L).occupation
    A_d, B_d, Q_d = mode.discrete()
    P, k, F, G, Bu = estimator.P, estimator.k, estimator.F, estimator.G, estimator.Bu
    lk = float(L @ k)
    n = 4 + d
    A = np.zeros((n, n))
    A[:2, :2] = A_d
    A[:2, 3 + d] = B_d
    A[2:4, :2] = np.outer(G, _C)
    A[2:4, 2:4] = F
    A[2:4, 3 + d] = Bu
    A[4, :2] = -lk * _C
    A[4, 2:4] = -(L @ P)
    for j in range(1, d):
        A[4 + j, 3 + j] = 1.0
    bv = np.zeros(n)
    bv[2:4] = G
    bv[4] = -lk
    Q = np.zeros((n, n))
    Q[:2, :2] = Q_d
    Q += mode.record_variance * np.outer(bv, bv)
    rho = float(np.max(np.abs(np.linalg.eigvals(A))))
    if not rho < 1.0:
        raise ValueError(
            f"the delayed loop is unstable at these gains: spectral radius {rho:.9g} >= 1 "
            f"(gain {L.tolist()}, delay {d} samples)"
        )
    # zero-point units for the conditioning: x by theta_zpf, s and b by their own scales
    X = mode._x_scale()
    S = _state_scale(mode, estimator)[2:]
    Tq = mode._torque_scale()
    D = np.concatenate([X, S, np.full(d, Tq)])
    Z = _lyapunov(A * D[None, :] / D[:, None], Q / np.outer(D, D)) * np.outer(D, D)
    J, w = mode.moment, mode.frequency
    energy = 0.5 * J * (Z[1, 1] + w**2 * Z[0, 0])
    return float(energy / (sc.hbar * w) - 0.5)
