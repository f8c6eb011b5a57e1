"""Which engine runs a config: the one table of what each engine supports.

There is one model -- a rigid body in the trap -- and two engines for it:

* ``"symmetric"``: the symmetric top's fast path (Euler-angle/vector state, the paper's
  equations; measured 2.2-2.7x cheaper per step on the dumbbell), for ``shape = "dumbbell"``
  and ``"spheroid"``;
* ``"general"``: the general rigid body (quaternion and body angular momentum), for every shape,
  the symmetric tops included (their moments and polarizability tensor, the same gas damping
  and shot noise).

``run.engine = "auto"`` (the default, absent from the resolved config) takes the symmetric
engine for a symmetric top unless the config uses something only the general engine has, and
the general engine otherwise; ``"symmetric"`` or ``"general"`` force one and are refused with
the table's reason when the config uses something that engine lacks. :data:`FEATURES` is that
table; :func:`choose_engine` reads it (the config validation calls it) and
:func:`features_markdown` prints it for docs/rigid_body.md (a test checks the docs hold it).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING

if TYPE_CHECKING:  # pragma: no cover
    from .config import Config

__all__ = ["ENGINES", "FEATURES", "Feature", "choose_engine", "features_markdown", "used"]

ENGINES = ("symmetric", "general")


@dataclass(frozen=True)
class Feature:
    """One row of the table: what a config uses (``name``, as its keys say it), whether each
    engine has it, and why the engine without it does not (``why``: the physics or the missing
    piece, for the refusal)."""

    name: str
    symmetric: bool
    general: bool
    why: str
    used: Callable[[Config], bool]

    def supported(self, engine: str) -> bool:
        return self.symmetric if engine == "symmetric" else self.general


def _named(cfg: Config) -> set[str]:
    """Every variable the config's [output] names (written or reduced)."""
    out = cfg.output
    return {*out.variables, *(out.statistics or ()), *(out.final or ()), *(out.psd or ())}


def _traces(cfg: Config) -> bool:
    return bool({"p45", "px"} & _named(cfg))


def _axis_along_z(cfg: Config) -> bool:
    i = cfg.initial
    if i is None or not i.by_quaternion:
        return False
    w, x, y, z = i.unit_quaternion()
    return abs(1.0 - 2.0 * (x * x + y * y)) > 1.0 - 1e-12  # R_zz = cos(beta) = +-1


def _symmetric_signals() -> tuple[str, ...]:
    from .feedback import SIGNALS

    return SIGNALS


#: the table: every feature that one engine lacks (everything else both have)
FEATURES: tuple[Feature, ...] = (
    Feature(
        "a body that is not a symmetric top (shape = 'ellipsoid', 'cluster', 'rigid')",
        False,
        True,
        "the symmetric engine's state is the symmetry axis and the spin about it",
        lambda c: not c.particle.symmetric,
    ),
    Feature(
        "feedback.signal with zeta, or another sum than none, py, pz, py+pz, xi, eta, xi+eta",
        False,
        True,
        "zeta (m_z) needs the spin angle, which the symmetric engine does not track, and its "
        "compiled signals are those seven",
        lambda c: c.feedback.signal not in _symmetric_signals(),
    ),
    Feature(
        "output.variables 'quaternion' or 'mode_energy', output 'occupation' (variables, "
        "statistics, final or psd)",
        False,
        True,
        "all need the spin angle, which the symmetric engine does not track (the phonons of "
        "each mode come from its mode energy)",
        lambda c: (
            bool({"quaternion", "mode_energy"} & set(c.output.variables))
            or "occupation" in _named(c)
        ),
    ),
    Feature(
        "[measurement] (a measured loop: feedback.law = 'cold-damping', 'lqg', or parametric "
        "on the record), output 'record', 'estimate', 'estimate_rate'",
        False,
        True,
        "the measured loop runs in the general kernel, on the modes of the one small-angle "
        "theory (a symmetric top runs it there)",
        lambda c: (
            c.measurement is not None
            or c.feedback.linear
            or bool({"record", "estimate", "estimate_rate"} & set(c.output.variables))
        ),
    ),
    Feature(
        "trap.beam = 'gaussian' (the centre of mass in the focus), output 'position', "
        "'velocity', 'com_energy'",
        False,
        True,
        "the centre of mass moves in the general kernel, with the rotation it is coupled to "
        "(a symmetric top runs it there)",
        lambda c: c.trap.beam == "gaussian",
    ),
    Feature(
        "initial.quaternion with the symmetry axis along lab z (beta = 0 or pi)",
        False,
        True,
        "the symmetric engine's Euler angles are singular there",
        _axis_along_z,
    ),
    Feature(
        "environment.rotational_damping",
        False,
        True,
        "a symmetric top's gas damping follows from its shape and the gas",
        lambda c: c.environment.rotational_damping is not None,
    ),
    Feature(
        "run.step_rule = 'any-state'",
        False,
        True,
        "the symmetric engine's step follows from the libration alone (its tail states' error "
        "is measured in docs/integrator.md)",
        lambda c: c.run.step_rule == "any-state",
    ),
    Feature(
        "trap.angular_frequency with noise.shot_noise",
        True,
        False,
        "the general engine's shot noise follows from the field E0 that sets the torque, and "
        "angular_frequency sets omega without the laser's field: give the laser's power and "
        "numerical_aperture (or trap.field_amplitude) instead",
        lambda c: c.trap.angular_frequency is not None and c.noise.shot_noise,
    ),
    Feature(
        "trap.angular_frequency with output p45 / px (detector traces)",
        True,
        False,
        "the traces are powers ~ E0^2, and the general engine's E0 is the field that gives "
        "angular_frequency, not the laser's (the symmetric engine's traces use the laser's): "
        "give the laser's power and numerical_aperture (or trap.field_amplitude) instead",
        lambda c: c.trap.angular_frequency is not None and _traces(c),
    ),
)


def used(cfg: Config) -> list[Feature]:
    """The rows of :data:`FEATURES` that ``cfg`` uses."""
    return [f for f in FEATURES if f.used(cfg)]


def _refusal(engine: str, missing: list[Feature]) -> str:
    rows = "; ".join(f"{f.name} ({f.why})" for f in missing)
    return f"run.engine = {engine!r} cannot run this config: {rows}"


def choose_engine(cfg: Config) -> str:
    """The engine that runs ``cfg`` ("symmetric" or "general"), by ``run.engine`` and the
    table. Raises ValueError naming the keys (and why) when no engine has all of them."""
    features = used(cfg)
    requested = cfg.run.engine or "auto"
    if requested != "auto":
        missing = [f for f in features if not f.supported(requested)]
        if missing:
            raise ValueError(_refusal(requested, missing))
        return requested
    for engine in ENGINES:
        if all(f.supported(engine) for f in features):
            return engine
    needs_general = [f.name for f in features if not f.symmetric]
    needs_symmetric = [f.name for f in features if not f.general]
    raise ValueError(
        f"this config combines {', '.join(needs_general)} with {', '.join(needs_symmetric)}: "
        "no engine has both ("
        + "; ".join(f"{f.name}: {f.why}" for f in features if not f.general)
        + ")"
    )


def features_markdown() -> str:
    """The table as Markdown (docs/rigid_body.md holds it; tests/test_engines.py checks)."""
    mark = {True: "yes", False: "no"}
    lines = [
        "| what the config uses | symmetric engine | general engine | why the other lacks it |",
        "|---|---|---|---|",
    ]
    for f in FEATURES:
        lines.append(f"| {f.name} | {mark[f.symmetric]} | {mark[f.general]} | {f.why} |")
    return "\n".join(lines)
