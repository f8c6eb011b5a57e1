"""The package version: one place, read by the build (pyproject.toml, ``[tool.setuptools.dynamic]``)
and by the modules that record it. A literal, not ``importlib.metadata.version`` (whose import
costs 0.02-0.05 s at every start of the command line and of the figures' process)."""

__version__: str = "0.1.0"
