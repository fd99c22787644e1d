"""`validate` and `run`: scenario files checked, or one of their closed loops run."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Annotated, Optional

import typer

from ..errors import SeaterBenchError
from .app import ConfigArg, app, console, user_errors


@app.command()
@user_errors
def validate(
    files: Annotated[
        list[Path],
        typer.Argument(
            help="Scenario YAML files to check (each with all its variants), or one variant as FILE:NAME.",
            show_default=False,
        ),
    ],
    show: Annotated[
        bool,
        typer.Option(
            "--show",
            help="Print each file as one YAML document with its extends: chain merged in "
            "(the 'ok' line a comment above it; documents apart by ---).",
        ),
    ] = False,
) -> None:
    """Check scenario files without running anything; exit 2 on the first bad one. A file with
    `variants:` is checked with each of them, one line each (--show prints what was named)."""
    from ..control.runnable import RUNNABLE
    from ..scenario.compose import split_variant
    from ..scenario.loading import compose_file, composed_yaml, load_scenario, scenario_variants

    for index, path in enumerate(files):
        named = [str(path)]
        if split_variant(path)[1] is None:
            named += [f"{path}:{name}" for name in scenario_variants(path)]
        for ref in named if not show else named[:1]:
            scenario = load_scenario(ref, RUNNABLE)
            from ..scenario.spec import count_runs  # once a file passed: it imports numpy

            ok = f"ok: {ref} ({count_runs(scenario)} runs)"
            if not show:
                console.print(ok, highlight=False, soft_wrap=True)  # one line, however long the path
                continue
            composed = compose_file(ref)
            pieces = [layer.source for layer in composed.layers if layer.source != composed.top.source]
            header = f"# {ok}" + (f", extends {', '.join(pieces)}" if pieces else "")
            if len(named) > 1:
                header += f"; variants (FILE:NAME): {', '.join(n.rsplit(':', 1)[1] for n in named[1:])}"
            typer.echo(("---\n" if index else "") + header + "\n" + composed_yaml(composed), nl=False)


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
    world: Annotated[
        Optional[int], typer.Option(help="With a world section: the world index, from 0; default: 0.")
    ] = None,
    plot: Annotated[
        Optional[Path],
        typer.Option(help="Write a Fig. 1-style plot to this PNG (into a folder: <name>-<run id>.png)."),
    ] = None,
    timeout: Annotated[
        Optional[float],
        typer.Option(
            help="Stop the run after this many seconds of wall-clock time; a plugin's step still "
            "going 5 s later is killed with its process.",
            show_default=False,
        ),
    ] = None,
) -> None:
    """Run one closed-loop NMPC simulation and print its metrics."""
    from ..control.runnable import RUNNABLE
    from ..scenario.loading import checked_run_spec, load_scenario

    if timeout is not None and not (timeout > 0 and math.isfinite(timeout)):
        raise SeaterBenchError(f"--timeout: expected a finite number of seconds > 0, got {timeout}")
    scenario = load_scenario(config, RUNNABLE)
    spec = checked_run_spec(scenario, dt, horizon, target, seed, world)
    # The closed loop and its solvers are imported once the file and the options are known good.
    from ..runs.orphans import terminated_as_interrupt
    from ..runs.supervised import simulate_apart, simulate_counting_warnings
    from .terminal import print_run

    try:
        with terminated_as_interrupt():
            # A plugin is untrusted code: it runs in a child process, never here.
            run_one = simulate_apart if spec.controller.kind == "plugin" else simulate_counting_warnings
            result = run_one(spec, timeout)
    except KeyboardInterrupt:
        raise typer.Exit(130) from None
    print_run(console, scenario.name, result)
    if plot is not None:
        from ..report.run_figure import plot_run

        if plot.is_dir():  # a folder: a file inside it, named after the run
            plot = plot / f"{scenario.name}-{spec.run_id}.png"
        elif not plot.suffix:  # matplotlib would add .png itself; say the name it writes
            plot = plot.with_name(plot.name + ".png")
        try:
            console.print(f"plot: {plot_run(result, plot)}", highlight=False, soft_wrap=True)
        except OSError as exc:
            raise SeaterBenchError(f"{plot}: cannot write plot: {exc.strerror}") from None
