"""Fan a stream of run specs out over an executor, in batches, with cache/resume and failure
isolation.

- The specs are read once, lazily (a sweep of 10^6 runs never holds them all): a run whose
  latest record in the store says 'ok' is reused (the store's index answers, no file per run);
  everything else (missing, error, crashed, timeout) is run again. `force=True` reruns everything.
- The rest go out in batches (a task is a batch: see batch_plan), each committed to the store as
  one file as soon as it finishes: by the worker itself in a local pool (same filesystem, so no
  trajectory crosses a pipe), else by this process from the bytes the worker sends back (Dask:
  no shared filesystem needed). A crash loses at most the batches in flight. On Ctrl-C a local
  pool's workers finish the run each is on and commit their batch's finished runs (at most
  STOP_GRACE_S; a second Ctrl-C stops at once); on Dask the batches in flight are lost.
- A run that raises is recorded as 'error'. A worker that dies breaks a process pool and fails
  every batch in flight; their runs are retried one at a time in a fresh pool, and a run that
  breaks the pool on its own is recorded as 'crashed'. On Dask the scheduler itself reruns the
  task of a dead worker and, past its allowed-failures, gives up with KilledWorker: that batch's
  runs are retried one at a time too, and the one that kills workers alone is 'crashed'. The
  sweep goes on either way.
"""

from __future__ import annotations

import itertools
import shutil
import sys
import time
from collections import deque
from collections.abc import Callable, Iterable, Iterator, Sized
from concurrent.futures import FIRST_COMPLETED, BrokenExecutor, Executor, Future, wait
from dataclasses import dataclass, field
from datetime import UTC, datetime
from pathlib import Path

from ..errors import SeaterBenchError
from ..scenario.named_axes import AxisLabels
from ..scenario.spec import PlannedRun, RunSpec
from ..scenario.store_schema import KEEP_ALL, Retention
from .executors import ExecutorFactory, kill_worker_groups, local_pool, worker_pids
from .machine import machine_state, reference_solve
from .manifest import machine_info
from .planning import RunOrder, batch_plan, pending
from .record import RunRecord
from .run_batch import (  # noqa: F401 - execute and with_time_ratio are used from here too
    KILL_GRACE_S,
    RUNNING_DIR,
    STOP_FILE,
    BatchOutcome,
    computed_with,
    execute,
    execute_batch,
    failed_record,
    with_time_ratio,
)
from .status import RunStatus
from .store import ResultStore
from .worker_watch import is_worker_death, overdue_workers, start_executor, terminate_workers, worker_count

# Failed runs a SweepReport keeps whole (for the summary it prints); beyond, it only counts.
MAX_FAILURES_KEPT = 1000
# After Ctrl-C, workers finish the run each is on and commit what their batch has, for this long.
STOP_GRACE_S = 10.0
# With a timeout, a run still going KILL_GRACE_S (run_batch.py) past it (a step that does not
# return: asleep, spinning, stuck in C code) is killed with its worker and recorded as timeout;
# each local worker says which run it is on, and since when, in RUNNING_DIR (run_batch.py). On
# Dask each worker runs its runs in a child it supervises and kills (run_batch.isolated).
# How often the sweep looks at the running runs when it has a timeout to enforce.
WATCH_INTERVAL_S = 0.5


@dataclass
class SweepReport:
    total: int
    computed: int = 0
    reused: int = 0
    failed: int = 0
    interrupted: bool = False
    # The first MAX_FAILURES_KEPT failed runs this sweep computed (the store has every record).
    failures: list[RunRecord] = field(default_factory=list)
    reused_from_other_code: int = 0  # reused runs whose record names another code hash
    # Cached batches that could not be trusted (damaged): run again, one line each.
    warnings: list[str] = field(default_factory=list)
    batches: int = 0  # committed by this sweep


def run_sweep(
    specs: Iterable[RunSpec | PlannedRun],
    store: ResultStore | str | Path,
    make_executor: Callable[[], Executor] | None = None,
    *,
    total: int | None = None,
    max_in_flight: int | None = None,
    force: bool = False,
    timeout_s: float | None = None,
    on_record: Callable[[RunRecord, bool], None] | None = None,
    manifest: dict | None = None,
    retention: Retention = KEEP_ALL,
    labels: AxisLabels | None = None,
    before_compute: Callable[[], None] | None = None,
) -> SweepReport:
    """Run every spec that has no finished result in `store`; return what happened.

    specs: any iterable, read once (a generator such as iter_specs keeps memory flat), of RunSpecs
    or of PlannedRuns (spec.iter_planned: a spec is then built only if it is run); total: how
    many it yields, if it has no len() (for the report and the manifest).
    store: a ResultStore or the path of a results folder.
    make_executor: a zero-argument callable returning a concurrent.futures.Executor (called
    again to replace a pool that a dying worker broke), such as an executors.ExecutorFactory;
    default: a local process pool with one worker per CPU. max_in_flight: batches submitted at
    once; default: the factory's max_in_flight (two per worker), or on Dask two per worker thread.
    on_record(record, reused) is called for every run as it is settled; for a reused run the
    record carries its id, case id and status only (reading every record back would cost more
    than the sweep). retention (the scenario's store section): whose trajectories are kept;
    a finished run whose trajectory it keeps but the store lacks is computed again.
    labels (spec.run_labels): the named axes' columns of the table, by expansion order.
    before_compute() is called once the first run to compute is known, before any executor
    starts (not at all when every run is reused): a check that only matters then, raising
    SeaterBenchError to stop the sweep before anything runs.
    KeyboardInterrupt stops the sweep, keeps every committed batch and is
    re-raised after runs.csv and the manifest are written.
    """
    if not isinstance(store, ResultStore):
        store = ResultStore(store)
    if total is None:
        total = len(specs) if isinstance(specs, Sized) else 0
    make_executor = make_executor or local_pool()
    with store.lock():
        report = SweepReport(total=total)
        report.warnings.extend(store.quarantine_damaged())
        (store.folder / STOP_FILE).unlink(missing_ok=True)  # left by a sweep killed while stopping
        started = datetime.now(UTC)
        timing: dict = {"machine_start": machine_state(), "reference_solve": None}
        order = RunOrder()
        try:
            todo = pending(specs, store, force, report, on_record, order, computed_with(), retention)
            _run_all(
                todo,
                store,
                make_executor,
                max_in_flight,
                timeout_s,
                report,
                on_record,
                timing,
                retention,
                before_compute,
            )
        except KeyboardInterrupt:
            report.interrupted = True
            raise
        finally:
            report.total = max(report.total, order.count)
            _write_summary(store, order, report, manifest, started, timing, labels)
    return report


def _write_summary(
    store: ResultStore,
    order: RunOrder,
    report: SweepReport,
    manifest: dict | None,
    started: datetime,
    timing: dict,
    labels: AxisLabels | None = None,
) -> None:
    """runs.parquet, runs.csv and manifest.json, also after Ctrl-C or a failed write (then a
    second failure stays silent: the first one's error says what happened)."""
    failing = sys.exc_info()[0] is not None
    try:
        store.write_table(order, labels)
        machine = {**machine_info(), "start": timing["machine_start"], "end": machine_state()}
        reference = timing["reference_solve"]
        try:
            earlier = store.manifest() if report.computed == 0 else {}
        except SeaterBenchError:  # damaged: this sweep's own record replaces it
            earlier = {}
        if "machine" in earlier:  # a rerun that computed nothing: the timings are the earlier sweep's
            machine, reference = earlier["machine"], earlier.get("reference_solve")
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
                    "batches": report.batches,
                },
                "machine": machine,  # of the sweep that computed the runs' timings
                "reference_solve": reference,
            }
        )
    except OSError as exc:
        if not failing:
            raise SeaterBenchError(
                f"{store.folder}: cannot write runs.csv or the manifest: {exc.strerror}"
            ) from None


def _run_all(
    windows: Iterator[list[RunSpec]],
    store: ResultStore,
    make_executor: Callable[[], Executor],
    max_in_flight: int | None,
    timeout_s: float | None,
    report: SweepReport,
    on_record: Callable[[RunRecord, bool], None] | None,
    timing: dict,
    retention: Retention = KEEP_ALL,
    before_compute: Callable[[], None] | None = None,
) -> None:
    first = next(windows, None)
    if first is None:
        return  # start no executor (a Dask cluster takes seconds) when every run is reused
    if before_compute is not None:
        before_compute()
    # A reference solve timed in this job, for the manifest and for workers that cannot time
    # their own: only when runs are computed here, so it belongs to the job that timed them.
    reference = timing["reference_solve"] = reference_solve()
    windows = itertools.chain([first], windows)
    number = store.next_batch_number()
    suspects: deque[RunSpec] = deque()  # in a batch when a worker died: retried one at a time
    executor = start_executor(make_executor, len(first) + max(0, report.total - report.reused - len(first)))
    workers = worker_count(executor, make_executor)
    limit = max_in_flight or getattr(make_executor, "max_in_flight", None) or 2 * workers
    queue: deque[list[RunSpec]] = deque()
    in_flight: dict[Future, tuple[int, list[RunSpec]]] = {}

    # A local pool's workers commit their batches themselves; others send the bytes back.
    in_worker = isinstance(make_executor, ExecutorFactory) and make_executor.same_filesystem
    # With a timeout, a local pool's run that outlives it by KILL_GRACE_S is killed with its worker.
    watching = in_worker and timeout_s is not None
    pids: set[int] = set()  # every local worker started: their process groups are killed at the end
    timed_out: dict[str, str] = {}  # run id -> why, for runs killed with their worker
    shutil.rmtree(store.folder / RUNNING_DIR, ignore_errors=True)

    def submit(batch: list[RunSpec]) -> None:
        nonlocal number
        # A ROS run's bag goes to <results>/bags (only then the extra argument).
        ros = (str(store.folder / "bags"),) if any(s.transport != "inprocess" for s in batch) else ()
        folder = str(store.folder) if in_worker else None
        # A store policy other than `all`, the last argument (bag_dir before it, None if not ROS).
        extra = (*(ros or (None,)), retention) if retention.policy != "all" else ros
        # Where the sweep cannot kill a worker (Dask), the worker runs each run in a child it
        # supervises: a run that exits, crashes or hangs is then its own record, not a dead worker.
        options: dict[str, bool] = {"isolate": True} if getattr(executor, "supervises_runs", False) else {}
        future = executor.submit(
            execute_batch,
            batch,
            timeout_s,
            reference,
            number,
            folder,
            *extra,
            **options,  # type: ignore[arg-type]
        )
        in_flight[future] = (number, batch)
        number += 1

    def stop_workers() -> None:
        terminate_workers(executor)
        executor.shutdown(wait=False, cancel_futures=True)

    def settle(records: list[RunRecord]) -> None:
        report.batches += 1
        for record in records:
            report.computed += 1
            if record.status != RunStatus.OK:
                report.failed += 1
                if len(report.failures) < MAX_FAILURES_KEPT:
                    report.failures.append(record)
            if on_record:
                on_record(record, False)

    def commit_here(batch_number: int, records: list[RunRecord], data: bytes | None) -> None:
        try:
            if data is None:
                store.commit(batch_number, records, [None] * len(records))
            else:
                store.note_batch(store.commit_bytes(batch_number, data).name, records)
        except OSError as exc:
            stop_workers()
            raise _cannot_save(store, report, exc.strerror) from None
        settle(records)

    def fail_alone(spec: RunSpec, status: RunStatus, message: str) -> None:
        nonlocal number
        commit_here(number, [failed_record(spec, status, message)], None)
        number += 1

    def kill_overdue() -> None:
        # A step that does not return: kill its worker's group; the pool breaks, and the run is
        # recorded as timeout where its batch is settled.
        assert timeout_s is not None
        limit = timeout_s + KILL_GRACE_S
        running = {spec.run_id for _, batch in in_flight.values() for spec in batch}
        for pid, run_id in overdue_workers(store.folder, worker_pids(executor), limit).items():
            if run_id in running and run_id not in timed_out:
                timed_out[run_id] = (
                    f"a step did not return: killed with its worker {limit:g} s after the run "
                    f"started (timeout {timeout_s:g} s + {KILL_GRACE_S:g} s)"
                )
                kill_worker_groups({pid})

    def settle_timed_out(batch: list[RunSpec]) -> list[RunSpec]:
        # The runs of a batch lost with its worker that were killed for their timeout are
        # recorded so; the others are returned, to be run again.
        rest = []
        for spec in batch:
            message = timed_out.pop(spec.run_id, None)
            if message is None:
                rest.append(spec)
            else:
                fail_alone(spec, RunStatus.TIMEOUT, message)
        return rest

    try:
        while True:
            while not queue and not suspects and (window := next(windows, None)) is not None:
                queue.extend(batch_plan(window, workers))
            if not (queue or suspects or in_flight):
                break
            # Suspects run alone, so a run that kills its worker is told apart from its neighbours.
            alone = bool(suspects)
            if alone:
                while suspects and not in_flight:
                    submit([suspects.popleft()])
            else:
                while queue and len(in_flight) < limit:
                    submit(queue.popleft())
            pids |= worker_pids(executor)
            done, _ = wait(
                in_flight, timeout=WATCH_INTERVAL_S if watching else None, return_when=FIRST_COMPLETED
            )
            if not done:
                kill_overdue()
                continue
            pool_broken, lost = False, []
            for future in done:
                batch_number, batch = in_flight.pop(future)
                try:
                    records, data, committed, unsaved = future.result()
                except SeaterBenchError:
                    raise  # not from a run (execute records those): a worker with other code
                except BaseException as exc:  # noqa: BLE001 - whatever a worker sent back
                    pool_broken |= isinstance(exc, BrokenExecutor)
                    if is_worker_death(exc) and timed_out:
                        batch = settle_timed_out(batch)
                        if not batch:
                            continue
                    # A broken pool fails every batch in flight, a KilledWorker only its own.
                    blamed = alone or (not isinstance(exc, BrokenExecutor) and len(batch) == 1)
                    if is_worker_death(exc) and not blamed:
                        lost.append((batch_number, batch))  # one of these runs killed the worker
                    elif is_worker_death(exc):
                        message = f"the worker process died while running it ({type(exc).__name__})"
                        fail_alone(batch[0], RunStatus.CRASHED, message)
                    else:
                        for spec in batch:
                            fail_alone(spec, RunStatus.ERROR, repr(exc))
                    continue
                if unsaved is not None:
                    stop_workers()
                    raise _cannot_save(store, report, unsaved)
                if in_worker:
                    if committed is not None:
                        store.note_batch(committed, records)
                    settle(records)
                else:
                    commit_here(batch_number, records, data)
            if pool_broken:
                # Every other batch in flight is lost with the pool, but for a batch its worker
                # committed before the pool broke (a local pool's workers commit their own).
                lost += list(in_flight.values())
                in_flight.clear()
                executor.shutdown(wait=False, cancel_futures=True)
                kill_worker_groups(pids)  # what the plugins of the dead pool's workers started
                pids.clear()
            for batch_number, batch in lost:
                committed = _committed_records(store, batch_number, batch) if in_worker else None
                if committed is not None:
                    settle(committed)
                else:
                    suspects.extend(settle_timed_out(batch))
            if pool_broken:
                executor = start_executor(make_executor, len(suspects) + sum(map(len, queue)))
    except KeyboardInterrupt:
        # Not a ROS run: Ctrl-C reached its graph too, so its end would be recorded as an error.
        ros = any(spec.transport != "inprocess" for _, batch in in_flight.values() for spec in batch)
        if in_worker and not ros:
            _finish_runs_in_progress(store, in_flight, settle)
        stop_workers()
        raise
    except SeaterBenchError:
        executor.shutdown(wait=False, cancel_futures=True)  # what finished is saved; stop the rest
        raise
    else:
        pids |= worker_pids(executor)
        executor.shutdown(wait=True)
    finally:
        # Every process a plugin started dies with its worker, however the sweep ends.
        kill_worker_groups(pids | worker_pids(executor))
        shutil.rmtree(store.folder / RUNNING_DIR, ignore_errors=True)


def _finish_runs_in_progress(
    store: ResultStore,
    in_flight: dict[Future, tuple[int, list[RunSpec]]],
    settle: Callable[[list[RunRecord]], None],
) -> None:
    """After Ctrl-C: tell the workers (which ignore SIGINT) to stop after the run each is on and
    commit the runs of its batch finished so far, and keep those batches, for at most
    STOP_GRACE_S. A second Ctrl-C, or the grace running out, leaves the rest to be computed again."""
    if not in_flight:
        return
    flag = store.folder / STOP_FILE
    try:
        flag.touch()
        deadline = time.monotonic() + STOP_GRACE_S
        pending_futures = set(in_flight)
        while pending_futures and (left := deadline - time.monotonic()) > 0:
            done, pending_futures = wait(pending_futures, timeout=left, return_when=FIRST_COMPLETED)
            for future in done:
                try:
                    records, _, committed, _ = future.result()
                except Exception:  # noqa: BLE001 - a batch that failed now is computed again
                    continue
                if committed is not None:
                    store.note_batch(committed, records)
                    settle(records)
    except KeyboardInterrupt:
        pass  # asked twice: stop now
    finally:
        flag.unlink(missing_ok=True)


def _cannot_save(store: ResultStore, report: SweepReport, reason: str | None) -> SeaterBenchError:
    # A full disk, a folder made read-only: stop, keep what is committed.
    return SeaterBenchError(
        f"{store.folder}: cannot save a batch of runs: {reason}; the {report.computed} runs "
        "finished before it are saved: run the same command again to resume"
    )


def _committed_records(store: ResultStore, number: int, batch: list[RunSpec]) -> list[RunRecord] | None:
    """The records of batch `number` if a worker committed it whole before its pool broke."""
    if number not in store.batch_files():
        return None
    try:
        records = {record.run_id: record for record in store.batch_records(number)}
    except SeaterBenchError:
        return None  # damaged: its runs are computed again
    found = [records.get(spec.run_id) for spec in batch]
    return None if any(r is None for r in found) else [r for r in found if r is not None]
