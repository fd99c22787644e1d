"""Executors a sweep can fan out over. The sweep takes any factory of concurrent.futures.Executor:
a local process pool (the default) or a Dask cluster (the optional `dask` extra, imported lazily)."""

from __future__ import annotations

import asyncio
import concurrent.futures
import logging
import math
import multiprocessing
import multiprocessing.connection
import multiprocessing.forkserver
import os
import signal
import socket
import struct
import threading
import time
from collections.abc import Callable
from concurrent.futures import Executor, Future, ProcessPoolExecutor
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, ParamSpec, TypeVar
from urllib.parse import urlsplit

from ..errors import SeaterBenchError
from .provenance import check_workers, checked, fingerprint

if TYPE_CHECKING:  # the optional `dask` extra
    import distributed

_P = ParamSpec("_P")
_T = TypeVar("_T")


def _init_worker() -> None:
    # Each worker leads its own process group, so that killing the group (kill_worker_groups)
    # also ends every process a plugin started in it. Ctrl-C then no longer reaches the worker,
    # and it ignores SIGINT besides: only the parent decides what to do with it.
    try:
        os.setsid()
    except OSError:  # already a group leader (a worker process started otherwise)
        pass
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    # A parent killed outright (SIGKILL, OOM killer) cannot stop its workers: they stop
    # themselves when the parent's sentinel (a pipe the parent holds open) closes.
    parent = multiprocessing.parent_process()
    if parent is not None:
        threading.Thread(target=_exit_with_parent, args=(parent.sentinel,), daemon=True).start()


def _exit_with_parent(sentinel: int) -> None:
    multiprocessing.connection.wait([sentinel])
    try:
        os.killpg(0, signal.SIGKILL)  # this worker and whatever a plugin started in its group
    finally:
        os._exit(1)


def worker_pids(executor: Executor) -> set[int]:
    """The pids of a local pool's worker processes now (ProcessPoolExecutor keeps them in a
    private dict); none for other executors."""
    return set((getattr(executor, "_processes", None) or {}).keys())


def kill_worker_groups(pids: set[int]) -> None:
    """SIGKILL the process group of each worker in `pids` (each leads its own: _init_worker):
    the worker if it still runs, and every process a plugin started in it, which would
    otherwise outlive the sweep."""
    for pid in pids:
        try:
            os.killpg(pid, signal.SIGKILL)
        except (ProcessLookupError, PermissionError):
            pass  # that group is gone


def default_workers() -> int:
    return os.cpu_count() or 1


@dataclass(frozen=True)
class ExecutorFactory:
    """Makes the executor a sweep fans out over; called again to replace a pool that a dying
    worker broke. max_in_flight: how many batches the sweep keeps submitted at once. Given `runs`
    (run_sweep passes how many are left), it starts no more workers than that."""

    make: Callable[[int | None], Executor]
    max_in_flight: int | None
    description: str
    # Starts what the first executor will need: a local pool's forkserver (in the background),
    # a remote Dask scheduler's connection (at once, so a bad address fails before the sweep
    # creates anything).
    warm_up: Callable[[], None] | None = None
    # Its workers see this process's filesystem (a local pool): each saves the runs it computes
    # into the results folder itself, so a trajectory never crosses a pipe (see sweep.py).
    same_filesystem: bool = False
    # Its warm_up checks what the user gave (a remote scheduler's address), rather than only
    # booting something: start_early runs it even when nothing is expected to compute.
    warm_up_checks: bool = False

    def __call__(self, runs: int | None = None) -> Executor:
        return self.make(runs)

    def start_early(self, computing: bool = True) -> None:
        """Begin starting the workers' machinery now, so that it boots while the caller goes on
        (loads the scenario, times the reference solve); connect to a remote scheduler (raising
        SeaterBenchError if none answers); nothing for executors without any. computing=False
        (the caller expects every run to be reused): only the scheduler's check, no pool boots."""
        if self.warm_up is not None and (computing or self.warm_up_checks):
            self.warm_up()


# What a worker needs to run a spec (sweep.execute): the forkserver imports it once, before it
# forks any worker, so every worker (and every replacement of a broken pool) starts with the solver
# stack loaded instead of importing it itself. "__main__" is the forkserver's default preload.
WORKER_PRELOAD = (
    "__main__",
    "seater_bench.runs.sweep",
    "seater_bench.sim.closed_loop",
    "seater_bench.runs.worker",
    # A worker encodes its batches with pyarrow, whose first array from Python lists imports
    # pandas: about a second per worker, paid here once instead.
    "pyarrow.parquet",
    "pandas",
)
# Batches kept submitted per worker: one running, one waiting, so a worker that finishes one
# starts the next at once instead of waiting for this process to hand it one.
BATCHES_IN_FLIGHT_PER_WORKER = 2


def local_pool(workers: int | None = None) -> ExecutorFactory:
    """A factory of process pools (forkserver where the platform has it, else spawn) whose
    workers ignore SIGINT. Each call builds a fresh pool, so a broken pool can be replaced.
    Its start_early() starts the forkserver (which preloads WORKER_PRELOAD) in the background."""
    methods = multiprocessing.get_all_start_methods()
    forkserver = "forkserver" in methods
    context = multiprocessing.get_context("forkserver" if forkserver else "spawn")
    count = workers or default_workers()
    if forkserver:
        # Takes effect when the forkserver starts (once per process, at the first pool or at
        # start_early); a forkserver already running keeps what it loaded.
        context.set_forkserver_preload(list(WORKER_PRELOAD))

    def make(runs: int | None = None) -> Executor:
        return ProcessPoolExecutor(
            max_workers=_at_most(count, runs), mp_context=context, initializer=_init_worker
        )

    warm_up = multiprocessing.forkserver.ensure_running if forkserver else None
    return ExecutorFactory(
        make, BATCHES_IN_FLIGHT_PER_WORKER * count, f"{count} workers", warm_up, same_filesystem=True
    )


def from_options(
    executor: str = "local",
    workers: int | None = None,
    address: str | None = None,
    connect_timeout_s: float | None = None,
) -> ExecutorFactory:
    """The executor of `seater-bench sweep --executor/--workers/--address/--connect-timeout`,
    checked: 'local' (a process pool of `workers`, default one per CPU) or 'dask' (the scheduler
    at `address`, given up on after `connect_timeout_s`, or a loopback LocalCluster of `workers`
    processes). A malformed address is refused here, before anything connects."""
    if workers is not None and workers < 1:
        raise SeaterBenchError("--workers must be >= 1")
    if executor not in ("local", "dask"):
        raise SeaterBenchError(f"--executor: expected local or dask, got {executor!r}")
    if address is not None and executor != "dask":
        raise SeaterBenchError("--address is the Dask scheduler to use: it needs --executor dask")
    if address is not None and workers is not None:
        raise SeaterBenchError(
            "--workers sizes a local pool or LocalCluster; with --address the "
            "scheduler's own workers run the sweep: drop one of the two"
        )
    if connect_timeout_s is not None:
        if address is None:
            raise SeaterBenchError("--connect-timeout bounds the connect to --address: it needs --address")
        if not (0 < connect_timeout_s <= MAX_CONNECT_TIMEOUT_S and math.isfinite(connect_timeout_s)):
            raise SeaterBenchError(
                f"--connect-timeout: expected seconds in (0, {MAX_CONNECT_TIMEOUT_S:g}], "
                f"got {connect_timeout_s}"
            )
    if executor == "local":
        return local_pool(workers)
    if address is not None:
        address = scheduler_address(address)
    # An explicit --connect-timeout is patience with a slow scheduler: its greeting may take as long.
    greeting_s = connect_timeout_s if connect_timeout_s is not None else None
    return dask_cluster(address, workers, connect_timeout_s or DEFAULT_CONNECT_TIMEOUT_S, greeting_s)


def _at_most(count: int, runs: int | None) -> int:
    # No more workers than runs to compute: a worker without a run only costs its start-up.
    return count if runs is None else max(1, min(count, runs))


# --- Dask ----------------------------------------------------------------------------------------

DASK_INSTALL_HINT = "pip install 'seater-bench[dask]'"
# How long connecting to --address may take in all: the TCP connect, Dask's handshake, the
# scheduler's reply. A refused connection is reported at once, whatever this is.
DEFAULT_CONNECT_TIMEOUT_S = 10.0
MAX_CONNECT_TIMEOUT_S = 600.0
ADDRESS_EXAMPLE = "tcp://HOST:8786"


def scheduler_address(address: str) -> str:
    """`address` (HOST:PORT or tcp://HOST:PORT, HOST may be [IPv6]) as tcp://HOST:PORT, or a
    SeaterBenchError saying what is wrong with it."""
    where = f"--address {address!r}"
    text = address.strip()
    scheme, sep, rest = text.partition("://")
    if not sep:
        scheme, rest = "tcp", text
    if scheme.lower() != "tcp":
        raise SeaterBenchError(f"{where}: expected the tcp:// scheme, e.g. {ADDRESS_EXAMPLE}")
    try:
        parts = urlsplit(f"tcp://{rest}")
        host, port = parts.hostname, parts.port
    except ValueError:
        raise SeaterBenchError(
            f"{where}: expected HOST:PORT with a port in 1-65535, e.g. {ADDRESS_EXAMPLE}"
        ) from None
    if not host or port is None or parts.path or parts.query or parts.fragment or parts.username:
        raise SeaterBenchError(f"{where}: expected HOST:PORT, e.g. {ADDRESS_EXAMPLE}")
    if not 1 <= port <= 65535:
        raise SeaterBenchError(f"{where}: port {port} is not in 1-65535")
    return f"tcp://[{host}]:{port}" if ":" in host else f"tcp://{host}:{port}"


# A Dask scheduler greets a new connection at once, unasked (distributed.comm.core's handshake:
# each side writes its handshake info on connecting): a message whose first 8 bytes are its
# length and the next 8 its frame count, little-endian, both small. A server that sends nothing
# within GREETING_S (an HTTP server waits for a request) or something else (SSH's banner) is not
# a scheduler, said at once rather than after the whole connect timeout.
GREETING_S = 1.0
GREETING_MAX_BYTES = 1 << 20  # a handshake is about a hundred bytes


def _greeting(connection: socket.socket, wait_s: float) -> bytes:
    """The first 16 bytes the server sends within wait_s (fewer if it stops or closes)."""
    received = b""
    deadline = time.monotonic() + wait_s
    while len(received) < 16:
        left = deadline - time.monotonic()
        if left <= 0:
            break
        connection.settimeout(left)
        try:
            chunk = connection.recv(16 - len(received))
        except (TimeoutError, OSError):
            break
        if not chunk:
            break
        received += chunk
    return received


def _greets_as_dask(greeting: bytes) -> bool:
    if len(greeting) < 16:
        return False
    length, frames = struct.unpack("<QQ", greeting)
    return 0 < length <= GREETING_MAX_BYTES and 0 < frames <= 64


def probe_scheduler(address: str, timeout_s: float, greeting_s: float | None = None) -> None:
    """Raise SeaterBenchError (one line) unless a Dask scheduler answers at `address`
    (tcp://HOST:PORT) within timeout_s: nothing listening is reported at once, a server that does
    not greet as a scheduler does within greeting_s (default GREETING_S, at most timeout_s) after
    that, and one that greets but does not answer as a scheduler after timeout_s."""
    parts = urlsplit(address)
    host, port = parts.hostname or "", parts.port or 0
    where = f"--address {address}"
    deadline = time.monotonic() + timeout_s  # one budget for the TCP connect and the reply
    try:
        with socket.create_connection((host, port), timeout=timeout_s) as connection:
            wait = min(timeout_s, GREETING_S if greeting_s is None else greeting_s)
            greeting = _greeting(connection, min(wait, max(0.0, deadline - time.monotonic())))
    except ConnectionRefusedError:
        raise SeaterBenchError(
            f"{where}: cannot connect: connection refused (is `dask scheduler` running there?)"
        ) from None
    except socket.gaierror as exc:
        raise SeaterBenchError(f"{where}: cannot connect: unknown host {host!r} ({exc.strerror})") from None
    except TimeoutError:
        raise SeaterBenchError(
            f"{where}: cannot connect: no answer within {timeout_s:g} s (--connect-timeout)"
        ) from None
    except OSError as exc:
        raise SeaterBenchError(f"{where}: cannot connect: {exc.strerror or exc}") from None
    if not _greets_as_dask(greeting):
        said = f"it sent {greeting[:16]!r}" if greeting else f"it sent nothing within {wait:g} s"
        raise SeaterBenchError(
            f"{where}: something answers there but not as a Dask scheduler ({said}); expected the "
            f"address a running `dask scheduler` prints, e.g. {ADDRESS_EXAMPLE}"
        )
    try:
        left = max(0.1, deadline - time.monotonic())
        identity = asyncio.run(asyncio.wait_for(_identity(address, left), left))
    except Exception:  # noqa: BLE001 - no Dask reply at all: timed out, closed, garbled
        identity = None
    if not isinstance(identity, dict) or identity.get("type") != "Scheduler":
        raise SeaterBenchError(
            f"{where}: something answers there but not as a Dask scheduler within {timeout_s:g} s; "
            f"expected the address a running `dask scheduler` prints, e.g. {ADDRESS_EXAMPLE}"
        )


async def _identity(address: str, timeout_s: float) -> Any:
    from distributed.core import rpc

    async with rpc(address, connection_args={}, timeout=timeout_s) as scheduler:
        return await scheduler.identity()


def dask_cluster(
    address: str | None = None,
    workers: int | None = None,
    connect_timeout_s: float = DEFAULT_CONNECT_TIMEOUT_S,
    greeting_s: float | None = None,
) -> ExecutorFactory:
    """A factory of executors that run on a Dask cluster: the scheduler at `address`
    (e.g. tcp://host:8786), or else a fresh LocalCluster of `workers` processes on loopback.

    Each call connects a new Client (and starts its LocalCluster); shutting the executor down
    closes both (a remote scheduler and its workers are left running). With an address, the
    factory's start_early() connects at once (the sweep calls it before it creates the results
    folder) and the first executor uses that Client. Raises SeaterBenchError if the `dask` extra
    is not installed or no scheduler answers within connect_timeout_s."""
    import importlib.util

    # Found, not imported yet (about a second): a server at --address that is no scheduler is
    # refused before that (probe_scheduler's greeting needs only a socket).
    if importlib.util.find_spec("distributed") is None or importlib.util.find_spec("dask") is None:
        raise SeaterBenchError(
            f"--executor dask needs dask and distributed, which are not installed: {DASK_INSTALL_HINT}"
        )
    count = workers or default_workers()

    connected: list[distributed.Client] = []  # the Client start_early made, for the first make

    def connect() -> distributed.Client:
        assert address is not None
        probe_scheduler(address, connect_timeout_s, greeting_s)
        from distributed import Client

        try:
            return Client(address, timeout=connect_timeout_s)
        except (OSError, ValueError) as exc:  # went away since the probe (a TimeoutError is an OSError)
            raise SeaterBenchError(
                f"--address {address}: cannot connect to a Dask scheduler there ({exc}); "
                f"expected the address a running `dask scheduler` prints, e.g. {ADDRESS_EXAMPLE}"
            ) from None

    def connect_early() -> None:
        if not connected:
            connected.append(connect())

    def make(runs: int | None = None) -> Executor:
        if address is not None:
            return DaskExecutor.checked(connected.pop() if connected else connect())
        from distributed import Client, LocalCluster

        # One thread per worker process: a run is CPU-bound Python and CasADi holding the GIL, so
        # more threads in one process would only take turns, each building its own solvers
        # (the solver cache is per thread). Processes give real parallelism and one cache each.
        cluster = LocalCluster(
            n_workers=_at_most(count, runs),
            threads_per_worker=1,
            processes=True,
            host="127.0.0.1",  # loopback only: nothing outside this machine can connect
            dashboard_address=None,
            # No dashboard; the scheduler's small HTTP endpoint (health, metrics) still listens, on
            # a free loopback port rather than 8787, which another cluster may hold.
            scheduler_kwargs={"dashboard_address": "127.0.0.1:0"},
            # Its workers' log lines are not the user's: a task's failure comes back through its
            # future, and closing the cluster races (a heartbeat to a scheduler already gone is
            # logged as an ERROR with its traceback).
            silence_logs=logging.CRITICAL,
            preload=[__name__],  # each worker runs dask_setup below
            # Dask's statistical profiler samples the running task's stack every 10 ms; measured
            # on the Table 1 runs it made the solves ~1.5x slower (docs/dask.md).
            config={"distributed.worker.profile.enabled": False},
        )
        return DaskExecutor.checked(Client(cluster), cluster)

    # Dask queues tasks on its scheduler and hands them to workers as threads free up (and a
    # cluster can grow or shrink): the sweep keeps two batches per worker thread submitted
    # (max_in_flight None; DaskExecutor.capacity).
    where = f"Dask scheduler {address}" if address else f"Dask LocalCluster, {count} workers"
    if address is None:
        return ExecutorFactory(make, None, where)
    return ExecutorFactory(make, None, where, connect_early, warm_up_checks=True)


# How long a Dask executor's shutdown waits for its workers to close their supervised children.
SUPERVISED_CLOSE_S = 5.0


def close_supervised() -> int:
    """Run on each Dask worker as the sweep's executor shuts down (supervised.close_all)."""
    from .supervised import close_all

    return close_all()


def dask_setup(worker: distributed.Worker) -> None:
    """Run by Dask in each worker process of our LocalCluster (as its `preload` module): as in
    the local pool, Ctrl-C reaches the whole process group, and only the client decides."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)


class DaskExecutor(Executor):
    """concurrent.futures on top of a Dask Client (and the LocalCluster it may own).

    Not distributed's own Client.get_executor(): when Dask gives up on a task that killed its
    workers, that executor's relay coroutine can raise the KilledWorker instead of passing it on,
    leaving the future (and the sweep) pending forever; and its shutdown() takes no
    cancel_futures. Here every outcome of a task, result or exception, is passed on."""

    # A Dask worker cannot be killed from here: each runs its runs in a child process it
    # supervises (run_batch.isolated), which it kills for a step that does not return.
    supervises_runs = True

    def __init__(self, client: distributed.Client, cluster: distributed.LocalCluster | None = None):
        self._client, self._cluster = client, cluster
        self._expected = fingerprint()  # every task checks its worker runs the same code as we do
        # Dask future -> ours; holding the Dask future keeps its task alive
        self._pending: dict[distributed.Future, Future] = {}
        self._lock = threading.Lock()

    @classmethod
    def checked(
        cls, client: distributed.Client, cluster: distributed.LocalCluster | None = None
    ) -> DaskExecutor:
        """An executor on `client`, once every connected worker runs our version and code hash."""
        executor = cls(client, cluster)
        try:
            check_workers(client)
        except BaseException:
            executor.shutdown(wait=False)
            raise
        return executor

    def submit(self, fn: Callable[_P, _T], /, *args: _P.args, **kwargs: _P.kwargs) -> Future[_T]:
        ours: Future[_T] = Future()
        ours.set_running_or_notify_cancel()  # a running future cannot be cancelled from outside
        # pure=False: every submit is a new task with a unique key. Dask's default (pure=True)
        # keys a call by a hash of its arguments, so rerunning a spec (--force, a retry) would get
        # back the old result that a scheduler still holds under that key, from any of its clients.
        task = self._client.submit(checked, self._expected, fn, *args, pure=False, **kwargs)
        with self._lock:
            self._pending[task] = ours
        task.add_done_callback(self._relay)
        return ours

    def _relay(self, task: distributed.Future) -> None:
        # Runs in the Client's callback thread, where task.result() is a blocking gather.
        with self._lock:
            ours = self._pending.pop(task)
        try:
            ours.set_result(task.result())
        except BaseException as exc:  # noqa: BLE001 - the run's error, KilledWorker, a cancellation
            ours.set_exception(exc)

    def _close_supervised(self) -> None:
        try:
            self._client.run(close_supervised, on_error="ignore")
        except Exception:  # noqa: BLE001 - a scheduler gone: each worker's child ends with it
            pass

    def capacity(self) -> int:
        """Tasks the cluster runs at once now: its workers' threads (the sweep sizes batches and
        keeps twice as many submitted, so a cluster of any size stays busy)."""
        return sum(self._client.nthreads().values()) or 1

    def shutdown(self, wait: bool = True, *, cancel_futures: bool = False) -> None:
        with self._lock:
            tasks, ours = list(self._pending), list(self._pending.values())
        if cancel_futures:
            self._client.cancel(tasks)
        elif wait:
            concurrent.futures.wait(ours)
        # Each worker's supervised child, and what a plugin started there, ends with the sweep;
        # bounded, as a worker being replaced may not answer (its child then ends with it).
        closing = threading.Thread(target=self._close_supervised, daemon=True)
        closing.start()
        closing.join(SUPERVISED_CLOSE_S)
        self._client.close()
        if self._cluster is not None:
            self._cluster.close()
