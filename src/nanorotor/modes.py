"""The confined libration modes of a body in the trap, counted in phonons (docs/modes.md).

Pure functions, SI units. One model for every body: a general rigid body
(:class:`nanorotor.rigid_system.RigidSystem`, its :class:`~nanorotor.models.rigid.RigidRotor`);
a symmetric top enters through its general-body conversion (``Config._rigid_system``,
``RigidParticle.from_symmetric_top``).

Mode k (about lab x, y, z) is the column V_k of :func:`nanorotor.models.rigid.libration_modes`:
a small lab rotation phi = sum_k V_k a_k with V^T J V = 1 and V^T K V = diag(omega_k^2) (J the
lab inertia, K the potential's Hessian at equilibrium), so that the mode coordinate a_k has unit
"mass" and E_k = (a_k'^2 + omega_k^2 a_k^2)/2 (docs/modes.md Eq. M1). The rates follow from one
projection (Eq. M4): a diffusion D_lab of the lab angular momentum (<dL dL^T> = 2 D_lab dt)
heats mode k at d<E_k>/dt = V_k^T D_lab V_k (J/s), i.e. V_k^T D_lab V_k / (hbar omega_k)
phonons/s:

* ``thermal_rate`` (Eq. M6): D_lab of the gas, R0 diag(Gamma_i I_i k_B T_gas) R0^T
  (:func:`nanorotor.noise.rigid_noise.rigid_gas_diffusion`) -- equal to Gamma_k k_B T_gas /
  (hbar omega_k) with Gamma_k = V_k^T R0 diag(Gamma_i I_i) R0^T V_k the mode's damping rate
  (Eq. M5);
* ``backaction_rate`` (Eq. M7): D_lab of the photon recoil at equilibrium
  (:func:`nanorotor.noise.rigid_noise.rigid_shot_noise_diffusion`, ``frame="lab"``).

A free axis (omega_k = 0 to :data:`nanorotor.models.rigid.FREE_AXIS_RATIO` of the fastest: a
symmetric top's spin, any body's rotation about lab x in linear polarisation) is no oscillator:
it has no phonons, it is left out of :func:`confined_modes`, and its occupation is NaN.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import TYPE_CHECKING

import numpy as np

from . import constants as sc
from .models import rigid as rg

if TYPE_CHECKING:  # pragma: no cover
    from .config import Config
    from .models.rigid import RigidRotor
    from .rigid_system import RigidSystem

__all__ = [
    "AXES",
    "Mode",
    "mode_basis",
    "confined",
    "effective_moments",
    "zero_point_angles",
    "mode_heating",
    "mode_damping_rates",
    "thermal_rates",
    "backaction_rates",
    "occupation_from_energy",
    "occupation",
    "confined_modes",
    "config_modes",
    "measured_modes",
    "loop_sample_time",
    "MODE_COLUMNS",
    "MEASURED_COLUMNS",
    "MODE_UNITS",
]

#: the lab axes the modes rotate about, in the order of libration_modes / mode_energies
AXES: tuple[str, str, str] = ("x", "y", "z")

#: the fields of :meth:`Mode.as_info` with their headers in the text of ``nanorotor info``
MODE_COLUMNS: tuple[tuple[str, str], ...] = (
    ("axis", "axis"),
    ("frequency", "frequency (rad/s)"),
    ("theta_zpf", "theta_zpf (rad)"),
    ("thermal_rate", "thermal (phonons/s)"),
    ("backaction_rate", "backaction (phonons/s)"),
    ("measurement_rate", "measurement (phonons/s)"),
    ("occupation_theory", "n theory (phonons)"),
    ("occupation_minimum", "n minimum (phonons)"),
)

#: the columns of :data:`MODE_COLUMNS` that a config's ``[measurement]`` fills (null without)
MEASURED_COLUMNS: tuple[str, ...] = ("measurement_rate", "occupation_theory", "occupation_minimum")

#: units of the fields of :meth:`Mode.as_info` (``nanorotor info --json``, entry ``modes``)
MODE_UNITS = (
    "axis: lab axis; frequency: rad/s; theta_zpf: rad; thermal_rate, backaction_rate, "
    "measurement_rate: phonons/s; occupation_theory, occupation_minimum: phonons (null: no "
    "[measurement], or no steady state)"
)


@dataclass(frozen=True)
class Mode:
    """One confined libration mode (docs/modes.md): ``axis`` (lab x, y or z), ``frequency``
    omega_k (rad/s), ``vector`` V_k (lab rotation components per unit mode coordinate,
    kg^-1/2 m^-1), ``moment`` J_k = 1/|V_k|^2 (kg m^2), ``theta_zpf`` (rad), ``damping_rate``
    Gamma_k (1/s, energy decay by the gas), ``thermal_rate`` and ``backaction_rate``
    (phonons/s); with a measured loop (:func:`measured_modes`; None without one)
    ``measurement_rate`` Gamma_meas = theta_zpf^2/(4 S_imp) (phonons/s), ``occupation_theory``
    (phonons: the linear theory's steady state of the configured law at the loop's sample time;
    None for a mode the law leaves alone without gas damping, which has none) and
    ``occupation_minimum`` (phonons: control.linear.occupation_minimum, the lower of optimal
    cold damping and optimal LQG on the Kalman estimate, at this imprecision and sample
    time)."""

    axis: str
    frequency: float
    vector: tuple[float, float, float]
    moment: float
    theta_zpf: float
    damping_rate: float
    thermal_rate: float
    backaction_rate: float
    measurement_rate: float | None = None
    occupation_theory: float | None = None
    occupation_minimum: float | None = None

    def as_info(self) -> dict[str, float | str]:
        """The fields ``nanorotor info --json`` reports (units: :data:`MODE_UNITS`)."""
        d = asdict(self)
        return {key: d[key] for key, _ in MODE_COLUMNS}


# --------------------------------------------------------------------------------------------
# the mode basis
# --------------------------------------------------------------------------------------------


def mode_basis(rotor: RigidRotor) -> tuple[np.ndarray, np.ndarray]:
    """(omega (3,) rad/s, V (3x3)) of :func:`nanorotor.models.rigid.libration_modes`: columns
    V_k ordered as rotations about lab x, y, z, V^T J V = 1, V^T K V = diag(omega^2) (Eq. M1)."""
    return rg.libration_modes(rotor)


def confined(omega: np.ndarray) -> np.ndarray:
    """Boolean (3,): which modes oscillate (omega_k > FREE_AXIS_RATIO max omega; the rule of
    :func:`nanorotor.models.rigid.mode_energies`)."""
    w = np.asarray(omega, dtype=float)
    return w > rg.FREE_AXIS_RATIO * np.max(w)


def effective_moments(V: np.ndarray) -> np.ndarray:
    """J_k = 1/|V_k|^2 (3,) (kg m^2): the moment of inertia about the unit mode axis
    u_k = V_k/|V_k|, u_k^T J u_k = V_k^T J V_k / |V_k|^2 (Eq. M2)."""
    return 1.0 / np.sum(np.asarray(V, dtype=float) ** 2, axis=0)


def zero_point_angles(rotor: RigidRotor) -> np.ndarray:
    """theta_zpf,k = |V_k| sqrt(hbar/(2 omega_k)) = sqrt(hbar/(2 J_k omega_k)) (3,) (rad): the
    length of the zero-point rotation along the mode vector (Eq. M2); NaN for a free axis."""
    w, V = mode_basis(rotor)
    out = np.full(3, np.nan)
    c = confined(w)
    out[c] = np.sqrt(sc.hbar / (2.0 * effective_moments(V)[c] * w[c]))
    return out


def mode_heating(rotor: RigidRotor, D_lab: np.ndarray) -> np.ndarray:
    """d<E_k>/dt = V_k^T D_lab V_k (3,) (J/s): the heating of each mode by a diffusion D_lab
    (3x3, kg^2 m^4 s^-3, <dL dL^T> = 2 D_lab dt) of the lab angular momentum at equilibrium
    (Eq. M4; a_k' = V_k^T L there, since V^-1 = V^T J)."""
    _, V = mode_basis(rotor)
    return np.einsum("ik,ij,jk->k", V, np.asarray(D_lab, dtype=float), V)


def _body_to_lab(rotor: RigidRotor, diagonal) -> np.ndarray:
    """R0 diag(d) R0^T (3x3): a per-body-axis matrix carried to the lab at equilibrium R0."""
    R0 = rg.equilibrium_rotations(rotor)[0]
    return R0 @ np.diag(np.asarray(diagonal, dtype=float)) @ R0.T


def mode_damping_rates(rotor: RigidRotor, gas_damping) -> np.ndarray:
    """Gamma_k = V_k^T R0 diag(Gamma_i I_i) R0^T V_k (3,) (1/s): the energy decay rate of mode k
    under the per-body-axis damping d pi_i/dt = -Gamma_i pi_i (Eq. M5; the diagonal of the
    damping matrix V^T G_lab J V in mode coordinates, G_lab = R0 diag(Gamma) R0^T)."""
    from .noise.rigid_noise import _rates

    return mode_heating(rotor, _body_to_lab(rotor, _rates(gas_damping) * rotor.inertia))


def _per_phonon(rotor: RigidRotor, heating: np.ndarray) -> np.ndarray:
    w, _ = mode_basis(rotor)
    out = np.full(3, np.nan)
    c = confined(w)
    out[c] = heating[c] / (sc.hbar * w[c])
    return out


def thermal_rates(rotor: RigidRotor, gas_damping, gas_temperature: float) -> np.ndarray:
    """Gamma_th,k = V_k^T D_gas V_k / (hbar omega_k) = Gamma_k k_B T_gas / (hbar omega_k) (3,)
    (phonons/s), D_gas = R0 diag(Gamma_i I_i k_B T_gas) R0^T the gas diffusion of
    :func:`nanorotor.noise.rigid_noise.rigid_gas_diffusion` carried to the lab (Eq. M6); NaN
    for a free axis."""
    from .noise.rigid_noise import rigid_gas_diffusion

    D = _body_to_lab(rotor, rigid_gas_diffusion(rotor.inertia, gas_damping, gas_temperature))
    return _per_phonon(rotor, mode_heating(rotor, D))


def backaction_rates(rotor: RigidRotor, wavelength: float) -> np.ndarray:
    """Gamma_ba,k = V_k^T D_shot V_k / (hbar omega_k) (3,) (phonons/s): the photon-recoil
    heating of mode k, D_shot the lab-frame shot-noise diffusion at equilibrium of
    :func:`nanorotor.noise.rigid_noise.rigid_shot_noise_diffusion` (Eq. M7); NaN for a free
    axis. Summed over the modes (times hbar omega_k / k_B) it is
    ``rigid_shot_noise_heating_rate`` (Eq. M8)."""
    from .noise.rigid_noise import rigid_shot_noise_diffusion

    D = rigid_shot_noise_diffusion(rotor, wavelength, frame="lab")
    return _per_phonon(rotor, mode_heating(rotor, D))


# --------------------------------------------------------------------------------------------
# occupation
# --------------------------------------------------------------------------------------------


def occupation_from_energy(energy: np.ndarray, omega: np.ndarray) -> np.ndarray:
    """n_k = E_k / (hbar omega_k) - 1/2 (..., 3) (phonons) from mode energies ``energy`` (...,
    3) in K (as :func:`nanorotor.models.rigid.mode_energies` gives them) and the frequencies
    omega (3,) (rad/s); NaN for a free axis (Eq. M3)."""
    w = np.asarray(omega, dtype=float)
    c = confined(w)
    quantum = np.where(c, sc.hbar * w / sc.k, np.nan)  # hbar omega_k / k_B (K)
    return np.asarray(energy, dtype=float) / quantum - 0.5


def occupation(rotor: RigidRotor, q: np.ndarray, pi: np.ndarray) -> np.ndarray:
    """The occupation n_k = E_k/(hbar omega_k) - 1/2 (..., 3) (phonons) of the librations about
    lab x, y, z of states (q (..., 4), pi (..., 3)), E_k their small-angle energies
    (:func:`nanorotor.models.rigid.mode_energies`, Eq. R10'); NaN for a free axis (Eq. M3).
    Classical states: at temperature T the mean is k_B T/(hbar omega_k) - 1/2, and n_k < 0
    is possible (docs/modes.md)."""
    w, _ = mode_basis(rotor)
    return occupation_from_energy(rg.mode_energies(rotor, q, pi), w)


# --------------------------------------------------------------------------------------------
# systems and configs
# --------------------------------------------------------------------------------------------


def confined_modes(system: RigidSystem) -> list[Mode]:
    """The confined modes of a general system, in lab-axis order: their frequencies, zero-point
    angles, gas damping and rates (docs/modes.md). ``thermal_rate`` is the gas at the system's
    pressure and gas temperature (0 without gas); ``backaction_rate`` is the photon recoil of
    the trap light at the trap's wavelength, whether or not ``noise.shot_noise`` puts it into
    a run (the light scatters either way)."""
    rotor = system.rotor
    w, V = mode_basis(rotor)
    gamma = mode_damping_rates(rotor, system.gas_damping)
    th = thermal_rates(rotor, system.gas_damping, system.gas_temperature)
    ba = backaction_rates(rotor, system.trap.wavelength)
    zpf = zero_point_angles(rotor)
    moments = effective_moments(V)
    return [
        Mode(
            AXES[k],
            float(w[k]),
            tuple(float(x) for x in V[:, k]),
            float(moments[k]),
            float(zpf[k]),
            float(gamma[k]),
            float(th[k]),
            float(ba[k]),
        )
        for k in np.flatnonzero(confined(w))
    ]


def measured_modes(system: RigidSystem, sample_time: float) -> list[Mode]:
    """:func:`confined_modes` of ``system`` with the fields of its measured loop
    (``system.loop``, nanorotor.control.loop.MeasuredLoop) at the loop's ``sample_time`` (s,
    the kernel's step) from the linear theory (nanorotor.control.linear, docs/feedback.md):
    ``measurement_rate`` (Eq. F7), ``occupation_theory`` (the stationary closed loop of the
    configured law and estimator, Eqs. F16-F18, at the sample instants; for a mode the law
    does not act on, the estimator's loop at zero gain, i.e. the gas equilibrium heated by
    the backaction, when the gas damps it, else None: it heats without bound) and
    ``occupation_minimum`` (control.linear.occupation_minimum); for a mode the sensor does not
    record (a detector sees one mode), measurement_rate 0 and occupation_minimum that zero-gain
    occupation. Without a loop the fields are
    None. Imports scipy (the linear theory) only with a loop."""
    from dataclasses import replace

    out = confined_modes(system)
    loop = getattr(system, "loop", None)
    if loop is None:
        return out
    from .control import linear

    by_axis = {m.axis: m for m in loop.modes}
    filled = []
    for mode in out:
        lm = by_axis[mode.axis]
        model = lm.model(sample_time)
        theory = None
        if lm.in_loop or lm.damping > 0:
            try:
                theory = loop.occupation_theory(lm, sample_time)
            except ValueError:  # no stationary state at this gain
                theory = None
        if lm.measured:
            rate, best = float(model.measurement_rate), float(linear.occupation_minimum(model))
        else:  # the sensor (a detector) does not record it: nothing to gain by a gain
            rate, best = 0.0, theory
        filled.append(
            replace(
                mode,
                measurement_rate=rate,
                occupation_theory=None if theory is None else float(theory),
                occupation_minimum=None if best is None else float(best),
            )
        )
    return filled


def config_modes(cfg: Config) -> list[Mode]:
    """:func:`confined_modes` of a config's body, a symmetric top through its general-body
    conversion (the one the general engine runs); with a ``[measurement]``, the measured loop's
    fields at the kernel's step (:func:`measured_modes`, :func:`loop_sample_time`)."""
    system = cfg._rigid_system()
    if getattr(system, "loop", None) is None:
        return confined_modes(system)
    return measured_modes(system, loop_sample_time(cfg, system))


def loop_sample_time(cfg: Config, system: RigidSystem) -> float:
    """The measured loop's sample time (s): the general engine's step for ``cfg``'s run (the
    step a run designs its loop at; fast_rigid.rigid_step with the ensemble's rate bound)."""
    from .ensemble import rigid_kinetic, rigid_max_rate
    from .integrators.fast_rigid import rigid_step

    dt, _ = rigid_step(
        system.rotor,
        system.feedback,
        cfg.output.sample_interval,
        steps_per_period=cfg.run.steps_per_period,
        temperature=system.temperature,
        max_rate=rigid_max_rate(cfg, system),
        kinetic=rigid_kinetic(cfg),
        integrator=cfg.run.integrator,
    )
    return float(dt)
