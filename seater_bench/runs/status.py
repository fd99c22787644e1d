"""How a run ended: the one status enum of records, runs.csv, tables and the gate."""

from __future__ import annotations

from enum import StrEnum


class RunStatus(StrEnum):
    """Only OK is a finished, reusable result; a sweep runs the others again."""

    OK = "ok"
    ERROR = "error"  # the run raised, or its solver failed at every step
    CRASHED = "crashed"  # the worker process died while running it
    TIMEOUT = "timeout"  # it ran past the sweep's --timeout
