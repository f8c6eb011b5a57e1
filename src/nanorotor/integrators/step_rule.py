"""The step-size rule of the fast engine: steps per libration period from the feedback depth.

The energy error of the default composition (blanes-moan-6) has two parts (docs/integrator.md):
the splitting error of the near-harmonic libration, the same at any temperature, and a part
proportional to the feedback's modulation depth

    feedback_depth = chi_max R^2 k_B T / (I_x omega)

(about chi R^2 <q q'> for thermal states at T). Up to WEAK_FEEDBACK_DEPTH (chi = 1e8 s/m^2 at
300 K for the paper's dumbbell) the first part dominates, and 10 steps per period keep the worst
relative energy error over 2 ms below ~4e-7; above it 13 steps keep it below 1e-6 (measured on
56 thermal states, benchmarks/accuracy_vs_steps.py). Beyond STRONG_FEEDBACK_DEPTH (chi ~ 1.1e9
s/m^2 at 300 K) the modulation itself stiffens the trap (m up to ~1 + depth eps/k_B T), so the
step shrinks as 1/sqrt(depth), up to MAX_DEFAULT_STEPS: at 760 Torr and chi = 1e11 (depth 13) the
trapped mean energy converges only from ~50 steps per period (measured: 501, 477, 441, 449,
452 K at 13, 26, 52, 104, 208; SE 8 K).

The **rate rule** (issue 22): the step must also resolve the body's own rotation. The general
engine's error grows with the rotation rate |Omega| of the fastest trajectory (at the default
split drift as (|Omega| h)^4, from the remainder of the kinetic splitting; with the exact drift
as (|Omega| h)^6, the composition's), so a body spinning or librating at large amplitude needs
more steps per libration period than the feedback depth asks. The step is the smaller of the
libration rule above and h <= RATE_STEP / Omega_max, with Omega_max a bound of the ensemble's
rotation rate from energy (:func:`rate_bound`): |Omega| <= sqrt(2 E / I_min) whenever the kinetic
energy is at most E, and T <= eps = T + U - U_min. The rule only binds when rotation is fast
(:func:`rate_limited_steps` leaves the libration rule's number as it is otherwise, so such runs
are bitwise unchanged). RATE_STEP_SPLIT and RATE_STEP_EXACT are the rotation per step at the
bound that kept the rotation-matrix error <= 1e-6 over 0.5 ms on every measured non-chaotic
state (benchmarks/step_rule_states.py, docs/integrator.md "The rate rule").
"""

from __future__ import annotations

import math

import numpy as np

from .. import constants as sc
from ..system import System
from .compositions import DEFAULT_COMPOSITION, Composition

__all__ = [
    "STEPS_WEAK_FEEDBACK",
    "STEPS_STRONG_FEEDBACK",
    "WEAK_FEEDBACK_DEPTH",
    "STRONG_FEEDBACK_DEPTH",
    "MAX_DEFAULT_STEPS",
    "steps_per_period_for",
    "choose_step",
    "feedback_depth",
    "default_steps_per_period",
    "delay_in_steps",
    "steps_per_period_for_delay",
    "RATE_STEP_SPLIT",
    "RATE_STEP_EXACT",
    "THERMAL_TAIL",
    "thermal_energy_bound",
    "rate_bound",
    "rate_limited_steps",
]

STEPS_WEAK_FEEDBACK: int = 10
STEPS_STRONG_FEEDBACK: int = 13
WEAK_FEEDBACK_DEPTH: float = 0.015
STRONG_FEEDBACK_DEPTH: float = 0.15
MAX_DEFAULT_STEPS: int = 256
#: rotation per step (rad) at the rate bound: the general engine's split drift (casimir-balanced)
RATE_STEP_SPLIT: float = 0.05
#: the same with the exact drift (kinetic="exact")
RATE_STEP_EXACT: float = 0.12
#: a thermal ensemble's energy bound is exceeded by any of its N states with this probability
THERMAL_TAIL: float = 0.1


def steps_per_period_for(depth: float) -> int:
    """Default steps per libration period for the feedback depth (see the module docstring)."""
    if not (depth >= 0.0):
        raise ValueError(f"feedback depth must be >= 0, got {depth!r}")
    if depth <= WEAK_FEEDBACK_DEPTH:
        return STEPS_WEAK_FEEDBACK
    if depth <= STRONG_FEEDBACK_DEPTH:
        return STEPS_STRONG_FEEDBACK
    scaled = STEPS_STRONG_FEEDBACK * math.sqrt(depth / STRONG_FEEDBACK_DEPTH)
    return min(MAX_DEFAULT_STEPS, math.ceil(scaled - 1e-9))


def choose_step(
    omega: float, sample_interval: float, steps_per_period: int | float = STEPS_STRONG_FEEDBACK
) -> tuple[float, int]:
    """(dt, steps_per_sample) with dt <= 2 pi/(omega steps_per_period) dividing the sample interval.

    The default is the safe step for unknown or strong feedback; the engine's default for a given
    system is :func:`default_steps_per_period`. ``steps_per_sample * dt == sample_interval`` up
    to rounding.
    """
    if not (omega > 0 and sample_interval > 0 and steps_per_period > 0):
        raise ValueError("omega, sample_interval and steps_per_period must be positive")
    target = 2.0 * math.pi / (omega * steps_per_period)
    sps = max(1, math.ceil(sample_interval / target * (1.0 - 1e-12)))
    return sample_interval / sps, sps


def feedback_depth(system: System) -> float:
    """chi_max R^2 k_B T / (I_x omega): the feedback's modulation depth for thermal states at the
    system's temperature (0 without feedback); it sets the default step."""
    fb = system.feedback
    if not fb.active:
        return 0.0
    chi_max = float(np.max(fb.strength_table()[1]))
    return (
        chi_max
        * system.feedback_length**2
        * sc.k
        * system.temperature
        / (system.inertia_perp * system.omega)
    )


def default_steps_per_period(system: System, composition: Composition = DEFAULT_COMPOSITION) -> int:
    """The default steps per libration period of the fast engine for this system: set by the
    feedback depth (:func:`steps_per_period_for`), and, with a feedback delay, at least enough
    steps that the delay spans the history the composition's interpolation needs."""
    spp = steps_per_period_for(feedback_depth(system))
    fb = system.feedback
    if fb.active:
        need = composition.min_delay_steps()
        spp = steps_per_period_for_delay(spp, system.period, fb.delay, need)
    return spp


def thermal_energy_bound(temperature: float, n_states: int, dof: int) -> float:
    """E (J) that all of ``n_states`` canonical states at ``temperature`` (K) stay below with
    probability 1 - THERMAL_TAIL: x k_B T with n Q(dof/2, x) = THERMAL_TAIL, Q the regularised
    upper incomplete gamma function (eps of a state with ``dof`` quadratic degrees of freedom
    is Gamma(dof/2)-distributed in units of k_B T; the potential's anharmonic part only lowers
    its tail)."""
    from scipy.special import gammainccinv

    if not (temperature > 0 and n_states >= 1 and dof >= 1):
        raise ValueError("temperature, n_states and dof must be positive")
    x = float(gammainccinv(0.5 * dof, min(1.0, THERMAL_TAIL / n_states)))
    return x * sc.k * temperature


def rate_bound(energy: float, inertia_min: float) -> float:
    """sqrt(2 E / I_min) (rad/s): the largest |Omega| of a rigid body whose kinetic energy is at
    most ``energy`` (J), I_min its smallest moment (kg m^2) about a rotation that counts."""
    if not (energy >= 0 and inertia_min > 0):
        raise ValueError("energy must be >= 0 and inertia_min > 0")
    return math.sqrt(2.0 * energy / inertia_min)


def rate_limited_steps(
    steps_per_period: float, omega: float, max_rate: float | None, rate_step: float
) -> float:
    """Steps per period of ``omega`` that also keep the rotation per step at ``max_rate``
    (rad/s) below ``rate_step`` (rad): ``steps_per_period`` itself (the same object, so the step
    is bitwise today's) unless 2 pi max_rate / (omega rate_step) is larger, capped at
    MAX_DEFAULT_STEPS times 4."""
    if max_rate is None or not (max_rate > 0):
        return steps_per_period
    need = 2.0 * math.pi * max_rate / (omega * rate_step)
    if need <= steps_per_period:
        return steps_per_period
    return float(min(4 * MAX_DEFAULT_STEPS, math.ceil(need * (1.0 + 1e-12))))


def delay_in_steps(delay: float, dt: float, min_steps: float) -> float:
    """tau / dt (steps) of a feedback delay ``delay`` (s) at step ``dt`` (s); ValueError when it
    is positive but shorter than ``min_steps`` (the composition's min_delay_steps)."""
    steps = delay / dt
    if delay > 0 and steps < min_steps:
        raise ValueError(
            f"feedback delay {delay:.3g} s is shorter than {min_steps:.2f} integration steps "
            f"({min_steps * dt:.3g} s), the least the delayed-signal interpolation supports; "
            "use 0 or a longer delay"
        )
    return steps


def steps_per_period_for_delay(
    steps_per_period: float, period: float, delay: float, min_steps: float
) -> float:
    """The steps per period, raised (to an integer) where a delay ``delay`` (s) would span
    fewer than ``min_steps`` steps of a libration ``period`` (s); unchanged without delay."""
    if delay <= 0:
        return steps_per_period
    need = min_steps * period / delay
    return max(steps_per_period, math.ceil(need * (1.0 + 1e-9)))
