"""What a sweep's parent knows of its workers and does to them: how many run at once, which
have been on one run too long (RUNNING_DIR, run_batch.py), whether an error is a worker's death,
and ending an interrupted pool's processes."""

from __future__ import annotations

import time
from collections.abc import Callable
from concurrent.futures import BrokenExecutor, Executor
from pathlib import Path

from .executors import ExecutorFactory, default_workers
from .run_batch import RUNNING_DIR


def overdue_workers(folder: Path, pids: set[int], limit_s: float) -> dict[int, str]:
    """Of the workers `pids`, those whose run started more than limit_s ago: pid -> run id."""
    overdue, now = {}, time.time()
    for pid in pids:
        try:
            run_id, started = Path(folder, RUNNING_DIR, str(pid)).read_text().split()
            if now - float(started) > limit_s:
                overdue[pid] = run_id
        except (OSError, ValueError):
            continue  # no run noted yet, or being replaced
    return overdue


def is_worker_death(exc: BaseException) -> bool:
    # A process pool says BrokenExecutor; Dask gives up on a task that killed workers with KilledWorker.
    return isinstance(exc, BrokenExecutor) or type(exc).__name__ == "KilledWorker"


def worker_count(executor: Executor, make_executor: Callable[[], Executor]) -> int:
    """How many runs the executor runs at once: a Dask cluster's threads, a pool's processes."""
    capacity = getattr(executor, "capacity", None)
    if callable(capacity):
        return max(1, int(capacity()))
    in_flight = getattr(make_executor, "max_in_flight", None)
    return max(1, (in_flight or 2 * default_workers()) // 2)


def start_executor(make_executor: Callable[[], Executor], runs: int) -> Executor:
    # An ExecutorFactory (local_pool, dask_cluster) starts no more workers than there are runs left.
    return make_executor(runs) if isinstance(make_executor, ExecutorFactory) else make_executor()


def terminate_workers(executor: Executor) -> None:
    # Workers ignore SIGINT, so a pool interrupted mid-run is ended here rather than left behind
    # (ProcessPoolExecutor keeps its processes in a private dict; other executors are left alone).
    for process in list((getattr(executor, "_processes", None) or {}).values()):
        if process.is_alive():
            process.terminate()
