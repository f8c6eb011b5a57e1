"""The command line: ``nanorotor run``, ``nanorotor info`` (and more, see ``--help``)."""

from __future__ import annotations

import contextlib
import json
import sys
import time
from pathlib import Path
from typing import TYPE_CHECKING, Annotated

import typer
from rich.console import Console
from rich.markup import escape

from ._version import __version__
from .describe import confined_modes, derived_quantities, file_sizes

if TYPE_CHECKING:  # the config module (pydantic, the physics) is imported by the commands
    from .config import Config

app = typer.Typer(
    add_completion=False,
    no_args_is_help=True,
    help="Rotational dynamics of optically levitated nanodumbbells under feedback cooling.",
)
err = Console(stderr=True)
out = Console()


def _print_version(value: bool) -> None:
    if value:
        print(f"nanorotor {__version__}")
        raise typer.Exit()


@app.callback()
def _main(
    version: Annotated[
        bool,
        typer.Option(
            "--version",
            callback=_print_version,
            is_eager=True,
            help="print the package version and exit",
        ),
    ] = False,
) -> None:
    """Rotational dynamics of optically levitated nanodumbbells under feedback cooling."""


ConfigArg = Annotated[
    Path | None,
    typer.Argument(help="TOML config; omitted: the built-in paper defaults.", show_default=False),
]


OverwriteOption = Annotated[
    bool,
    typer.Option(
        "--overwrite",
        help="replace an existing results file (and discard the checkpoints of another run)",
    ),
]


def _load(path: Path | None) -> Config:
    from .config import ConfigError, load_config

    try:
        return load_config(path)
    except ConfigError as exc:
        err.print(f"[bold red]error:[/] {escape(str(exc))}", highlight=False, soft_wrap=True)
        raise typer.Exit(code=2) from None


def _bad(message: str, code: int = 2) -> None:
    err.print(f"[bold red]error:[/] {escape(message)}", highlight=False, soft_wrap=True)
    raise typer.Exit(code=code)


def _Progress(total: int, duration_ms: float, quiet: bool):
    from .progress import TrajectoryProgress

    return TrajectoryProgress(err, total, duration_ms, quiet)


@app.command()
def run(
    config: ConfigArg = None,
    output: Annotated[Path, typer.Option("--output", "-o", help="results file (.nc)")] = Path(
        "nanorotor-results/results.nc"
    ),
    workers: Annotated[
        int | None, typer.Option(help="threads/processes; default all cores")
    ] = None,
    chunk_size: Annotated[
        int | None, typer.Option(help="trajectories per checkpointed chunk")
    ] = None,
    resume: Annotated[
        bool,
        typer.Option(
            help="reuse the finished chunks of an interrupted run (a finished file of the "
            "same config is kept as it is)"
        ),
    ] = False,
    overwrite: OverwriteOption = False,
    figures: Annotated[bool, typer.Option(help="write summary figures beside the output")] = True,
    quiet: Annotated[bool, typer.Option("--quiet", "-q", help="no progress bar")] = False,
) -> None:
    """Run an ensemble and write a netCDF results file (and summary figures)."""
    cfg = _load(config)
    if workers is not None and workers < 1:
        _bad(f"--workers must be >= 1, got {workers}")
    if chunk_size is not None and chunk_size < 1:
        _bad(f"--chunk-size must be >= 1, got {chunk_size}")
    if output.suffix != ".nc":
        _bad(f"--output must end in .nc, got {output}")
    from .run_figures import FigureJob, FigureProcess

    energy_stats = "energy" in (cfg.output.statistics or ())
    figures = figures and ("energy" in cfg.output.variables or energy_stats)
    # the figures' process imports matplotlib while this one runs (nanorotor.run_figures)
    with FigureProcess() if figures else contextlib.nullcontext() as painter:
        done = _run(cfg, output, workers, chunk_size, resume, overwrite, quiet)
        if not (done and painter):
            return
        job = FigureJob(
            results=str(output),
            stem=str(output.with_suffix("")),
            temperature=cfg.environment.temperature,
            trajectory={"tip_y", "tip_z"} <= set(cfg.output.variables),
        )
        try:
            made = painter.draw(job)
        except RuntimeError as exc:  # the results file is complete: say so
            _bad(f"{exc}; the results file {output} is complete", code=1)
    if not quiet:
        err.print(f"figures: {', '.join(str(p) for p in made)}")


def _run(cfg: Config, output: Path, workers, chunk_size, resume, overwrite, quiet) -> bool:
    """The ensemble of ``run``: False if a finished file of the same config was kept."""
    from .ensemble import run_ensemble
    from .safety import cli_errors, finished_results

    t0 = time.perf_counter()
    if not quiet:
        from .safety import format_bytes

        results, checkpoints = file_sizes(cfg, chunk_size)
        err.print(
            f"{cfg.run.trajectories} trajectories x {cfg.run.duration * 1e3:g} ms -> {output}: "
            f"about {format_bytes(results)} (checkpoints {format_bytes(checkpoints)} while "
            "running)",
            highlight=False,
        )
    with cli_errors(err):
        if resume:  # finished already: say so and return (run_ensemble checks it again)
            note = finished_results(
                output, {"config": cfg.to_toml_dict()}, resume=True, overwrite=overwrite
            )
            if note:
                err.print(escape(note), highlight=False, soft_wrap=True)
                return False
        with _Progress(cfg.run.trajectories, cfg.run.duration * 1e3, quiet) as prog:
            run_ensemble(
                cfg,
                output,
                workers=workers,
                chunk_size=chunk_size,
                resume=resume,
                overwrite=overwrite,
                progress=prog,
                notify=_notify,
            )
    wall = time.perf_counter() - t0
    if not quiet:
        note = prog.compile_note()
        if note:
            err.print(note, highlight=False)
        err.print(
            f"wrote {output} ({cfg.run.trajectories} trajectories x "
            f"{cfg.run.duration * 1e3:g} ms, {wall:.1f} s)",
            highlight=False,
        )
    return True


#: the estimate under its former name here (benchmarks/bench_startup.py times it so, on older
#: trees too)
_file_sizes = file_sizes


def _notify(message: str) -> None:
    """Reports of a run (damaged checkpoints, a signal received) on stderr."""
    err.print(f"[yellow]note:[/] {escape(message)}", highlight=False, soft_wrap=True)


def _shown(value) -> str:
    """A value for the text table: numbers to 6 digits, lists element by element."""
    if isinstance(value, str):
        return value
    if value is None:
        return "–"
    if isinstance(value, list):
        return "[" + ", ".join(_shown(v) for v in value) + "]"
    return f"{value:.6g}"


@app.command()
def info(
    config: ConfigArg = None,
    as_json: Annotated[bool, typer.Option("--json", help="one JSON object")] = False,
) -> None:
    """Print every derived quantity of a config."""
    cfg = _load(config)
    q = derived_quantities(cfg)
    modes = confined_modes(cfg)
    from .modes import MEASURED_COLUMNS, MODE_COLUMNS, MODE_UNITS  # the modes table's columns

    if as_json:
        entries = {k: {"value": v, "unit": u} for k, (v, u) in q.items()}
        entries["modes"] = {"value": modes, "unit": MODE_UNITS}
        print(json.dumps(entries, indent=1))
        return
    from rich.table import Table

    table = Table(title="nanorotor: derived quantities (SI)")
    table.add_column("quantity")
    table.add_column("value", justify="right")
    table.add_column("unit")
    for k, (v, u) in q.items():
        table.add_row(k, _shown(v), u)
    out.print(table)
    mt = Table(title="confined libration modes (docs/modes.md)")
    # the measured loop's columns only with a [measurement] (null without one)
    columns = [
        (key, header)
        for key, header in MODE_COLUMNS
        if key not in MEASURED_COLUMNS or any(m[key] is not None for m in modes)
    ]
    for _, header in columns:
        mt.add_column(header, justify="right", overflow="fold")  # digits wrap, never cut
    for m in modes:
        mt.add_row(*(_shown(m[key]) for key, _ in columns))
    out.print(mt)


@app.command()
def detect(
    config: ConfigArg = None,
    alpha: Annotated[float, typer.Option(help="Euler angle alpha (rad)")] = 0.0,
    beta: Annotated[float, typer.Option(help="Euler angle beta (rad)")] = 1.5707963267948966,
    offset: Annotated[
        str | None,
        typer.Option(
            help="axial offset of the particle, e.g. '400 nm' (m if bare); "
            "default: the radiation-pressure offset of Eq. 19"
        ),
    ] = None,
    as_json: Annotated[bool, typer.Option("--json", help="one JSON object (watts)")] = False,
    figure: Annotated[
        Path | None,
        typer.Option(help="also write a PNG of both signals against angle, next to p_y and p_z"),
    ] = None,
) -> None:
    """Detector signals P45 (45-degree PBS) and Px (split detector) for one orientation."""
    import math

    from .detection import axial_offset_force_balance, detector_signals
    from .units import to_si

    cfg = _load(config)
    if not (0.0 <= beta <= math.pi):
        _bad(f"--beta must be in [0, pi], got {beta}")
    p, trap = cfg.particle.build(), cfg.trap.build()
    if offset is None:
        z = axial_offset_force_balance(p, trap)
    else:
        try:
            z = to_si(float(offset) if _is_number(offset) else offset, "m")
        except ValueError as exc:
            _bad(f"--offset: {exc}")
    sig = detector_signals(alpha, beta, particle=p, trap=trap, offset=z)
    res = {
        "p45": float(sig["p45"]),
        "px": float(sig["px"]),
        "offset": z,
        "p45_homodyne": float(sig["p45_homodyne"]),
        "px_homodyne": float(sig["px_homodyne"]),
    }
    if figure is not None:
        from .plots import plot_detector_signals

        plot_detector_signals(p, trap, figure)
        res["figure"] = str(figure)
    if as_json:
        print(json.dumps(res))
        return
    out.print(f"orientation alpha = {alpha:g} rad, beta = {beta:g} rad, offset z = {z:.4g} m")
    out.print(f"P45 (45-degree PBS)  = {res['p45']:.6g} W   (homodyne {res['p45_homodyne']:.4g} W)")
    out.print(f"Px  (split detector) = {res['px']:.6g} W   (homodyne {res['px_homodyne']:.4g} W)")


@app.command()
def reproduce(
    target: Annotated[
        str,
        typer.Argument(
            help="fig2 | fig3 | fig4 | fig5 | checks | noise | asymmetric | feedback | all"
        ),
    ] = "all",
    trajectories: Annotated[
        int | None, typer.Option(help="trajectories per ensemble; default: the paper's counts")
    ] = None,
    out_dir: Annotated[Path, typer.Option("--out", help="output folder")] = Path(
        "nanorotor-results/reproduce"
    ),
    seed: Annotated[int, typer.Option(help="random seed")] = 1,
    workers: Annotated[int | None, typer.Option(help="threads; default all cores")] = None,
    quiet: Annotated[bool, typer.Option("--quiet", "-q", help="no progress display")] = False,
) -> None:
    """Reproduce the paper's figures: PNGs, netCDF data, summary.json and summary.md."""
    from .reproduce import TARGETS
    from .reproduce import reproduce as do_reproduce

    if target != "all" and target not in TARGETS:
        _bad(f"TARGET must be one of {', '.join(TARGETS)} or all; got {target!r}")
    if trajectories is not None and trajectories < 1:
        _bad(f"--trajectories must be >= 1, got {trajectories}")
    from .safety import cli_errors

    t0 = time.perf_counter()
    names = TARGETS if target == "all" else (target,)
    for name in names:
        if not quiet:
            err.print(f"[bold]reproduce {name}[/] ...")
        with (
            cli_errors(err, again="run the same command again to continue (it resumes)"),
            _Progress(1, 0.0, quiet) as prog,
        ):

            def progress(done, total, _p=prog):
                _p.bar.update(_p.task, completed=done, total=total)

            do_reproduce(
                name,
                out_dir,
                trajectories=trajectories,
                seed=seed,
                workers=workers,
                progress=progress,
            )
    if not quiet:
        err.print(f"wrote {out_dir}/summary.md and figures ({time.perf_counter() - t0:.0f} s)")


@app.command()
def sweep(
    config_path: Annotated[
        Path,
        typer.Argument(
            metavar="CONFIG",
            help="TOML config whose sweep table lists the swept parameters",
            show_default=False,
        ),
    ],
    output: Annotated[Path, typer.Option("--output", "-o", help="results file (.nc)")] = Path(
        "nanorotor-results/sweep.nc"
    ),
    scheduler: Annotated[
        str | None,
        typer.Option(
            help="Dask scheduler address, e.g. tcp://host:8786; default: a local cluster on all "
            "cores"
        ),
    ] = None,
    resume: Annotated[
        bool,
        typer.Option(
            help="reuse finished chunks of an interrupted sweep (a finished file of the same "
            "sweep is kept as it is)"
        ),
    ] = False,
    overwrite: OverwriteOption = False,
    workers: Annotated[
        int | None,
        typer.Option(help="local worker processes (without --scheduler); default all cores"),
    ] = None,
    quiet: Annotated[bool, typer.Option("--quiet", "-q", help="no progress bar")] = False,
) -> None:
    """Run a parameter sweep (on a local or remote Dask cluster) into one netCDF file."""
    from .config import ConfigError
    from .safety import cli_errors, finished_results
    from .sweeps import plan_sweep, run_sweep

    bad = _bad

    if workers is not None and workers < 1:
        bad(f"--workers must be >= 1, got {workers}")
    if workers is not None and scheduler is not None:
        bad(
            "--workers sizes the local cluster; with --scheduler size the cluster with "
            "`dask worker --nworkers N --nthreads 1`"
        )
    if output.suffix != ".nc":
        bad(f"--output must end in .nc, got {output}")
    try:
        plan = plan_sweep(config_path)
    except ConfigError as exc:
        bad(str(exc))
    t0 = time.perf_counter()
    total = len(plan.points) * plan.base.run.trajectories
    if resume:  # finished already: say so and return (run_sweep checks it again)
        with cli_errors(err):
            note = finished_results(
                output,
                {"config": plan.base.to_toml_dict(), "sweep": plan.description()},
                resume=True,
                overwrite=overwrite,
            )
        if note:
            err.print(escape(note), highlight=False, soft_wrap=True)
            return
    try:
        from .progress import TrajectoryProgress

        duration_ms = plan.base.run.duration * 1e3
        label = f"sweep ({len(plan.points)} points) trajectories"
        with cli_errors(err), TrajectoryProgress(err, total, duration_ms, quiet, label) as prog:
            run_sweep(
                config_path,
                None,
                output,
                scheduler=scheduler,
                workers=workers,
                resume=resume,
                overwrite=overwrite,
                progress=prog,
                notify=_notify,
            )
    except ConfigError as exc:
        bad(str(exc))
    except typer.Exit:
        raise
    except Exception as exc:  # a chunk failed on a worker, a lost cluster, ...
        bad(f"{exc}\nfinished chunks are kept in {output}.chunks; rerun with --resume", code=1)
    if not quiet:
        shape = " x ".join(f"{n} {d}" for d, n in zip(plan.dims, plan.shape, strict=True))
        err.print(
            f"wrote {output} ({shape} points x {plan.base.run.trajectories} trajectories, "
            f"{time.perf_counter() - t0:.1f} s)",
            highlight=False,
        )


def _is_number(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


def main() -> None:  # pragma: no cover
    app()


if __name__ == "__main__":  # pragma: no cover
    sys.exit(app())
