"""Parameter sweeps on Dask: ``nanorotor sweep CONFIG --output F.nc [--scheduler ADDRESS]``.

A sweep is a base config plus a ``[sweep]`` table of swept parameters (dotted config keys)::

    [sweep]
    mode = "grid"                                              # or "zip"
    trap.ellipticity = { start = 0, stop = 0.785, num = 9 }    # a range (linspace, both ends)
    feedback.strength = ["1e7 s/m^2", "1e8 s/m^2"]             # a list; unit strings allowed

Ranges take ``start``, ``stop`` and either ``num`` (``scale = "linear"`` or ``"log"``) or
``step`` (start, start + step, ... up to stop). Every point is validated by
:func:`~nanorotor.config.parse_config` before any work is submitted; a refusal names the
parameter and the value.

Data flow: plan (all points validated) -> chunks of trajectories of every point, each a pure
function of (point config, trajectory indices) -> Dask futures (local cluster or a remote
scheduler; ``retries`` and Dask's rescheduling of a lost worker's tasks) -> each finished chunk
written atomically, on the client, to ``<output>.chunks/`` -> all chunks assembled in a fixed
order into ``<output>.partial`` -> renamed to ``<output>``. The file therefore does not depend on
the scheduler, the number of workers or the order in which chunks finish, and a killed client
continues with ``resume=True`` from the chunks it had written.
"""

from __future__ import annotations

import copy
import itertools
import json
import math
import re
import threading
import uuid
import warnings
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ._version import __version__
from .config import KEY_UNITS, Config, ConfigError, parse_config, read_toml
from .io import (
    ChunkStore,
    Coordinate,
    PointGrid,
    chunks_bytes,
    config_fingerprint,
    ensure_space,
    planned_bytes,
    results_file_bytes,
    write_results,
)
from .outputs.wiring import output_plan, size_kwargs
from .safety import OutputLock, SignalGuard, finished_results, shrink_hint, write_failure
from .variables import TRAJECTORY_VARIABLES

__all__ = [
    "SweepError",
    "SweepParameter",
    "SweepPlan",
    "plan_sweep",
    "run_sweep",
]

ProgressFn = Callable[[int, int], None]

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

SUMMARY_ATTRS: dict[str, dict[str, str]] = {
    "final_energy_mean": {
        "units": "K",
        "long_name": "mean over trajectories of energy at the last sample (t = run.duration)",
    },
    "final_energy_sem": {
        "units": "K",
        "long_name": "standard error of final_energy_mean: std (ddof = 1) / sqrt(trajectories); "
        "NaN for a single trajectory",
    },
    "initial_energy_mean": {"units": "K", "long_name": "mean over trajectories of energy at t = 0"},
    "initial_energy_sem": {
        "units": "K",
        "long_name": "standard error of initial_energy_mean (ddof = 1); NaN for one trajectory",
    },
    "energy_mean": {"units": "K", "long_name": "mean over trajectories of energy, per sample"},
    "clip_count_total": {
        "units": "1",
        "long_name": "sum over trajectories of clip_count (samples with 1 + chi R^2 q q' < 0)",
    },
    "clipped_trajectories": {
        "units": "1",
        "long_name": "number of trajectories with clip_count > 0",
    },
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

    from .config import Unit, _unit_of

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


def _check_name(name: str) -> None:
    path = _path(name)
    if path is None or len(path) < 2 or not isinstance(path[1], str):
        raise SweepError(
            f"sweep: unknown parameter {name!r}: parameters are dotted config keys "
            "section.key, e.g. trap.ellipticity, or a path into a list such as "
            "particle.spheres[1].radius or particle.semi_axes[0]"
        )
    section, key = str(path[0]), str(path[1])
    model = _section_model(section)
    if model is None:
        sections = ", ".join(Config.model_fields)
        raise SweepError(
            f"sweep: unknown parameter {name!r}: no config section {section!r} "
            f"(sections: {sections})"
        )
    if key not in model.model_fields:
        keys = ", ".join(model.model_fields)
        raise SweepError(
            f"sweep: unknown parameter {name!r}: section [{section}] has no key "
            f"{key!r} (keys: {keys})"
        )
    if name in UNSWEEPABLE:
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


def _set(data: dict, name: str, value: Any) -> dict:
    """A copy of the config dict with the value at ``name`` (a key, or a path into a list or
    table that the base config must already hold)."""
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
                f"sweep parameter {name!r}: the base config's list {inside} has no item "
                f"{comp} (it holds {held}); a path into a list needs the item in the base config"
            )
        if depth == len(path) - 1:
            break
        try:
            node = node[comp]
        except (KeyError, TypeError):
            raise SweepError(
                f"sweep parameter {name!r}: the base config has no {comp!r} in {inside!r}: "
                "a path into a list or table needs the base config to hold it"
            ) from None
    last = path[-1]
    if isinstance(last, str) and not isinstance(node, dict):
        raise SweepError(f"sweep parameter {name!r}: {last!r} is not inside a table")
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
    from .units import to_si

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
        from .units import to_si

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


# ---------------------------------------------------------------------------------------------
# Work: one chunk of one point (runs on a Dask worker)
# ---------------------------------------------------------------------------------------------

_KERNEL_LOCK = threading.Lock()


def _chunk_task(resolved: dict, start: int, stop: int, version: str) -> dict[str, np.ndarray]:
    """Observables of trajectories start..stop of the point config ``resolved`` (pure)."""
    if version != __version__:
        raise RuntimeError(
            f"nanorotor version mismatch: the client runs {version}, this worker "
            f"{__version__}; install the same version everywhere"
        )
    import numba

    from .ensemble import chunk_result

    cfg = parse_config(resolved, "(sweep chunk)")
    idx = np.arange(start, stop)
    try:
        layer = numba.threading_layer()
    except ValueError:  # no parallel kernel has run yet in this process
        layer = None
    if layer in (None, "workqueue"):  # workqueue is not thread-safe: one kernel at a time
        with _KERNEL_LOCK:
            return chunk_result(cfg, idx, workers=1)
    return chunk_result(cfg, idx, workers=1)


# ---------------------------------------------------------------------------------------------
# Assembly: chunk files -> one results file, in a fixed order
# ---------------------------------------------------------------------------------------------


def _coordinate_data(values: tuple) -> np.ndarray:
    if all(isinstance(v, str) for v in values):
        return np.array(values, dtype=object)
    if all(isinstance(v, int) for v in values):
        return np.array(values, dtype=np.int64)
    return np.array(values, dtype=np.float64)


def _sem(x: np.ndarray) -> float:
    return float(x.std(ddof=1) / math.sqrt(x.size)) if x.size > 1 else math.nan


def _grid(plan: SweepPlan) -> tuple[PointGrid, tuple[str, ...]]:
    """The sweep's leading dimensions and parameter coordinates (and, in zip mode, the names
    the other per-point variables list in their "coordinates" attribute)."""
    coords = []
    if plan.mode != "grid":
        coords.append(
            Coordinate(
                "point",
                ("point",),
                np.arange(plan.shape[0], dtype=np.int64),
                {"long_name": "sweep point (zip mode)"},
            )
        )
    for p in plan.parameters:
        attrs = {"units": p.units} if p.units is not None else {}
        attrs |= {"long_name": f"swept config key {p.name}", "config_key": p.name}
        dims = (p.name,) if plan.mode == "grid" else ("point",)
        coords.append(Coordinate(p.name, dims, _coordinate_data(p.values), attrs))
    zipped = tuple(p.name for p in plan.parameters) if plan.mode != "grid" else ()
    return PointGrid(plan.dims, plan.shape, tuple(coords)), zipped


class _PointSummaries:
    """Per-point ensemble summaries of a sweep, accumulated chunk by chunk in the writer's
    fixed order (so they do not depend on chunking): final/initial energy mean and SEM, the
    mean energy over time, clip counts."""

    def __init__(self, plan: SweepPlan) -> None:
        base = plan.base
        self.N, self.S, self.shape = base.run.trajectories, base.n_samples, plan.shape
        self.has_energy = "energy" in base.output.variables
        names = (
            ["final_energy_mean", "final_energy_sem", "initial_energy_mean", "initial_energy_sem"]
            if self.has_energy
            else []
        ) + ["clip_count_total", "clipped_trajectories"]
        self.data = {
            n: np.zeros(self.shape, dtype=np.int64 if n.startswith("clip") else np.float64)
            for n in names
        }
        self.energy_mean = np.zeros((*self.shape, self.S)) if self.has_energy else None
        self._point = -1

    def _start(self, i: int) -> None:
        self._point = i
        self.first, self.last = np.empty(self.N), np.empty(self.N)
        self.acc = np.zeros(self.S)
        self.clips = np.empty(self.N, dtype=np.int64)

    def _close(self, idx: tuple[int, ...]) -> None:
        if self.has_energy:
            self.data["final_energy_mean"][idx] = self.last.mean()
            self.data["final_energy_sem"][idx] = _sem(self.last)
            self.data["initial_energy_mean"][idx] = self.first.mean()
            self.data["initial_energy_sem"][idx] = _sem(self.first)
            self.energy_mean[idx] = self.acc / self.N
        self.data["clip_count_total"][idx] = self.clips.sum()
        self.data["clipped_trajectories"][idx] = np.count_nonzero(self.clips)

    def add(self, i: int, idx: tuple[int, ...], start: int, arrays: dict) -> None:
        if i != self._point:
            self._start(i)
        stop = start + arrays["clip_count"].shape[0]
        self.clips[start:stop] = arrays["clip_count"]
        if self.has_energy:
            e = arrays["energy"]
            self.first[start:stop] = e[:, 0]
            self.last[start:stop] = e[:, -1]
            for row in e:  # trajectory order: the sum does not depend on chunking
                self.acc += row
        if stop == self.N:
            self._close(idx)

    def write(self, f, dims: tuple[str, ...], zipped: tuple[str, ...]) -> None:
        for name, data in self.data.items():
            v = f.create_variable(name, dims, data=data)
            for key, val in SUMMARY_ATTRS[name].items():
                v.attrs[key] = val
        # with [output] statistics = ["energy"] the file has energy_mean of the reductions
        if self.has_energy and "energy_mean" not in f.variables:
            v = f.create_variable("energy_mean", dims + ("time",), data=self.energy_mean)
            for key, val in SUMMARY_ATTRS["energy_mean"].items():
                v.attrs[key] = val
        if zipped:
            for v in f.variables.values():
                if v.dimensions and v.dimensions[0] == "point" and v.name not in zipped:
                    if v.name != "point":
                        v.attrs["coordinates"] = " ".join(zipped)


def _assemble(
    plan: SweepPlan,
    store: ChunkStore,
    bounds: list[tuple[int, int]],
    output: Path,
    attrs: dict,
    check: Callable[[], None] | None = None,
) -> None:
    """The sweep's results file: the per-trajectory series of every point (io.write_results),
    the per-point summaries and, with ``[output]`` reductions, their statistics per point."""
    grid, zipped = _grid(plan)
    summaries = _PointSummaries(plan)
    write_results(
        store,
        output,
        variables=plan.base.output.variables,
        times=plan.base.sample_times(),
        n_traj=plan.base.run.trajectories,
        bounds=bounds,
        attrs=attrs,
        grid=grid,
        check=check,
        on_chunk=summaries.add,
        finish=lambda f: summaries.write(f, plan.dims, zipped),
        reductions=output_plan(plan.base),
        series_dtype=plan.base.output.series_dtype,
    )


# ---------------------------------------------------------------------------------------------
# Run
# ---------------------------------------------------------------------------------------------


def _file_attrs(plan: SweepPlan) -> dict:
    from .ensemble import file_attrs

    attrs = file_attrs(plan.base)
    attrs["title"] = "nanorotor sweep"
    attrs["sweep_mode"] = plan.mode
    attrs["sweep"] = json.dumps(plan.description(), sort_keys=True)
    return attrs


def _check_versions(client) -> None:
    """Refuse a cluster whose workers run another nanorotor (or none)."""
    import importlib.metadata

    try:
        found = client.run(importlib.metadata.version, "nanorotor")
    except Exception as exc:  # PackageNotFoundError, or a worker that cannot run it
        raise SweepError(
            f"a Dask worker has no nanorotor installed ({exc!r}); install nanorotor "
            f"{__version__} in every worker's environment"
        ) from None
    bad = {w: v for w, v in found.items() if v != __version__}
    if bad:
        w, v = next(iter(bad.items()))
        raise SweepError(
            f"Dask worker {w} runs nanorotor {v}, this client {__version__}; "
            "install the same version everywhere"
        )


def run_sweep(
    base: Config | Mapping | str | Path,
    sweep_spec: Mapping | None,
    output: str | Path,
    *,
    client=None,
    scheduler: str | None = None,
    workers: int | None = None,
    resume: bool = False,
    progress: ProgressFn | None = None,
    chunk_size: int | None = None,
    retries: int = 2,
    overwrite: bool = True,
    notify: Callable[[str], None] | None = None,
) -> Path:
    """Run a sweep and write ``output`` (netCDF); return its path.

    ``base``: a :class:`Config`, a TOML-like dict or a TOML path (its ``[sweep]`` table is used
    when ``sweep_spec`` is None). Work goes to ``client`` (a ``distributed.Client``, left open),
    or to the scheduler at ``scheduler`` ("tcp://host:8786"), or else to a local cluster of
    ``workers`` processes (default: all cores). Every finished chunk is checkpointed in
    ``<output>.chunks/``; ``resume`` reuses the chunks of an interrupted identical sweep.
    ``progress(done, total)`` is called with trajectories (over all points) done. The file does
    not depend on the scheduler, the workers, ``chunk_size`` or completion order.
    Raises :class:`SweepError` (before any work is submitted) for a malformed sweep. The local
    cluster starts worker processes by spawning: call this under ``if __name__ == "__main__":``
    in a script.

    Existing results, a second run on the same output, a full disk and SIGINT/SIGTERM behave
    as in :func:`~nanorotor.ensemble.run_ensemble` (``overwrite``, ``notify``; a signal
    cancels the chunks not yet finished and keeps the written ones).
    """
    plan = plan_sweep(base, sweep_spec)
    output = Path(output)
    if output.suffix != ".nc":
        raise SweepError(f"output must end in .nc, got {output}")
    if client is not None and scheduler is not None:
        raise SweepError("give either client or scheduler, not both")
    if workers is not None:
        if client is not None or scheduler is not None:
            raise SweepError(
                "workers sizes the local cluster only; size a remote cluster with "
                "`dask worker --nworkers N --nthreads 1`"
            )
        if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
            raise SweepError(f"workers must be an integer >= 1, got {workers!r}")
    if retries < 0:
        raise SweepError(f"retries must be >= 0, got {retries}")
    size = chunk_size or plan.base.run.chunk_size
    if size < 1:
        raise SweepError(f"chunk_size must be >= 1, got {size}")
    N = plan.base.run.trajectories
    resolved = [p.to_toml_dict() for p in plan.points]
    fingerprint = config_fingerprint(
        {"sweep": plan.description(), "points": resolved, "_chunk": size, "_version": __version__}
    )
    try:
        output.parent.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise write_failure(output, 0, exc, "", "") from None
    expected = {"config": plan.base.to_toml_dict(), "sweep": plan.description()}
    with OutputLock(output), SignalGuard(notify) as guard:
        note = finished_results(output, expected, resume=resume, overwrite=overwrite)
        if note:
            (notify or _log)(note)
            return output
        total = len(plan.points) * N
        store = ChunkStore(
            output,
            {"kind": "sweep", **expected, "chunk_size": size},
            resume=resume,
            overwrite=overwrite,
            total=total,
            hint=shrink_hint(plan.base),
            notify=notify,
        )
        S, names = plan.base.n_samples, plan.base.output.variables
        kw = size_kwargs(plan.base)
        results_bytes = results_file_bytes([*names, *TRAJECTORY_VARIABLES], N, S, plan.shape, **kw)
        if not store.chunks:  # by arithmetic, before any list of chunks is made
            try:
                ensure_space(
                    store,
                    [chunks_bytes(names, N, S, size, copies=len(plan.points), **kw)],
                    output,
                    results_bytes,
                )
            except BaseException:
                store.remove()
                raise
        bounds = [(s, min(N, s + size)) for s in range(0, N, size)]
        tasks = [
            (i * len(bounds) + c, i, b)
            for i in range(len(plan.points))
            for c, b in enumerate(bounds)
        ]
        pending = [t for t in tasks if not store.done(t[0])]
        done = total - sum(b[1] - b[0] for _, _, b in pending)
        try:
            if store.chunks:  # resuming: what is left
                ensure_space(
                    store,
                    [planned_bytes(names, b[1] - b[0], S, **kw) for _, _, b in pending],
                    output,
                    results_bytes,
                )
            if progress:
                progress(done, total)
            if pending:
                with _connect(client, scheduler, workers) as cl:
                    _check_versions(cl)
                    done = _execute(
                        cl,
                        plan,
                        resolved,
                        pending,
                        store,
                        fingerprint,
                        retries,
                        done,
                        total,
                        progress,
                        guard,
                    )
            guard.check(done, total)
            _assemble(
                plan, store, bounds, output, _file_attrs(plan), lambda: guard.check(done, total)
            )
        except BaseException:
            if not store.chunks:
                store.remove()  # nothing to resume from: leave no empty checkpoint dir
            raise
        store.remove()
    return output


def _log(message: str) -> None:
    import logging

    logging.getLogger("nanorotor").warning(message)


class _connect:
    """The client to submit to: the given one (left open), a remote one, or a local cluster."""

    def __init__(self, client, scheduler, workers) -> None:
        self.client, self.scheduler, self.workers = client, scheduler, workers
        self.owned: list = []

    def __enter__(self):
        if self.client is not None:
            return self.client
        from distributed import Client, LocalCluster

        if self.scheduler is not None:
            try:
                c = Client(self.scheduler, timeout="20s")
            except (OSError, TimeoutError, ValueError) as exc:
                raise SweepError(
                    f"cannot connect to the Dask scheduler {self.scheduler!r}: {exc}"
                ) from None
            self.owned.append(c)
            return c
        from .ensemble import default_workers

        with warnings.catch_warnings():  # the HTTP server moves off a taken port 8787: fine
            warnings.filterwarnings("ignore", message="Port 8787 is already in use")
            cluster = LocalCluster(
                n_workers=self.workers or default_workers(),
                threads_per_worker=1,
                processes=True,
                host="127.0.0.1",
                dashboard_address=None,
            )
        self.owned.append(cluster)
        c = Client(cluster)
        self.owned.append(c)
        return c

    def __exit__(self, *exc) -> None:
        for obj in reversed(self.owned):
            try:
                obj.close()
            except Exception:  # noqa: BLE001 - closing must not hide the real error
                pass


def _execute(
    client, plan, resolved, pending, store, fingerprint, retries, done, total, progress, guard
) -> int:
    """Submit the pending chunks and write each as it finishes; return trajectories done.

    After a signal (``guard``) the chunks already finished are written and the rest are
    cancelled."""
    import time

    from distributed import as_completed

    token = uuid.uuid4().hex[:8]
    meta = {}
    futures = []
    for k, i, (start, stop) in pending:
        fut = client.submit(
            _chunk_task,
            resolved[i],
            start,
            stop,
            __version__,
            key=f"nanorotor-sweep-{fingerprint}-{token}-{k:06d}",
            retries=retries,
        )
        meta[fut.key] = (k, i, start, stop)
        futures.append(fut)
    left = len(futures)
    try:
        ready = as_completed(futures)
        while left:
            stopping = guard.stopping  # after a signal: write what has finished, then stop
            batch = ready.next_batch(block=False)
            if stopping and not batch:
                break
            if not batch:
                time.sleep(0.05)  # poll, so that a signal is seen while waiting
                continue
            if stopping:
                left = len(batch)  # this batch is the last
            for fut in batch:
                left -= 1
                k, i, start, stop = meta[fut.key]
                try:
                    arrays = fut.result()
                except Exception as exc:
                    shown = ", ".join(f"{n} = {v!r}" for n, v in plan.point_values(i).items())
                    raise RuntimeError(
                        f"sweep point {shown}, trajectories {start}..{stop - 1} failed: {exc!r}"
                    ) from exc
                store.write(k, start, arrays)
                fut.release()
                done += stop - start
                if progress:
                    progress(done, total)
    finally:
        client.cancel([f for f in futures if not f.done()])
    return done


# ---------------------------------------------------------------------------------------------
# Command line: `nanorotor sweep` (registered in cli.py)
# ---------------------------------------------------------------------------------------------
