"""What a run says while it runs (Python's warnings, NumPy's among them; the lines CasADi writes
through Python's stdout and stderr, its warnings among them) is kept in the run's record as a
count and the first message, not printed over the sweep's progress."""

from __future__ import annotations

import contextlib
import io
import warnings
from collections.abc import Iterator
from dataclasses import dataclass

FIRST_MESSAGE_CHARS = 500  # of the first message, kept
PENDING_CHARS = 10_000  # a line longer than this counts as one message here


@dataclass
class RunOutput:
    count: int = 0
    first: str = ""

    def note(self, message: str) -> None:
        message = message.strip()
        if message:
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


@contextlib.contextmanager
def captured_output() -> Iterator[RunOutput]:
    """Note every warning and every line written to sys.stdout or sys.stderr in the block."""
    output = RunOutput()
    lines = _Lines(output)

    def show(message: Warning | str, category: type[Warning], *_: object, **__: object) -> None:
        output.note(f"{category.__name__}: {message}")

    with warnings.catch_warnings():
        warnings.simplefilter("always")
        warnings.showwarning = show
        try:
            with contextlib.redirect_stdout(lines), contextlib.redirect_stderr(lines):
                yield output
        finally:
            lines.close_lines()
