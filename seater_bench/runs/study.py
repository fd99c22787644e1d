"""Sweep several scenario files one after the other, each into its own results folder: what
`seater-bench sweep` does, callable from Python. Prints nothing: progress reaches the caller
through callbacks, and each config's outcome comes back as a ConfigSweep."""

from __future__ import annotations

import errno
import functools
import itertools
import math
import os
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

from ..control.runnable import RUNNABLE
from ..errors import SeaterBenchError
from ..scenario.loading import Loaded, load_in_two_steps
from ..scenario.schema import Scenario
from ..scenario.spec import RunSpec, count_runs, iter_planned, iter_specs, run_labels
from ..scenario.store_schema import Retention
from .executors import ExecutorFactory, local_pool
from .record import RunRecord
from .store import ResultStore

if TYPE_CHECKING:
    # Imported when the sweep starts (it loads the solver stack): a bad file is refused first.
    from .sweep import SweepReport

# Runs a dry run lists one by one; beyond DRY_RUN_CACHE_CHECK runs it only counts them (each
# run's id is a hash of its spec: ~20 us a run, so 10^6 runs would take 20 s to look up).
DRY_RUN_PREVIEW = 20
DRY_RUN_CACHE_CHECK = 100_000


@dataclass(frozen=True)
class SweepPreview:
    """What a dry run finds for one config: its first runs, each with whether its finished
    result would be reused, and how many runs would be computed (None: not counted, with
    force=True or beyond DRY_RUN_CACHE_CHECK runs)."""

    total: int
    first: list[tuple[RunSpec, bool]]
    pending: int | None
    force: bool


@dataclass
class ConfigSweep:
    """One config of sweep_configs: its scenario, results folder and run count, then either the
    dry run's preview or the sweep's report."""

    config: Path
    scenario: Scenario
    folder: Path
    runs: int
    preview: SweepPreview | None = None
    report: SweepReport | None = None


def sweep_configs(
    configs: Sequence[str | Path],
    *,
    out: str | Path | None = None,
    make_executor: ExecutorFactory | None = None,
    force: bool = False,
    dry_run: bool = False,
    timeout_s: float | None = None,
    on_start: Callable[[ConfigSweep, str], None] | None = None,
    on_record: Callable[[RunRecord, bool], None] | None = None,
    on_finish: Callable[[ConfigSweep], None] | None = None,
    loaded: Sequence[Loaded] | None = None,
) -> list[ConfigSweep]:
    """Run every (dt, N) x target x seed of each config, one config after the other, reusing
    finished runs (run_sweep); every file is loaded and checked before anything runs.

    out: the results folder (one config only); default: results/<scenario name> for each.
    make_executor: where runs execute (executors.from_options); default: a local process pool.
    dry_run: run nothing; each ConfigSweep gets a preview instead of a report.
    on_start(sweep, executor description) is called before a config's runs start,
    on_record(record, reused) as each run is settled (run_sweep), on_finish(sweep) once a config
    is done (also in a dry run). loaded: the configs as load_in_two_steps gave them, if the caller
    loaded them already (the CLI does, before it imports this module). KeyboardInterrupt stops
    the sweep with every finished run saved and is re-raised. Raises SeaterBenchError for a bad
    option or file, before running anything.
    """
    make_executor = make_executor or local_pool()
    if timeout_s is not None and not (timeout_s > 0 and math.isfinite(timeout_s)):
        raise SeaterBenchError(f"--timeout: expected a finite number of seconds > 0, got {timeout_s}")
    if out is not None and len(configs) > 1:
        raise SeaterBenchError(
            f"--out names one results folder, for one config; got {len(configs)} configs "
            "(without --out each goes to results/<scenario name>)"
        )
    # Each file's schema first (pydantic alone): a bad one is refused before anything starts.
    loaded = loaded if loaded is not None else [load_in_two_steps(config) for config in configs]
    scenarios = [scenario for scenario, _ in loaded]
    folders = [Path(out) if out is not None else Path("results") / s.name for s in scenarios]
    # A config swept into its folder before, whole: most likely nothing of it is computed now, so
    # neither the pool nor its solver check (CasADi) is needed before its runs are looked up.
    reused = [
        not (force or dry_run) and swept_whole(scenario, folder)
        for scenario, folder in zip(scenarios, folders)
    ]
    if not dry_run:  # boots while the solver stack loads (a no-op once running)
        make_executor.start_early(computing=not all(reused))
    from .manifest import sweep_manifest
    from .transports import check_transports

    for (_, check), later in zip(loaded, reused):
        if not later:
            check(RUNNABLE)  # this build's solvers and their options (CasADi)
    if not dry_run:  # a transport that cannot run here says so once, not in every run's record
        check_transports({scenario.transport for scenario in scenarios})
    for index, folder in enumerate(folders):
        if folder in folders[:index]:
            raise SeaterBenchError(
                f"{configs[index]}: its scenario {scenarios[index].name!r} is also that of "
                f"{configs[folders.index(folder)]}; both would write {folder}"
            )
    sweeps = []
    for (config, scenario, folder), (_, check), later in zip(
        zip(configs, scenarios, folders), loaded, reused
    ):
        if dry_run:
            _check_results_folder(folder)  # what ResultStore(folder) would refuse, creating nothing
            sweep = ConfigSweep(Path(config), scenario, folder, count_runs(scenario))
            sweep.preview = preview(scenario, ResultStore(folder, create=False), force)
        else:
            store = ResultStore(folder)
            sweep = ConfigSweep(Path(config), scenario, folder, count_runs(scenario))
            if on_start:
                on_start(sweep, make_executor.description)
            sweep.report = run_sweep(
                iter_planned(scenario),
                store,
                make_executor,
                total=sweep.runs,
                force=force,
                timeout_s=timeout_s,
                on_record=on_record,
                manifest=sweep_manifest(scenario, str(config)),
                retention=Retention(scenario.store, scenario.noise.seed_list()),
                labels=run_labels(scenario),
                # Checked once a run of it is to compute, if not checked above.
                before_compute=functools.partial(check, RUNNABLE) if later else None,
            )
        sweeps.append(sweep)
        if on_finish:
            on_finish(sweep)
    return sweeps


def run_sweep(*args: Any, **kwargs: Any) -> SweepReport:
    """sweep.run_sweep, imported on the first call (it loads the solver stack)."""
    from .sweep import run_sweep as run

    return run(*args, **kwargs)


def swept_whole(scenario: Scenario, folder: Path) -> bool:
    """Whether the last sweep into `folder` was of this same scenario (its manifest's config),
    ran to its end and left no run failed: then its runs are most likely all reused now. A
    guess, from the manifest alone (the store's index says for sure, once a sweep reads it)."""
    try:
        manifest = ResultStore(folder, create=False).manifest()
    except SeaterBenchError:
        return False  # damaged: the sweep says so
    runs = manifest.get("runs")
    return (
        isinstance(runs, dict)
        and manifest.get("interrupted") is False
        and runs.get("failed") == 0
        and runs.get("total") == count_runs(scenario)
        and manifest.get("config") == scenario.model_dump(mode="json")
    )


def _check_results_folder(folder: Path) -> None:
    """Raise the SeaterBenchError ResultStore(folder) would raise, without creating anything: the
    folder, or its nearest existing parent, must be a writable folder."""
    existing = folder
    while not os.path.lexists(existing) and existing != existing.parent:
        existing = existing.parent
    if existing == folder and folder.is_dir():
        if not os.access(folder, os.W_OK):
            raise SeaterBenchError(f"{folder}: results folder is not writable")
        return
    if not existing.is_dir():  # the store's first mkdir is of folder/runs: on or under a file
        raise SeaterBenchError(f"{folder}: cannot create results folder: {os.strerror(errno.ENOTDIR)}")
    if not os.access(existing, os.W_OK | os.X_OK):
        raise SeaterBenchError(f"{folder}: cannot create results folder: {os.strerror(errno.EACCES)}")


def preview(scenario: Scenario, store: ResultStore, force: bool = False) -> SweepPreview:
    """What a sweep of `scenario` into `store` would run (a dry run), without running it."""
    total = count_runs(scenario)
    index = store.index()

    def reused(run_id: str) -> bool:
        return not force and index.is_finished(run_id)

    first = [(spec, reused(spec.run_id)) for spec in itertools.islice(iter_specs(scenario), DRY_RUN_PREVIEW)]
    if force or total > DRY_RUN_CACHE_CHECK:
        return SweepPreview(total, first, None, force)
    pending = sum(not reused(planned.run_id) for planned in iter_planned(scenario))
    return SweepPreview(total, first, pending, force)
