"""What a worker does with a batch of a sweep (sweep.py hands it out): each run through its
transport, never raising for a failure of the run itself, its record with the code that
computed it and its time ratio to a reference solve timed in this worker, and the batch encoded
and committed to the results folder (or sent back as bytes where the folder is not shared)."""

from __future__ import annotations

import math
import os
import time
import traceback
from pathlib import Path
from typing import NamedTuple

from ..scenario.spec import RunSpec
from ..scenario.store_schema import KEEP_ALL, Retention
from .capture import captured_output
from .machine import reference_cpu_time, worker_reference
from .provenance import code_hash, git_state
from .record import RunRecord
from .status import RunStatus
from .store import ResultStore
from .transports import transport

STOP_FILE = (
    ".stopping"  # in the results folder while a stopped sweep's workers finish (they look between runs)
)
# With a timeout, each local worker notes here (one file per worker, named by its pid) which run
# it is on and since when (sweep.py kills a worker whose run is overdue).
RUNNING_DIR = ".running"


def failed_record(spec: RunSpec, status: RunStatus, message: str) -> RunRecord:
    """The record of a run that produced no result (error, crashed, timeout)."""
    return RunRecord(spec.run_id, status, spec.model_dump(mode="json"), error=message, case_id=spec.case_id)


def execute(
    spec: RunSpec, timeout_s: float | None = None, bag_dir: str | None = None
) -> tuple[RunRecord, dict | None]:
    """Run one spec in a worker through its transport (runs.transports); never raises for a
    failure of the run itself. A transport that records its runs (ros: a bag) leaves the
    recording in bag_dir."""
    # Here, not at import: the sweep's parent imports this module and runs nothing itself.
    from ..sim.closed_loop import RunCrashed, RunTimeout

    try:
        bag = None if bag_dir is None else Path(bag_dir) / f"{spec.run_id}.bag"
        with captured_output() as said:  # warnings go into the record, not over the progress bar
            result = transport(spec.transport)(spec, timeout_s=timeout_s, bag_path=bag)
    except RunTimeout as exc:
        return failed_record(spec, RunStatus.TIMEOUT, str(exc)), None
    except BaseException as exc:  # noqa: BLE001 - any failure of a run is recorded, not raised
        # BaseException too: a plugin's sys.exit, KeyboardInterrupt (a worker ignores SIGINT, so
        # it is the plugin's own) or exception class of its own is that run's failure.
        detail = traceback.format_exception_only(type(exc), exc)[-1].strip().splitlines()[0]
        # A run whose node died crashed, as one that kills its worker does; other failures are errors.
        status = RunStatus.CRASHED if isinstance(exc, RunCrashed) else RunStatus.ERROR
        return failed_record(spec, status, detail), None
    metrics, spec_data = {**result.metrics, **said.as_metrics()}, spec.model_dump(mode="json")
    # case_id computed here, where the spec is at hand: runs.csv then needs no spec validated again.
    origin, case_id = computed_with(), spec.case_id
    if metrics["steps"] > 0 and metrics["solver_failures"] == metrics["steps"]:
        message = f"the solver failed in all {metrics['steps']} steps"
        failed = RunRecord(spec.run_id, RunStatus.ERROR, spec_data, metrics, message, case_id, origin)
        return failed, None
    record = RunRecord(spec.run_id, RunStatus.OK, spec_data, metrics, "", case_id, origin)
    return record, result.trajectory.as_arrays()


class BatchOutcome(NamedTuple):
    """What a worker sends back for a batch: its records, and either the encoded batch (for the
    sweep to commit), the name of the file it committed itself, or why committing failed (an
    OSError's text: the sweep stops on it)."""

    records: list[RunRecord]
    data: bytes | None = None
    committed: str | None = None
    unsaved: str | None = None


def compile_ahead(spec: RunSpec) -> bool:
    """In a worker: build the controller of `spec`'s structure once, which leaves its compiled C
    in the on-disk code cache (control.codegen) for every later build, in any worker; whether it
    was compiled now. Nothing is kept in this worker (its runs build their own, and charge the
    build to their first run as always); a build that fails is left to that run to record."""
    from ..control.factory import build_controller
    from ..control.ocp import Structure

    try:
        controller = build_controller(Structure.of(spec))
    except Exception:  # noqa: BLE001 - the run that needs it records why
        return False
    return bool(getattr(controller, "compiled_now", False))


def execute_batch(
    specs: list[RunSpec],
    timeout_s: float | None,
    reference: dict | None,
    number: int,
    folder: str | None = None,
    bag_dir: str | None = None,
    retention: Retention = KEEP_ALL,
    *,
    isolate: bool = False,
) -> BatchOutcome:
    """Run a batch of specs in a worker (execute, then each run's time ratio to the reference
    timed in this worker, or to the job's `reference` where that fails) and encode it as batch
    `number`. With `folder` (a worker that shares the results
    folder's filesystem) the batch is committed there, else its bytes come back for the sweep to
    commit (see BatchOutcome). `retention` says whose trajectories the batch keeps.

    isolate (a Dask worker, which the sweep cannot kill): each run goes through a child process
    this worker supervises (supervised.py), so that a run that exits, crashes or hangs is that
    run's `crashed` or `timeout`, killed with all it started, and the worker goes on."""
    from .batches import encode

    records, trajectories = [], []
    stopping = Path(folder, STOP_FILE) if folder is not None else None
    board = Path(folder, RUNNING_DIR, str(os.getpid())) if folder is not None and timeout_s else None
    for spec in specs:
        if stopping is not None and stopping.exists():
            break  # the sweep was interrupted: commit the runs finished so far, start no other
        if board is not None:
            _note_running(board, spec.run_id)
        record, trajectory = (isolated if isolate else execute)(spec, timeout_s, bag_dir)
        if board is not None:
            board.unlink(missing_ok=True)
        passed = record.metrics.get("passed")
        if trajectory is not None and not retention.wants(spec.run_id, spec.seed, passed):
            trajectory = None
        record.trajectory_kept = trajectory is not None
        records.append(with_time_ratio(record, _local_reference() or reference))
        trajectories.append(trajectory)
    if not records:
        return BatchOutcome([])
    data = encode(records, trajectories)
    if folder is None:
        return BatchOutcome(records, data=data)
    try:
        path = ResultStore(folder, create=False).commit_bytes(number, data)
    except OSError as exc:
        return BatchOutcome(records, unsaved=exc.strerror or type(exc).__name__)
    return BatchOutcome(records, committed=path.name)


# A run still going this long past its timeout (a step that does not return) is killed with the
# process it runs in: by the sweep in a local pool, by its supervising worker where isolated.
KILL_GRACE_S = 5.0


def isolated(
    spec: RunSpec, timeout_s: float | None = None, bag_dir: str | None = None
) -> tuple[RunRecord, dict | None]:
    """execute() in this thread's supervised child: its death is the run's `crashed`, and with a
    timeout a run still going KILL_GRACE_S past it is killed with the child and is `timeout`."""
    from .supervised import CallFailed, ChildDied, ChildTimedOut, killed_past_timeout, worker_supervisor

    deadline = None if timeout_s is None else timeout_s + KILL_GRACE_S
    try:
        return worker_supervisor().call(execute, spec, timeout_s, bag_dir, deadline_s=deadline)
    except ChildTimedOut:
        return failed_record(spec, RunStatus.TIMEOUT, killed_past_timeout(timeout_s, KILL_GRACE_S)), None
    except ChildDied as exc:
        return failed_record(spec, RunStatus.CRASHED, f"the process running it {exc}"), None
    except CallFailed as exc:  # execute records a run's own failures: this is the machinery's
        return failed_record(spec, RunStatus.ERROR, str(exc)), None


def _note_running(board: Path, run_id: str) -> None:
    """Say in board (RUNNING_DIR/<pid>) that this worker starts run_id now."""
    try:
        board.parent.mkdir(exist_ok=True)
        temporary = board.with_suffix(".tmp")
        temporary.write_text(f"{run_id} {time.time()!r}")
        temporary.replace(board)
    except OSError:
        pass  # then only the loop's own check between steps bounds this run


def computed_with() -> dict:
    """What a run record keeps of the code that computed it."""
    return {"code_hash": code_hash(), "git_commit": git_state()["git_commit"]}


def _local_reference() -> dict | None:
    try:
        return worker_reference()
    except Exception:  # noqa: BLE001 - a worker without a working IPOPT: the job's reference
        return None


def with_time_ratio(record: RunRecord, reference: dict | None) -> RunRecord:
    """Add solve_time_ratio = the run's median thread-CPU solve time / a reference solve's median
    CPU time (reference_cpu_time_s): how fast the controller is against a fixed NLP on the same
    machine at the time. Medians on both sides: steps slowed by a cold cache, another program or
    the hypervisor do not move them (a p95 over a 20-step run is its max), and a controller twice
    as slow doubles the ratio all the same."""
    metrics = record.metrics
    ref = reference_cpu_time(reference)
    median = metrics.get("solve_cpu_time_median_s")
    if record.status == RunStatus.OK and ref and isinstance(median, float) and math.isfinite(median):
        metrics["solve_time_ratio"] = median / ref
        metrics["reference_cpu_time_s"] = ref
    return record
