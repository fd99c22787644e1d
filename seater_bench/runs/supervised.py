"""Calls into untrusted code (a plugin controller's runs) made in a child process that this one
supervises: whatever the callee does there (exit, crash, hang, fork) is one exception here.

The child is a fresh Python (`-c`), leader of its own session, kept for the next call (its
solvers stay built); it takes each call (a module-level function and its arguments, pickled)
from a pipe and sends the result back on another. A call given a deadline that has not answered
by then has the child's whole process group killed (ChildTimedOut); a child that dies mid-call
(`os._exit`, a segfault) is ChildDied; the next call starts a new child. What the callee raises,
BaseException included, comes back as CallFailed with its one-line text: no exception object
crosses, and this side unpickles only classes of the standard library, NumPy, pydantic and
seater_bench, so a plugin's code never runs here. A child whose parent dies kills its own
group. What the child prints is dropped (a run captures its own output into its record).
"""

from __future__ import annotations

import io
import os
import pickle
import select
import signal
import struct
import subprocess
import sys
import threading
import time
import traceback
from collections.abc import Callable
from typing import Any, BinaryIO

from ..scenario.spec import RunSpec
from ..sim.trajectory import RunResult

_HEADER = struct.Struct("!Q")
# What this side unpickles from a child: the modules (by their top-level package) whose classes a
# run's result is made of.
_TRUSTED = frozenset(
    {
        "builtins",
        "copyreg",
        "collections",
        "datetime",
        "enum",
        "pathlib",
        "_codecs",
        "numpy",
        "pydantic",
        "pydantic_core",
        "seater_bench",
    }
)
# How often a child looks whether its parent still lives.
_PARENT_POLL_S = 0.2


class CallFailed(Exception):
    """The callee raised: `kind` is "seater" (a SeaterBenchError), "timeout" (the run's own
    RunTimeout) or "other", and the message its one line."""

    def __init__(self, kind: str, message: str):
        super().__init__(message)
        self.kind = kind


class ChildDied(Exception):
    """The child ended before it answered; the message says how (exit code or signal)."""


class ChildTimedOut(Exception):
    """The call did not answer within its deadline; the child was killed with its group."""


def ended_how(code: int) -> str:
    """A child's exit status in words: 'exited with code 7', 'was killed by SIGSEGV'."""
    if code >= 0:
        return f"exited with code {code}"
    try:
        return f"was killed by {signal.Signals(-code).name}"
    except ValueError:
        return f"was killed by signal {-code}"


class _Trusted(pickle.Unpickler):
    def find_class(self, module: str, name: str) -> Any:
        if module.split(".")[0] not in _TRUSTED:
            raise pickle.UnpicklingError(f"a child's answer names {module}.{name}, which is not ours")
        return super().find_class(module, name)


def _send(stream: BinaryIO, data: bytes) -> None:
    stream.write(_HEADER.pack(len(data)) + data)
    stream.flush()


def _receive_exactly(fd: int, size: int, deadline: float | None) -> bytes | None:
    """`size` bytes from fd by the deadline (monotonic), None at end of file; TimeoutError past it."""
    chunks, left = [], size
    while left:
        wait = None if deadline is None else max(0.0, deadline - time.monotonic())
        ready, _, _ = select.select([fd], [], [], wait)
        if not ready:
            raise TimeoutError
        chunk = os.read(fd, min(left, 1 << 20))
        if not chunk:
            return None
        chunks.append(chunk)
        left -= len(chunk)
    return b"".join(chunks)


class Supervised:
    """One supervised child at a time, started at the first call (and after one that killed it)."""

    def __init__(self) -> None:
        self._child: subprocess.Popen | None = None
        self._requests: BinaryIO | None = None
        self._answers = -1

    def _start(self) -> None:
        request_read, request_write = os.pipe()
        answer_read, answer_write = os.pipe()
        command = (
            "from seater_bench.runs.supervised import _child_main; "
            f"_child_main({request_read}, {answer_write})"
        )
        try:
            self._child = subprocess.Popen(
                [sys.executable, "-c", command],
                pass_fds=(request_read, answer_write),
                stdin=subprocess.DEVNULL,
                stdout=subprocess.DEVNULL,
                stderr=subprocess.DEVNULL,
                start_new_session=True,  # its own process group: killed with all it started
                env={**os.environ, "PYTHONPATH": os.pathsep.join(sys.path)},  # imports what we do
            )
        finally:
            os.close(request_read)
            os.close(answer_write)
        self._requests = os.fdopen(request_write, "wb")
        self._answers = answer_read

    def call(self, function: Callable[..., Any], *args: Any, deadline_s: float | None = None) -> Any:
        """function(*args) in the child; raises CallFailed, ChildDied or ChildTimedOut."""
        if self._child is None:
            self._start()
        assert self._child is not None and self._requests is not None
        deadline = None if deadline_s is None else time.monotonic() + deadline_s
        try:
            try:
                _send(self._requests, pickle.dumps((function, args)))
                header = _receive_exactly(self._answers, _HEADER.size, deadline)
                data = (
                    None
                    if header is None
                    else _receive_exactly(self._answers, _HEADER.unpack(header)[0], deadline)
                )
            except BrokenPipeError:
                data = None
            except TimeoutError:
                self.close()
                raise ChildTimedOut(f"no answer within {deadline_s:g} s: killed") from None
            if data is None:
                code = self._child.wait()
                self.close()
                raise ChildDied(ended_how(code))
            answer = _Trusted(io.BytesIO(data)).load()
        except (ChildDied, ChildTimedOut):
            raise
        except BaseException:  # Ctrl-C, an answer that cannot be read: the child goes
            self.close()
            raise
        if answer[0] == "ok":
            return answer[1]
        raise CallFailed(answer[1], answer[2])

    def close(self) -> None:
        """Kill the child's process group (the child and all it started) and forget it."""
        child, self._child = self._child, None
        if child is None:
            return
        try:
            os.killpg(child.pid, signal.SIGKILL)
        except (ProcessLookupError, PermissionError):
            pass
        child.wait()
        if self._requests is not None:
            try:
                self._requests.close()
            except OSError:
                pass
        os.close(self._answers)
        self._requests, self._answers = None, -1


_local = threading.local()
_all: list[Supervised] = []  # every thread's, for close_all
_all_lock = threading.Lock()


def worker_supervisor() -> Supervised:
    """This thread's supervised child, kept from task to task (a Dask worker's thread)."""
    supervised = getattr(_local, "supervised", None)
    if supervised is None:
        supervised = _local.supervised = Supervised()
        with _all_lock:
            _all.append(supervised)
    return supervised


def close_all() -> int:
    """Kill every supervised child of this process with all it started (a sweep ends: what a
    plugin forked goes with it); how many were running."""
    with _all_lock:
        running = [supervised for supervised in _all if supervised._child is not None]
    for supervised in running:
        supervised.close()
    return len(running)


# --- the child's side ----------------------------------------------------------------------------


def _kind(exc: BaseException) -> str:
    from ..errors import SeaterBenchError
    from ..sim.steering import RunTimeout

    if isinstance(exc, RunTimeout):
        return "timeout"
    return "seater" if isinstance(exc, SeaterBenchError) else "other"


def _one_line(exc: BaseException) -> str:
    text = traceback.format_exception_only(type(exc), exc)[-1].strip()
    return (text.splitlines() or [type(exc).__name__])[0]


def _exit_with_parent(parent: int) -> None:
    while os.getppid() == parent:
        time.sleep(_PARENT_POLL_S)
    try:
        os.killpg(0, signal.SIGKILL)  # this child and whatever its callee started
    finally:
        os._exit(1)


def _child_main(request_fd: int, answer_fd: int) -> None:
    """Answer calls until the parent closes the request pipe (or dies)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # only the parent decides about Ctrl-C
    threading.Thread(target=_exit_with_parent, args=(os.getppid(),), daemon=True).start()
    answers = os.fdopen(answer_fd, "wb")
    while True:
        header = _receive_exactly(request_fd, _HEADER.size, None)
        data = None if header is None else _receive_exactly(request_fd, _HEADER.unpack(header)[0], None)
        if data is None:
            os._exit(0)
        try:
            function, args = pickle.loads(data)
            answer: tuple = ("ok", function(*args))
        except BaseException as exc:  # noqa: BLE001 - whatever the callee raised is its answer
            kind = _kind(exc)
            answer = (
                "raised",
                kind,
                _one_line(exc) if kind == "other" else (str(exc).splitlines() or [kind])[0],
            )
        try:
            payload = pickle.dumps(answer)
        except BaseException as exc:  # noqa: BLE001 - a result that does not pickle
            payload = pickle.dumps(("raised", "other", f"its result cannot be sent back ({_one_line(exc)})"))
        _send(answers, payload)


# --- one run apart: `seater-bench run` of a plugin -----------------------------------------------


def simulate_counting_warnings(spec: RunSpec, timeout_s: float | None) -> RunResult:
    """simulate(spec, timeout_s), its warnings and output counted in its metrics (capture.py), as
    a sweep counts them: `run` of a built-in controller here, of a plugin in simulate_apart's child."""
    from ..sim.closed_loop import simulate
    from .capture import captured_output

    with captured_output() as said:
        result = simulate(spec, timeout_s)
    result.metrics.update(said.as_metrics())
    return result


def killed_past_timeout(timeout_s: float | None, grace_s: float) -> str:
    """What a run killed past its timeout (ChildTimedOut) is recorded with."""
    return (
        f"a step did not return: killed with its process {(timeout_s or 0.0) + grace_s:g} s after "
        f"the run started (timeout {timeout_s:g} s + {grace_s:g} s)"
    )


def simulate_apart(spec: RunSpec, timeout_s: float | None = None, grace_s: float = 5.0) -> RunResult:
    """sim.closed_loop.simulate(spec, timeout_s) (its warnings counted in its metrics, as `run`
    counts them) in a supervised child, killed with all it started
    once it returns; with a timeout, a step still going grace_s past it is killed. Any failure of
    the run (a raise, an exit, a crash, a hang past the bound) is one SeaterBenchError line."""
    from ..errors import SeaterBenchError

    supervised = Supervised()
    deadline = None if timeout_s is None else timeout_s + grace_s
    where = f"run {spec.run_id}"
    try:
        result = supervised.call(simulate_counting_warnings, spec, timeout_s, deadline_s=deadline)
    except CallFailed as exc:
        status = {"seater": "", "timeout": "timeout: "}.get(exc.kind, "the run raised ")
        raise SeaterBenchError(f"{where}: {status}{exc}") from None
    except ChildDied as exc:
        raise SeaterBenchError(f"{where}: crashed: the process running it {exc}") from None
    except ChildTimedOut:
        raise SeaterBenchError(f"{where}: timeout: {killed_past_timeout(timeout_s, grace_s)}") from None
    finally:
        supervised.close()
    if not isinstance(result, RunResult):
        raise SeaterBenchError(f"{where}: error: its process sent back {type(result).__name__}")
    return result
