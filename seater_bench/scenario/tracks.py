"""Where a moving obstacle is (motion.py: the keys that say how it moves): its position at any
time, its mean speed, and the same track at another speed."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from collections.abc import Sequence

    from .motion import ObstacleMotion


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
