"""The `seater-bench` command line: parses arguments, calls the library, prints."""

from __future__ import annotations

import functools
import math
from pathlib import Path
from typing import Annotated, Optional

import typer
from rich.console import Console
from rich.markup import escape
from rich.table import Table

from .errors import SeaterBenchError
from .loading import load_scenario
from .spec import expand, run_spec

app = typer.Typer(
    help="Reproduce, check and extend the SEATER single-shooting NMPC paper.",
    no_args_is_help=True,
    pretty_exceptions_enable=False,
    add_completion=False,
    rich_markup_mode=None,  # help texts say "[s]" and ".[dask]": plain text, not markup
)
console = Console()
errors = Console(stderr=True, soft_wrap=True)


def user_errors(command):
    """Print a user error in one line and exit 2 instead of showing a traceback."""

    @functools.wraps(command)
    def wrapper(*args, **kwargs):
        try:
            return command(*args, **kwargs)
        except SeaterBenchError as exc:
            # escape(): a message is text, not markup ("seater-bench[dask]" would lose "[dask]").
            errors.print(f"[bold red]error:[/] {escape(str(exc))}", highlight=False, soft_wrap=True)
            raise typer.Exit(2) from None

    return wrapper


ConfigArg = Annotated[Path, typer.Argument(help="Scenario YAML file.", show_default=False)]


@app.command()
@user_errors
def validate(
    files: Annotated[list[Path], typer.Argument(help="Scenario YAML files to check.", show_default=False)],
):
    """Check scenario files without running anything; exit 2 on the first bad one."""
    for path in files:
        scenario = load_scenario(path)
        console.print(f"ok: {path} ({len(expand(scenario))} runs)", highlight=False)


def _write_text(path: Path, text: str, what: str) -> None:
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text)
    except OSError as exc:
        raise SeaterBenchError(f"{path}: cannot write {what}: {exc.strerror}") from None


def _format(value) -> str:
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, float):
        return "—" if math.isnan(value) else f"{value:.4g}"
    return str(value) if value != "" else "—"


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
):
    """Run one closed-loop NMPC simulation and print its metrics."""
    from .closed_loop import simulate

    scenario = load_scenario(config)
    first = scenario.grid.all_cases()[0]
    if (dt is not None and dt <= 0) or (horizon is not None and horizon < 1):
        raise SeaterBenchError("--dt must be > 0 and --horizon must be >= 1")
    spec = run_spec(
        scenario,
        dt if dt is not None else first.dt_s,
        horizon if horizon is not None else first.horizon,
        target,
        seed if seed is not None else scenario.noise.seed_list()[0],
    )
    result = simulate(spec)
    table = Table(
        title=f"{scenario.name}: ΔT={spec.dt_s:g} s, N={spec.horizon}, target {target} "
        f"{tuple(spec.target)}, seed {spec.seed}",
    )
    table.add_column("metric")
    table.add_column("value", justify="right")
    for name, value in result.metrics.items():
        table.add_row(name, _format(value))
    console.print(table)
    verdict = (
        "[green]PASS[/]" if result.metrics["passed"] else f"[red]FAIL[/] ({result.metrics['fail_reasons']})"
    )
    console.print(f"verdict: {verdict}   run id {spec.run_id}")
    if plot is not None:
        from .report.plots import plot_run

        try:
            console.print(f"plot: {plot_run(result, plot)}")
        except OSError as exc:
            raise SeaterBenchError(f"{plot}: cannot write plot: {exc.strerror}") from None


@app.command()
@user_errors
def sweep(
    config: ConfigArg,
    workers: Annotated[
        Optional[int],
        typer.Option(
            help="Worker processes of the local pool or of a Dask LocalCluster; default: CPU count."
        ),
    ] = None,
    out: Annotated[
        Optional[Path], typer.Option(help="Results folder; default: results/<scenario name>.")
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
):
    """Run every (dt, N) x target x seed of a scenario; reuse finished runs, resume after Ctrl-C."""
    from .executors import dask_cluster, default_workers, local_pool
    from .store import ResultStore
    from .sweep import run_sweep, sweep_manifest

    scenario = load_scenario(config)
    if workers is not None and workers < 1:
        raise SeaterBenchError("--workers must be >= 1")
    if timeout is not None and timeout <= 0:
        raise SeaterBenchError("--timeout must be > 0 seconds")
    if executor not in ("local", "dask"):
        raise SeaterBenchError(f"--executor: expected local or dask, got {executor!r}")
    if address is not None and executor != "dask":
        raise SeaterBenchError("--address is the Dask scheduler to use: it needs --executor dask")
    if address is not None and workers is not None:
        raise SeaterBenchError(
            "--workers sizes a local pool or LocalCluster; with --address the "
            "scheduler's own workers run the sweep: drop one of the two"
        )
    specs = expand(scenario)
    folder = out or Path("results") / scenario.name
    store = ResultStore(folder)
    if dry_run:
        _print_dry_run(specs, store, force)
        return
    count = workers or default_workers()
    if executor == "local":
        make_executor, max_in_flight, where = local_pool(count), count, f"{count} workers"
    else:
        # Dask queues tasks on its scheduler and hands them to workers as threads free up (and a
        # cluster can grow or shrink), so the whole sweep is submitted at once, longest runs first.
        make_executor = dask_cluster(address, count)
        max_in_flight = len(specs)
        where = f"Dask scheduler {address}" if address else f"Dask LocalCluster, {count} workers"
    console.print(f"{scenario.name}: {len(specs)} runs -> {folder} ({where})", highlight=False)
    with _SweepProgress(len(specs)) as progress:
        try:
            report = run_sweep(
                specs,
                store,
                make_executor,
                max_in_flight=max_in_flight,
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
    console.print(
        f"done: {report.computed} computed, {report.reused} reused, {report.failed} failed "
        f"-> {folder / 'runs.csv'}",
        highlight=False,
    )
    for record in report.records.values():
        if record.status != "ok":
            errors.print(f"  {record.status}: run {record.run_id}: {record.error}", highlight=False)


def _print_dry_run(specs, store, force: bool) -> None:
    table = Table(title="would run")
    for column in ("run id", "dt [s]", "N", "target", "seed", "state"):
        table.add_column(column)
    pending = 0
    for spec in specs:
        finished = store.finished(spec.run_id) is not None and not force
        pending += not finished
        table.add_row(
            spec.run_id,
            f"{spec.dt_s:g}",
            str(spec.horizon),
            str(spec.target_index),
            str(spec.seed),
            "reuse" if finished else "run",
        )
    console.print(table)
    console.print(f"{pending} to run, {len(specs) - pending} to reuse", highlight=False)


class _SweepProgress:
    """A rich progress bar counting done / failed / remaining runs, with an ETA."""

    def __init__(self, total: int):
        from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn, TimeRemainingColumn

        self.total, self.finished, self.failed = total, 0, 0
        self._progress = Progress(
            TextColumn("[bold]sweep"),
            BarColumn(),
            TextColumn(
                "{task.completed}/{task.total} done, {task.fields[failed]} failed, {task.fields[left]} left"
            ),
            TimeElapsedColumn(),
            TextColumn("ETA"),
            TimeRemainingColumn(),
            console=errors,
            transient=False,
        )
        self._task = self._progress.add_task("sweep", total=total, failed=0, left=total)

    def update(self, record, reused: bool) -> None:
        self.finished += record.status == "ok"
        self.failed += record.status != "ok"
        done = self.finished + self.failed
        self._progress.update(self._task, completed=done, failed=self.failed, left=self.total - done)

    def stop(self):
        self._progress.stop()

    def __enter__(self):
        self._progress.start()
        return self

    def __exit__(self, *exc):
        self._progress.stop()


ResultsArg = Annotated[Path, typer.Argument(help="Results folder of a sweep.", show_default=False)]


def _paper_table_of(results: Path) -> int | None:
    import json

    try:
        manifest = json.loads((results / "manifest.json").read_text())
    except (OSError, ValueError):
        return None
    return manifest.get("config", {}).get("paper_table")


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
):
    """Tabulate a sweep in the paper's layout with its numbers beside ours: per (dt, N) cell
    (Tables 1-2), or per trial for waypoint scenarios (Tables 3-4)."""
    from .report.tables import cell_table, is_waypoint_results, render, trial_table
    from .store import load_results

    if format not in ("md", "csv", "tex"):
        raise SeaterBenchError(f"--format: expected md, csv or tex, got {format!r}")
    runs = load_results(results)
    waypoint_runs = is_waypoint_results(runs)
    allowed = (3, 4) if waypoint_runs else (1, 2)
    kind = "waypoint trial tables" if waypoint_runs else "dt x N tables"
    if paper is not None and paper not in allowed:
        raise SeaterBenchError(
            f"--paper: expected {allowed[0]} or {allowed[1]} for these results (the paper's {kind}), "
            f"got {paper}"
        )
    compare = paper if paper is not None else _paper_table_of(results)
    if compare not in allowed:
        compare = None  # a manifest naming a table of the other kind: nothing to put beside
    cells = (trial_table if waypoint_runs else cell_table)(runs, compare)
    text = render(cells, format)
    if output is None:
        typer.echo(text, nl=False)
        return
    _write_text(output, text, "table")
    console.print(f"table: {output}", highlight=False)


@app.command()
@user_errors
def plot(
    results: ResultsArg,
    out: Annotated[Optional[Path], typer.Option(help="Folder for the PNGs; default: RESULTS/plots.")] = None,
):
    """Draw a sweep: paths per cell, pass-rate and error heatmaps, solve-time distributions.
    For waypoint scenarios: planned vs driven paths per cell (the paper's Fig. 3), solve times."""
    from .report import plots
    from .report.tables import cell_table, is_waypoint_results
    from .store import ResultStore, load_results

    runs = load_results(results)
    store = ResultStore(results)
    folder = out or results / "plots"
    name = str(runs["scenario"].iloc[0]) if len(runs) else results.name
    waypoint_runs = is_waypoint_results(runs)
    draw_cell = plots.plot_waypoint_paths if waypoint_runs else plots.plot_cell_paths
    try:
        written = (
            []
            if waypoint_runs
            else [plots.plot_heatmaps(cell_table(runs), folder / "heatmaps.png", title=name)]
        )
        written.append(
            plots.plot_solve_times(
                store, runs, folder / "solve-times.png", title=f"{name}: per-step solve time"
            )
        )
        for (dt, horizon), cell in runs.groupby(["dt_s", "horizon"], sort=True):
            written.append(draw_cell(store, cell, folder / f"paths-{plots.cell_label(dt, horizon)}.png"))
    except OSError as exc:
        raise SeaterBenchError(f"{folder}: cannot write plots: {exc.strerror}") from None
    console.print(f"{len(written)} plots in {folder}", highlight=False)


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
):
    """Regression gate: compare a finished sweep with a baseline, run by run.

    Exit 0: no regression; 1: a run regressed or is not comparable; 2: usage or config error."""
    from .regression import (
        BaselineMismatch,
        baseline_frame,
        compare,
        load_baseline,
        load_tolerances,
        to_markdown,
    )
    from .store import atomic_write, load_results

    current = baseline_frame(load_results(results))
    tolerances = load_tolerances(results / "manifest.json", baseline.with_suffix(".tolerances.yaml"))
    old = None
    if baseline.exists():
        try:
            old = load_baseline(baseline)
        except BaselineMismatch as exc:
            if not update_baseline:
                raise SeaterBenchError(f"{exc}; rewrite it with --update-baseline") from None
            errors.print(f"{exc}; replacing it", highlight=False)
    elif not update_baseline:
        raise SeaterBenchError(f"{baseline}: no baseline here (create one with --update-baseline)")
    comparison = compare(current, old, tolerances) if old is not None else None
    if comparison is not None:
        _print_comparison(comparison)
        if report is not None:
            text = to_markdown(comparison, f"seater-bench check: {results} against {baseline}")
            _write_text(report, text, "report")
    if update_baseline:
        try:
            baseline.parent.mkdir(parents=True, exist_ok=True)
            atomic_write(baseline, lambda f: current.to_csv(f, index=False))
        except OSError as exc:
            raise SeaterBenchError(f"{baseline}: cannot write baseline: {exc.strerror}") from None
        console.print(f"baseline written: {baseline} ({len(current)} runs)", highlight=False)
        return
    if comparison.failed:
        raise typer.Exit(1)


def _print_comparison(comparison) -> None:
    changed = comparison.rows[comparison.rows["outcome"] != "unchanged"]
    if not changed.empty:
        table = Table(title="runs that moved")
        for column in ("outcome", "run", "cell", "what moved"):
            table.add_column(column)
        for row in changed.itertuples():
            style = {"regressed": "red", "improved": "green"}.get(row.outcome, "yellow")
            table.add_row(f"[{style}]{row.outcome}[/]", row.run_id, row.cell, row.changes)
        console.print(table)
    verdict = "[red]FAIL[/]" if comparison.failed else "[green]PASS[/]"
    console.print(f"check: {verdict} — {comparison.summary()}")


# ROS nodes and bag-metrics (seater_bench/ros/cli.py).
from .ros.cli import register  # noqa: E402

register(app)


def main():
    app()
