"""What a run says while it runs (Python's warnings, NumPy's among them; the lines CasADi writes
through Python's stdout and stderr, its warnings among them; and what native code writes to the
process's file descriptors 1 and 2: IPOPT, a solver's C code, a plugin's extension) is kept in
the run's record as a count and the first message, not printed over the sweep's progress."""

from __future__ import annotations

import contextlib
import ctypes
import io
import os
import sys
import threading
import warnings
from collections.abc import Iterator
from dataclasses import dataclass

FIRST_MESSAGE_CHARS = 500  # of the first message, kept
PENDING_CHARS = 10_000  # a line longer than this counts as one message here


# After a run, how long the reader of its native output waits for what is still in the pipe (a
# process the run started and left holding the pipe open does not hold the run up longer).
DRAIN_S = 1.0


@dataclass
class RunOutput:
    count: int = 0
    first: str = ""

    def __post_init__(self) -> None:
        self._lock = threading.Lock()  # the native output's reader notes from its own thread

    def note(self, message: str) -> None:
        message = message.strip()
        if message:
            with self._lock:
                self.count += 1
                self.first = self.first or message.splitlines()[0][:FIRST_MESSAGE_CHARS]

    def as_metrics(self) -> dict[str, int | str]:
        return {"warnings_count": self.count, "first_warning": self.first}


class _Lines(io.TextIOBase):
    """A text stream that notes each line written to it."""

    def __init__(self, output: RunOutput) -> None:
        self.output, self.pending = output, ""

    def writable(self) -> bool:
        return True

    def write(self, text: str) -> int:
        *lines, self.pending = (self.pending + text).split("\n")
        for line in lines:
            self.output.note(line)
        if len(self.pending) > PENDING_CHARS:
            self.output.note(self.pending)
            self.pending = ""
        return len(text)

    def close_lines(self) -> None:
        self.output.note(self.pending)
        self.pending = ""


def _flush_c_stdio() -> None:
    """Write out what C code left in stdio's buffers (printf's), so it lands where fd 1 is now."""
    with contextlib.suppress(Exception):
        ctypes.CDLL(None).fflush(None)


@contextlib.contextmanager
def _native_lines(output: RunOutput) -> Iterator[None]:
    """Point file descriptors 1 and 2 at a pipe for the block, a thread noting each line read
    from it; restored afterwards, whatever the block raises. Where they cannot be redirected (no
    such descriptors, as in some embedded interpreters) the block runs as it is."""
    if not _NATIVE.acquire(blocking=False):  # another thread's run holds them (a threaded worker)
        yield
        return
    try:
        saved = os.dup(1), os.dup(2)
    except OSError:
        _NATIVE.release()
        yield
        return
    read_end, write_end = os.pipe()
    lines = _Lines(output)

    def drain() -> None:
        with os.fdopen(read_end, "rb", buffering=0) as pipe:
            while chunk := pipe.read(65536):
                lines.write(chunk.decode("utf-8", "replace"))
        lines.close_lines()

    reader = threading.Thread(target=drain, name="run-output", daemon=True)
    reader.start()
    for stream in (sys.__stdout__, sys.__stderr__):
        with contextlib.suppress(Exception):
            stream.flush()  # type: ignore[union-attr]
    _flush_c_stdio()
    os.dup2(write_end, 1)
    os.dup2(write_end, 2)
    os.close(write_end)
    try:
        yield
    finally:
        _flush_c_stdio()
        os.dup2(saved[0], 1)
        os.dup2(saved[1], 2)
        os.close(saved[0])
        os.close(saved[1])
        _NATIVE.release()
        reader.join(DRAIN_S)


# One block at a time points the process's descriptors 1 and 2 at its pipe.
_NATIVE = threading.Lock()


@contextlib.contextmanager
def captured_output(native: bool = True) -> Iterator[RunOutput]:
    """Note every warning and every line written to sys.stdout or sys.stderr in the block, and
    (`native`) every line written to file descriptors 1 and 2 (a process's own: use it where no
    other thread writes to the terminal meanwhile, as a sweep's worker and `run` do)."""
    output = RunOutput()
    lines = _Lines(output)

    def show(message: Warning | str, category: type[Warning], *_: object, **__: object) -> None:
        output.note(f"{category.__name__}: {message}")

    with warnings.catch_warnings():
        warnings.simplefilter("always")
        warnings.showwarning = show
        try:
            with contextlib.ExitStack() as stack:
                if native:
                    stack.enter_context(_native_lines(output))
                stack.enter_context(contextlib.redirect_stdout(lines))
                stack.enter_context(contextlib.redirect_stderr(lines))
                yield output
        finally:
            lines.close_lines()
