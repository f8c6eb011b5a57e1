"""nanorotor: rotational dynamics of optically levitated nanodumbbells.

Public API (SI units; energies in kelvin)::

    from nanorotor import Dumbbell, Trap, Feedback, System, load_config, run_ensemble
"""

from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("nanorotor")
except PackageNotFoundError:  # running from a source tree
    __version__ = "0.0.0+unknown"

from .config import Config, ConfigError, load_config, parse_config  # noqa: E402
from .ensemble import run_ensemble  # noqa: E402
from .feedback import Feedback  # noqa: E402
from .particle import Dumbbell, Spheroid  # noqa: E402
from .system import Environment, System  # noqa: E402
from .thermal import thermal_states  # noqa: E402
from .trap import Trap  # noqa: E402

__all__ = [
    "__version__",
    "Config",
    "ConfigError",
    "Dumbbell",
    "Environment",
    "Feedback",
    "Spheroid",
    "System",
    "Trap",
    "load_config",
    "parse_config",
    "run_ensemble",
    "thermal_states",
]
