"""Unit strings in configs: a bare number is SI; a string carries its unit ("85 nm").

The strings are read by pint. Importing pint and building its registry takes about half a
second (pint also imports dask), more than the rest of ``nanorotor info``, so each string's
value in SI is remembered on disk once pint has converted it: a JSON file beside the package's
numba cache (``__pycache__/units-cache.json``, or the file ``NANOROTOR_UNITS_CACHE`` names;
``NANOROTOR_UNITS_CACHE=0`` turns it off). A string found there is not read again: the value
is the float pint gave, written exactly (``repr``); the file is keyed by the pint and nanorotor
versions, and only successful conversions are stored (errors always come from pint).
"""

from __future__ import annotations

import json
import math
import os
from functools import lru_cache
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    import pint

__all__ = ["to_si", "registry"]

#: environment variable: the units cache file, or 0 for none
CACHE_ENV = "NANOROTOR_UNITS_CACHE"


@lru_cache(maxsize=1)
def registry() -> pint.UnitRegistry:
    """The package's pint registry (created once)."""
    import pint

    ureg = pint.UnitRegistry()
    ureg.define("Torr = torr")  # the spelling physicists use
    return ureg


def to_si(value: object, unit: str) -> float:
    """Convert ``value`` to the SI ``unit`` ("m", "W", "s", "s/m^2", "kg/m^3", "rad/s", "K", ...).

    Raises ``ValueError`` with a message saying what was expected.
    """
    if isinstance(value, bool):
        raise ValueError(f"expected a number or a quantity in {unit}, got a boolean")
    if isinstance(value, int | float):
        out = float(value)
    elif isinstance(value, str):
        known = _memo().get(f"{unit}|{value}")
        if known is not None:
            return known
        out = _pint_to_si(value, unit)
        _remember(f"{unit}|{value}", out)
    else:
        raise ValueError(f"expected a number or a quantity string in {unit}, got {value!r}")
    if not math.isfinite(out):
        raise ValueError(f"{value!r} is not finite")
    return out


def _pint_to_si(value: str, unit: str) -> float:
    """``value`` (a quantity string) in ``unit`` by pint; ValueError if it cannot be."""
    import pint

    ureg = registry()
    if unit == "rad/s" and "hz" in value.lower():
        raise ValueError(
            f"{value!r}: give angular frequencies in rad/s (Hz is ambiguous by 2 pi here)"
        )
    try:
        q = ureg.Quantity(value.strip())
    except Exception as exc:  # pint raises several kinds
        raise ValueError(f"cannot read {value!r} as a quantity in {unit} ({exc})") from None
    target = ureg.Quantity(1.0, unit)
    if not isinstance(q, pint.Quantity):
        q = ureg.Quantity(float(q))
    if q.dimensionless and not target.dimensionless:
        raise ValueError(f"{value!r} has no unit; expected a quantity in {unit}")
    try:
        if unit == "K":
            out = float(q.to("K").magnitude)
        else:
            out = float(q.to(unit).magnitude)
    except pint.DimensionalityError:
        raise ValueError(
            f"{value!r} has the wrong unit: expected something convertible to {unit}"
        ) from None
    if not math.isfinite(out):
        raise ValueError(f"{value!r} is not finite")
    return out


# -- the cache of conversions ------------------------------------------------------------------


def _cache_file() -> Path | None:
    setting = os.environ.get(CACHE_ENV, "")
    if setting == "0":
        return None
    if setting:
        return Path(setting)
    return Path(__file__).parent / "__pycache__" / "units-cache.json"


@lru_cache(maxsize=1)
def _cache_key() -> str:
    """What the remembered values depend on: the pint and nanorotor versions."""
    from importlib.metadata import PackageNotFoundError, version

    from ._version import __version__

    try:
        pint_version = version("pint")
    except PackageNotFoundError:  # pragma: no cover - pint is a dependency
        pint_version = "?"
    return f"pint {pint_version}, nanorotor {__version__}, Torr = torr"


@lru_cache(maxsize=1)
def _memo() -> dict[str, float]:
    """The remembered conversions ("unit|string" -> SI value), empty if none or stale."""
    path = _cache_file()
    if path is None:
        return {}
    try:
        data = json.loads(path.read_text())
    except (OSError, ValueError):
        return {}
    if not isinstance(data, dict) or data.get("key") != _cache_key():
        return {}
    values = data.get("values")
    if not isinstance(values, dict):
        return {}
    return {k: float(v) for k, v in values.items() if isinstance(v, float)}


def _remember(key: str, value: float) -> None:
    """Store one conversion (atomically: a whole new file replaces the old; best effort)."""
    memo = _memo()
    memo[key] = value
    path = _cache_file()
    if path is None:
        return
    tmp = path.with_name(f"{path.name}.{os.getpid()}.tmp")
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp.write_text(json.dumps({"key": _cache_key(), "values": memo}, indent=0))
        os.replace(tmp, path)
    except OSError:  # a read-only install: convert with pint each time
        tmp.unlink(missing_ok=True)
