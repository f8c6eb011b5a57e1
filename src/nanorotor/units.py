"""Unit strings in configs: a bare number is SI; a string carries its unit ("85 nm")."""

from __future__ import annotations

import math
from functools import lru_cache

import pint

__all__ = ["to_si", "registry"]


@lru_cache(maxsize=1)
def registry() -> pint.UnitRegistry:
    """The package's pint registry (created once)."""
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
    else:
        raise ValueError(f"expected a number or a quantity string in {unit}, got {value!r}")
    if not math.isfinite(out):
        raise ValueError(f"{value!r} is not finite")
    return out
