"""The `seater-bench` command line: parses arguments, calls the library, prints."""

from __future__ import annotations

import functools
import math
from pathlib import Path
from typing import Annotated, Optional

import typer
from rich.console import Console
from rich.table import Table

from .errors import SeaterBenchError
from .scenario import load_scenario

app = typer.Typer(
    help="Reproduce, check and extend the SEATER single-shooting NMPC paper.",
    no_args_is_help=True,
    pretty_exceptions_enable=False,
    add_completion=False,
)
console = Console()
errors = Console(stderr=True)


def user_errors(command):
    """Print a user error in one line and exit 2 instead of showing a traceback."""

    @functools.wraps(command)
    def wrapper(*args, **kwargs):
        try:
            return command(*args, **kwargs)
        except SeaterBenchError as exc:
            errors.print(f"[bold red]error:[/] {exc}", highlight=False, soft_wrap=True)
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
        console.print(f"ok: {path} ({len(scenario.expand())} runs)", highlight=False)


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
    spec = scenario.run_spec(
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


def main():
    app()
