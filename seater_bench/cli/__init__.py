"""The `seater-bench` command line: parses arguments, calls one public library function per
command, prints. Everything a command does is callable from Python (see each function called)."""

from __future__ import annotations

import atexit
import functools
import math
import os
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Annotated, Optional, ParamSpec, TypeVar

import typer
from rich.console import Console
from rich.markup import escape

from ..errors import SeaterBenchError

# Each command imports what it needs (scenarios, solvers, pandas, plots) when it runs: `sweep`
# starts its worker pool's forkserver first, which then loads the solver stack while this
# process loads the rest.

app = typer.Typer(
    help="Reproduce, check and extend the SEATER single-shooting NMPC paper.",
    no_args_is_help=True,
    pretty_exceptions_enable=False,
    add_completion=False,
    rich_markup_mode=None,  # help texts say "[s]" and ".[dask]": plain text, not markup
)
console = Console()
errors = Console(stderr=True, soft_wrap=True)

_P = ParamSpec("_P")
_T = TypeVar("_T")


def user_errors(command: Callable[_P, _T]) -> Callable[_P, _T]:
    """Print a user error in one line and exit 2 instead of showing a traceback."""

    @functools.wraps(command)
    def wrapper(*args: _P.args, **kwargs: _P.kwargs) -> _T:
        try:
            return command(*args, **kwargs)
        except SeaterBenchError as exc:
            # escape(): a message is text, not markup ("seater-bench[dask]" would lose "[dask]").
            errors.print(f"[bold red]error:[/] {escape(str(exc))}", highlight=False, soft_wrap=True)
            raise typer.Exit(2) from None

    return wrapper


ConfigArg = Annotated[Path, typer.Argument(help="Scenario YAML file.", show_default=False)]
ResultsArg = Annotated[Path, typer.Argument(help="Results folder of a sweep.", show_default=False)]


def _write_text(path: Path, text: str, what: str) -> None:
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text)
    except OSError as exc:
        raise SeaterBenchError(f"{path}: cannot write {what}: {exc.strerror}") from None


def _emit(text: str, output: Path | None, what: str) -> None:
    """Print `text`, or write it to `output` and say where."""
    if output is None:
        typer.echo(text, nl=False)
        return
    _write_text(output, text, what)
    console.print(f"{what}: {output}", highlight=False)


@app.command()
@user_errors
def validate(
    files: Annotated[list[Path], typer.Argument(help="Scenario YAML files to check.", show_default=False)],
) -> None:
    """Check scenario files without running anything; exit 2 on the first bad one."""
    from ..control.solver_options import RUNNABLE
    from ..scenario.loading import load_scenario
    from ..scenario.spec import count_runs

    for path in files:
        console.print(f"ok: {path} ({count_runs(load_scenario(path, RUNNABLE))} runs)", highlight=False)


@app.command()
@user_errors
def run(
    config: ConfigArg,
    dt: Annotated[
        Optional[float], typer.Option(help="Sampling time ΔT [s]; default: first grid case.")
    ] = None,
    horizon: Annotated[
        Optional[int], typer.Option(help="Prediction horizon N; default: first grid case.")
    ] = None,
    target: Annotated[int, typer.Option(help="Index of the scenario's target, from 0.")] = 0,
    seed: Annotated[Optional[int], typer.Option(help="Noise seed; default: the scenario's first.")] = None,
    plot: Annotated[Optional[Path], typer.Option(help="Write a Fig. 1-style plot to this PNG.")] = None,
) -> None:
    """Run one closed-loop NMPC simulation and print its metrics."""
    from ..control.solver_options import RUNNABLE
    from ..scenario.loading import load_scenario
    from ..scenario.spec import first_run_spec
    from ..sim.closed_loop import simulate
    from .terminal import print_run

    scenario = load_scenario(config, RUNNABLE)
    spec = first_run_spec(scenario, dt, horizon, target, seed)
    result = simulate(spec)
    print_run(console, scenario.name, result)
    if plot is not None:
        from ..report.plots import plot_run

        try:
            console.print(f"plot: {plot_run(result, plot)}")
        except OSError as exc:
            raise SeaterBenchError(f"{plot}: cannot write plot: {exc.strerror}") from None


@app.command()
@user_errors
def sweep(
    configs: Annotated[
        list[Path],
        typer.Argument(
            help="Scenario YAML files, swept one after the other (one start-up for all).",
            metavar="CONFIG",
            show_default=False,
        ),
    ],
    workers: Annotated[
        Optional[int],
        typer.Option(
            help="Worker processes of the local pool or of a Dask LocalCluster; default: CPU count."
        ),
    ] = None,
    out: Annotated[
        Optional[Path],
        typer.Option(help="Results folder (one config only); default: results/<scenario name>."),
    ] = None,
    force: Annotated[bool, typer.Option(help="Recompute runs that already finished.")] = False,
    dry_run: Annotated[bool, typer.Option(help="List what would run, run nothing.")] = False,
    timeout: Annotated[Optional[float], typer.Option(help="Wall-clock limit per run [s].")] = None,
    executor: Annotated[
        str,
        typer.Option(
            help="Where runs execute: 'local' (a process pool on this machine) or 'dask' (a Dask "
            "cluster; needs the extra: pip install 'seater-bench[dask]')."
        ),
    ] = "local",
    address: Annotated[
        Optional[str],
        typer.Option(
            help="With --executor dask: the scheduler to submit to, e.g. tcp://HOST:8786; "
            "default: start a LocalCluster of --workers processes on this machine.",
            show_default=False,
        ),
    ] = None,
) -> None:
    """Run every (dt, N) x target x seed of each scenario; reuse finished runs, resume after Ctrl-C."""
    from ..runs.executors import from_options

    make_executor = from_options(executor, workers, address)
    if timeout is not None and not (timeout > 0 and math.isfinite(timeout)):
        raise SeaterBenchError(f"--timeout: expected a finite number of seconds > 0, got {timeout}")
    if out is not None and len(configs) > 1:
        raise SeaterBenchError(
            f"--out names one results folder, for one config; got {len(configs)} configs "
            "(without --out each goes to results/<scenario name>)"
        )
    if not dry_run:
        make_executor.start_early()  # a local pool's forkserver boots while we go on
    from ..control.solver_options import RUNNABLE
    from ..runs.status import RunStatus
    from ..runs.store import ResultStore
    from ..runs.sweep import run_sweep, sweep_manifest
    from ..scenario.loading import load_scenario
    from ..scenario.spec import iter_specs
    from .terminal import SweepProgress, print_dry_run, print_warnings

    # Every file checked before anything runs (a bad one is one line, exit 2).
    scenarios = [load_scenario(config, RUNNABLE) for config in configs]
    folders = [out or Path("results") / scenario.name for scenario in scenarios]
    for index, folder in enumerate(folders):
        if folder in folders[:index]:
            raise SeaterBenchError(
                f"{configs[index]}: its scenario {scenarios[index].name!r} is also that of "
                f"{configs[folders.index(folder)]}; both would write {folder}"
            )
    for config, scenario, folder in zip(configs, scenarios, folders):
        if dry_run:
            print_dry_run(console, scenario, ResultStore(folder, create=False), force)
            continue
        store = ResultStore(folder)
        specs = list(iter_specs(scenario))
        console.print(f"{scenario.name}: {len(specs)} runs -> {folder} ({make_executor.description})")
        with SweepProgress(errors, len(specs)) as progress:
            try:
                report = run_sweep(
                    specs,
                    store,
                    make_executor,
                    force=force,
                    timeout_s=timeout,
                    on_record=progress.update,
                    manifest=sweep_manifest(scenario, str(config)),
                )
            except KeyboardInterrupt:
                progress.stop()
                errors.print(
                    f"interrupted: {progress.finished} of {len(specs)} runs are saved in {folder}; "
                    f"run the same command again to resume.",
                    highlight=False,
                )
                raise typer.Exit(130) from None
        print_warnings(errors, report.warnings)
        console.print(
            f"done: {report.computed} computed, {report.reused} reused, {report.failed} failed "
            f"-> {folder / 'runs.csv'}",
            highlight=False,
        )
        for record in report.records.values():
            if record.status != RunStatus.OK:
                errors.print(f"  {record.status}: run {record.run_id}: {record.error}", highlight=False)
    if dry_run:
        return
    _finished.append("sweep")


@app.command()
@user_errors
def table(
    results: ResultsArg,
    format: Annotated[str, typer.Option("--format", "-f", help="md, csv or tex.")] = "md",
    output: Annotated[
        Optional[Path], typer.Option("--output", "-o", help="Write here instead of printing.")
    ] = None,
    paper: Annotated[
        Optional[int],
        typer.Option(
            help="Paper table to compare with: 1 or 2 (dt x N), 3 or 4 (waypoint trials); "
            "default: the scenario's paper_table."
        ),
    ] = None,
) -> None:
    """Tabulate a sweep in the paper's layout with its numbers beside ours: per (dt, N) cell
    (Tables 1-2), or per trial for waypoint scenarios (Tables 3-4)."""
    from ..report.tables import sweep_table

    _emit(sweep_table(results, format, paper), output, "table")


@app.command()
@user_errors
def plot(
    results: ResultsArg,
    out: Annotated[Optional[Path], typer.Option(help="Folder for the PNGs; default: RESULTS/plots.")] = None,
) -> None:
    """Draw a sweep: paths per cell, pass-rate and error heatmaps, solve-time distributions.
    For waypoint scenarios: planned vs driven paths per cell (the paper's Fig. 3), solve times."""
    from ..report.plots import plot_sweep

    written = plot_sweep(results, out)
    console.print(f"{len(written)} plots in {out or results / 'plots'}", highlight=False)


@app.command()
@user_errors
def check(
    results: ResultsArg,
    baseline: Annotated[Path, typer.Option(help="Baseline CSV written by --update-baseline.")] = Path(
        "results/baseline/ci.csv"
    ),
    report: Annotated[
        Optional[Path], typer.Option(help="Also write the comparison as Markdown here.")
    ] = None,
    update_baseline: Annotated[
        bool,
        typer.Option(
            "--update-baseline", help="Write the baseline from these results (after showing what changed)."
        ),
    ] = False,
) -> None:
    """Regression gate: compare a finished sweep with a baseline, run by run.

    Exit 0: no regression; 1: a run regressed or is not comparable; 2: usage or config error."""
    from ..analysis.regression import check as check_sweep
    from ..analysis.regression import to_markdown
    from .terminal import print_comparison

    outcome = check_sweep(results, baseline, update=update_baseline)
    if outcome.replaced_old_format:
        errors.print(f"{outcome.replaced_old_format}; replacing it", highlight=False)
    if outcome.comparison is not None:
        print_comparison(console, outcome.comparison)
        if report is not None:
            title = f"seater-bench check: {results} against {baseline}"
            _write_text(report, to_markdown(outcome.comparison, title), "report")
    if outcome.baseline_written is not None:
        console.print(f"baseline written: {baseline} ({outcome.baseline_written} runs)", highlight=False)
    if outcome.failed:
        raise typer.Exit(1)


from .report import register  # noqa: E402  (report, compare)

register(app, user_errors, console, _emit)

# ROS nodes and bag-metrics (seater_bench/ros/cli.py).
from .ros import register as register_ros  # noqa: E402

register_ros(app, user_errors, console)


def _start_pool_early(args: list[str]) -> None:
    """`seater-bench sweep` on the local pool: start the pool's forkserver before typer parses
    the command line (~0.1 s, mostly importing pydantic), so that it boots on another core
    meanwhile. A guess from the raw arguments: a wrong one only costs an idle forkserver, which
    exits with this process; the sweep command checks its options and starts it anyway."""
    if args[:1] == ["sweep"] and not {"--dry-run", "--help"} & set(args):
        if not any(arg.endswith("dask") for arg in args):
            from ..runs.executors import local_pool

            local_pool(1).start_early()


# Commands that finished with every file they write closed (see main).
_finished: list[str] = []


def main() -> None:
    _start_pool_early(sys.argv[1:])
    try:
        app()
    except SystemExit as done:
        if not _finished or not isinstance(done.code, (int, type(None))):
            raise
        # A finished sweep has written and closed every file (runs, runs.csv, manifest) and shut
        # its pool down: run the exit handlers and leave without tearing the interpreter down
        # (~0.06 s of freeing numpy, pydantic and CasADi objects that the OS frees anyway).
        sys.stdout.flush()
        sys.stderr.flush()
        atexit._run_exitfuncs()
        os._exit(done.code or 0)
