"""Fan a list of run specs out over an executor, with cache/resume and failure isolation.

- A run whose record in the store says 'ok' is reused; everything else (missing, error, crashed,
  timeout) is run again. `force=True` reruns everything.
- Results are saved as each run finishes, so nothing a worker finished is lost when the sweep is
  interrupted: by the worker itself in a local pool (execute_and_save: same filesystem, and the
  trajectory never crosses a pipe), else by this process as each future completes, so no shared
  filesystem is needed (Dask). Either way the trajectory first, then the record, each atomically.
- A run that raises is recorded as 'error'. A worker that dies breaks a process pool and fails
  every run in flight; those runs are retried one at a time in a fresh pool, and a run that
  breaks the pool on its own is recorded as 'crashed'. The sweep goes on either way. On Dask the
  scheduler itself reruns the tasks of a dead worker and, past its allowed-failures, gives up
  with KilledWorker: recorded as 'crashed' too.
"""

from __future__ import annotations

import math
import sys
import time
import traceback
from collections import deque
from collections.abc import Callable, Sequence
from concurrent.futures import FIRST_COMPLETED, BrokenExecutor, Executor, Future, wait
from dataclasses import dataclass, field
from datetime import UTC, datetime
from pathlib import Path

from ..errors import SeaterBenchError
from ..scenario.schema import Scenario
from ..scenario.spec import RunSpec
from ..sim.closed_loop import RunCrashed, RunTimeout, simulate
from .executors import ExecutorFactory, default_workers, local_pool
from .machine import machine_state, reference_solve, reference_time
from .provenance import code_hash, git_state, software
from .status import RunStatus
from .store import ResultStore, RunRecord, machine_info


@dataclass
class SweepReport:
    total: int
    computed: int = 0
    reused: int = 0
    failed: int = 0
    interrupted: bool = False
    records: dict[str, RunRecord] = field(default_factory=dict)
    reused_from_other_code: int = 0  # reused runs whose record names another code hash
    # Cached records that could not be trusted (damaged, another run's): run again, one line each.
    warnings: list[str] = field(default_factory=list)


def failed_record(spec: RunSpec, status: RunStatus, message: str) -> RunRecord:
    """The record of a run that produced no result (error, crashed, timeout)."""
    return RunRecord(spec.run_id, status, spec.model_dump(mode="json"), error=message, case_id=spec.case_id)


def execute(
    spec: RunSpec, timeout_s: float | None = None, bag_dir: str | None = None
) -> tuple[RunRecord, dict | None]:
    """Run one spec in a worker; never raises for a failure of the run itself. A `transport: ros`
    run goes over its own ROS graph and leaves its bag in bag_dir (seater_bench.ros.run)."""
    try:
        if spec.transport == "ros":
            from ..ros.run import simulate_ros

            bag = None if bag_dir is None else Path(bag_dir) / f"{spec.run_id}.bag"
            result = simulate_ros(spec, timeout_s=timeout_s, bag_path=bag)
        else:
            result = simulate(spec, timeout_s=timeout_s)
    except RunTimeout as exc:
        return failed_record(spec, RunStatus.TIMEOUT, str(exc)), None
    except Exception as exc:  # noqa: BLE001 - any failure of a run is recorded, not raised
        detail = traceback.format_exception_only(type(exc), exc)[-1].strip()
        # A run whose node died crashed, as one that kills its worker does; other failures are errors.
        status = RunStatus.CRASHED if isinstance(exc, RunCrashed) else RunStatus.ERROR
        return failed_record(spec, status, detail), None
    metrics, spec_data = result.metrics, spec.model_dump(mode="json")
    # case_id computed here, where the spec is at hand: runs.csv then needs no spec validated again.
    origin, case_id = computed_with(), spec.case_id
    if metrics["steps"] > 0 and metrics["solver_failures"] == metrics["steps"]:
        message = f"the solver failed in all {metrics['steps']} steps"
        failed = RunRecord(spec.run_id, RunStatus.ERROR, spec_data, metrics, message, case_id, origin)
        return failed, None
    record = RunRecord(spec.run_id, RunStatus.OK, spec_data, metrics, "", case_id, origin)
    return record, result.trajectory.as_arrays()


def execute_and_save(
    spec: RunSpec,
    timeout_s: float | None,
    folder: str,
    reference: dict | None,
    bag_dir: str | None = None,
) -> tuple[RunRecord, str | None]:
    """execute() in a worker that shares the results folder's filesystem: the run is saved there
    (with its time ratio to this job's `reference`) and only its record comes back, with None,
    or with why saving failed (an OSError's text: the sweep stops on it)."""
    record, trajectory = execute(spec, timeout_s, bag_dir)
    record = with_time_ratio(record, reference)
    try:
        ResultStore(folder, create=False).save(record, trajectory)
    except OSError as exc:
        return record, exc.strerror or type(exc).__name__
    return record, None


def computed_with() -> dict:
    """What a run record keeps of the code that computed it."""
    return {"code_hash": code_hash(), "git_commit": git_state()["git_commit"]}


def cost_estimate(spec: RunSpec) -> float:
    """Rough relative cost of a run: steps x horizon x (1 + obstacles); longest go first."""
    return spec.max_steps * spec.horizon * (1 + len(spec.obstacles))


def _is_worker_death(exc: BaseException) -> bool:
    # A process pool says BrokenExecutor; Dask gives up on a task that killed workers with KilledWorker.
    return isinstance(exc, BrokenExecutor) or type(exc).__name__ == "KilledWorker"


def run_sweep(
    specs: Sequence[RunSpec],
    store: ResultStore | str | Path,
    make_executor: Callable[[], Executor] | None = None,
    *,
    max_in_flight: int | None = None,
    force: bool = False,
    timeout_s: float | None = None,
    on_record: Callable[[RunRecord, bool], None] | None = None,
    manifest: dict | None = None,
) -> SweepReport:
    """Run every spec that has no finished result in `store`; return what happened.

    store: a ResultStore or the path of a results folder.
    make_executor: a zero-argument callable returning a concurrent.futures.Executor (called
    again to replace a pool that a dying worker broke), such as an executors.ExecutorFactory;
    default: a local process pool with one worker per CPU. max_in_flight: runs submitted at
    once; default: the factory's max_in_flight (the pool's worker count; all runs on Dask).
    on_record(record, reused) is called
    for every run as it is settled. KeyboardInterrupt stops the sweep, keeps what finished and
    is re-raised after runs.csv and the manifest are written.
    """
    if not isinstance(store, ResultStore):
        store = ResultStore(store)
    make_executor = make_executor or local_pool()
    if max_in_flight is None:
        factory_limit = getattr(make_executor, "max_in_flight", default_workers())
        max_in_flight = factory_limit or len(specs)  # None: the executor queues them all itself
    with store.lock():
        report = SweepReport(total=len(specs))
        todo = _reuse_finished(specs, store, force, report, on_record)
        started = datetime.now(UTC)
        # Machine state, and a reference solve timed in this job (the gate's yardstick): only when
        # runs are computed here, so the reference belongs to the job that timed them.
        timing = {"machine_start": machine_state(), "reference_solve": reference_solve() if todo else None}
        try:
            _run_all(
                todo,
                store,
                make_executor,
                max_in_flight,
                timeout_s,
                report,
                on_record,
                timing["reference_solve"],
            )
        except KeyboardInterrupt:
            report.interrupted = True
            raise
        finally:
            _write_summary(store, specs, report, manifest, started, timing)
    return report


def _reuse_finished(
    specs: Sequence[RunSpec],
    store: ResultStore,
    force: bool,
    report: SweepReport,
    on_record: Callable[[RunRecord, bool], None] | None,
) -> list[RunSpec]:
    """Settle every spec whose finished result can be reused; the rest, longest first."""
    todo, current = [], computed_with()
    for spec in {spec.run_id: spec for spec in specs}.values():
        cached, problem = (None, "") if force else store.check_finished(spec.run_id)
        if problem:
            report.warnings.append(f"{store.record_path(spec.run_id)}: {problem}; running it again")
        if cached is None:
            todo.append(spec)
            continue
        report.reused += 1
        report.records[spec.run_id] = cached
        if cached.computed_with.get("code_hash") != current["code_hash"]:
            report.reused_from_other_code += 1
        if on_record:
            on_record(cached, True)
    if report.reused_from_other_code:
        report.warnings.append(
            f"{report.reused_from_other_code} reused runs were computed by other code than this "
            f"(code hash {current['code_hash']}, commit {current['git_commit'] or 'unknown'}): "
            "rerun with --force to recompute them"
        )
    return sorted(todo, key=cost_estimate, reverse=True)


def _write_summary(
    store: ResultStore,
    specs: Sequence[RunSpec],
    report: SweepReport,
    manifest: dict | None,
    started: datetime,
    timing: dict,
) -> None:
    """runs.csv and manifest.json, also after Ctrl-C or a failed write (then a second failure
    stays silent: the first one's error says what happened)."""
    failing = sys.exc_info()[0] is not None
    try:
        store.write_table([spec.run_id for spec in specs], report.records)
        store.write_manifest(
            {
                **(manifest or {}),
                "started": started.isoformat(),
                "finished": datetime.now(UTC).isoformat(),
                "interrupted": report.interrupted,
                "runs": {
                    "total": report.total,
                    "computed": report.computed,
                    "reused": report.reused,
                    "reused_from_other_code": report.reused_from_other_code,
                    "failed": report.failed,
                },
                "machine": {**machine_info(), "start": timing["machine_start"], "end": machine_state()},
                "reference_solve": timing["reference_solve"],
            }
        )
    except OSError as exc:
        if not failing:
            raise SeaterBenchError(
                f"{store.folder}: cannot write runs.csv or the manifest: {exc.strerror}"
            ) from None


def with_time_ratio(record: RunRecord, reference: dict | None) -> RunRecord:
    """Add solve_time_ratio = the run's 95th-percentile thread-CPU solve time / this job's
    reference solve (its CPU minimum): how fast the controller is against a fixed NLP on the
    same machine at the time. The p95 of CPU time, not the max: one step slowed by a cold cache
    or the hypervisor does not move it, a 2x slower controller doubles it."""
    metrics = record.metrics
    ref = reference_time(reference, "cpu")
    p95 = metrics.get("solve_cpu_time_p95_s")
    if record.status == RunStatus.OK and ref and isinstance(p95, float) and math.isfinite(p95):
        metrics["solve_time_ratio"] = p95 / ref
    return record


def _run_all(
    todo: list[RunSpec],
    store: ResultStore,
    make_executor: Callable[[], Executor],
    max_in_flight: int,
    timeout_s: float | None,
    report: SweepReport,
    on_record: Callable[[RunRecord, bool], None] | None,
    reference: dict | None = None,
) -> None:
    if not todo:
        return  # start no executor (a Dask cluster takes seconds) when every run is reused
    queue = deque(todo)
    suspects: deque[RunSpec] = deque()  # in flight when a worker died: retried one at a time
    started = time.time()
    executor = _start(make_executor, len(queue))
    in_flight: dict[Future, RunSpec] = {}

    # A local pool's workers save their runs themselves (execute_and_save); others return them.
    in_worker = isinstance(make_executor, ExecutorFactory) and make_executor.same_filesystem

    def submit(spec: RunSpec) -> Future:
        # A ROS run's bag goes to <results>/bags (only then the extra argument).
        ros = (str(store.folder / "bags"),) if spec.transport == "ros" else ()
        if in_worker:
            return executor.submit(execute_and_save, spec, timeout_s, str(store.folder), reference, *ros)
        return executor.submit(execute, spec, timeout_s, *ros)

    def cannot_save(record: RunRecord, reason: str | None) -> SeaterBenchError:
        # A full disk, a folder made read-only: stop, keep what is saved.
        _terminate_workers(executor)
        executor.shutdown(wait=False, cancel_futures=True)
        return SeaterBenchError(
            f"{store.folder}: cannot save run {record.run_id}: {reason}; the "
            f"{report.computed} runs finished before it are saved: run the same command again to resume"
        )

    def settle(record: RunRecord, trajectory: dict | None, saved: bool = False) -> None:
        if not saved:
            record = with_time_ratio(record, reference)
            try:
                store.save(record, trajectory)
            except OSError as exc:
                raise cannot_save(record, exc.strerror) from None
        report.records[record.run_id] = record
        report.computed += 1
        report.failed += record.status != RunStatus.OK
        if on_record:
            on_record(record, False)

    try:
        while queue or suspects or in_flight:
            # Suspects run alone, so a run that kills its worker is told apart from its neighbours.
            limit = 1 if suspects else max_in_flight
            source = suspects if suspects else queue
            while source and len(in_flight) < limit:
                spec = source.popleft()
                in_flight[submit(spec)] = spec
            done, _ = wait(in_flight, return_when=FIRST_COMPLETED)
            pool_broken, lost = False, []
            for future in done:
                spec = in_flight.pop(future)
                try:
                    outcome = future.result()
                except SeaterBenchError:
                    raise  # not from the run (execute records those): a worker with other code
                except Exception as exc:  # noqa: BLE001
                    pool_broken |= isinstance(exc, BrokenExecutor)
                    if isinstance(exc, BrokenExecutor) and limit > 1:
                        lost.append(spec)  # this run or a neighbour killed the worker
                    elif _is_worker_death(exc):
                        message = f"the worker process died while running it ({type(exc).__name__})"
                        settle(failed_record(spec, RunStatus.CRASHED, message), None)
                    else:
                        settle(failed_record(spec, RunStatus.ERROR, repr(exc)), None)
                    continue
                if in_worker:  # (record, why saving failed): saved there unless it failed
                    record, unsaved = outcome
                    if unsaved is not None:
                        raise cannot_save(record, unsaved)
                    settle(record, None, saved=True)
                else:
                    settle(*outcome)
            if pool_broken:
                # Every other run in flight is lost with the pool: retry them all, one at a time,
                # but for a run its worker saved before the pool broke (a local pool's workers
                # save their own runs): that one is finished.
                for spec in lost + list(in_flight.values()):
                    saved = _saved_since(store, spec, started) if in_worker else None
                    if saved is not None:
                        settle(saved, None, saved=True)
                    else:
                        suspects.append(spec)
                in_flight.clear()
                executor.shutdown(wait=False, cancel_futures=True)
                executor = _start(make_executor, len(suspects) + len(queue))
    except KeyboardInterrupt:
        _terminate_workers(executor)
        executor.shutdown(wait=False, cancel_futures=True)
        raise
    except SeaterBenchError:
        executor.shutdown(wait=False, cancel_futures=True)  # what finished is saved; stop the rest
        raise
    executor.shutdown(wait=True)


def _saved_since(store: ResultStore, spec: RunSpec, since: float) -> RunRecord | None:
    """The finished record of a run if its file was written after `since` (by this sweep)."""
    record, _ = store.check_finished(spec.run_id)
    if record is None or store.record_path(spec.run_id).stat().st_mtime < since:
        return None
    return record


def _start(make_executor: Callable[[], Executor], runs: int) -> Executor:
    # An ExecutorFactory (local_pool, dask_cluster) starts no more workers than there are runs left.
    return make_executor(runs) if isinstance(make_executor, ExecutorFactory) else make_executor()


def _terminate_workers(executor: Executor) -> None:
    # Workers ignore SIGINT, so a pool interrupted mid-run is ended here rather than left behind
    # (ProcessPoolExecutor keeps its processes in a private dict; other executors are left alone).
    for process in list((getattr(executor, "_processes", None) or {}).values()):
        if process.is_alive():
            process.terminate()


def sweep_manifest(scenario: Scenario, config_path: str) -> dict:
    """What a sweep's manifest.json records besides its counts and times: the scenario, and the
    software that computed it (provenance.software)."""
    stack = software()
    return {
        "scenario": scenario.name,
        "config_path": config_path,
        "config": scenario.model_dump(mode="json"),
        # Kept under their earlier names too, which readers of older manifests use.
        "seater_bench_version": stack["seater_bench"],
        "code_hash": stack["code_hash"],
        "casadi_version": stack["packages"]["casadi"],
        "software": stack,
        "created_unix": time.time(),
    }
