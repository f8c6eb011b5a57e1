"""nanorotor: rotational dynamics of optically levitated nanodumbbells."""

from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("nanorotor")
except PackageNotFoundError:  # running from a source tree
    __version__ = "0.0.0+unknown"
