"""nanorotor: rotational dynamics of optically levitated nanodumbbells.

Public API (SI units; energies in kelvin)::

    import nanorotor
    ds = nanorotor.simulate("paper.toml", {"feedback.strength": "1e8 s/m^2"})  # xarray.Dataset
    grid = nanorotor.sweep("sweep.toml")                                    # its [sweep] table

    from nanorotor import Dumbbell, Trap, Feedback, System, load_config, run_ensemble

The names are imported on first use, so that ``import nanorotor.config`` (or any module without
kernels) does not load numba.
"""

from __future__ import annotations

from importlib import import_module
from typing import TYPE_CHECKING, Any

from ._version import __version__

#: public name -> module that defines it
_PUBLIC: dict[str, str] = {
    "Config": ".config",
    "ConfigError": ".config",
    "load_config": ".config",
    "parse_config": ".config",
    "run_ensemble": ".ensemble",
    "simulate": ".api",
    "sweep": ".api",
    "resolve_config": ".api",
    "plot": ".plot",
    "Feedback": ".feedback",
    "Dumbbell": ".particle",
    "Spheroid": ".particle",
    "Environment": ".system",
    "System": ".system",
    "thermal_states": ".thermal",
    "Trap": ".trap",
}

__all__ = [
    "__version__",
    "Config",
    "ConfigError",
    "load_config",
    "parse_config",
    "run_ensemble",
    "simulate",
    "sweep",
    "resolve_config",
    "plot",
    "Feedback",
    "Dumbbell",
    "Spheroid",
    "Environment",
    "System",
    "thermal_states",
    "Trap",
]


def __getattr__(name: str) -> Any:
    if name in _PUBLIC:
        module = import_module(_PUBLIC[name], __name__)
        value = module if _PUBLIC[name] == f".{name}" else getattr(module, name)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'nanorotor' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(__all__)


if TYPE_CHECKING:  # pragma: no cover - for type checkers and IDEs
    from . import plot
    from .api import resolve_config, simulate, sweep
    from .config import Config, ConfigError, load_config, parse_config
    from .ensemble import run_ensemble
    from .feedback import Feedback
    from .particle import Dumbbell, Spheroid
    from .system import Environment, System
    from .thermal import thermal_states
    from .trap import Trap
