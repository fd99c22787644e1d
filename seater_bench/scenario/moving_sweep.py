"""The sweep axes of moving obstacles: `grid.obstacle_speed_mps` and `grid.obstacle_prediction`.

Each (speed, prediction) pair is a variant of the scenario: every moving obstacle (in
`obstacles` and in the grid's cases) set to that speed along its own track (tracks.with_speed),
and `controller.obstacle_prediction` set to that mode. spec.iter_planned expands each variant as
it expands a scenario without these axes; without them the scenario is its only variant, so
nothing about such a study changes.
"""

from __future__ import annotations

from collections.abc import Iterator
from typing import TYPE_CHECKING

from .motion import any_moving
from .tracks import with_speed

if TYPE_CHECKING:
    from .schema import Obstacle, Scenario


def variant_count(scenario: Scenario) -> int:
    grid = scenario.grid
    return max(len(grid.obstacle_speed_mps), 1) * max(len(grid.obstacle_prediction), 1)


def _at_speed(obstacles: list[Obstacle] | None, speed: float | None) -> list[Obstacle] | None:
    if obstacles is None or speed is None:
        return obstacles
    return [with_speed(o, speed) for o in obstacles]  # type: ignore[misc]


def variants(scenario: Scenario) -> Iterator[Scenario]:
    """The scenario once per (speed, prediction) of its grid's axes, speed outermost, one at a time."""
    grid = scenario.grid
    if not grid.obstacle_speed_mps and not grid.obstacle_prediction:
        yield scenario
        return
    speeds: list[float | None] = list(grid.obstacle_speed_mps) or [None]
    modes = list(grid.obstacle_prediction) or [scenario.controller.obstacle_prediction]
    for speed in speeds:
        cases = [c.model_copy(update={"obstacles": _at_speed(c.obstacles, speed)}) for c in grid.cases]
        for mode in modes:
            yield scenario.model_copy(
                update={
                    "obstacles": _at_speed(scenario.obstacles, speed),
                    "grid": grid.model_copy(update={"cases": cases}),
                    "controller": scenario.controller.model_copy(update={"obstacle_prediction": mode}),
                }
            )


def speed_axis_problems(scenario: Scenario) -> list[tuple[tuple, str]]:
    """A speed axis with no moving obstacle to set (its runs would all be the same run)."""
    if not scenario.grid.obstacle_speed_mps:
        return []
    obstacles = [*scenario.obstacles, *(o for c in scenario.grid.cases for o in c.obstacles or [])]
    if any_moving(obstacles):
        return []
    return [
        (
            ("grid", "obstacle_speed_mps"),
            "expected a moving obstacle (velocity or path) in obstacles or grid.cases to set the speed of",
        )
    ]
