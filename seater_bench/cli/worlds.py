"""`worlds`: a scenario's generated worlds previewed without running them, one line each, and
optionally drawn to PNGs."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Optional

import typer

from .app import ConfigArg, app, console, user_errors


@app.command()
@user_errors
def worlds(
    config: ConfigArg,
    render: Annotated[
        Optional[Path],
        typer.Option(
            help="Draw each world (inflated map, discs, shortest path) to DIR/<name>-world-<i>.png."
        ),
    ] = None,
) -> None:
    """Build the worlds of a scenario's world section (each checked solvable and scored) and print
    one line per world: size, discs, redraws, shortest path and BARN's difficulty metrics."""
    from ..scenario.loading import load_scenario
    from ..scenario.worlds import iter_scenario_worlds, summary_line

    scenario = load_scenario(config)
    drawn = 0
    # Each world's line as soon as it is built (and drawn), none held: 10^4 worlds stream.
    for world in iter_scenario_worlds(scenario):
        console.print(summary_line(world), highlight=False, soft_wrap=True)
        if render is not None:
            from ..report.worlds import render_world

            assert scenario.world is not None  # iter_scenario_worlds refuses a scenario without one
            render_world(
                world, scenario.world.cell_m, render / f"{scenario.name}-world-{world.infos[0].index}.png"
            )
            drawn += 1
    if render is not None:
        console.print(f"pictures: {drawn} in {render}", highlight=False, soft_wrap=True)
