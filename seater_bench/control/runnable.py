"""The load-time check that a scenario can run on this build, importing CasADi on first use.

load_scenario validates a file's schema first and calls its checks only on a valid scenario, so a
file that fails the schema is refused before CasADi (a second or more to import) is loaded."""

from __future__ import annotations

from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from ..scenario.schema import Scenario


def solver_problems(scenario: Scenario) -> list[tuple[tuple, str]]:
    """solver_options.solver_problems, imported on the first call."""
    from .solver_options import solver_problems as check

    return check(scenario)


# What callers pass to load_scenario(..., checks=...) to have a scenario that this build can run.
RUNNABLE = (solver_problems,)
