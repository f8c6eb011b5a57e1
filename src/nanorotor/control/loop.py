"""A measured feedback loop on the librations of any body: what it measures, how, and which law.

:class:`MeasuredLoop` is the loop of a config's ``[measurement]`` and linear ``[feedback]`` law
(issue 23; docs/feedback.md): per confined mode k (about lab x, y, z; nanorotor.modes) its
linear model (frequency, effective moment, gas damping, thermal + backaction torque diffusion,
imprecision), which modes the law acts on, the estimator, the law's gain (or ``None``: the
optimum at the loop's sample time) and the actuator's bound. :meth:`MeasuredLoop.kernel_arrays`
designs the estimator and gain at the kernel's step (the loop's sample time) with
nanorotor.control.linear and packs them for the compiled loop (nanorotor.integrators.loop_step).

The angles: theta = M phi, phi the small lab rotation from the principal equilibrium R0,
M = diag(|V_k|) V^-1 (V the mode vectors of nanorotor.models.rigid.libration_modes); the
torques: tau_lab = D T with D's column k = |V_k| J_lab V_k, so that theta_k'' = T_k / J_k on
the linearised modes (J_k = 1/|V_k|^2; docs/feedback.md). For a body whose modes are the lab
axes (V diagonal), theta_k is the rotation about lab axis k and T_k the torque about it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .. import constants as sc

__all__ = [
    "ACTUATORS",
    "ESTIMATORS",
    "LAWS",
    "SENSORS",
    "detector_sensor",
    "LoopMode",
    "MeasuredLoop",
    "measured_loop",
]

#: the laws of a measured loop: the linear ones (a torque) and parametric feedback on the record
#: (the modulation of nanorotor.feedback with q q' from the estimate)
LAWS = ("cold-damping", "lqg", "parametric")
#: the estimators of a measured loop (``feedback.estimator``)
ESTIMATORS = ("kalman", "bandpass")
#: what records the angles (``feedback.detector``): each mode's angle, or a detector's signal
SENSORS = ("ideal", "pbs45", "split")
#: the actuators: an ideal torque about each mode axis, or the trap polarisation's angle in the
#: transverse plane (the mode about the beam axis z only)
ACTUATORS = ("torque", "polarization")


@dataclass(frozen=True)
class LoopMode:
    """One measured mode: ``axis`` (lab x, y, z), ``frequency`` (rad/s), ``moment`` J_k
    (kg m^2), ``damping`` gamma_k (1/s, the gas), ``diffusion`` D_k = D_th + D_ba (kg^2 m^4
    s^-3, <dL^2> = 2 D dt), ``backaction`` D_ba alone, ``imprecision`` S_imp (rad^2/Hz,
    two-sided), ``in_loop`` (the law acts on it), ``gain`` (the law's damping gamma_fb in 1/s or
    control cost rho; None: the optimum)."""

    axis: str
    frequency: float
    moment: float
    damping: float
    diffusion: float
    backaction: float
    imprecision: float
    in_loop: bool
    gain: float | None
    #: the sensor records this mode (False: a detector that does not see it; no record)
    measured: bool = True

    def model(self, sample_time: float):
        """The mode's :class:`nanorotor.control.linear.ModeModel` at ``sample_time`` (s); for a
        mode without a record, with a placeholder imprecision (1 rad^2/Hz) that nothing uses
        (no estimate acts on it)."""
        from .linear import ModeModel

        return ModeModel(
            self.frequency,
            self.moment,
            self.damping,
            self.diffusion,
            self.imprecision if self.measured else 1.0,
            sample_time,
        )


@dataclass(frozen=True)
class MeasuredLoop:
    """The measured loop of a body (module docstring): ``law`` ("cold-damping" | "lqg"),
    ``estimator`` ("kalman" | "bandpass"), ``modes`` (the confined modes, lab-axis order),
    ``max_torque`` (N m, per mode), ``bandpass_width`` (1/s; None: omega_k / 10) and
    ``bandpass_center`` (rad/s; None: omega_k, one centre for every mode if given), the frames
    ``r0`` (3x3), ``free_axis`` (-1: none), ``angle_matrix`` M and ``torque_matrix`` D."""

    law: str
    estimator: str
    modes: tuple[LoopMode, ...]
    max_torque: float
    bandpass_width: float | None
    r0: tuple[tuple[float, float, float], ...]
    free_axis: int
    angle_matrix: tuple[tuple[float, float, float], ...]
    torque_matrix: tuple[tuple[float, float, float], ...]
    bandpass_center: float | None = None
    #: the torque acts this long (s) after the estimate that commands it (whole loop samples)
    delay: float = 0.0
    #: what records the angles: "ideal" (each mode's angle) or a detector ("pbs45", "split")
    sensor: str = "ideal"
    #: the detector's calibrated form (.feedback.rigid_detector.rigid_detector_form; None: ideal)
    sensor_form: tuple[float, ...] | None = None
    #: per mode x, y, z: 1/c_k for the mode the detector reads (y_k = f_k q / c_k), else 0
    sensor_gain: tuple[float, float, float] = (0.0, 0.0, 0.0)

    def delay_steps(self, sample_time: float) -> int:
        """The delay in loop samples: round(delay / dt), at least 1 for a delay > 0."""
        if self.delay <= 0:
            return 0
        return max(1, int(round(self.delay / sample_time)))

    def occupation_theory(self, mode: LoopMode, sample_time: float) -> float:
        """The linear theory's steady occupation of ``mode`` under this loop at
        ``sample_time`` (nanorotor.control.linear: steady_state, or delayed_occupation)."""
        from . import linear

        est, gain = self.design(mode, sample_time)
        d = self.delay_steps(sample_time)
        model = mode.model(sample_time)
        if d == 0 or not mode.in_loop:
            return linear.steady_state(model, est, gain).occupation
        return linear.delayed_occupation(model, est, gain, d)

    def design(self, mode: LoopMode, sample_time: float):
        """(estimator, gain L) of ``mode`` at ``sample_time`` (nanorotor.control.linear)."""
        from . import linear

        model = mode.model(sample_time)
        if not mode.measured:
            # no record and no torque: the open loop, whatever the estimator (a band-pass,
            # which needs no Riccati solution, stands for it at zero gain)
            return linear.bandpass(model), np.zeros(2)
        if self.estimator == "kalman":
            est = linear.kalman(model)
        else:
            est = linear.bandpass(model, center=self.bandpass_center, width=self.bandpass_width)
        if not mode.in_loop or self.law == "parametric":
            return est, np.zeros(2)
        if self.law == "cold-damping":
            g = mode.gain
            if g is None:
                g = linear.optimal_damping(model, self.estimator)
            return est, linear.cold_damping_gain(model, g)
        rho = mode.gain if mode.gain is not None else linear.optimal_control_cost(model)
        if self.estimator != "kalman":
            raise ValueError("feedback.law = 'lqg' needs feedback.estimator = 'kalman'")
        return est, linear.lqr_gain(model, rho)

    def kernel_arrays(
        self, sample_time: float, temperature: float, rotor=None, feedback=None
    ) -> dict[str, object]:
        """The kernel's loop fields (.integrators.rigid_kernel.RigidKernelParameters ctl_*) at
        the loop's ``sample_time`` (s, the kernel's step); a Kalman filter's prior is the
        thermal state at ``temperature`` (K): <theta^2> = k_B T/(J omega^2), <theta'^2> =
        k_B T/J, the initial states' spread. Parametric feedback on the record needs the
        ``rotor`` and its ``feedback`` (signal): q q' = theta_hat^T H rate_hat with
        H = M^-T (sum_t g_t g_t^T) M^-1, g_t the signal's gradients at R0 (Eq. R12)."""
        from ..feedback.rigid_detector import FORM_SIZE
        from ..integrators.loop_step import COEFFICIENTS, KALMAN

        coef = np.zeros((3, COEFFICIENTS))
        kal = np.zeros((3, KALMAN))
        sigma = np.zeros(3)
        omega = np.zeros(3)
        for mode in self.modes:
            if not mode.measured:  # no record: the kernel's row stays off (sigma 0)
                continue
            k = "xyz".index(mode.axis)
            est, gain = self.design(mode, sample_time)
            coef[k] = np.concatenate(
                [
                    np.ravel(est.P),
                    np.ravel(est.k),
                    np.ravel(est.F),
                    np.ravel(est.G),
                    np.ravel(est.Bu),
                    np.ravel(gain),
                ]
            )
            sigma[k] = math.sqrt(mode.imprecision / sample_time)
            omega[k] = mode.frequency
            if self.estimator == "kalman":
                A, B, Q = mode.model(sample_time).discrete()
                kT = sc.k * temperature
                kal[k] = [
                    *np.ravel(A), *np.ravel(B), Q[0, 0], Q[0, 1], Q[1, 1],
                    mode.imprecision / sample_time,
                    kT / (mode.moment * mode.frequency**2), 0.0, kT / mode.moment,
                ]  # fmt: skip
        return {
            "ctl": True,
            "ctl_r0": np.ascontiguousarray(np.ravel(self.r0), dtype=np.float64),
            "ctl_free": int(self.free_axis),
            "ctl_angle": np.ascontiguousarray(np.ravel(self.angle_matrix), dtype=np.float64),
            "ctl_torque": np.ascontiguousarray(np.ravel(self.torque_matrix), dtype=np.float64),
            "ctl_coef": coef,
            "ctl_sigma": sigma,
            "ctl_tmax": float(self.max_torque),
            "ctl_kalman": kal,
            "ctl_parametric": self.law == "parametric",
            "ctl_signal": self._signal_form(rotor, feedback),
            "ctl_omega": omega,
            "ctl_delay": self.delay_steps(sample_time),
            "ctl_sensor": np.ascontiguousarray(
                self.sensor_form if self.sensor_form is not None else np.zeros(FORM_SIZE),
                dtype=np.float64,
            ),
            "ctl_sensor_gain": np.asarray(self.sensor_gain, dtype=np.float64),
        }

    def _signal_form(self, rotor, feedback) -> np.ndarray:
        """H (9,) row-major of :meth:`kernel_arrays` (zeros unless parametric)."""
        if self.law != "parametric":
            return np.zeros(9)
        from ..models.rigid import signal_gradients

        g = signal_gradients(rotor, feedback.signal)
        Mi = np.linalg.inv(np.array(self.angle_matrix))
        return np.ascontiguousarray(np.ravel(Mi.T @ (g.T @ g) @ Mi), dtype=np.float64)


def _per_mode(value, name: str) -> tuple[float | None, float | None, float | None]:
    """One value (or None) for every mode, or one per lab axis x, y, z."""
    if value is None or isinstance(value, int | float):
        return (value, value, value)
    vals = tuple(value)
    if len(vals) != 3:
        raise ValueError(f"{name} takes one value or three (modes x, y, z), got {value!r}")
    return vals  # type: ignore[return-value]


def measured_loop(
    system,
    *,
    law: str,
    estimator: str,
    efficiency: float | None = None,
    imprecision=None,
    gain=None,
    modes: tuple[str, ...] | None = None,
    actuator: str = "torque",
    max_torque: float | None = None,
    bandpass_width: float | None = None,
    bandpass_center: float | None = None,
    delay: float = 0.0,
    sensor: str = "ideal",
) -> MeasuredLoop:
    """The :class:`MeasuredLoop` of a general ``system`` (nanorotor.rigid_system.RigidSystem).

    ``efficiency`` eta (0 < eta <= 1) sets each mode's imprecision at the quantum limit
    S_imp S_ba = hbar^2/(4 eta), S_ba = 2 D_ba (docs/feedback.md); ``imprecision`` (rad^2/Hz,
    two-sided; one value or one per mode x, y, z) gives it instead. ``gain``: the law's damping
    gamma_fb (1/s) or control cost rho, one or one per mode, None: the optimum. ``modes``: the
    lab axes the law acts on (default: every confined mode the actuator reaches and the sensor
    records). ``sensor``: "ideal" (each confined mode's angle is recorded) or a detector,
    "pbs45" or "split" (``feedback.detector``): its calibrated signal records the one mode it
    sees, with the imprecision of its photon shot noise at ``efficiency``
    (:func:`detector_sensor`). ValueError naming the key for what cannot be."""
    from ..models import rigid as rg
    from ..modes import AXES, confined, mode_basis
    from ..modes import confined_modes as system_modes
    from . import linear

    if law not in LAWS:
        raise ValueError(f"feedback.law must be one of {', '.join(LAWS)}; got {law!r}")
    if estimator not in ESTIMATORS:
        raise ValueError(
            f"feedback.law = {law!r} needs feedback.estimator = "
            f"{' or '.join(map(repr, ESTIMATORS))} (got {estimator!r})"
        )
    if delay and not (math.isfinite(delay) and delay >= 0):
        raise ValueError(f"feedback.delay must be >= 0 (s), got {delay!r}")
    if (
        delay
        and law != "parametric"
        and (gain is None or (not isinstance(gain, int | float) and None in tuple(gain)))
    ):
        raise ValueError(
            "feedback.delay: the optimal gains are those of the undelayed loop (a delayed loop "
            "can be unstable at them); give feedback.damping or control_cost as numbers"
        )
    if law == "parametric":
        if estimator != "kalman":
            raise ValueError(
                "parametric feedback on the record needs feedback.estimator = 'kalman' (its "
                f"prediction follows the applied modulation); got {estimator!r}"
            )
        modes = ()  # no torque: the modulation acts through the light
    if law == "lqg" and estimator != "kalman":
        raise ValueError(
            f"feedback.law = 'lqg' is the LQR gain on the Kalman estimate: set "
            f"feedback.estimator = 'kalman' (got {estimator!r})"
        )
    if actuator not in ACTUATORS:
        raise ValueError(
            f"feedback.actuator must be one of {', '.join(ACTUATORS)}; got {actuator!r}"
        )
    if sensor not in SENSORS:
        raise ValueError(f"feedback.detector must be one of {', '.join(SENSORS)}; got {sensor!r}")
    if sensor != "ideal" and imprecision is not None:
        raise ValueError(
            f"measurement.imprecision: with feedback.detector = {sensor!r} the detector's photon "
            "shot noise sets the imprecision; give measurement.efficiency (its detection "
            "efficiency) instead"
        )
    if (efficiency is None) == (imprecision is None):
        raise ValueError("[measurement] takes efficiency or imprecision (one of the two)")
    if efficiency is not None and not (math.isfinite(efficiency) and 0 < efficiency <= 1):
        raise ValueError(f"measurement.efficiency must be in (0, 1], got {efficiency!r}")
    rotor = system.rotor
    w, V = mode_basis(rotor)
    ok = confined(w)
    free = np.flatnonzero(~ok)
    if free.size > 1:
        raise ValueError(
            "[measurement]: this body has more than one free axis at equilibrium; only its "
            "confined librations can be measured"
        )
    R0 = rg.equilibrium_rotations(rotor)[0]
    norms = np.linalg.norm(V, axis=0)
    M = np.diag(norms) @ np.linalg.inv(V)
    reach = {"torque": AXES, "polarization": ("z",)}[actuator]
    confined_axes = tuple(AXES[k] for k in np.flatnonzero(ok))
    form, inv_c, detector_imp = None, (0.0, 0.0, 0.0), None
    recorded = confined_axes
    if sensor != "ideal":
        form, inv_c, detector_imp = detector_sensor(system, sensor, efficiency, R0, M, ok)
        recorded = tuple(AXES[k] for k in range(3) if inv_c[k] != 0.0)
    if modes is None:
        modes = tuple(a for a in recorded if a in reach)
    for a in modes:
        if a not in AXES:
            raise ValueError(f"feedback.modes names lab axes x, y, z; got {a!r}")
        if a not in confined_axes:
            raise ValueError(
                f"feedback.modes: the rotation about lab {a} is free at equilibrium (no "
                "libration to cool); confined: " + ", ".join(confined_axes)
            )
        if a not in reach:
            raise ValueError(
                f"feedback.actuator = 'polarization' rotates the trap polarisation in the "
                f"transverse plane: it exerts a torque about the beam axis z only, not about "
                f"lab {a}; use actuator = 'torque' or feedback.modes = ['z']"
            )
        if a not in recorded:
            raise ValueError(
                f"feedback.modes: the {sensor} detector does not see the rotation about lab {a} "
                f"(it records the mode about lab {recorded[0]} only); drop {a!r} from "
                "feedback.modes or use feedback.detector = 'ideal'"
            )
    imp = _per_mode(imprecision, "measurement.imprecision")
    gains = _per_mode(gain, "feedback.damping" if law == "cold-damping" else "control_cost")
    out = []
    for mode in system_modes(system):
        k = AXES.index(mode.axis)
        w_k, J_k = mode.frequency, mode.moment
        d_th = mode.thermal_rate * sc.hbar * w_k * J_k
        d_ba = mode.backaction_rate * sc.hbar * w_k * J_k
        measured = mode.axis in recorded
        if detector_imp is not None:
            s_imp = detector_imp if measured else math.inf
        elif imprecision is None:
            s_imp = linear.imprecision_at_efficiency(d_ba, efficiency)
        else:
            s_imp = float(imp[k])
            if not (math.isfinite(s_imp) and s_imp > 0):
                raise ValueError(
                    f"measurement.imprecision must be > 0 (rad^2/Hz), got {imprecision!r}"
                )
        g = gains[k]
        if g is not None and not (math.isfinite(g) and g > 0):
            key = "feedback.damping" if law == "cold-damping" else "feedback.control_cost"
            raise ValueError(f"{key} must be > 0 or 'optimal', got {gain!r}")
        out.append(
            LoopMode(
                mode.axis,
                w_k,
                J_k,
                mode.damping_rate,
                d_th + d_ba,
                d_ba,
                s_imp,
                mode.axis in modes,
                None if g is None else float(g),
                measured,
            )  # fmt: skip
        )
    J_lab = R0 @ np.diag(rotor.inertia) @ R0.T
    D = (J_lab @ V) * norms[None, :]
    tmax = math.inf if max_torque is None else float(max_torque)
    if not tmax > 0:
        raise ValueError(f"feedback.max_torque must be > 0 (N m), got {max_torque!r}")
    return MeasuredLoop(
        law,
        estimator,
        tuple(out),
        tmax,
        bandpass_width,
        tuple(map(tuple, R0)),
        int(free[0]) if free.size == 1 else -1,
        tuple(map(tuple, M)),
        tuple(map(tuple, D)),
        bandpass_center,
        float(delay),
        sensor,
        None if form is None else tuple(float(c) for c in form),
        inv_c,
    )


#: probe angle (rad) of the detector's small-angle sensitivities (symmetric differences: the
#: quadratic term cancels, the cubic one is ~1e-12 relative)
_PROBE = 1e-6
#: the largest sensitivity to another confined mode, relative to the recorded one's, that a
#: per-mode loop on one detector accepts
CROSS_SENSITIVITY = 1e-2


def detector_sensor(system, sensor: str, efficiency: float, R0, M, confined_mask):
    """(form, 1/c, S_imp) of a detector as the loop's sensor (docs/feedback.md, Eq. F26).

    ``form``: the calibrated detector signal q(R) (.feedback.rigid_detector); c_k = dq/dtheta_k
    its small-angle sensitivity to mode k (theta = M phi, phi the lab rotation from R0;
    symmetric differences), so that the record y_k = f_k q / c_k of the one mode it sees (f_k
    the nearest equilibrium's flip, for the lab tensor and so q depend only on phi) is
    theta_k + O(theta^2); ``1/c`` is that per mode (0: not recorded); S_imp the imprecision of
    its photon shot noise, hbar omega_L P_det / (eta (dP/dtheta_k)^2) with P_det the power on
    its two ports (``detection.shot_noise_imprecision``, ``rigid_detector.detected_power``).
    ValueError if it sees no confined mode, or a second one above :data:`CROSS_SENSITIVITY`."""
    from scipy.spatial.transform import Rotation

    from ..detection import shot_noise_imprecision
    from ..feedback.rigid_detector import detected_power, rigid_detector_form
    from ..feedback.rigid_detector import rigid_detector_signal as signal
    from ..modes import AXES

    particle, trap = system.particle, system.trap
    form = rigid_detector_form(sensor, particle=particle, trap=trap)
    Mi = np.linalg.inv(M)
    c = np.zeros(3)
    for k in range(3):
        step = _PROBE * Mi[:, k]
        Rp = Rotation.from_rotvec(step).as_matrix() @ R0
        Rm = Rotation.from_rotvec(-step).as_matrix() @ R0
        c[k] = float(signal(Rp, form)[0] - signal(Rm, form)[0]) / (2.0 * _PROBE)
    c = np.where(confined_mask, c, 0.0)
    k = int(np.argmax(np.abs(c)))
    if not abs(c[k]) > 0:
        raise ValueError(f"feedback.detector = {sensor!r} sees none of this body's librations")
    cross = [AXES[j] for j in range(3) if j != k and abs(c[j]) > CROSS_SENSITIVITY * abs(c[k])]
    if cross:
        raise ValueError(
            f"feedback.detector = {sensor!r} sees the librations about lab {AXES[k]} and "
            f"{', '.join(cross)} together (sensitivities {np.array2string(c, precision=3)}); "
            "a per-mode loop needs a sensor that records one mode: use feedback.detector = "
            "'ideal'"
        )
    slope = c[k] / form[30]  # dP/dtheta_k (W/rad): q = (P - P0) / slope_form
    power = detected_power(sensor, particle=particle, trap=trap)
    s_imp = shot_noise_imprecision(power, slope, efficiency, trap.wavelength)
    inv_c = tuple(1.0 / c[k] if j == k else 0.0 for j in range(3))
    return form, inv_c, s_imp
