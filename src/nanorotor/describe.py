"""What a config describes: every derived quantity of its system (what ``nanorotor info``
prints), its confined libration modes and the estimated sizes of its files, as data.

Pure functions of a validated :class:`~nanorotor.config.Config`: name -> (value, unit) tables
and lists of dicts; the command line (``nanorotor.cli``) only formats and prints them. The
physics is imported where it is used, so that ``nanorotor info`` loads no numba, HDF5 or
scipy.signal (tests/test_startup.py).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from .config import Config

__all__ = [
    "Quantity",
    "PAPER_OMEGA",
    "derived_quantities",
    "com_quantities",
    "confined_modes",
    "file_sizes",
]

#: a derived quantity: (value, unit); a value may be a list (or a string)
Quantity = tuple[float | list, str]


def file_sizes(cfg: Config, chunk_size: int | None = None) -> tuple[int, int]:
    """(results file, all checkpoints) estimated bytes of a run of ``cfg``."""
    from .io import chunks_bytes, results_file_bytes
    from .outputs.wiring import size_kwargs
    from .variables import TRAJECTORY_VARIABLES

    names, N, S = cfg.output.variables, cfg.run.trajectories, cfg.n_samples
    kw = size_kwargs(cfg)  # the reductions ([output] statistics/final/psd) and precision
    results = results_file_bytes([*names, *TRAJECTORY_VARIABLES], N, S, **kw)
    return results, chunks_bytes(names, N, S, chunk_size or cfg.run.chunk_size, **kw)


def derived_quantities(cfg: Config) -> dict[str, Quantity]:
    """Every derived quantity of a config: name -> (value, unit); a value may be a list.

    Every shape carries ``mass`` (kg), ``moments_of_inertia`` (principal, about body x, y, z,
    kg m^2), ``polarizability`` (the body-frame tensor, C m^2/V) and ``libration_frequencies``
    [omega_x, omega_y, omega_z] about the lab axes at equilibrium (rad/s, 0 for a free axis),
    and the centre of mass in the focus (:func:`com_quantities`)."""
    s = cfg.system()
    if cfg.particle.symmetric:
        q = _symmetric_top_quantities(cfg, _symmetric_system(cfg, s))
        if cfg.engine == "general":  # (e.g. with a [measurement]): the step the run takes
            q.update(_general_engine_step(cfg, s))
    else:
        q = _rigid_quantities(cfg, s)
    # a general body as built for the run (a cluster's solve not repeated); a symmetric top
    # as the particle itself (s may hold the general engine's rescaled stand-in)
    q.update(com_quantities(cfg, None if cfg.particle.symmetric else s.particle))
    results, checkpoints = file_sizes(cfg)
    q["results file (estimated)"] = (float(results), "B")
    q["checkpoints while running (estimated)"] = (float(checkpoints), "B")
    return q


#: what ``com_note`` says where the focus holds the body
COM_THEORY_NOTE = (
    "focus theory (nanorotor.focus), the laser's E0; the centre of mass moves in a run with "
    "trap.beam = 'gaussian' (else it is held fixed)"
)


def com_quantities(cfg: Config, particle=None) -> dict[str, Quantity]:
    """The centre of mass of the config's body in the focused Gaussian beam, by the focus
    theory (docs/physics.md, "The Gaussian focus and six degrees of freedom"; a run moves the
    COM with trap.beam = "gaussian"): ``com_frequencies`` [Omega_x, Omega_y, Omega_z] (rad/s,
    :func:`nanorotor.focus.com_frequencies`) and ``equilibrium_offset`` [x, y, z] (m,
    :func:`nanorotor.focus.equilibrium_offset`), and ``com_note`` (what they are).

    The focus is the laser's own: ``cfg.trap.build()`` (E0 from power, numerical aperture and
    wavelength, or ``trap.field_amplitude``), never the symmetric top's trap rescaled to
    ``trap.angular_frequency`` (a rotation-only shortcut, ``Config._rigid_system``); the body
    is ``cfg.particle.build()`` (or ``particle``, that particle built already). Where the focus
    does not hold the body (:func:`nanorotor.focus.check_trappable` refuses it: scattering
    beyond the axial gradient force, a body larger than the waist) both values are None and
    ``com_note`` says why."""
    from . import focus

    trap = cfg.trap.build()
    try:
        body, _ = focus.as_focus_body(particle if particle is not None else cfg.particle.build())
        modes = focus.small_oscillations(body, trap)  # about focus.equilibrium, once
    except ValueError as exc:
        return {
            "com_frequencies": (None, "rad/s"),
            "equilibrium_offset": (None, "m"),
            "com_note": (f"the focus does not trap the body: {exc}", ""),
        }
    return {
        "com_frequencies": (list(modes.com_frequencies), "rad/s"),
        "equilibrium_offset": ([float(v) for v in modes.position], "m"),
        "com_note": (COM_THEORY_NOTE, ""),
    }


def _symmetric_system(cfg: Config, s):
    """The symmetric top's :class:`~nanorotor.system.System` of ``cfg``: ``s`` itself, or, where
    the config runs on the general engine (``s`` a RigidSystem), the top built from the same
    sections (its derived quantities are the top's whichever engine runs it)."""
    from .rigid_system import RigidSystem

    if not isinstance(s, RigidSystem):
        return s
    from .system import System

    env = cfg.environment
    return System(
        cfg.particle.build(),
        cfg.trap.build(),
        cfg.feedback.build(),
        env.temperature,
        cfg._environment(),
    )


def _general_engine_step(cfg: Config, s) -> dict[str, Quantity]:
    """The general engine's step for a symmetric top it runs (``s`` the RigidSystem)."""
    from .modes import loop_sample_time

    dt = loop_sample_time(cfg, s)
    return {
        "steps per period (general engine, the one that runs it)": (s.period / dt, "1"),
        "time step (general engine)": (dt, "s"),
    }


def _symmetric_top_quantities(cfg: Config, s) -> dict[str, Quantity]:
    from . import constants as sc
    from .integrators.compositions import composition
    from .integrators.step_rule import default_steps_per_period, feedback_depth
    from .models.small_angle import normal_mode_frequencies

    p = s.particle
    a_perp, a_par = p.polarizability
    wc = s.thermal_omega_c
    w_plus, w_minus = normal_mode_frequencies(s.omega_xi, s.omega_eta, wc)
    a_x, a_z = float(abs(a_perp)), float(abs(a_par))
    q: dict[str, Quantity] = {
        "mass": (p.mass, "kg"),
        "moments_of_inertia": ([s.inertia_perp, s.inertia_perp, s.inertia_axial], "kg m^2"),
        "polarizability": ([[a_x, 0.0, 0.0], [0.0, a_x, 0.0], [0.0, 0.0, a_z]], "C m^2/V"),
        # at equilibrium n || lab x: the spin about x is free, eta rotates about y, xi about z
        "libration_frequencies": (list(s.libration_frequencies), "rad/s"),
        "moment_of_inertia_perp (I_x)": (s.inertia_perp, "kg m^2"),
        "moment_of_inertia_axial (I_z)": (s.inertia_axial, "kg m^2"),
        "polarizability_perp (alpha_x)": (a_x, "C m^2/V"),
        "polarizability_axial (alpha_z)": (a_z, "C m^2/V"),
        "beam_waist (w0)": (s.trap.waist, "m"),
        "field_amplitude (E0)": (s.trap.field_amplitude, "V/m"),
        "trap_depth (A)": (s.depth, "J"),
        "trap_depth / k_B": (s.depth / sc.k, "K"),
        "omega": (s.omega, "rad/s"),
        "omega_xi": (s.omega_xi, "rad/s"),
        "omega_eta": (s.omega_eta, "rad/s"),
        "omega_c (thermal, sqrt(k_B T I_z)/I_x)": (wc, "rad/s"),
        "omega_plus (thermal omega_c)": (w_plus, "rad/s"),
        "omega_minus (thermal omega_c)": (w_minus, "rad/s"),
        "period (2 pi/omega)": (s.period, "s"),
        "periods in run": (cfg.run.duration / s.period, "1"),
        "hbar omega / k_B": (s.quantum_temperature, "K"),
        "chi R^2": (s.feedback.strength * s.feedback_length**2, "s"),
        "mean thermal energy 2 k_B T / k_B": (2 * s.temperature, "K"),
        "feedback depth chi_max R^2 k_B T/(I_x omega)": (feedback_depth(s), "1"),
        "steps per period (fast engine)": (
            float(
                cfg.run.steps_per_period
                or default_steps_per_period(s, composition(cfg.run.integrator))
            ),
            "1",
        ),
        "free rotation between kicks (run.kinetic)": (
            "exact (free symmetric top: L fixed, the axis precessing about L)",
            "",
        ),
    }
    env = s.environment
    if env.pressure > 0:
        from .noise import knudsen_number

        g_perp, g_par = s.gas_damping
        q["pressure"] = (env.pressure, "Pa")
        q["gas temperature"] = (s.gas_temperature, "K")
        q["Knudsen number (mean free path / R)"] = (
            float(knudsen_number(p, env.pressure, s.gas_temperature, env.gas)),
            "1",
        )
        q["gas damping Gamma_perp (tumbling)"] = (g_perp, "1/s")
        q["gas damping Gamma_par (spin)"] = (g_par, "1/s")
        q["gas heating of eps, 2 Gamma_perp T_gas"] = (2 * g_perp * s.gas_temperature, "K/s")
    if env.shot_noise:
        q["shot-noise heating of eps at equilibrium"] = (s.shot_noise_heating_rate, "K/s")
    if cfg.particle.shape == "dumbbell":
        q.update(_dumbbell_models(cfg, s))
    elif cfg.trap.angular_frequency is not None:
        q["omega (from laser, not used)"] = (_laser_omega(p, s), "rad/s")
    return q


#: the paper's libration frequency (Sec. IV), for comparison with the laser numbers
PAPER_OMEGA = 2.19e6


def _laser_omega(particle, s) -> float:
    """omega (rad/s) from the trap's field and the particle's polarizability anisotropy."""
    from .trap import libration_frequency, potential_depth

    depth = potential_depth(particle.polarizability_anisotropy, s.trap.field_amplitude)
    return libration_frequency(depth, s.inertia_perp)


def _dumbbell_models(cfg: Config, s) -> dict[str, Quantity]:
    """omega from the laser numbers with each polarizability model, beside the paper's."""
    from dataclasses import replace

    used = "" if cfg.trap.angular_frequency is None else ", not used"
    q: dict[str, Quantity] = {}
    for model in ("cluster", "spheroid"):
        p = replace(s.particle, polarizability_model=model)
        mark = " (this config's model)" if model == s.particle.polarizability_model else ""
        q[f"omega from laser, {model} polarizability{mark}{used}"] = (_laser_omega(p, s), "rad/s")
    q["omega of the paper (Sec. IV)"] = (PAPER_OMEGA, "rad/s")
    return q


def _rigid_quantities(cfg: Config, s) -> dict[str, Quantity]:
    from . import constants as sc

    p, rotor = s.particle, s.rotor
    w = s.libration_frequencies
    q: dict[str, Quantity] = {
        "shape": (cfg.particle.shape, ""),
        "mass": (p.mass, "kg"),
        "moments_of_inertia": (list(p.moments_of_inertia), "kg m^2"),
        "polarizability": ([list(r) for r in p.polarizability], "C m^2/V"),
        "principal polarizabilities (alpha_1 >= alpha_2 >= alpha_3)": (
            list(rotor.principal_polarizabilities),
            "C m^2/V",
        ),
        "long axis e1 (body frame)": (rotor.long_axis.tolist(), "1"),
        "middle axis e2 (body frame)": (rotor.middle_axis.tolist(), "1"),
        "libration_frequencies": (list(w), "rad/s"),
        "field_amplitude (E0)": (s.trap.field_amplitude, "V/m"),
        # U_max - U_min = w_x (alpha_1 - alpha_3): e1 turned from lab x to lab z
        "U_max - U_min, / k_B": (
            rotor.field_weights[0]
            * (rotor.principal_polarizabilities[0] - rotor.principal_polarizabilities[2])
            / sc.k,
            "K",
        ),
        "feedback_length (R_f)": (p.feedback_length, "m"),
        "chi R_f^2": (s.feedback.strength * p.feedback_length**2, "s"),
        "period of the fastest libration": (s.period, "s"),
        "periods in run": (cfg.run.duration / s.period, "1"),
        "symmetric top about body axis": (
            -1.0 if rotor.symmetry_axis is None else float(rotor.symmetry_axis),
            "(-1: none)",
        ),
    }
    if p.shape != "rigid":
        q["rotation geometry -> body (rows: body axes)"] = ([list(r) for r in p.rotation], "1")
        q["polarizability relative accuracy (estimated)"] = (p.polarizability_error, "1")
    if max(w) > 0 and min(w) >= 0:
        q["hbar omega_max / k_B"] = (sc.hbar * max(w) / sc.k, "K")
        from .ensemble import rigid_kinetic, rigid_max_rate
        from .integrators.fast_rigid import rigid_feedback_depth, rigid_step

        max_rate = rigid_max_rate(cfg, s)
        dt, per_sample = rigid_step(
            rotor,
            s.feedback,
            cfg.output.sample_interval,
            steps_per_period=cfg.run.steps_per_period,
            temperature=s.temperature,
            max_rate=max_rate,
            kinetic=rigid_kinetic(cfg),
            integrator=cfg.run.integrator,
        )
        if max_rate is not None:
            q["rotation-rate bound of the step rule (ensemble)"] = (max_rate, "rad/s")
        q["feedback depth (general body)"] = (
            rigid_feedback_depth(rotor, s.feedback, s.temperature),
            "1",
        )
        q["steps per period (fast engine)"] = (s.period / dt, "1")
        q["time step (fast engine)"] = (dt, "s")
        q["free rotation between kicks (run.kinetic)"] = (
            "exact (Jacobi elliptic functions)"
            if cfg.run.kinetic == "exact"
            else "split (symmetric top + remainder, casimir-balanced)",
            "",
        )
    env = s.environment
    if env.pressure > 0:
        q["pressure"] = (env.pressure, "Pa")
        q["gas temperature"] = (s.gas_temperature, "K")
        q["gas damping (Gamma_x, Gamma_y, Gamma_z), body axes"] = (list(s.gas_damping), "1/s")
    if env.shot_noise:
        q["shot-noise heating of eps at equilibrium"] = (s.shot_noise_heating_rate, "K/s")
    return q


def confined_modes(cfg: Config) -> list[dict]:
    """The confined libration modes of a config (docs/modes.md), one dict a mode
    (``Mode.as_info``: the keys of ``modes.MODE_COLUMNS``, units ``modes.MODE_UNITS``)."""
    from .modes import config_modes

    return [m.as_info() for m in config_modes(cfg)]
