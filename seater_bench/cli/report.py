"""`compare`, `leaderboard` and `report`: two sweeps compared cell by cell, several controllers
ranked, sweeps made into one HTML page."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Optional

import typer

from ..errors import SeaterBenchError
from .app import app, check_folders, console, emit, user_errors

if TYPE_CHECKING:
    from rich.console import Console

    from ..analysis.compare import Comparison


FormatOption = Annotated[
    Optional[str], typer.Option("--format", "-f", help="md or csv; default: a table on the terminal.")
]
OutputOption = Annotated[
    Optional[Path], typer.Option("--output", "-o", help="Write md/csv here instead of printing.")
]
SeedOption = Annotated[int, typer.Option(help="Seed of the bootstrap's random generator.")]


def _format(format: str | None, output: Path | None) -> str | None:
    if format not in (None, "md", "csv"):
        raise SeaterBenchError(f"--format: expected md or csv, got {format!r}")
    if output is not None and format is None:
        return "csv" if output.suffix == ".csv" else "md"
    return format


@app.command()
@user_errors
def compare(
    folders: Annotated[
        list[Path],
        typer.Argument(
            help="Results folders: A (the reference) and B; three or more: their leaderboard. One "
            "study folder with a controller axis: its two controllers (more: their leaderboard).",
            show_default=False,
        ),
    ],
    format: FormatOption = None,
    output: OutputOption = None,
    seed: SeedOption = 0,
) -> None:
    """Two sweeps side by side, runs matched by case id: per (dt, N) cell the difference of each
    metric's mean (B - A) with a 95 % paired bootstrap CI, the verdicts, the runs that changed.
    Three or more folders: the same as `leaderboard` of them. One study folder with a controller
    axis (runs.csv's controller_name): its second controller against its first."""
    if len(folders) > 2:
        _leaderboard(folders, format, output, seed, None)
        return
    format = _format(format, output)
    check_folders(*folders)  # before the heavy imports: a bad folder is one quick line
    from ..analysis import compare as comparing

    if len(folders) == 1:
        sides = comparing.study_sides(folders[0])
        if len(sides) > 2:
            _leaderboard(folders, format, output, seed, None)
            return
        result = comparing.compare(sides[0], sides[1], seed=seed)
    else:
        result = comparing.compare(folders[0], folders[1], seed=seed)
    if format is None:
        _print_compare(console, result)
        return
    text = comparing.to_markdown(result) if format == "md" else comparing.to_csv(result)
    emit(text, output, "comparison")


@app.command()
@user_errors
def leaderboard(
    folders: Annotated[
        list[Path],
        typer.Argument(
            help="Results folders, one per controller and suite (2 or more), or study folders with a "
            "controller axis (one is enough).",
            show_default=False,
        ),
    ],
    format: Annotated[Optional[str], typer.Option("--format", "-f", help="md or csv; default: md.")] = None,
    output: OutputOption = None,
    seed: SeedOption = 0,
    diagram: Annotated[
        Optional[Path],
        typer.Option(
            help="Also draw the critical-difference diagram here (PNG); with several suites, one per "
            "suite and overall, the suite's name added before the suffix.",
            show_default=False,
        ),
    ] = None,
) -> None:
    """Rank several controllers on the tasks they share: per suite and overall, pass rate with its
    Wilson interval, SPL, collisions, real-time failures and solve times (each 'valid/runs'),
    average ranks over tasks, the Friedman test, the Nemenyi critical difference (Demšar 2006),
    paired bootstrap intervals of each pair's difference, and how often the top stays on top."""
    _leaderboard(folders, format, output, seed, diagram)


def _leaderboard(
    folders: list[Path], format: str | None, output: Path | None, seed: int, diagram: Path | None
) -> None:
    format = _format(format, output) or "md"
    check_folders(*folders)
    from ..analysis.leaderboard import leaderboard as rank
    from ..report import leaderboard_output as out

    result = rank(out.load_study(folders), seed=seed)
    emit(out.to_markdown(result) if format == "md" else out.to_csv(result), output, "leaderboard")
    if diagram is not None:
        for path in out.write_diagrams(result, diagram):
            console.print(f"diagram: {path}", highlight=False)


@app.command()
@user_errors
def report(
    results: Annotated[
        list[Path],
        typer.Argument(help="Results folders of sweeps (two: adds a comparison).", show_default=False),
    ],
    output: Annotated[
        Optional[Path], typer.Option("--output", "-o", help="HTML file; default: RESULTS/report.html.")
    ] = None,
    compare: Annotated[
        Optional[list[str]],
        typer.Option(
            "--compare",
            help="A:B, two of the RESULTS folders to compare (B against A); repeatable. "
            "Default: the two folders when exactly two are given.",
            show_default=False,
        ),
    ] = None,
    target_profile: Annotated[
        Optional[Path],
        typer.Option(
            help="Beside each margin folder's heatmap, the predicted verdict of each cell on the "
            "computer of this calibrate profile (docs/delay.md#calibrate).",
            show_default=False,
        ),
    ] = None,
    reference_profile: Annotated[
        Optional[Path],
        typer.Option(
            help="With --target-profile: the profile the margins were measured on; default "
            "RESULTS/profile.json, else results/profiles/amd-epyc-2core.json.",
            show_default=False,
        ),
    ] = None,
    workload: Annotated[
        Optional[str],
        typer.Option(help="With --target-profile: paper or fast; default: from the folder's controller."),
    ] = None,
) -> None:
    """One self-contained HTML page (no network needed to open it): summary, tables beside the
    paper's with confidence intervals, plots, failed runs and how to rerun them, the manifest."""
    target = output or (results[0] / "report.html" if len(results) == 1 else Path("results/index.html"))
    pairs = None
    if compare:
        pairs = []
        for text in compare:
            a, sep, b = text.partition(":")
            if not sep or not a or not b:
                raise SeaterBenchError(f"--compare: expected A:B (two results folders), got {text!r}")
            pairs.append((Path(a), Path(b)))
    after = _predictions(results, target_profile, reference_profile, workload) if target_profile else None
    check_folders(*results)  # options first, as before; then the folders, before the report loads
    from ..report.html import write_report

    path, size = write_report(results, target, compare_pairs=pairs, after_figures=after)
    console.print(f"report: {path} ({size / 1e6:.2f} MB)", highlight=False)


def _predictions(
    results: list[Path], target_profile: Path, reference_profile: Path | None, workload: str | None
) -> dict[int, str]:
    """report --target-profile: the prediction's HTML for each margin folder among `results`
    (the profile is checked even when none is: a bad profile is exit 2 either way)."""
    from ..report.margin_section import prediction_html
    from .calibrate import load_profile, prediction

    load_profile(target_profile)
    sections = {}
    for i, folder in enumerate(results):
        if (folder / "margin.csv").is_file():
            head, rows, name, slowdown, kind = prediction(folder, target_profile, reference_profile, workload)
            sections[i] = prediction_html(head, rows, name, slowdown, kind)
    if not sections:
        raise SeaterBenchError(
            "--target-profile: none of the results folders has a margin.csv (seater-bench margin)"
        )
    return sections


def _print_compare(console: Console, result: Comparison) -> None:
    from rich.table import Table

    from ..analysis.compare import metric_text

    cells = Table(title=f"{result.label_b} vs {result.label_a}: verdicts per cell")
    for column in ("ΔT [s]", "N", "matched", "pass rate A → B", "verdict A → B", "runs changed"):
        cells.add_column(column)
    for row in result.cells.itertuples():
        style = "" if row.verdicts_agree else "[yellow]"
        cells.add_row(
            f"{row.dt_s:g}",
            str(row.horizon),
            str(row.matched),
            f"{row.pass_rate_a:.0%} → {row.pass_rate_b:.0%}",
            f"{style}{row.verdict_a} → {row.verdict_b}",
            str(row.runs_changed),
        )
    console.print(cells)
    metrics = Table(title="B − A per metric (mean over matched runs, 95 % paired bootstrap CI)")
    for column in ("ΔT [s]", "N", "metric", "mean A", "mean B", "B − A [95 % CI]"):
        metrics.add_column(column)
    for _, row in result.metrics.iterrows():
        style = {"better": "[bold green]", "worse": "[bold red]", "changed": "[bold]"}.get(
            row["change"], "[dim]"
        )
        name = row["metric"] + (" (timing)" if row["timing"] else "")
        metrics.add_row(
            f"{row['dt_s']:g}",
            str(row["horizon"]),
            name,
            f"{row['mean_a']:.4g}",
            f"{row['mean_b']:.4g}",
            f"{style}{metric_text(row)}",
        )
    console.print(metrics)
    console.print(result.summary(), highlight=False)
