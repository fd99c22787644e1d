"""Fan a list of run specs out over an executor, with cache/resume and failure isolation.

- A run whose record in the store says 'ok' is reused; everything else (missing, error, crashed,
  timeout) is run again. `force=True` reruns everything.
- Results are saved by this process as each future completes, so nothing a worker finished is
  lost when the sweep is interrupted, and no shared filesystem is needed.
- A run that raises is recorded as 'error'. A worker that dies breaks a process pool and fails
  every run in flight; those runs are retried one at a time in a fresh pool, and a run that
  breaks the pool on its own is recorded as 'crashed'. The sweep goes on either way. On Dask the
  scheduler itself reruns the tasks of a dead worker and, past its allowed-failures, gives up
  with KilledWorker: recorded as 'crashed' too.
"""

from __future__ import annotations

import time
import traceback
from collections import deque
from collections.abc import Callable, Sequence
from concurrent.futures import FIRST_COMPLETED, BrokenExecutor, Executor, Future, wait
from dataclasses import dataclass, field
from datetime import UTC, datetime
from pathlib import Path

from .closed_loop import RunTimeout, simulate
from .executors import default_workers, local_pool
from .spec import RunSpec
from .store import CRASHED, ERROR, OK, TIMEOUT, ResultStore, RunRecord, machine_info


@dataclass
class SweepReport:
    total: int
    computed: int = 0
    reused: int = 0
    failed: int = 0
    interrupted: bool = False
    records: dict[str, RunRecord] = field(default_factory=dict)


def failed_record(spec: RunSpec, status: str, message: str) -> RunRecord:
    """The record of a run that produced no result (error, crashed, timeout)."""
    return RunRecord(spec.run_id, status, spec.model_dump(mode="json"), error=message)


def execute(
    spec: RunSpec, timeout_s: float | None = None, bag_dir: str | None = None
) -> tuple[RunRecord, dict | None]:
    """Run one spec in a worker; never raises for a failure of the run itself. A `transport: ros`
    run goes over its own ROS graph and leaves its bag in bag_dir (seater_bench.ros.run)."""
    try:
        if spec.transport == "ros":
            from .ros.run import simulate_ros

            bag = None if bag_dir is None else Path(bag_dir) / f"{spec.run_id}.bag"
            result = simulate_ros(spec, timeout_s=timeout_s, bag_path=bag)
        else:
            result = simulate(spec, timeout_s=timeout_s)
    except RunTimeout as exc:
        return failed_record(spec, TIMEOUT, str(exc)), None
    except Exception as exc:  # noqa: BLE001 - any failure of a run is recorded, not raised
        detail = traceback.format_exception_only(type(exc), exc)[-1].strip()
        return failed_record(spec, ERROR, detail), None
    metrics, spec_data = result.metrics, spec.model_dump(mode="json")
    if metrics["steps"] > 0 and metrics["solver_failures"] == metrics["steps"]:
        message = f"the solver failed in all {metrics['steps']} steps"
        return RunRecord(spec.run_id, ERROR, spec_data, metrics, message), None
    return RunRecord(spec.run_id, OK, spec_data, metrics), result.trajectory.as_arrays()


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
    again to replace a pool that a dying worker broke); default: a local process pool with one
    worker per CPU. max_in_flight: runs submitted at once; default: the pool's worker count.
    on_record(record, reused) is called
    for every run as it is settled. KeyboardInterrupt stops the sweep, keeps what finished and
    is re-raised after runs.csv and the manifest are written.
    """
    if not isinstance(store, ResultStore):
        store = ResultStore(store)
    make_executor = make_executor or local_pool()
    max_in_flight = max_in_flight or getattr(make_executor, "workers", default_workers())
    report = SweepReport(total=len(specs))
    unique = list({spec.run_id: spec for spec in specs}.values())
    todo = []
    for spec in unique:
        cached = None if force else store.finished(spec.run_id)
        if cached is not None:
            report.reused += 1
            report.records[spec.run_id] = cached
            if on_record:
                on_record(cached, True)
        else:
            todo.append(spec)
    todo.sort(key=cost_estimate, reverse=True)

    started = datetime.now(UTC)
    try:
        _run_all(todo, store, make_executor, max_in_flight, timeout_s, report, on_record)
    except KeyboardInterrupt:
        report.interrupted = True
        raise
    finally:
        store.write_table([spec.run_id for spec in specs])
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
                    "failed": report.failed,
                },
                "machine": machine_info(),
            }
        )
    return report


def _run_all(todo, store, make_executor, max_in_flight, timeout_s, report, on_record):
    if not todo:
        return  # start no executor (a Dask cluster takes seconds) when every run is reused
    queue = deque(todo)
    suspects: deque[RunSpec] = deque()  # in flight when a worker died: retried one at a time
    executor = make_executor()
    in_flight: dict[Future, RunSpec] = {}

    def settle(record: RunRecord, trajectory):
        store.save(record, trajectory)
        report.records[record.run_id] = record
        report.computed += 1
        report.failed += record.status != OK
        if on_record:
            on_record(record, False)

    try:
        while queue or suspects or in_flight:
            # Suspects run alone, so a run that kills its worker is told apart from its neighbours.
            limit = 1 if suspects else max_in_flight
            source = suspects if suspects else queue
            while source and len(in_flight) < limit:
                spec = source.popleft()
                bags = str(store.folder / "bags") if spec.transport == "ros" else None
                in_flight[executor.submit(execute, spec, timeout_s, bags)] = spec
            done, _ = wait(in_flight, return_when=FIRST_COMPLETED)
            pool_broken, lost = False, []
            for future in done:
                spec = in_flight.pop(future)
                try:
                    record, trajectory = future.result()
                except Exception as exc:  # noqa: BLE001
                    pool_broken |= isinstance(exc, BrokenExecutor)
                    if isinstance(exc, BrokenExecutor) and limit > 1:
                        lost.append(spec)  # this run or a neighbour killed the worker
                    elif _is_worker_death(exc):
                        message = f"the worker process died while running it ({type(exc).__name__})"
                        settle(failed_record(spec, CRASHED, message), None)
                    else:
                        settle(failed_record(spec, ERROR, repr(exc)), None)
                    continue
                settle(record, trajectory)
            if pool_broken:
                # Every other run in flight is lost with the pool: retry them all, one at a time.
                suspects.extend(lost + list(in_flight.values()))
                in_flight.clear()
                executor.shutdown(wait=False, cancel_futures=True)
                executor = make_executor()
    except KeyboardInterrupt:
        _terminate_workers(executor)
        executor.shutdown(wait=False, cancel_futures=True)
        raise
    executor.shutdown(wait=True)


def _terminate_workers(executor: Executor) -> None:
    # Workers ignore SIGINT, so a pool interrupted mid-run is ended here rather than left behind
    # (ProcessPoolExecutor keeps its processes in a private dict; other executors are left alone).
    for process in list((getattr(executor, "_processes", None) or {}).values()):
        if process.is_alive():
            process.terminate()


def sweep_manifest(scenario, config_path: str) -> dict:
    import casadi

    from . import __version__

    manifest = {
        "scenario": scenario.name,
        "config_path": config_path,
        "config": scenario.model_dump(mode="json"),
        "seater_bench_version": __version__,
        "casadi_version": casadi.__version__,
        "created_unix": time.time(),
    }
    if scenario.plant.type == "mujoco":
        import mujoco

        manifest["mujoco_version"] = mujoco.__version__
    return manifest
