"""`margin`: the slowdown margin of every (dt, N) cell of a config (analysis/margin.py), as
margin.csv and margin.png in the results folder its probes are swept into, with profile.json:
this computer's calibrate profile, the reference of a later --target-profile prediction."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Optional

import typer

from ..errors import SeaterBenchError
from .app import ConfigArg, app, console, user_errors, write_text


@app.command()
@user_errors
def margin(
    config: ConfigArg,
    out: Annotated[
        Optional[Path], typer.Option(help="Results folder of the probes; default: results/<name>-margin.")
    ] = None,
    tolerance: Annotated[
        float,
        typer.Option(
            min=0.001,
            max=1.0,
            help="Stop bisecting when the bracket's ends are within this ratio - 1 (0.25: the step "
            "a measured margin reproduces, docs/delay.md#checking-the-margin).",
        ),
    ] = 0.25,  # analysis.margin.DEFAULT_TOLERANCE, not imported: the CLI starts without it (tested)
    workers: Annotated[
        Optional[int], typer.Option(min=1, help="Worker processes; default: CPU count.")
    ] = None,
    timeout: Annotated[Optional[float], typer.Option(min=0.0, help="Wall-clock limit per run [s].")] = None,
    dt: Annotated[
        Optional[list[float]],
        typer.Option(help="Only the cells of this dt (repeatable); default: every cell."),
    ] = None,
    pass_rate: Annotated[
        Optional[float],
        typer.Option(
            help="A probe passes when the cell's pass rate's lower 95 % Wilson bound is >= this, "
            "in (0, 1); default: the cell rule (half its runs pass).",
        ),
    ] = None,
    profile: Annotated[
        bool,
        typer.Option(
            help="Also calibrate this computer (a few seconds) into OUT/profile.json: the reference "
            "of a later `table`/`report --target-profile`."
        ),
    ] = True,
) -> None:
    """Per (dt, N) cell, the largest s in [1, 64] at which it still passes when every command
    waits s x its own solve time (loop.compute_delay scaled): "works on a computer up to s x
    slower than this one". Measured, so not deterministic. Each probe is a cached sweep."""
    from ..scenario.loading import load_scenario

    if pass_rate is not None and not 0.0 < pass_rate < 1.0:
        raise SeaterBenchError(f"--pass-rate: expected a number in (0, 1), got {pass_rate:g}")
    scenario = load_scenario(config)  # a bad file is one line before the solvers and plots load
    import pandas as pd

    from ..analysis.calibrate import workload_for
    from ..analysis.cells import CellRule
    from ..analysis.margin import cell_margins, cells_of, margin_rows, sweep_runner
    from ..report.margin_plot import plot_margins
    from ..runs.executors import local_pool

    rule = CellRule(pass_rate)
    folder = out or Path("results") / f"{scenario.name}-margin"
    cells = {cell: specs for cell, specs in cells_of(scenario).items() if not dt or cell[0] in dt}
    if not cells:
        raise SeaterBenchError(f"--dt: no cell of {config} has dt {', '.join(f'{d:g}' for d in dt or [])}")

    def progress(number: int, runs: int) -> None:
        console.print(f"round {number}: {runs} runs", highlight=False)

    runner = sweep_runner(folder, local_pool(workers), timeout)
    margins = cell_margins(cells, runner, tolerance, rule, on_round=progress)  # Ctrl-C ends its pool
    runner.close()
    if profile:  # right after the probes, under the same conditions (docs/delay.md#calibrate)
        from ..analysis.calibrate import calibrate, profile_json

        write_text(folder / "profile.json", profile_json(calibrate()), "profile")
    table = pd.DataFrame(margin_rows(margins)).assign(workload=workload_for(scenario.controller))
    write_text(folder / "margin.csv", table.to_csv(index=False), "margin table")
    plot_margins(margins, folder / "margin.png", f"{scenario.name}: slowdown margin (measured)")
    console.print(f"rule: {rule.label}", highlight=False)
    for m in margins:
        console.print(f"dt {m.dt_s:g} N {m.horizon}: {m.label}  ({m.probes} probes)", highlight=False)
    console.print(
        f"margin: {folder / 'margin.csv'}, {folder / 'margin.png'} (measured: not deterministic)",
        highlight=False,
    )
    if runner.unfinished:
        console.print(
            f"warning: {runner.unfinished} probe runs did not finish and counted as failing "
            f"(see {folder / 'runs.csv'}, column error)",
            highlight=False,
        )
