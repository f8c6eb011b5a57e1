"""nanorotor in a notebook: :func:`simulate` and :func:`sweep` return ``xarray.Dataset`` s.

::

    import nanorotor
    ds = nanorotor.simulate("paper.toml", {"feedback.strength": "1e8 s/m^2"})
    ds = nanorotor.simulate(**{"run.trajectories": 50})          # built-in defaults
    grid = nanorotor.sweep("sweep.toml")                          # its [sweep] table

Both go through the code of ``nanorotor run`` / ``nanorotor sweep`` (the same chunks, seeds,
reductions and results layout), in memory: the Dataset equals the one that
``xarray.open_dataset`` reads from the file the command line writes for the same config
(tested). Long runs that must survive an interruption belong on the command line (or
:func:`nanorotor.run_ensemble`), whose checkpoints ``--resume`` continues.
"""

from __future__ import annotations

import copy
import tomllib
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any

from .config import DEFAULT_CONFIG_TOML, Config, ConfigError, parse_config, read_toml

if TYPE_CHECKING:  # pragma: no cover
    import xarray as xr

__all__ = ["simulate", "sweep", "resolve_config"]

ConfigLike = Config | Mapping | str | Path | None
ProgressLike = bool | Callable[[int, int], None]


def _config_data(config: ConfigLike) -> tuple[dict, str]:
    """(the config as a TOML-like dict, where it came from) of any accepted form."""
    if config is None:
        return tomllib.loads(DEFAULT_CONFIG_TOML), "(built-in defaults)"
    if isinstance(config, Config):
        return config.to_toml_dict(), "(Config)"
    if isinstance(config, Mapping):
        return copy.deepcopy(dict(config)), "(dict)"
    if isinstance(config, Path):
        return read_toml(config), str(config)
    if isinstance(config, str):
        if "\n" in config or "=" in config or "[" in config:  # TOML text, not a file name
            try:
                return tomllib.loads(config), "(TOML text)"
            except tomllib.TOMLDecodeError as exc:
                raise ConfigError(f"invalid TOML text: {exc}") from None
        if not Path(config).is_file():
            raise ConfigError(
                f"config {config!r}: no such file (give a TOML path, TOML text, a dict or a "
                "nanorotor.Config)"
            )
        return read_toml(config), config
    raise ConfigError(
        f"config must be a nanorotor.Config, a dict, a TOML path or TOML text, got "
        f"{type(config).__name__}"
    )


def _with_overrides(data: dict, overrides: Mapping[str, Any]) -> dict:
    """``data`` with each dotted key of ``overrides`` set (``"feedback.strength"``, or a path
    into a list such as ``"particle.spheres[1].radius"``); unknown keys are refused."""
    from .sweeps.plan import _check_name, _set

    for name, value in overrides.items():
        if not isinstance(name, str):
            raise ConfigError(f"override keys are dotted config keys (strings), got {name!r}")
        _check_name(name, "override")
        data = _set(data, name, value, "override")
    return data


def _merged(overrides: Mapping[str, Any] | None, more: Mapping[str, Any]) -> dict[str, Any]:
    if overrides is not None and not isinstance(overrides, Mapping):
        raise ConfigError(
            f"overrides must be a dict of dotted config keys, got {type(overrides).__name__}"
        )
    both = dict(overrides or {})
    twice = sorted(set(both) & set(more))
    if twice:
        raise ConfigError(f"override {twice[0]!r} is given twice")
    return both | dict(more)


def resolve_config(
    config: ConfigLike = None, overrides: Mapping[str, Any] | None = None, /, **more: Any
) -> Config:
    """The validated :class:`~nanorotor.config.Config` of ``config`` (a ``Config``, a dict of
    TOML tables, a TOML path or TOML text; None: the built-in defaults of ``nanorotor run``)
    with the dotted-key ``overrides`` applied. A ``[sweep]`` table is refused: use
    :func:`sweep`. Raises :class:`~nanorotor.config.ConfigError` naming the key."""
    data, source = _config_data(config)
    if "sweep" in data:
        raise ConfigError(
            f"{source} has a [sweep] table: use nanorotor.sweep() for a sweep (or remove the "
            "table to simulate the base config)"
        )
    data = _with_overrides(data, _merged(overrides, more))
    return parse_config(data, source)


def _progress(progress: ProgressLike, total: int, duration_ms: float, label: str):
    """A context manager yielding the ``progress(done, total)`` callable (or None)."""
    from contextlib import nullcontext

    if callable(progress) and not isinstance(progress, bool):
        return nullcontext(progress)
    if not progress:
        return nullcontext(None)
    from rich.console import Console

    from .progress import TrajectoryProgress

    return TrajectoryProgress(Console(stderr=True), total, duration_ms, False, label)


def simulate(
    config: ConfigLike = None,
    overrides: Mapping[str, Any] | None = None,
    /,
    *,
    workers: int | None = None,
    chunk_size: int | None = None,
    progress: ProgressLike = True,
    **more: Any,
) -> xr.Dataset:
    """Run an ensemble in memory and return its results as an ``xarray.Dataset``.

    ``config``: a :class:`~nanorotor.config.Config`, a dict of TOML tables, a TOML path or
    TOML text; None gives the built-in defaults of ``nanorotor run`` (the paper's dumbbell,
    100 trajectories x 1 ms). ``overrides`` (a dict) and keyword arguments set dotted config
    keys, values as in a TOML file (a unit string or an SI number):
    ``simulate(cfg, {"feedback.strength": "1e8 s/m^2"})`` or
    ``simulate(cfg, **{"run.trajectories": 50})``.

    ``workers`` (default: all cores) and ``chunk_size`` (default ``run.chunk_size``) change
    neither the numbers nor the Dataset. ``progress``: a progress bar (in a terminal or in
    Jupyter) when True, none when False, or a callable ``progress(done, total)``.

    The Dataset is the one ``nanorotor run`` writes for the same config, as
    ``xarray.open_dataset`` reads it back: the variables of ``[output] variables`` over
    (trajectory, time), ``clip_count`` over trajectory, the ``[output]`` reductions
    (``energy_mean`` ...), units and descriptions in each variable's attrs, and the resolved
    config as JSON in ``attrs["config"]``.
    """
    from .ensemble import simulate_ensemble

    cfg = resolve_config(config, _merged(overrides, more))
    with _progress(progress, cfg.run.trajectories, cfg.run.duration * 1e3, "trajectories") as p:
        return simulate_ensemble(cfg, workers=workers, chunk_size=chunk_size, progress=p)


def sweep(
    config: ConfigLike,
    overrides: Mapping[str, Any] | None = None,
    /,
    *,
    spec: Mapping | None = None,
    client=None,
    scheduler: str | None = None,
    workers: int | None = None,
    chunk_size: int | None = None,
    progress: ProgressLike = True,
    **more: Any,
) -> xr.Dataset:
    """Run a parameter sweep in memory and return its results as an ``xarray.Dataset``.

    ``config`` as for :func:`simulate`, with its ``[sweep]`` table, or the table given as
    ``spec`` (``{"trap.ellipticity": {"start": 0, "stop": 0.785, "num": 9}}``); ``overrides``
    and keyword arguments set dotted keys of the base config. The work runs on ``client`` (a
    ``distributed.Client``, left open), on the scheduler at ``scheduler``, or on a local Dask
    cluster of ``workers`` processes (default: all cores; in a script call this under
    ``if __name__ == "__main__":``). The Dataset equals ``xarray.open_dataset`` of the file
    ``nanorotor sweep`` writes for the same sweep: every point's series with the sweep's
    leading dimensions, the per-point summaries and the ``[output]`` reductions.
    """
    from .sweeps import SweepError, plan_sweep, sweep_dataset

    data, source = _config_data(config)
    table = data.pop("sweep", None)
    if spec is not None and table is not None:
        raise SweepError(f"{source} has a [sweep] table and spec was also given")
    data = _with_overrides(data, _merged(overrides, more))
    plan = plan_sweep(data, spec if spec is not None else table)
    total = len(plan.points) * plan.base.run.trajectories
    with _progress(progress, total, plan.base.run.duration * 1e3, "sweep") as p:
        return sweep_dataset(
            plan,
            client=client,
            scheduler=scheduler,
            workers=workers,
            chunk_size=chunk_size,
            progress=p,
        )
