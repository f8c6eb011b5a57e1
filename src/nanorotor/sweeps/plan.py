"""Sweep plans: the ``[sweep]`` table, its parameters, and every point's validated config.

A sweep is a base config plus a ``[sweep]`` table of swept parameters (dotted config keys)::

    [sweep]
    mode = "grid"                                              # or "zip"
    trap.ellipticity = { start = 0, stop = 0.785, num = 9 }    # a range (linspace, both ends)
    feedback.strength = ["1e7 s/m^2", "1e8 s/m^2"]             # a list; unit strings allowed

Ranges take ``start``, ``stop`` and either ``num`` (``scale = "linear"`` or ``"log"``) or
``step`` (start, start + step, ... up to stop). Every point is validated by
:func:`~nanorotor.config.parse_config` before any work is submitted; a refusal names the
parameter and the value.

Nothing here runs: :mod:`nanorotor.sweeps.run` does the work.
"""

from __future__ import annotations

import copy
import itertools
import math
import re
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..config import KEY_UNITS, Config, ConfigError, parse_config, read_toml

__all__ = ["SweepError", "SweepParameter", "SweepPlan", "plan_sweep"]

MODES = ("grid", "zip")
RANGE_KEYS = ("start", "stop", "num", "step", "scale")
#: keys a sweep may not vary: they change the shape of the arrays (or are not scalars)
UNSWEEPABLE = {
    "run.trajectories": "every point must have the same trajectory dimension",
    "run.duration": "every point must have the same time dimension",
    "output.sample_interval": "every point must have the same time dimension",
    "output.variables": "every point must record the same variables",
    **dict.fromkeys(
        ("output.statistics", "output.final", "output.psd", "output.psd_window"),
        "every point must reduce the same outputs (they share the file's variables)",
    ),
    "output.precision": "every point's series share one variable (one dtype)",
    "run.chunk_size": "the chunking does not change the results",
    "feedback.schedule": "it is a list of entries, not a scalar",
}


class SweepError(ConfigError):
    """A sweep that cannot be run; the message names the parameter (and value) and why."""


# ---------------------------------------------------------------------------------------------
# Plan: the swept parameters and every point's validated config
# ---------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class SweepParameter:
    """One swept config key and its values (resolved: SI numbers, as the point configs hold)."""

    name: str  #: dotted config key, e.g. "trap.ellipticity"
    values: tuple  #: resolved values, in sweep order
    units: str | None  #: SI unit of the values; None for strings
    spec: Any  #: the values as given (list or range table), JSON-safe

    @property
    def section(self) -> str:
        return self.name.split(".", 1)[0]

    @property
    def key(self) -> str:
        return self.name.split(".", 1)[1]


@dataclass(frozen=True)
class SweepPlan:
    """A validated sweep: base config, parameters and the config of every point (C order)."""

    base: Config
    mode: str
    parameters: tuple[SweepParameter, ...]
    points: tuple[Config, ...]

    @property
    def dims(self) -> tuple[str, ...]:
        """The sweep dimensions of the results file: one per parameter (grid) or ("point",)."""
        return tuple(p.name for p in self.parameters) if self.mode == "grid" else ("point",)

    @property
    def shape(self) -> tuple[int, ...]:
        if self.mode == "grid":
            return tuple(len(p.values) for p in self.parameters)
        return (len(self.points),)

    def index(self, i: int) -> tuple[int, ...]:
        """The file index (along :attr:`dims`) of point ``i``."""
        return tuple(int(j) for j in np.unravel_index(i, self.shape))

    def point_values(self, i: int) -> dict[str, Any]:
        """Parameter name -> value at point ``i``."""
        idx = self.index(i)
        if self.mode == "grid":
            return {p.name: p.values[j] for p, j in zip(self.parameters, idx, strict=True)}
        return {p.name: p.values[i] for p in self.parameters}

    def description(self) -> dict:
        """The sweep as stored in the file attrs (JSON)."""
        return {
            "mode": self.mode,
            "dims": list(self.dims),
            "points": len(self.points),
            "parameters": [
                {"name": p.name, "units": p.units, "values": list(p.values), "spec": p.spec}
                for p in self.parameters
            ],
        }


def _section_model(section: str):
    field = Config.model_fields.get(section)
    if field is None:
        return None
    ann = field.annotation
    if isinstance(ann, type):
        return ann
    for arg in getattr(ann, "__args__", ()):  # InitialConfig | None
        if isinstance(arg, type) and hasattr(arg, "model_fields"):
            return arg
    return None


_PART = re.compile(r"^([A-Za-z_][A-Za-z0-9_]*)((?:\[\d+\])*)$")


def _path(name: str) -> list[str | int] | None:
    """The components of a parameter name: ``particle.spheres[1].radius`` ->
    ["particle", "spheres", 1, "radius"]; None if it is not of that form."""
    out: list[str | int] = []
    for part in name.split("."):
        m = _PART.match(part)
        if m is None:
            return None
        out.append(m.group(1))
        out.extend(int(i) for i in re.findall(r"\d+", m.group(2)))
    return out


def _field_units(name: str) -> str | None:
    """The SI unit a config key is given in ("rad", "s/m^2"; "1" for plain numbers): the
    config's explicit table for section.key, the Unit marker of the field for a path into a
    list or a nested table (``particle.spheres[1].radius``)."""
    if name in KEY_UNITS:
        return KEY_UNITS[name]
    path = _path(name)
    if path is None:
        return None
    from typing import get_args

    from ..config import Unit, _unit_of

    ann: Any = _section_model(str(path[0]))
    for comp in path[1:]:
        model = _model_in(ann)
        if isinstance(comp, str):
            if model is None or comp not in model.model_fields:
                return None
            info = model.model_fields[comp]
            # pydantic keeps a plain field's Annotated markers in .metadata
            marks = [m.si for m in info.metadata if isinstance(m, Unit)]
            if marks and comp == path[-1]:
                return marks[0]
            ann = info.annotation
        else:  # a list index: the element type
            lists = [a for a in _union_args(ann) if getattr(a, "__origin__", None) is list]
            if not lists:
                return None
            ann = get_args(lists[0])[0]
    if _model_in(ann) is not None:
        return None
    return _unit_of(ann) or ("1" if ann in (int, float) else None)


def _union_args(ann: Any) -> list:
    from typing import get_args

    out, stack = [], [ann]
    while stack:
        a = stack.pop()
        args = get_args(a)
        if getattr(a, "__origin__", None) is list or not args:
            out.append(a)
        else:
            stack.extend(args)
    return out


def _model_in(ann: Any):
    for a in _union_args(ann):
        if isinstance(a, type) and hasattr(a, "model_fields"):
            return a
    return None


def _check_name(name: str, what: str = "sweep") -> None:
    """Refuse ``name`` unless it is a dotted config key (or a path into one of its lists);
    ``what`` starts the message ("sweep", "override")."""
    path = _path(name)
    if path is None or len(path) < 2 or not isinstance(path[1], str):
        raise SweepError(
            f"{what}: unknown parameter {name!r}: parameters are dotted config keys "
            "section.key, e.g. trap.ellipticity, or a path into a list such as "
            "particle.spheres[1].radius or particle.semi_axes[0]"
        )
    section, key = str(path[0]), str(path[1])
    model = _section_model(section)
    if model is None:
        sections = ", ".join(Config.model_fields)
        raise SweepError(
            f"{what}: unknown parameter {name!r}: no config section {section!r} "
            f"(sections: {sections})"
        )
    if key not in model.model_fields:
        keys = ", ".join(model.model_fields)
        raise SweepError(
            f"{what}: unknown parameter {name!r}: section [{section}] has no key "
            f"{key!r} (keys: {keys})"
        )
    if what == "sweep" and name in UNSWEEPABLE:
        raise SweepError(f"sweep: parameter {name!r} cannot be swept: {UNSWEEPABLE[name]}")


def _is_range(value: Any) -> bool:
    return isinstance(value, Mapping) and any(k in value for k in RANGE_KEYS)


def _flatten(spec: Mapping) -> tuple[str, list[tuple[str, Any]]]:
    """(mode, [(dotted name, values or range)]) of a [sweep] table (nested or quoted keys)."""
    if not isinstance(spec, Mapping):
        raise SweepError(f"sweep: expected a table of parameters, got {spec!r}")
    mode = spec.get("mode", "grid")
    if mode not in MODES:
        raise SweepError(f"sweep: mode must be one of {', '.join(MODES)}, got {mode!r}")
    params: list[tuple[str, Any]] = []

    def walk(prefix: str, table: Mapping) -> None:
        for k, v in table.items():
            name = f"{prefix}.{k}" if prefix else str(k)
            if isinstance(v, Mapping) and not _is_range(v):
                walk(name, v)
            else:
                params.append((name, v))

    walk("", {k: v for k, v in spec.items() if k != "mode"})
    if not params:
        raise SweepError(
            "sweep: no parameters to sweep (add e.g. "
            "trap.ellipticity = { start = 0, stop = 0.785, num = 9 })"
        )
    names = [n for n, _ in params]
    dup = {n for n in names if names.count(n) > 1}
    if dup:
        raise SweepError(f"sweep: parameter {sorted(dup)[0]!r} is given twice")
    return mode, params


def _json_safe(value: Any) -> Any:
    if isinstance(value, Mapping):
        return {str(k): _json_safe(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_json_safe(v) for v in value]
    if isinstance(value, np.generic):
        return value.item()
    return value


def _set(data: dict, name: str, value: Any, what: str = "sweep parameter") -> dict:
    """A copy of the config dict with the value at ``name`` (a key, or a path into a list or
    table that the base config must already hold); ``what`` names it in errors."""
    out = copy.deepcopy(data)
    path = _path(name)
    if path is None or len(path) == 2:
        section, key = name.split(".", 1)
        sec = out.get(section)
        out[section] = dict(sec) if isinstance(sec, Mapping) else {}
        out[section][key] = value
        return out
    node: Any = out
    for depth, comp in enumerate(path):
        inside = ".".join(str(c) for c in path[:depth])
        if isinstance(comp, int) and not (isinstance(node, list) and comp < len(node)):
            held = len(node) if isinstance(node, list) else 0
            raise SweepError(
                f"{what} {name!r}: the base config's list {inside} has no item "
                f"{comp} (it holds {held}); a path into a list needs the item in the base config"
            )
        if depth == len(path) - 1:
            break
        try:
            node = node[comp]
        except (KeyError, TypeError):
            raise SweepError(
                f"{what} {name!r}: the base config has no {comp!r} in {inside!r}: "
                "a path into a list or table needs the base config to hold it"
            ) from None
    last = path[-1]
    if isinstance(last, str) and not isinstance(node, dict):
        raise SweepError(f"{what} {name!r}: {last!r} is not inside a table")
    node[last] = value
    return out


def _resolved_at(cfg: Config, name: str) -> Any:
    """The validated config's value at ``name`` (a key or a path)."""
    node: Any = cfg
    for comp in _path(name) or name.split("."):
        node = node[comp] if isinstance(comp, int) else getattr(node, comp)
    return node


def _resolve_one(base_data: dict, name: str, value: Any) -> Any:
    """The value as the validated config holds it (SI); refuses it naming parameter and value."""
    if isinstance(value, list | tuple | Mapping) or value is None:
        raise SweepError(f"sweep parameter {name!r}: value {value!r} is not a single value")
    path = _path(name)
    if path is not None and len(path) > 2:
        # a path into a list (geometry): one item changed alone may not make a valid body
        # (spheres that overlap until their centres move too), so the value is converted to SI
        # here and the whole point is validated once all its parameters are set
        return _si_value(name, value)
    try:
        cfg = parse_config(_set(base_data, name, value), f"(sweep point {name} = {value!r})")
    except ConfigError as exc:
        raise SweepError(f"sweep parameter {name!r}: value {value!r} is refused: {exc}") from None
    resolved = _resolved_at(cfg, name)
    if isinstance(resolved, bool) or not isinstance(resolved, int | float | str):
        raise SweepError(
            f"sweep parameter {name!r}: value {value!r} resolves to {resolved!r}, "
            "not a number or a string"
        )
    return resolved


def _si_value(name: str, value: Any) -> float:
    """A number (SI) or a quantity string converted to the parameter's SI unit."""
    from ..units import to_si

    if isinstance(value, bool) or not isinstance(value, int | float | str):
        raise SweepError(f"sweep parameter {name!r}: value {value!r} is not a number or quantity")
    units = _field_units(name)
    if units is None:
        raise SweepError(f"sweep parameter {name!r}: not a numeric config value")
    try:
        v = to_si(value, units)
    except ValueError as exc:
        raise SweepError(f"sweep parameter {name!r}: value {value!r} is refused: {exc}") from None
    if not math.isfinite(v):
        raise SweepError(f"sweep parameter {name!r}: value {value!r} is not finite")
    return float(v)


def _range_values(base_data: dict, name: str, spec: Mapping) -> list:
    unknown = [k for k in spec if k not in RANGE_KEYS]
    if unknown:
        raise SweepError(
            f"sweep parameter {name!r}: unknown range key {unknown[0]!r} "
            f"(a range takes {', '.join(RANGE_KEYS)})"
        )
    for k in ("start", "stop"):
        if k not in spec:
            raise SweepError(
                f"sweep parameter {name!r}: a range needs start and stop (missing {k})"
            )
    if ("num" in spec) == ("step" in spec):
        raise SweepError(f"sweep parameter {name!r}: a range needs exactly one of num or step")
    scale = spec.get("scale", "linear")
    if scale not in ("linear", "log"):
        raise SweepError(f"sweep parameter {name!r}: scale must be linear or log, got {scale!r}")

    def end(v):  # a unit string is converted by the key's own validator
        return v if isinstance(v, int | float) else _resolve_one(base_data, name, v)

    start, stop = end(spec["start"]), end(spec["stop"])
    for label, v in (("start", start), ("stop", stop)):
        if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
            raise SweepError(
                f"sweep parameter {name!r}: range {label} must be a finite number "
                f"or quantity, got {spec[label]!r}"
            )
    if "num" in spec:
        num = spec["num"]
        if isinstance(num, bool) or not isinstance(num, int):
            raise SweepError(f"sweep parameter {name!r}: num must be an integer, got {num!r}")
        if num < 1:
            raise SweepError(
                f"sweep parameter {name!r}: empty range: num must be >= 1, got num = {num}"
            )
        if scale == "log":
            if start <= 0 or stop <= 0:
                raise SweepError(
                    f"sweep parameter {name!r}: a log range needs start, stop > 0 "
                    f"(got {start!r}, {stop!r})"
                )
            vals = np.geomspace(float(start), float(stop), num)
        else:
            vals = np.linspace(float(start), float(stop), num)
        if num > 1 and start == stop:
            raise SweepError(
                f"sweep parameter {name!r}: degenerate range: start = stop = "
                f"{start!r} with num = {num} repeats one value"
            )
        return [float(v) for v in vals]
    if scale == "log":
        raise SweepError(f"sweep parameter {name!r}: a log range takes num, not step")
    step = spec["step"]
    if isinstance(step, str):
        from ..units import to_si

        units = _field_units(name)
        try:
            step = to_si(step, units or "1")
        except ValueError as exc:
            raise SweepError(f"sweep parameter {name!r}: step {step!r}: {exc}") from None
    if (
        isinstance(step, bool)
        or not isinstance(step, int | float)
        or not step
        or not math.isfinite(step)
    ):
        raise SweepError(f"sweep parameter {name!r}: step must be a nonzero number, got {step!r}")
    n = math.floor((stop - start) / step * (1 + 1e-12) + 1e-9) + 1
    if n < 1:
        raise SweepError(
            f"sweep parameter {name!r}: empty range: from {start!r} by {step!r} "
            f"never reaches {stop!r}"
        )
    if all(isinstance(v, int) for v in (start, stop, step)):
        return [start + k * step for k in range(n)]
    return [float(start + k * step) for k in range(n)]


def plan_sweep(base: Config | Mapping | str | Path, spec: Mapping | None = None) -> SweepPlan:
    """Validate a sweep: every parameter, every value and every point; nothing is run.

    ``base`` is a config (a :class:`Config`, a TOML-like dict or a TOML path); ``spec`` the
    ``[sweep]`` table, or None to take it from the base. Raises :class:`SweepError`.
    """
    base_data, file_spec = _base_data(base)
    if spec is None:
        spec = file_spec
    elif file_spec is not None:
        raise SweepError("sweep: the base config has a [sweep] table and a sweep was also given")
    if spec is None:
        raise SweepError("sweep: no [sweep] table (add one with the parameters to sweep)")
    try:
        base_cfg = parse_config(base_data, "(sweep base)")
    except ConfigError as exc:
        raise SweepError(f"sweep: the base config is invalid: {exc}") from None
    mode, raw = _flatten(spec)
    params = []
    for name, values in raw:
        _check_name(name)
        if _is_range(values):
            given = _range_values(base_data, name, values)
        elif isinstance(values, list | tuple):
            given = list(values)
            if not given:
                raise SweepError(f"sweep parameter {name!r}: empty list of values")
        else:
            raise SweepError(
                f"sweep parameter {name!r}: expected a list of values or a range "
                f"{{ start, stop, num }}, got {values!r}"
            )
        resolved = tuple(_resolve_one(base_data, name, v) for v in given)
        kinds = {type(v) for v in resolved}
        if len(kinds) > 1 and not kinds <= {int, float}:
            raise SweepError(f"sweep parameter {name!r}: values of mixed kinds {resolved!r}")
        if float in kinds:
            resolved = tuple(float(v) for v in resolved)
        if mode == "grid" and len(set(resolved)) < len(resolved):
            raise SweepError(
                f"sweep parameter {name!r}: values repeat {list(resolved)!r}; a grid "
                "dimension needs distinct values"
            )
        params.append(SweepParameter(name, resolved, _field_units(name), _json_safe(values)))
    if mode == "zip":
        lengths = {p.name: len(p.values) for p in params}
        if len(set(lengths.values())) > 1:
            shown = ", ".join(f"{n} has {k}" for n, k in lengths.items())
            raise SweepError(f"sweep: zip mode needs lists of equal length: {shown} values")
        combos = [tuple(p.values[i] for p in params) for i in range(len(params[0].values))]
    else:
        combos = list(itertools.product(*(p.values for p in params)))
    points = []
    for combo in combos:
        data = base_data
        for p, v in zip(params, combo, strict=True):
            data = _set(data, p.name, v)
        shown = ", ".join(f"{p.name} = {v!r}" for p, v in zip(params, combo, strict=True))
        try:
            points.append(parse_config(data, f"(sweep point {shown})"))
        except ConfigError as exc:
            raise SweepError(f"sweep point {shown} is refused: {exc}") from None
    return SweepPlan(base_cfg, mode, tuple(params), tuple(points))


def _base_data(base) -> tuple[dict, Mapping | None]:
    """(config dict without [sweep], the [sweep] table or None)."""
    if isinstance(base, Config):
        return base.to_toml_dict(), None
    if isinstance(base, str | Path):
        try:
            data = read_toml(base)
        except ConfigError as exc:
            raise SweepError(str(exc)) from None
    elif isinstance(base, Mapping):
        data = copy.deepcopy(dict(base))
    else:
        raise SweepError(f"sweep: base config must be a Config, dict or path, got {base!r}")
    spec = data.pop("sweep", None)
    return data, spec
