"""Obstacles that move: the `velocity` / `path` / `at_end` keys of an obstacle, and
where a moving obstacle is at time t.

An obstacle's track starts at its (x, y) at t = 0. `velocity: [vx, vy]` moves it in a straight
line for ever; `path: [[t, x, y], ...]` (times > 0, increasing) moves it linearly from (x, y)
through each point in turn, and after the last point `at_end` says what it does: `hold` stays,
`loop` starts the track over from (x, y) (end the path at (x, y) for a closed loop), `bounce`
drives it back along the track and forth again. An obstacle with neither is static, and its
JSON (so every run id) is exactly what it was before these keys existed.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Annotated, Literal, Self

import numpy as np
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


def _track(obstacle: ObstacleMotion) -> np.ndarray:
    """(P + 1, 3) knots (t, x, y) of a path obstacle's track, (0, x, y) first."""
    start = (0.0, obstacle.x, obstacle.y)
    return np.array([start, *(obstacle.path or [])], dtype=float)


def position(obstacle: ObstacleMotion, t: np.ndarray | float) -> np.ndarray:
    """Centre of `obstacle` at time(s) t [s] >= 0: shape (..., 2) for t of shape (...)."""
    t = np.asarray(t, dtype=float)
    x, y = obstacle.x, obstacle.y
    if obstacle.velocity is not None:
        vx, vy = obstacle.velocity
        return np.stack([x + vx * t, y + vy * t], axis=-1)
    if obstacle.path is None:
        return np.stack(np.broadcast_arrays(np.full_like(t, x), np.full_like(t, y)), axis=-1)
    knots = _track(obstacle)
    duration = knots[-1, 0]
    if obstacle.at_end == "loop":
        t = np.mod(t, duration)
    elif obstacle.at_end == "bounce":
        phase = np.mod(t, 2 * duration)
        t = np.where(phase > duration, 2 * duration - phase, phase)
    # np.interp holds the end values outside the knots: `hold`.
    return np.stack([np.interp(t, knots[:, 0], knots[:, 1]), np.interp(t, knots[:, 0], knots[:, 2])], axis=-1)


def positions(obstacles: Sequence[ObstacleMotion], t: np.ndarray) -> np.ndarray:
    """(M, T, 2): every obstacle's centre at every time of t (T,)."""
    t = np.asarray(t, dtype=float).reshape(-1)
    return np.array([position(o, t) for o in obstacles], dtype=float).reshape(len(obstacles), len(t), 2)


def mean_speed(obstacle: ObstacleMotion) -> float:
    """|velocity|, or a path's length over its duration (0 for a static obstacle)."""
    if obstacle.velocity is not None:
        return math.hypot(*obstacle.velocity)
    if obstacle.path is None:
        return 0.0
    knots = _track(obstacle)
    return float(np.sum(np.hypot(*np.diff(knots[:, 1:], axis=0).T)) / knots[-1, 0])


def with_speed(obstacle: ObstacleMotion, speed: float) -> ObstacleMotion:
    """The obstacle moving along the same track at `speed` [m/s] (a sweep's obstacle_speed_mps):
    its velocity rescaled, or its path's times scaled so its mean speed is `speed`. A static
    obstacle, or one of speed 0, is returned as it is."""
    current = mean_speed(obstacle)
    if current == 0:
        return obstacle
    if obstacle.velocity is not None:
        vx, vy = obstacle.velocity
        return obstacle.model_copy(update={"velocity": (vx * speed / current, vy * speed / current)})
    assert obstacle.path is not None
    scale = current / speed
    return obstacle.model_copy(update={"path": [(t * scale, x, y) for t, x, y in obstacle.path]})
