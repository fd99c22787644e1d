"""The `seater-bench` command line: one small module per command group, each parsing its
options, calling one public library function and printing (app.py holds the typer app, the
one-line user errors and main). Importing it loads typer only (rich comes with the first thing a
command prints): each command imports what it needs (scenarios, solvers, pandas, plots) when it
runs."""

# Each module adds its commands to the app when imported, in this order (that of --help).
from . import scenario, sweep, results, report, ros, worlds, recommend, margin, calibrate  # noqa: F401, I001
from .app import app, main

__all__ = ["app", "main"]
