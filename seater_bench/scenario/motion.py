"""Obstacles that move: the `velocity` / `path` / `at_end` keys of an obstacle (tracks.py: where
one is at time t).

An obstacle's track starts at its (x, y) at t = 0. `velocity: [vx, vy]` moves it in a straight
line for ever; `path: [[t, x, y], ...]` (times > 0, increasing) moves it linearly from (x, y)
through each point in turn, and after the last point `at_end` says what it does: `hold` stays,
`loop` starts the track over from (x, y) (end the path at (x, y) for a closed loop), `bounce`
drives it back along the track and forth again. An obstacle with neither is static, and its
JSON (so every run id) is exactly what it was before these keys existed.

The schema only: tracks.py computes where an obstacle is, with numpy, which a command refusing
its scenario file never needs to import.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Annotated, Literal, Self

from pydantic import Field, SerializerFunctionWrapHandler, model_serializer, model_validator

from .schema_base import FiniteFloat, Frozen

if TYPE_CHECKING:
    from collections.abc import Sequence

AtEnd = Literal["hold", "loop", "bounce"]
Prediction = Literal["constant_velocity", "oracle", "static"]
PathPoint = tuple[FiniteFloat, FiniteFloat, FiniteFloat]
MAX_PATH_POINTS = 1_000
_MOTION_KEYS = ("velocity", "path", "at_end")


class ObstacleMotion(Frozen):
    """The motion keys of an obstacle (schema.Obstacle derives from this)."""

    if TYPE_CHECKING:  # schema.Obstacle's own fields, which the tracks start from
        x: float
        y: float

    velocity: tuple[FiniteFloat, FiniteFloat] | None = None
    """Constant velocity [m/s] (vx, vy) from (x, y) at t = 0; omitted: no straight-line motion."""
    path: Annotated[list[PathPoint], Field(min_length=1, max_length=MAX_PATH_POINTS)] | None = None
    """Piecewise-linear track [[t, x, y], ...] after (x, y) at t = 0: times [s] > 0, increasing."""
    at_end: AtEnd = "hold"
    """After the path's last point: hold (stay), loop (start over from (x, y)), bounce (go back)."""

    @model_validator(mode="after")
    def _one_motion(self) -> Self:
        if self.velocity is not None and self.path is not None:
            raise ValueError("give either velocity or path, not both")
        if self.path is not None:
            times = [point[0] for point in self.path]
            if times[0] <= 0:
                raise ValueError(
                    f"path[0]: expected a time > 0 (the track starts at (x, y) at t = 0), got {times[0]}"
                )
            for i in range(1, len(times)):
                if not times[i] > times[i - 1]:
                    raise ValueError(
                        f"path[{i}]: expected times that increase, got {times[i]} after {times[i - 1]}"
                    )
        return self

    @model_serializer(mode="wrap")
    def _static_as_before(self, handler: SerializerFunctionWrapHandler) -> dict:
        # Motion keys at their defaults are left out, so a static obstacle serialises (and
        # hashes into run ids) exactly as it did before they existed.
        data = handler(self)
        if self.velocity is None:
            data.pop("velocity", None)
        if self.path is None:
            data.pop("path", None)
        if self.at_end == "hold":
            data.pop("at_end", None)
        return data


def is_moving(obstacle: ObstacleMotion) -> bool:
    return getattr(obstacle, "velocity", None) is not None or getattr(obstacle, "path", None) is not None


def any_moving(obstacles: Sequence[ObstacleMotion]) -> bool:
    return any(is_moving(o) for o in obstacles)
