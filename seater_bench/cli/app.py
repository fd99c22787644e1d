"""The typer app every command module adds its commands to, the consoles they print on, the
one-line handling of user errors, and main()."""

from __future__ import annotations

import functools
import gc
import io
import os
import sys
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any, ParamSpec, TextIO, TypeVar, cast

import typer

from ..errors import SeaterBenchError

if TYPE_CHECKING:
    from rich.console import Console

app = typer.Typer(
    help="Reproduce, check and extend the SEATER single-shooting NMPC paper.",
    no_args_is_help=True,
    pretty_exceptions_enable=False,
    add_completion=False,
    rich_markup_mode=None,  # help texts say "[s]" and ".[dask]": plain text, not markup
)


class _LazyConsole:
    """A rich Console made at its first use: a command that only refuses its input never imports
    rich (some 80 ms of a 0.5 s refusal; print_error writes that line itself)."""

    def __init__(self, **options: Any) -> None:
        self._options: dict[str, Any] = options
        self._console: Console | None = None

    def __getattr__(self, name: str) -> Any:
        return getattr(self.real, name)

    @property
    def real(self) -> Console:
        if self._console is None:
            from rich.console import Console

            self._console = Console(**self._options)
        return self._console

    # rich's progress bar enters its console (`with console:`), which __getattr__ cannot answer.
    def __enter__(self) -> Console:
        return self.real.__enter__()

    def __exit__(self, *exc: object) -> None:
        self.real.__exit__(*exc)


console = cast("Console", _LazyConsole())
errors = cast("Console", _LazyConsole(stderr=True, soft_wrap=True))


def print_error(message: str) -> None:
    """A user error's one line on stderr: "error:" in bold red on a terminal (rich), the plain
    text anywhere else (a pipe, a log, a test)."""
    if sys.stderr is not None and sys.stderr.isatty():
        from rich.markup import escape

        # escape(): a message is text, not markup ("seater-bench[dask]" would lose "[dask]").
        errors.print(f"[bold red]error:[/] {escape(message)}", highlight=False, soft_wrap=True, emoji=False)
    elif sys.stderr is not None:
        sys.stderr.write(f"error: {message}\n")


_P = ParamSpec("_P")
_T = TypeVar("_T")


def user_errors(command: Callable[_P, _T]) -> Callable[_P, _T]:
    """Print a user error in one line and exit 2 instead of showing a traceback."""

    @functools.wraps(command)
    def wrapper(*args: _P.args, **kwargs: _P.kwargs) -> _T:
        try:
            return command(*args, **kwargs)
        except SeaterBenchError as exc:
            print_error(str(exc))
            raise typer.Exit(2) from None

    return wrapper


ConfigArg = Annotated[
    Path, typer.Argument(help="Scenario YAML file, or its variant as FILE:NAME.", show_default=False)
]
ResultsArg = Annotated[Path, typer.Argument(help="Results folder of a sweep.", show_default=False)]


def check_folders(*folders: Path) -> None:
    """Refuse a results folder that has no table of runs (or a manifest that cannot be read)
    before a command imports its heavy layers (pandas, matplotlib, the report): its one line
    comes in a fraction of a second (runs_csv.check_results_folder)."""
    from ..runs.runs_csv import check_results_folder

    for folder in folders:
        check_results_folder(folder)


def write_text(path: Path, text: str, what: str) -> None:
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text)
    except OSError as exc:
        raise SeaterBenchError(f"{path}: cannot write {what}: {exc.strerror}") from None


def emit(text: str, output: Path | None, what: str) -> None:
    """Print `text`, or write it to `output` and say where."""
    if output is None:
        typer.echo(text, nl=False)
        return
    write_text(output, text, what)
    console.print(f"{what}: {output}", highlight=False)


# The exit code of a command whose output could not be written (stdout closed, a reader gone,
# a full disk): 128 + SIGPIPE, what a shell reports for a process a broken pipe ended.
EXIT_OUTPUT_LOST = 141


class _GuardedStdout(io.TextIOBase):
    """sys.stdout for a command: a write that fails (a broken pipe, a full disk, a closed
    descriptor) never interrupts the command's work; the output from there on is dropped and
    main() ends with EXIT_OUTPUT_LOST once the command is done (its results saved)."""

    def __init__(self, stream: TextIO | None) -> None:
        self.stream, self.lost = stream, stream is None

    def write(self, text: str) -> int:
        if not self.lost and self.stream is not None:
            try:
                self.stream.write(text)
            except (OSError, ValueError):  # ValueError: the stream was closed
                self._lose()
        return len(text)

    def flush(self) -> None:
        if not self.lost and self.stream is not None:
            try:
                self.stream.flush()
            except (OSError, ValueError):
                self._lose()

    def _lose(self) -> None:
        self.lost = True
        # What is still buffered goes nowhere when Python flushes stdout at exit, instead of
        # raising there ("Exception ignored ... BrokenPipeError").
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, 1)
        os.close(devnull)

    def isatty(self) -> bool:
        return self.stream is not None and not self.lost and self.stream.isatty()

    def fileno(self) -> int:
        if self.stream is None:
            raise io.UnsupportedOperation("stdout is closed")
        return self.stream.fileno()

    @property
    def encoding(self) -> str:  # type: ignore[override]
        return getattr(self.stream, "encoding", None) or "utf-8"


def main() -> None:
    """The `seater-bench` entry point (pyproject's seater_bench.cli:main)."""
    from ..control.interrupts import count_interrupts
    from ..runs.orphans import become_subreaper, kill_orphans

    count_interrupts()  # Ctrl-C inside a CasADi solve is not lost (control/interrupts.py)

    stdout = _GuardedStdout(sys.stdout)
    sys.stdout = stdout
    # Orphans among this command's descendants (a plugin's double-forked daemon) come to this
    # process, which kills them as it ends.
    become_subreaper()
    try:
        app()
    except SystemExit as exc:
        if stdout.lost and exc.code in (0, None):
            raise SystemExit(EXIT_OUTPUT_LOST) from None
        raise
    finally:
        kill_orphans()
        # The process ends next. Its shutdown still runs the exit handlers and flushes and
        # closes what is open, but its garbage collections need not walk the objects a command
        # leaves alive (a sweep: some 50,000, of numpy, pydantic and CasADi), which the OS frees
        # anyway: that walk was most of the shutdown (about 0.1-0.3 s after a sweep).
        gc.freeze()
