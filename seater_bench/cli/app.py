"""The typer app every command module adds its commands to, the consoles they print on, the
one-line handling of user errors, and main()."""

from __future__ import annotations

import functools
import gc
from collections.abc import Callable
from pathlib import Path
from typing import Annotated, ParamSpec, TypeVar

import typer
from rich.console import Console
from rich.markup import escape

from ..errors import SeaterBenchError

app = typer.Typer(
    help="Reproduce, check and extend the SEATER single-shooting NMPC paper.",
    no_args_is_help=True,
    pretty_exceptions_enable=False,
    add_completion=False,
    rich_markup_mode=None,  # help texts say "[s]" and ".[dask]": plain text, not markup
)
console = Console()
errors = Console(stderr=True, soft_wrap=True)

_P = ParamSpec("_P")
_T = TypeVar("_T")


def user_errors(command: Callable[_P, _T]) -> Callable[_P, _T]:
    """Print a user error in one line and exit 2 instead of showing a traceback."""

    @functools.wraps(command)
    def wrapper(*args: _P.args, **kwargs: _P.kwargs) -> _T:
        try:
            return command(*args, **kwargs)
        except SeaterBenchError as exc:
            # escape(): a message is text, not markup ("seater-bench[dask]" would lose "[dask]").
            errors.print(f"[bold red]error:[/] {escape(str(exc))}", highlight=False, soft_wrap=True)
            raise typer.Exit(2) from None

    return wrapper


ConfigArg = Annotated[Path, typer.Argument(help="Scenario YAML file.", show_default=False)]
ResultsArg = Annotated[Path, typer.Argument(help="Results folder of a sweep.", show_default=False)]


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


def main() -> None:
    """The `seater-bench` entry point (pyproject's seater_bench.cli:main)."""
    try:
        app()
    finally:
        # The process ends next. Its shutdown still runs the exit handlers and flushes and
        # closes what is open, but its garbage collections need not walk the objects a command
        # leaves alive (a sweep: some 50,000, of numpy, pydantic and CasADi), which the OS frees
        # anyway: that walk was most of the shutdown (about 0.1-0.3 s after a sweep).
        gc.freeze()
