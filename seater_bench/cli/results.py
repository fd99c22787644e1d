"""`table`, `plot` and `check`: a finished sweep's results folder tabulated, drawn, or gated
against a baseline."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Optional

import typer

from ..errors import SeaterBenchError
from .app import ResultsArg, app, check_folders, console, emit, errors, user_errors, write_text

# One controller of a study folder with a controller axis (runs.csv's controller_name).
ControllerOption = Annotated[
    Optional[str],
    typer.Option(
        help="One controller of a study folder's controller axis (its controller_name).", show_default=False
    ),
]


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
    target_profile: Annotated[
        Optional[Path],
        typer.Option(
            help="RESULTS is a margin folder or margin CSV: predict each cell on the computer of "
            "this calibrate profile (docs/delay.md#calibrate)."
        ),
    ] = None,
    reference_profile: Annotated[
        Optional[Path],
        typer.Option(
            help="Profile of the computer the margins were measured on; default RESULTS/profile.json, "
            "else results/profiles/amd-epyc-2core.json."
        ),
    ] = None,
    workload: Annotated[
        Optional[str], typer.Option(help="With --target-profile: paper (IPOPT margins) or fast (jit/RTI).")
    ] = None,
    tolerance: Annotated[
        Optional[float],
        typer.Option(
            min=0.0,
            max=1.0,
            help="With --target-profile: the margins' bisection tolerance; default: margin.csv's own.",
        ),
    ] = None,
    controller: ControllerOption = None,
) -> None:
    """Tabulate a sweep in the paper's layout with its numbers beside ours: per (dt, N) cell
    (Tables 1-2), or per trial for waypoint scenarios (Tables 3-4). A worlds sweep's pass rate
    per difficulty quintile of its worlds follows. With --target-profile, RESULTS is a margin
    table instead, and each cell gets its predicted verdict on that computer."""
    if target_profile is not None:
        from .calibrate import predicted_table

        if format != "md":
            raise SeaterBenchError("--format: the prediction of --target-profile is md only")
        text = predicted_table(results, target_profile, reference_profile, workload, tolerance)
        emit(text, output, "table")
        return
    if format not in ("md", "csv", "tex"):
        raise SeaterBenchError(f"--format: expected md, csv or tex, got {format!r}")
    check_folders(results)
    from ..report.tables import sweep_table

    emit(sweep_table(results, format, paper, controller), output, "table")


@app.command()
@user_errors
def plot(
    results: ResultsArg,
    out: Annotated[
        Optional[Path],
        typer.Option(
            help="Folder for the PNGs; default: RESULTS/plots (with --controller, RESULTS/plots/NAME)."
        ),
    ] = None,
    controller: ControllerOption = None,
) -> None:
    """Draw a sweep: paths per cell, pass-rate and error heatmaps, solve-time distributions.
    For waypoint scenarios: planned vs driven paths per cell (the paper's Fig. 3), solve times."""
    check_folders(results)
    from ..report.plots import plot_sweep

    notes: list[str] = []
    written = plot_sweep(results, out, notes, controller)
    console.print(f"{len(written)} plots in {out or results / 'plots' / (controller or '')}", highlight=False)
    for note in notes:
        console.print(f"note: {note}", highlight=False, soft_wrap=True)


@app.command()
@user_errors
def check(
    results: ResultsArg,
    baseline: Annotated[
        Optional[Path],
        typer.Option(
            help="Baseline CSV written by --update-baseline; default results/baseline/ci.csv "
            "(with --rule: none, unless given)."
        ),
    ] = None,
    report: Annotated[
        Optional[Path], typer.Option(help="Also write the comparison as Markdown here.")
    ] = None,
    update_baseline: Annotated[
        bool,
        typer.Option(
            "--update-baseline", help="Write the baseline from these results (after showing what changed)."
        ),
    ] = False,
    identical: Annotated[
        bool,
        typer.Option(
            "--identical",
            help="Also demand bit-identical behaviour: every run's command_hash equal to its baseline's.",
        ),
    ] = False,
    rule: Annotated[
        Optional[list[str]],
        typer.Option(
            metavar="NAME",
            help="A rule on RESULTS itself (repeatable): nav2-completes, nav2-delay-model-halves-cte "
            "(docs/nav2-latency.md).",
        ),
    ] = None,
    against: Annotated[
        Optional[Path],
        typer.Option(help="nav2-delay-model-halves-cte: the results folder without a delay model."),
    ] = None,
) -> None:
    """Regression gate: compare a finished sweep with a baseline, run by run.

    With --rule, the rules are checked on RESULTS (and the baseline only if --baseline is given).
    Exit 0: no regression; 1: a run regressed, is not comparable, or a rule fails; 2: usage or
    config error."""
    check_folders(results)  # a folder with no results is one line before the analysis loads
    from ..analysis.nav2_rules import check_rule
    from ..analysis.regression import check as check_sweep
    from ..analysis.regression import to_markdown
    from .terminal import print_comparison

    rules_failed = False
    for name in rule or []:
        verdict = check_rule(name, results, against)
        console.print(verdict.summary(), highlight=False)
        for line in verdict.failures:
            console.print(f"  {line}", highlight=False, soft_wrap=True)
        rules_failed |= not verdict.passed
    if rule and baseline is None:
        if rules_failed:
            raise typer.Exit(1)
        return
    baseline = baseline if baseline is not None else Path("results/baseline/ci.csv")
    outcome = check_sweep(results, baseline, update=update_baseline, identical=identical)
    if outcome.replaced_old_format:
        errors.print(f"{outcome.replaced_old_format}; replacing it", highlight=False)
    if outcome.comparison is not None:
        print_comparison(console, outcome.comparison)
        if report is not None:
            title = f"seater-bench check: {results} against {baseline}"
            write_text(report, to_markdown(outcome.comparison, title), "report")
    if outcome.baseline_written is not None:
        console.print(f"baseline written: {baseline} ({outcome.baseline_written} runs)", highlight=False)
    if outcome.failed or rules_failed:
        raise typer.Exit(1)


@app.command()
@user_errors
def migrate(
    folders: Annotated[list[Path], typer.Argument(help="Results folders of the old layout (runs/*.json).")],
) -> None:
    """Convert results folders of the old layout (one JSON record and one .npz trajectory per run)
    into the columnar store, in place: batches/, runs.parquet and runs.csv; runs/ and
    trajectories/ are removed once everything is written (docs/results-store.md)."""
    from ..runs.migrate import migrate_folder

    for folder in folders:
        migration = migrate_folder(folder)
        from .terminal import print_warnings  # (rich: once there is something to show)

        print_warnings(errors, migration.skipped)
        batches = f"{migration.batches} batch" + ("" if migration.batches == 1 else "es")
        console.print(
            f"{folder}: {migration.runs} runs in {batches}"
            + (f", {len(migration.skipped)} left out" if migration.skipped else ""),
            highlight=False,
        )
