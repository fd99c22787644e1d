"""Executors a sweep can fan out over. The sweep takes any factory of concurrent.futures.Executor."""

from __future__ import annotations

import multiprocessing
import multiprocessing.connection
import os
import signal
import threading
from concurrent.futures import Executor, ProcessPoolExecutor


def _init_worker() -> None:
    # Ctrl-C goes to the whole process group; only the parent decides what to do with it.
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    # A parent killed outright (SIGKILL, OOM killer) cannot stop its workers: they stop
    # themselves when the parent's sentinel (a pipe the parent holds open) closes.
    parent = multiprocessing.parent_process()
    if parent is not None:
        threading.Thread(target=_exit_with_parent, args=(parent.sentinel,), daemon=True).start()


def _exit_with_parent(sentinel: int) -> None:
    multiprocessing.connection.wait([sentinel])
    os._exit(1)


def default_workers() -> int:
    return os.cpu_count() or 1


def local_pool(workers: int | None = None):
    """A factory of process pools (forkserver where the platform has it, else spawn) whose
    workers ignore SIGINT. Each call builds a fresh pool, so a broken pool can be replaced."""
    methods = multiprocessing.get_all_start_methods()
    context = multiprocessing.get_context("forkserver" if "forkserver" in methods else "spawn")
    count = workers or default_workers()

    def make() -> Executor:
        return ProcessPoolExecutor(max_workers=count, mp_context=context, initializer=_init_worker)

    make.workers = count
    return make
