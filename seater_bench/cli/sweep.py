"""`sweep`: options parsed, runs.study.sweep_configs called, its progress and outcome printed."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Optional

import typer

from .app import app, console, errors, user_errors

if TYPE_CHECKING:
    from ..runs.record import RunRecord
    from ..runs.study import ConfigSweep
    from .terminal import SweepProgress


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
    connect_timeout: Annotated[
        Optional[float],
        typer.Option(
            help="With --address: give up connecting to the scheduler after this many seconds [default: 10].",
            show_default=False,
        ),
    ] = None,
) -> None:
    """Run every (dt, N) x target x seed of each scenario; reuse finished runs, resume after Ctrl-C."""
    from ..scenario.loading import load_in_two_steps

    # Each file's schema before the sweep's modules (the executors, numpy, the store) load: a bad
    # file is one line at once. sweep_configs then starts the local pool's forkserver (which
    # imports the solver stack on another core) while this process runs the further checks.
    loaded = [load_in_two_steps(config) for config in configs]
    from ..runs.executors import from_options

    make_executor = from_options(executor, workers, address, connect_timeout)
    from ..runs.orphans import terminated_as_interrupt
    from ..runs.study import sweep_configs

    shown = _SweepOutput()
    try:
        with terminated_as_interrupt():  # SIGTERM stops it as Ctrl-C does: runs saved, workers killed
            sweep_configs(
                configs,
                out=out,
                make_executor=make_executor,
                force=force,
                dry_run=dry_run,
                timeout_s=timeout,
                on_start=shown.start,
                on_record=shown.record,
                on_finish=shown.finish,
                loaded=loaded,
            )
    except KeyboardInterrupt:
        shown.interrupted()
        raise typer.Exit(130) from None
    finally:
        shown.stop()  # a bar left by an error is gone before user_errors prints it


class _SweepOutput:
    """What `sweep` shows of sweep_configs' progress: per config a header line, a progress bar
    while it runs, then warnings, the counts and the failed runs (or a dry run's preview)."""

    def __init__(self) -> None:
        self.sweep: ConfigSweep | None = None
        self.progress: SweepProgress | None = None

    def start(self, sweep: ConfigSweep, where: str) -> None:
        from .terminal import SweepProgress

        console.print(f"{sweep.scenario.name}: {sweep.runs} runs -> {sweep.folder} ({where})")
        self.sweep, self.progress = sweep, SweepProgress(errors, sweep.runs)
        self.progress.start()

    def record(self, record: RunRecord, reused: bool) -> None:
        if self.progress is not None:
            self.progress.update(record, reused)

    def finish(self, sweep: ConfigSweep) -> None:
        from .terminal import print_dry_run, print_warnings

        self.stop()
        self.sweep = None
        if sweep.preview is not None:
            print_dry_run(console, sweep.preview)
        if sweep.report is None:
            return
        report = sweep.report
        print_warnings(errors, report.warnings)
        console.print(
            f"done: {report.computed} computed, {report.reused} reused, {report.failed} failed "
            f"-> {sweep.folder / 'runs.csv'}",
            highlight=False,
        )
        for record in report.failures:
            errors.print(f"  {record.status}: run {record.run_id}: {record.error}", highlight=False)
        if report.failed > len(report.failures):
            errors.print(
                f"  ... and {report.failed - len(report.failures)} more (see runs.csv)", highlight=False
            )

    def interrupted(self) -> None:
        finished = self.progress.finished if self.progress is not None else 0
        self.stop()
        if self.sweep is not None:  # else interrupted while loading or between two configs
            errors.print(
                f"interrupted: {finished} of {self.sweep.runs} runs are saved in {self.sweep.folder}; "
                f"run the same command again to resume.",
                highlight=False,
            )

    def stop(self) -> None:
        if self.progress is not None:
            self.progress.stop()
        self.progress = None
