"""The fast route of a general rigid body: the compiled splitting kernel (.rigid_kernel).

    integrate_rigid_fast(rotor, feedback, q0, pi0, times, *, steps_per_period=None,
                         temperature=300.0, workers=None, rng_state=None, noise=None,
                         integrator=None, kinetic=None, max_rate=None)
        -> (q (N, S, 4), pi (N, S, 3))

Same composition table (nanorotor.integrators.compositions, default blanes-moan-6) and step rule
(.step_rule: steps per period from the feedback depth) as the symmetric top, with the period of
the fastest small-angle libration, and besides it the rate rule (.step_rule, issue 22): at most
RATE_STEP rad of rotation per step at the ensemble's rotation-rate bound
(:func:`rigid_rate_bound`). The drift (free rigid body) is split as in .rigid_flows; the
named kinetic splittings are :data:`KINETIC_SPLITTINGS` and :data:`BALANCED`, the default
(:func:`drift_plan`; measured in docs/integrator.md). As in the symmetric top's kernel, chi(t) is
evaluated at the start of each step (a breakpoint within 1e-6 dt after a step start counts as at
it). The lab's loop -- detection noise, feedback delay, the unclipped modulation -- as in the
symmetric top's kernel (.rigid_kernel, docs/rigid_body.md); not yet here: detector signals.
"""

from __future__ import annotations

import math

import numpy as np

from .. import constants as sc
from ..feedback.rigid_detector import FORM_SIZE
from ..models.rigid import (
    RIGID_TERMS,
    RigidFeedback,
    RigidRotor,
    lab_inertia,
    libration_modes,
    normalize_quaternion,
)
from ..noise.rigid_noise import RigidNoise, rigid_ou_parameters, rigid_shot_parameters
from .com_step import COM_SIZE
from .compositions import Composition, composition
from .step_rule import (
    RATE_STEP_EXACT,
    RATE_STEP_SPLIT,
    choose_step,
    delay_in_steps,
    rate_bound,
    rate_limited_steps,
    steps_per_period_for,
    steps_per_period_for_delay,
    thermal_energy_bound,
)

__all__ = [
    "KINETIC_SPLITTINGS",
    "DEFAULT_KINETIC",
    "integrate_rigid_fast",
    "rigid_kernel_parameters",
    "rigid_step",
    "rigid_feedback_depth",
    "rigid_rate_bound",
    "rigid_rate_inertia",
    "thermal_dof",
    "drift_sequence",
    "drift_plan",
    "BALANCED",
    "EXACT",
]

_CBRT2 = 2.0 ** (1.0 / 3.0)
_Y4 = [1.0 / (2.0 - _CBRT2), -_CBRT2 / (2.0 - _CBRT2), 1.0 / (2.0 - _CBRT2)]

#: the kinetic splittings: (Casimir part used, Strang weights of the axis rotations)
KINETIC_SPLITTINGS: dict[str, tuple[bool, tuple[float, ...]]] = {
    # |pi|^2/(2 I_r) exactly + one Strang step A(1/2) B(1) A(1/2) of the two remaining axes
    "casimir-strang": (True, (1.0,)),
    # the same with two Strang sub-steps
    "casimir-strang-2": (True, (0.5, 0.5)),
    # the same with Yoshida's fourth-order triple jump of Strang steps
    "casimir-yoshida-4": (True, tuple(_Y4)),
    # Dullweber, Leimkuhler & McLachlan (1997): X(1/2) Y(1/2) Z(1) Y(1/2) X(1/2), no Casimir part
    "dlm": (False, (1.0,)),
}
#: Strang in every drift, the composition's largest drifts a triple jump that cancels the sum of
#: the cubes of all the step's pieces (FSAL compositions; otherwise casimir-yoshida-4)
BALANCED = "casimir-balanced"
#: the exact free rotation of the asymmetric top (.rigid_exact: Jacobi elliptic functions and the
#: rotation about the fixed lab angular momentum), no splitting of T
EXACT = "exact"
DEFAULT_KINETIC = BALANCED


def drift_sequence(
    rotor: RigidRotor, kinetic: str | None = None, *, weights: tuple[float, ...] | None = None
) -> tuple[float, np.ndarray, np.ndarray]:
    """(1/I_r, axes, half-angle coefficients) of one drift's splitting (the same in every
    drift; None and casimir-balanced give casimir-yoshida-4's, see :func:`drift_plan`): the
    Casimir rotation |pi|^2/(2 I_r) (1/I_r = 0 without it) and the axis rotations, each
    b = coef pi_axis tau.

    The reference axis r is the one with the middle 1/I (the remainder coefficients c_k =
    1/I_k - 1/I_r are then smallest and of opposite sign); for two equal moments it is one of
    the pair, so one axis rotation is left and the drift is exact. The outer axis (half weights)
    is the one with the smaller |c|."""
    name = "casimir-yoshida-4" if kinetic in (None, BALANCED) else kinetic
    if name not in KINETIC_SPLITTINGS:
        raise ValueError(
            f"kinetic must be one of {', '.join(KINETIC_SPLITTINGS)}, {BALANCED}, {EXACT}; "
            f"got {kinetic!r}"
        )
    casimir, named = KINETIC_SPLITTINGS[name]
    weights = named if weights is None else weights
    inv = 1.0 / rotor.inertia
    if casimir:
        order = np.argsort(inv, kind="stable")
        r = int(order[1])  # with two equal moments one of the pair: one axis term is left
        inv_r = float(inv[r])
        others = [k for k in range(3) if k != r]
        coef = {k: float(inv[k] - inv_r) for k in others}
        live = [k for k in others if coef[k] != 0.0]
        if len(live) <= 1:
            axes = live
            ws = [1.0] * len(live)
        else:
            outer, inner = sorted(live, key=lambda k: abs(coef[k]))
            axes, ws = [], []
            for w in weights:  # A(w/2) B(w) A(w/2), adjacent A's merged
                if axes and axes[-1] == outer:
                    ws[-1] += 0.5 * w
                else:
                    axes.append(outer)
                    ws.append(0.5 * w)
                axes += [inner, outer]
                ws += [w, 0.5 * w]
        cf = [0.5 * w * coef[k] for k, w in zip(axes, ws, strict=True)]
        return inv_r, np.array(axes, dtype=np.int64), np.array(cf)
    axes = [0, 1, 2, 1, 0]
    ws = [0.5, 0.5, 1.0, 0.5, 0.5]
    cf = [0.5 * w * inv[k] for k, w in zip(axes, ws, strict=True)]
    return 0.0, np.array(axes, dtype=np.int64), np.array(cf)


def _triple_jump(r: float) -> tuple[float, float, float]:
    """(w1, w2, w1), 2 w1 + w2 = 1, with 2 w1^3 + w2^3 = r (Yoshida's for r = 0)."""
    roots = np.roots([-6.0, 12.0, -6.0, 1.0 - r])
    real = roots[np.abs(roots.imag) < 1e-9].real
    w1 = float(real[np.argmin(np.abs(real - 1.0 / (2.0 - _CBRT2)))])
    return (w1, 1.0 - 2.0 * w1, w1)


def drift_plan(
    rotor: RigidRotor, kinetic: str | None, method: Composition
) -> tuple[float, np.ndarray, np.ndarray, np.ndarray]:
    """(1/I_r, axes (drifts, K), coefficients (drifts, K), lengths (drifts,)): the axis
    rotations of each drift of the composition (row i: drift weight method.drift[i]).

    Named splittings use the same sequence in every drift. ``casimir-balanced``: one Strang step
    A(1/2) B(1) A(1/2) of the remainder in each drift, except the drifts of largest |weight|,
    which get a triple jump (w1, w2, w1) chosen so that the sum of the cubes of all Strang pieces
    of a step vanishes: the O(h^3) error of the remainder splitting (tau^3 E3 per piece, added
    up at leading order) then cancels over the step, and the method stays symmetric (O(h^5)
    next), at fewer rotations than a triple jump in every drift. Needs an FSAL composition (no
    merged drifts); otherwise casimir-yoshida-4 is used. ``exact``: no axis rotations (the kernel
    applies .rigid_exact.free_rotation in each drift; 1/I_r = 0)."""
    a = np.array(method.drift)
    name = DEFAULT_KINETIC if kinetic is None else kinetic
    if name == EXACT:
        return (
            0.0,
            np.zeros((a.size, 1), dtype=np.int64),
            np.zeros((a.size, 1)),
            np.zeros(a.size, dtype=np.int64),
        )
    rows: list[tuple[np.ndarray, np.ndarray]] = []
    if name == BALANCED and method.fsal:
        inv_r, axes, cf = drift_sequence(rotor, "casimir-strang")
        big = np.abs(a) >= np.max(np.abs(a)) * (1.0 - 1e-12)
        small3 = float(np.sum(a[~big] ** 3))
        r = -small3 / float(np.sum(a[big] ** 3))
        tj = _triple_jump(r)
        for i in range(a.size):
            if big[i]:
                rows.append(drift_sequence(rotor, "casimir-strang", weights=tj)[1:])
            else:
                rows.append((axes, cf))
    else:
        if name == BALANCED:
            name = "casimir-yoshida-4"
        inv_r, axes, cf = drift_sequence(rotor, name)
        rows = [(axes, cf)] * a.size
    K = max(1, max(ax.size for ax, _ in rows))
    A = np.zeros((a.size, K), dtype=np.int64)
    C = np.zeros((a.size, K))
    L = np.zeros(a.size, dtype=np.int64)
    for i, (ax, c) in enumerate(rows):
        A[i, : ax.size] = ax
        C[i, : ax.size] = c
        L[i] = ax.size
    return inv_r, A, C, L


def rigid_feedback_depth(
    rotor: RigidRotor, feedback: RigidFeedback | None, temperature: float
) -> float:
    """chi_max R_f^2 k_B T / (J_k omega_k), the largest over the confined small-angle modes k
    (J_k the lab moment about the mode's axis): the modulation depth for thermal states at
    ``temperature``, as step_rule.feedback_depth for the symmetric top (0 without feedback)."""
    if feedback is None or not feedback.active:
        return 0.0
    chi_max = float(np.max(feedback.strength_table()[1]))
    w, _ = libration_modes(rotor)
    J = np.diag(lab_inertia(rotor))
    wmax = float(np.max(w))
    ok = w > 1e-3 * wmax
    return float(
        chi_max * rotor.feedback_length**2 * sc.k * temperature * np.max(1.0 / (J[ok] * w[ok]))
    )


def rigid_rate_inertia(rotor: RigidRotor) -> float:
    """The smallest moment (kg m^2) about which a rotation moves the body's axes: the smallest
    moment, or for a body with two equal moments the pair's (its spin about the symmetry axis is
    solved exactly by the drift and moves no polarizability axis)."""
    m = np.asarray(rotor.inertia, dtype=float)
    s = rotor.symmetry_axis
    return float(np.min(np.delete(m, s)) if s is not None else np.min(m))


def thermal_dof(rotor: RigidRotor) -> int:
    """Quadratic degrees of freedom of eps at small angles: the kinetic ones (3; 2 for a
    symmetric top, whose spin eps leaves out) and one per confined libration mode."""
    w = np.asarray(libration_modes(rotor)[0])
    confined = int(np.sum(w > 1e-3 * np.max(w)))
    return (3 if rotor.symmetry_axis is None else 2) + confined


def rigid_rate_bound(
    rotor: RigidRotor,
    energy: float,
    duration: float = 0.0,
    noise: RigidNoise | None = None,
    n_states: int = 1,
) -> float:
    """A bound (rad/s) of the rotation rate |Omega| an ensemble reaches in a run (step_rule's
    rate rule): sqrt(2 E / I) (:func:`rigid_rate_inertia`) with

        E = max(energy, E_gas) + E_shot,

    ``energy`` (J) the largest eps of the initial states, E_gas the energy that ``n_states``
    canonical states at the gas temperature stay below (step_rule.thermal_energy_bound; with
    gas the ensemble relaxes towards them, and its mean energy never exceeds the larger of the
    initial and the gas's), E_shot the same bound for a canonical spread of mean H_shot
    ``duration`` (the diffusive gain of shot noise, H_shot its heating rate at equilibrium,
    K/s). The
    feedback is taken not to heat (a heating loop is caught afterwards: integrate_rigid_fast
    warns when the samples exceed the bound)."""
    E = float(energy)
    dof = thermal_dof(rotor)
    if noise is not None and noise.gas:
        E = max(E, thermal_energy_bound(noise.gas_temperature, n_states, dof))
    if noise is not None and noise.wavelength is not None and duration > 0:
        from ..noise.rigid_noise import rigid_shot_noise_heating_rate

        heat = rigid_shot_noise_heating_rate(rotor, noise.wavelength) * float(duration)  # K
        if heat > 0:  # diffusive: the N states' gains spread as a canonical tail of mean heat
            E += thermal_energy_bound(2.0 * heat / dof, n_states, dof)
    return rate_bound(E, rigid_rate_inertia(rotor))


def rigid_step(
    rotor: RigidRotor,
    feedback: RigidFeedback | None,
    interval: float,
    *,
    steps_per_period: float | None = None,
    temperature: float = 300.0,
    max_rate: float | None = None,
    kinetic: str | None = None,
    integrator: Composition | str | None = None,
) -> tuple[float, int]:
    """(dt, steps_per_sample) for samples ``interval`` apart: steps per period of the fastest
    libration from the feedback depth (step_rule.steps_per_period_for), at least enough that a
    feedback delay spans the history the composition (``integrator``) interpolates, raised where the
    ensemble's rotation-rate bound ``max_rate`` (rad/s, :func:`rigid_rate_bound`) asks for more
    (step_rule.rate_limited_steps, at RATE_STEP_EXACT for ``kinetic="exact"``, else
    RATE_STEP_SPLIT); ``steps_per_period``, when given, overrides both."""
    w = max(libration_modes(rotor)[0])
    if not w > 0:
        raise ValueError(
            "the rotor has no confined libration (E0 = 0?): the step rule needs a libration period"
        )
    if steps_per_period:
        return choose_step(float(w), interval, steps_per_period)
    spp = steps_per_period_for(rigid_feedback_depth(rotor, feedback, temperature))
    if feedback is not None and feedback.active:
        spp = steps_per_period_for_delay(
            spp, 2.0 * math.pi / w, feedback.delay, composition(integrator).min_delay_steps()
        )
    rate_step = RATE_STEP_EXACT if kinetic == EXACT else RATE_STEP_SPLIT
    spp = rate_limited_steps(spp, float(w), max_rate, rate_step)
    return choose_step(float(w), interval, spp)


def rigid_kernel_parameters(
    rotor: RigidRotor,
    feedback: RigidFeedback | None,
    dt: float,
    steps_per_sample: int,
    n_samples: int,
    *,
    t0: float = 0.0,
    integrator: Composition | str | None = None,
    noise: RigidNoise | None = None,
    kinetic: str | None = None,
    loop=None,
    temperature: float = 300.0,
    com: np.ndarray | None = None,
):
    """The kernel's parameter record (.rigid_kernel.RigidKernelParameters); ``loop``: a
    :class:`nanorotor.control.loop.MeasuredLoop`, designed at the step ``dt``; ``com``: the
    centre of mass's record (.com_step.com_parameters), None: rotation only."""
    from .rigid_exact import canonical_frame
    from .rigid_kernel import RigidKernelParameters

    fb = feedback if feedback is not None else RigidFeedback()
    terms = fb.terms
    weights = np.array([1.0 if t in terms else 0.0 for t in RIGID_TERMS])
    chi_times, chi_values = fb.strength_table()
    method = composition(integrator)
    a, b = method.arrays()
    m_lo, m_hi = fb.clip_bounds()
    al = rotor.polarizability_tensor
    wx, wy = rotor.field_weights
    inv_r, axes, cf, lens = drift_plan(rotor, kinetic, method)
    frame = canonical_frame(rotor.inertia) if kinetic == EXACT else None
    exact = 0 if kinetic != EXACT else (2 if frame is not None else 1)
    nz = noise if noise is not None else RigidNoise()
    kT = sc.k * nz.gas_temperature
    lab = fb.active
    psd = fb.detection_noise if lab else 0.0
    det_sigma = math.sqrt(psd / (2.0 * dt)) if psd > 0 else 0.0
    delay_steps = delay_in_steps(fb.delay if lab else 0.0, dt, method.min_delay_steps())
    has_detector = lab and fb.detector != "ideal"
    if has_detector and fb.detector_form is None:
        raise ValueError(
            f"feedback detector {fb.detector!r} needs its detector_form "
            "(nanorotor.feedback.rigid_detector.rigid_detector_form; a config sets it)"
        )
    detector = np.array(fb.detector_form, dtype=np.float64) if has_detector else np.zeros(FORM_SIZE)

    def ou(h):
        if not nz.gas:
            return np.array([1.0, 1.0, 1.0, 0.0, 0.0, 0.0])
        return rigid_ou_parameters(h, nz.gas_damping, rotor.inertia, kT)

    return RigidKernelParameters(
        inv_i=1.0 / rotor.inertia,
        alpha=np.array([al[0, 0], al[0, 1], al[0, 2], al[1, 1], al[1, 2], al[2, 2]]),
        w2x=2.0 * wx,
        w2y=2.0 * wy,
        e1=np.ascontiguousarray(rotor.long_axis),
        e2=np.ascontiguousarray(rotor.middle_axis),
        weights=weights,
        has_signal=bool(terms),
        r2=rotor.feedback_length**2,
        chi_times=np.ascontiguousarray(chi_times, dtype=np.float64),
        chi_values=np.ascontiguousarray(chi_values, dtype=np.float64),
        t0=float(t0),
        dt=float(dt),
        steps_per_sample=int(steps_per_sample),
        n_samples=int(n_samples),
        drift=a,
        kick=b,
        inv_iref=inv_r,
        rot_axis=axes,
        rot_coef=cf,
        rot_len=lens,
        exact=exact,
        inertia=np.ascontiguousarray(rotor.inertia, dtype=np.float64),
        exact_perm=np.array(frame[:3] if frame else (0, 1, 2), dtype=np.int64),
        exact_sgn=float(frame[3]) if frame else 1.0,
        exact_cs=frame[4] if frame else np.zeros(26),
        m_lo=float(m_lo),
        m_hi=float(m_hi),
        noise=int(nz.active),
        ou=ou(dt),
        ou_half=ou(0.5 * dt),
        shot=rigid_shot_parameters(dt, rotor, nz.wavelength),
        shot_half=rigid_shot_parameters(0.5 * dt, rotor, nz.wavelength),
        det_sigma=det_sigma,
        delay=delay_steps,
        detector=detector,
        has_detector=has_detector,
        **(loop.kernel_arrays(dt, temperature, rotor, fb) if loop is not None else _NO_LOOP),
        com_p=np.zeros(COM_SIZE) if com is None else np.ascontiguousarray(com, dtype=np.float64),
    )


#: the kernel's loop fields without a measured loop
_NO_LOOP = {
    "ctl": False,
    "ctl_r0": np.eye(3).ravel(),
    "ctl_free": -1,
    "ctl_angle": np.zeros(9),
    "ctl_torque": np.zeros(9),
    "ctl_coef": np.zeros((3, 16)),
    "ctl_sigma": np.zeros(3),
    "ctl_tmax": math.inf,
    "ctl_kalman": np.zeros((3, 13)),
    "ctl_parametric": False,
    "ctl_signal": np.zeros(9),
    "ctl_omega": np.zeros(3),
    "ctl_delay": 0,
    "ctl_sensor": np.zeros(FORM_SIZE),
    "ctl_sensor_gain": np.zeros(3),
}


def integrate_rigid_fast(
    rotor: RigidRotor,
    feedback: RigidFeedback | None,
    q0: np.ndarray,
    pi0: np.ndarray,
    times: np.ndarray,
    *,
    steps_per_period: float | None = None,
    temperature: float = 300.0,
    workers: int | None = None,
    rng_state: np.ndarray | None = None,
    noise: RigidNoise | None = None,
    integrator: Composition | str | None = None,
    kinetic: str | None = None,
    max_rate: float | None = 0.0,
    loop=None,
    loop_out: np.ndarray | None = None,
    com: np.ndarray | None = None,
    com0: np.ndarray | None = None,
    com_out: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """(q, pi) samples, (N, S, 4) and (N, S, 3), at equally spaced ``times`` (s; times[0] is the
    time of the initial states q0 (N, 4), pi0 (N, 3) kg m^2/s, body frame).

    ``max_rate`` (rad/s): the ensemble's rotation-rate bound of the rate rule (rigid_step);
    0 (the default, as a config's default ``run.step_rule``): the libration rule alone; None:
    :func:`rigid_rate_bound` of the given states (their largest eps, the noise and the run's
    duration), the rule of ``run.step_rule = "any-state"``. The step then depends on the states,
    so to run an ensemble in chunks or to continue a run bitwise, pass the whole ensemble's
    value (nanorotor.ensemble does). A RuntimeWarning says when the samples rotate faster than
    the bound (heating beyond it).

    ``steps_per_period``: overrides the step rule (per period of the fastest libration);
    ``temperature`` (K): sets the feedback depth of the step rule (the run's temperature);
    ``workers``: numba threads; ``noise``: a :class:`~nanorotor.noise.rigid_noise.RigidNoise`
    (gas damping per body axis, shot noise), which needs ``rng_state`` ((N, 4) uint64,
    nanorotor.streams.noise_rng_states; advanced in place); ``integrator``: a composition or its
    name (default blanes-moan-6); ``kinetic``: the drift's splitting (default
    :data:`DEFAULT_KINETIC`). Results depend on neither ``workers`` nor how the ensemble is
    chunked (a run may be continued from its last sample with times starting there; a measured
    loop's estimator then restarts from zero).

    ``loop``: a measured feedback loop (:class:`nanorotor.control.loop.MeasuredLoop`, issue 23),
    designed at the step; it needs ``noise`` with shot noise (its backaction) and
    ``rng_state``. ``loop_out`` (N, S, 9), when given, receives per sample the record, the
    estimated angle and the estimated rate of the modes about lab x, y, z (NaN for a mode not
    measured; .rigid_kernel).

    ``com``: the centre of mass in the Gaussian focus (issue 25; .com_step.com_parameters of
    the rotor, the trap's focus and the mass): six degrees of freedom, with ``com0`` (N, 6) the
    initial position (m) and velocity (m/s) and ``com_out`` (N, S, 6), filled with their
    samples. Rotation and translation are coupled through the focus (the torque scales with the
    intensity profile g(r), the force with the orientation). Not yet with noise, a measured
    loop or lab feedback (ValueError); the step rule needs the fastest libration to be faster
    than the centre of mass's transverse frequency, or ``steps_per_period``.
    """
    import numba

    from .rigid_kernel import rigid_kernel

    q0 = np.ascontiguousarray(np.atleast_2d(np.asarray(q0, dtype=np.float64)))
    norm = np.linalg.norm(q0, axis=-1)
    if q0.shape[-1] != 4 or np.any(np.abs(norm - 1.0) > 1e-12):
        # kept as given when unit (a continued run starts from the kernel's own samples)
        q0 = np.ascontiguousarray(normalize_quaternion(q0))
    pi0 = np.ascontiguousarray(np.atleast_2d(np.asarray(pi0, dtype=np.float64)))
    N = q0.shape[0]
    if pi0.shape != (N, 3):
        raise ValueError(f"pi0 must have shape ({N}, 3), got {pi0.shape}")
    times = np.asarray(times, dtype=float)
    if times.ndim != 1 or times.size < 2:
        raise ValueError("times must be a 1-D array of at least two equally spaced times")
    interval = float(times[1] - times[0])
    if not interval > 0 or not np.allclose(np.diff(times), interval, rtol=1e-9, atol=0.0):
        raise ValueError("times must be increasing and equally spaced")
    if loop is not None and (noise is None or not noise.shot):
        raise ValueError(
            "a measured loop needs the shot noise of its light (its backaction): pass noise "
            "with a wavelength"
        )
    if com is not None:
        com0, com_out = _check_com(rotor, com, com0, com_out, N, times.size, steps_per_period)
        if (
            noise is not None
            and noise.active
            or loop is not None
            or (feedback is not None and feedback.active)
        ):
            raise ValueError(
                "the centre of mass runs without noise, a measured loop or lab feedback (delay, "
                "detection noise, detectors) so far: the translational gas and recoil noise and "
                "the position dependence of a detector are not implemented yet"
            )
    if steps_per_period is None and max_rate is None and N > 0:
        from ..models.rigid import energy

        eps_max = float(np.max(energy(rotor, q0, pi0))) * sc.k
        max_rate = rigid_rate_bound(rotor, eps_max, float(times[-1] - times[0]), noise, N)
    dt, sps = rigid_step(
        rotor,
        feedback,
        interval,
        steps_per_period=steps_per_period,
        temperature=temperature,
        max_rate=max_rate,
        kinetic=kinetic,
        integrator=integrator,
    )
    params = rigid_kernel_parameters(
        rotor,
        feedback,
        dt,
        sps,
        times.size,
        t0=float(times[0]),
        integrator=integrator,
        noise=noise,
        kinetic=kinetic,
        loop=loop,
        temperature=temperature,
        com=com,
    )
    if params.noise or params.det_sigma > 0 or params.ctl:
        if rng_state is None or rng_state.shape != (N, 4) or rng_state.dtype != np.uint64:
            raise ValueError("noise needs rng_state, an (N, 4) uint64 array")
    else:
        rng_state = np.zeros((N, 4), dtype=np.uint64)
    out_q = np.empty((N, times.size, 4))
    out_pi = np.empty((N, times.size, 3))
    if N == 0:
        return out_q, out_pi
    if workers:
        numba.set_num_threads(max(1, min(int(workers), numba.config.NUMBA_NUM_THREADS)))
    # compile-time gates (None prunes a feature's code before numba types the kernel)
    noisy = True if params.noise else None
    lab = True if (params.det_sigma > 0 or params.delay > 0 or params.has_detector) else None
    ctl = True if params.ctl else None
    if loop_out is None:
        loop_out = np.empty((N, 0, 9))
    elif loop_out.shape != (N, times.size, 9):
        raise ValueError(f"loop_out must have shape ({N}, {times.size}, 9), got {loop_out.shape}")
    # the exact free rotation (kinetic="exact") and the feedback kick (the kicks are plain
    # wherever chi R_f^2 == 0 or there is no signal), gated only in runs without noise, lab,
    # loop and feedback: with feedback, pruning the exact drift changed the feedback path's
    # last bits (LLVM's code for what is left changes), so those runs keep the whole kernel
    fb_on = params.has_signal and bool(np.any(params.chi_values * params.r2 != 0.0))
    bare = noisy is None and lab is None and ctl is None
    fbk = None if bare and not fb_on else True
    xdrift = None if bare and not fb_on and not params.exact else True
    gate = True if com is not None else None
    if com is None:
        com0, com_out = np.empty((N, 6)), np.empty((N, 0, 6))
    rigid_kernel(
        q0, pi0, rng_state, out_q, out_pi, loop_out, params, noisy, lab, ctl,
        com0, com_out, gate, xdrift, fbk,
    )  # fmt: skip
    if not math.isfinite(float(np.sum(out_pi))):
        raise RuntimeError("rigid fast integration produced non-finite values")
    if steps_per_period is None and max_rate:  # 0: the rate rule switched off
        rate_step = RATE_STEP_EXACT if kinetic == EXACT else RATE_STEP_SPLIT
        _warn_if_faster(rotor, out_pi, max_rate, rate_step / dt)
    return out_q, out_pi


def _check_com(rotor, com, com0, com_out, N, S, steps_per_period):
    """The centre of mass's arrays of :func:`integrate_rigid_fast`, checked."""
    com = np.asarray(com)
    if com.shape != (COM_SIZE,):
        raise ValueError(f"com must be the {COM_SIZE} numbers of com_step.com_parameters")
    com0 = np.ascontiguousarray(np.asarray(com0, dtype=np.float64))
    if com0.shape != (N, 6) or not np.all(np.isfinite(com0)):
        raise ValueError(f"com0 must be ({N}, 6) finite positions (m) and velocities (m/s)")
    if com_out is None or com_out.shape != (N, S, 6):
        raise ValueError(f"com_out must be an ({N}, {S}, 6) array")
    if steps_per_period is None:
        from ..models.rigid import equilibrium_rotations

        # the transverse frequency at the focus: m Omega^2 = 4 |U_rot(R0)| / w0^2
        R0 = equilibrium_rotations(rotor)[0]
        wx, wy = rotor.field_weights
        a = R0 @ rotor.polarizability_tensor @ R0.T
        omega = math.sqrt(4.0 * (wx * a[0, 0] + wy * a[1, 1]) * com[0] * com[9])
        if omega >= max(libration_modes(rotor)[0]):
            raise ValueError(
                f"the centre of mass oscillates at {omega:.3g} rad/s, faster than the fastest "
                "libration, which sets the step: give steps_per_period (run.steps_per_period)"
            )
    return com0, com_out


def _warn_if_faster(rotor: RigidRotor, out_pi: np.ndarray, max_rate: float, allowed: float) -> None:
    """A RuntimeWarning when some sample rotates faster than the step rule's rate bound and
    than the step allows (``allowed`` = RATE_STEP / dt, rad/s: the rate at which the rate rule
    would have asked for this step)."""
    inv = 1.0 / np.asarray(rotor.inertia, dtype=float)
    if rotor.symmetry_axis is not None:
        inv[rotor.symmetry_axis] = 0.0  # the exactly solved spin of a symmetric top
    fastest = 0.0
    for a in range(0, out_pi.shape[0], 64):  # in blocks: no copy of the whole output
        w2 = np.einsum("nsk,k->ns", out_pi[a : a + 64] ** 2, inv**2)
        fastest = max(fastest, float(np.max(w2)))
    fastest = math.sqrt(fastest)
    if fastest > max(max_rate, allowed) * (1.0 + 1e-9):
        import warnings

        warnings.warn(
            f"a trajectory rotated at |Omega| = {fastest:.3g} rad/s, above the {max_rate:.3g} "
            "rad/s the step was chosen for (it gained energy from the feedback or the noise "
            "beyond the rate bound): its rotation error may exceed the default's 1e-6 over "
            "0.5 ms; give a larger max_rate or steps_per_period (run.steps_per_period)",
            RuntimeWarning,
            stacklevel=3,
        )
