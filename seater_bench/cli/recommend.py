"""`recommend`: options parsed, the scenario's search section run as an Optuna study whose trials
are cached sweep runs (analysis.recommend), its outputs written and summed up."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Annotated, Optional

import typer

from ..errors import SeaterBenchError
from .app import ConfigArg, app, console, errors, user_errors


@app.command()
@user_errors
def recommend(
    config: ConfigArg,
    out: Annotated[
        Optional[Path],
        typer.Option(
            help="Results folder: the runs, the study and its outputs; default: results/<name>-recommend."
        ),
    ] = None,
    workers: Annotated[Optional[int], typer.Option(help="Worker processes; default: CPU count.")] = None,
    executor: Annotated[
        str, typer.Option(help="Where runs execute: 'local' (a process pool) or 'dask' (as for sweep).")
    ] = "local",
    address: Annotated[
        Optional[str], typer.Option(help="With --executor dask: the scheduler, e.g. tcp://HOST:8786.")
    ] = None,
    min_pass_rate: Annotated[
        Optional[float],
        typer.Option(help="Override search.min_pass_rate: the lower 95 % bound a setting must reach."),
    ] = None,
    trials: Annotated[Optional[int], typer.Option(help="Override search.trials.")] = None,
    max_runs: Annotated[Optional[int], typer.Option(help="Override search.max_runs: the run budget.")] = None,
    minimise: Annotated[
        Optional[str],
        typer.Option(
            help="Override search.minimise: metrics separated by commas, "
            "e.g. position_error_m,time_to_goal_s."
        ),
    ] = None,
    timeout: Annotated[Optional[float], typer.Option(help="Wall-clock limit per run [s].")] = None,
) -> None:
    """Search the scenario's `search:` space for the setting that meets the pass rate at the least
    cost: a Pareto front, a recommendation and the sweep that reruns it (docs/recommend.md).
    Ctrl-C keeps every finished trial; the same command resumes the study."""
    from ..runs.executors import from_options

    make_executor = from_options(executor, workers, address)
    if timeout is not None and not (timeout > 0 and math.isfinite(timeout)):
        raise SeaterBenchError(f"--timeout: expected a finite number of seconds > 0, got {timeout}")
    from ..scenario.loading import load_in_two_steps

    # The file's schema and its search section first: a bad file is one line before the pool,
    # the solvers and the report's modules load.
    scenario, check = load_in_two_steps(config)
    if scenario.search is None:
        raise SeaterBenchError(
            f"{config}: no search: section; expected one naming what to vary (docs/recommend.md)"
        )
    make_executor.start_early()
    from ..analysis.recommend import run_study
    from ..analysis.search_space import ahead_specs
    from ..analysis.trial_runs import SweepEvaluator
    from ..control.runnable import RUNNABLE
    from ..report.recommend_output import write_outputs
    from ..runs.manifest import sweep_manifest
    from ..scenario.search_schema import with_overrides

    check(RUNNABLE)  # this build's solvers and their options (CasADi)
    overrides: dict[str, object] = {"min_pass_rate": min_pass_rate, "trials": trials, "max_runs": max_runs}
    if minimise is not None:
        overrides["minimise"] = [name.strip() for name in minimise.split(",") if name.strip()]
    search = with_overrides(scenario.search, overrides)
    scenario = scenario.model_copy(update={"search": search})
    folder = out if out is not None else Path("results") / f"{scenario.name}-recommend"
    evaluator = SweepEvaluator(folder, make_executor, timeout, sweep_manifest(scenario, str(config)))
    # Every setting's compiled controller, built on the pool's workers side by side, ahead of
    # the trials (one at a time, which would leave a worker idle while the other compiles).
    evaluator.compile_ahead(ahead_specs(scenario))
    storage = _journal(folder / "study.journal")
    console.print(f"{scenario.name}: searching -> {folder} ({make_executor.description})", highlight=False)

    def shown(number: int, candidate: object) -> None:
        from ..analysis.recommend import Candidate

        assert isinstance(candidate, Candidate)
        console.print(
            f"  trial {number}: {candidate.key} {candidate.passes}/{candidate.runs} passed, "
            f"{candidate.stopped}",
            highlight=False,
        )

    try:
        result = run_study(scenario, evaluator, storage, on_trial=shown)
    except KeyboardInterrupt:
        evaluator.close(terminate=True)
        errors.print(
            f"interrupted: the finished trials and runs are saved in {folder}; "
            "run the same command again to resume.",
            highlight=False,
        )
        raise typer.Exit(130) from None
    evaluator.close()
    paths = write_outputs(result, scenario, str(config), folder, evaluator.computed)
    console.print(
        f"done: {len(result.candidates)} settings, {result.runs_used} runs ({evaluator.computed} computed, "
        f"{evaluator.reused} reused) -> {paths['summary']}",
        highlight=False,
    )
    chosen = result.chosen
    if chosen is None:
        best = result.best_infeasible
        found = "" if best is None else f"; best found {best.key}: {best.passes}/{best.runs} passed"
        raise SeaterBenchError(
            f"{config}: no setting meets search.min_pass_rate {search.min_pass_rate:g}{found} "
            f"(outputs in {folder})"
        )
    low = chosen.bounds[0]
    console.print(
        f"recommended: {chosen.key}: {chosen.passes}/{chosen.runs} passed, lower 95 % bound {low:.3f}"
        f"{'' if chosen.guaranteed else ' (below the target: seed cap reached)'}",
        highlight=False,
    )
    if "rerun" in paths:
        console.print(f"rerun: seater-bench sweep {paths['rerun']} --out {folder}", highlight=False)


def _journal(path: Path) -> object:
    """The study's Optuna storage: a journal file beside the runs (a rerun resumes from it)."""
    import optuna
    from optuna.storages.journal import JournalFileBackend

    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        return optuna.storages.JournalStorage(JournalFileBackend(str(path)))
    except OSError as exc:
        raise SeaterBenchError(f"{path}: cannot open the study's journal: {exc.strerror}") from None
