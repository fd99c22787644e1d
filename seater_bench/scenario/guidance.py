"""Global-path guidance of a run on a world (`world.guidance`, docs/worlds.md#guidance): the
world's shortest path given room (with_room: worlds.py records it as the world's path), made
into guide waypoints, or into a carrot point a lookahead ahead on the path that the controller
steers to each step.

Pure geometry on the recorded path (WorldInfo.path, points about 0.25 m apart, start to goal):
spec.run_spec makes the waypoints, the closed loop's Steering moves the carrot.
"""

from __future__ import annotations

import math

import numpy as np

from .geometry import CapsuleIndex
from .occupancy import resample
from .schema_base import Pose
from .shortest_path import Obstacles


def _headings(points: np.ndarray) -> np.ndarray:
    """Heading of each point but the first: the direction from the point before it."""
    step = np.diff(points, axis=0)
    return np.arctan2(step[:, 1], step[:, 0])


def with_room(points: np.ndarray, obstacles: Obstacles, room_m: float, rounds: int = 12) -> np.ndarray:
    """A path's points (the exact shortest path's, resampled) moved off the grown obstacles, each
    up to `room_m` beyond them where the world has that room: in rounds, each point steps (at
    most room_m / 4) away from its nearest obstacle, a step kept only where it leaves the point
    farther from every obstacle than before, so in a passage too narrow for the room the points
    settle between its sides. The ends stay where they are."""
    moved = np.array(points, dtype=float)
    if len(moved) < 3 or len(obstacles.capsules) == 0:
        return moved
    near = CapsuleIndex(obstacles.capsules, obstacles.capsule_radii + room_m)
    for _ in range(rounds):
        gap, away = _clearance(obstacles, near, moved[1:-1])
        step = np.clip(room_m - gap, 0.0, room_m / 4)
        trial = moved[1:-1] + step[:, None] * away
        if obstacles.box is not None:
            x0, y0, x1, y1 = obstacles.box
            trial = np.clip(trial, (x0, y0), (x1, y1))
        better = (step > 0) & (_clearance(obstacles, near, trial)[0] > gap)
        if not better.any():
            break
        moved[1:-1][better] = trial[better]
    return moved


def _clearance(obstacles: Obstacles, near: CapsuleIndex, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Each point's distance beyond the nearest grown obstacle within the index's reach (inf where
    none is) and the unit direction away from it."""
    rows, which = near.near(np.hstack((points, points)))
    axes = obstacles.capsules[which]
    ab = axes[:, 2:] - axes[:, :2]
    length2 = np.einsum("ij,ij->i", ab, ab)
    t = np.clip(
        np.einsum("ij,ij->i", points[rows] - axes[:, :2], ab) / np.where(length2 > 0, length2, 1.0), 0, 1
    )
    offset = points[rows] - (axes[:, :2] + t[:, None] * ab)
    gap = np.hypot(*offset.T) - obstacles.capsule_radii[which]
    nearest = np.full(len(points), np.inf)
    np.minimum.at(nearest, rows, gap)
    # The pair that is each point's nearest gives its direction.
    direction = np.zeros((len(points), 2))
    first = gap == nearest[rows]
    direction[rows[first]] = offset[first] / np.maximum(np.hypot(*offset[first].T), 1e-300)[:, None]
    return nearest, direction


def guide_waypoints(path: np.ndarray, goal: Pose, spacing_m: float) -> tuple[Pose, ...]:
    """The path resampled evenly at about `spacing_m` (occupancy.resample), its start left out,
    each point facing the way the path arrives at it (a robot following the path reaches it with
    that heading, so the waypoint switch's heading test holds there); the last point is `goal`,
    with the goal's own heading."""
    points = resample(np.asarray(path, dtype=float).reshape(-1, 2), spacing_m)
    if len(points) < 2:
        return (goal,)
    headings = _headings(points)
    inner = tuple(
        (round(float(x), 6), round(float(y), 6), round(float(theta), 6))
        for (x, y), theta in zip(points[1:-1], headings[:-1], strict=True)
    )
    return (*inner, goal)


class PathCarrot:
    """The moving target of `path` guidance. Each step: the path point nearest the measured
    position, searched from the last nearest point to `2 * lookahead_m` along the path past it
    (progress never goes back, and a later stretch of the path across a wall is not taken for
    this one); the target is the point `lookahead_m` further along the path, facing along the
    path there; once the goal is within `lookahead_m` along the path, the goal pose itself."""

    def __init__(self, path: np.ndarray, goal: Pose, lookahead_m: float):
        self.points = np.asarray(path, dtype=float).reshape(-1, 2)
        self.along = np.concatenate(([0.0], np.cumsum(np.hypot(*np.diff(self.points, axis=0).T))))
        self.goal = np.asarray(goal, dtype=float)
        self.lookahead_m = lookahead_m
        self.nearest = 0  # index of the path point nearest the robot at the last step

    def target(self, measured: np.ndarray) -> np.ndarray:
        """The target (x, y, theta) for the robot measured at `measured`."""
        along = self.along
        if len(self.points) < 2:
            return self.goal
        end = int(np.searchsorted(along, along[self.nearest] + 2 * self.lookahead_m, side="right"))
        window = self.points[self.nearest : max(end, self.nearest + 1)]
        gaps = np.hypot(window[:, 0] - measured[0], window[:, 1] - measured[1])
        self.nearest += int(np.argmin(gaps))
        wanted = along[self.nearest] + self.lookahead_m
        if wanted >= along[-1]:
            return self.goal
        segment = int(np.searchsorted(along, wanted, side="right")) - 1
        a, b = self.points[segment], self.points[segment + 1]
        share = (wanted - along[segment]) / (along[segment + 1] - along[segment])
        x, y = a + share * (b - a)
        return np.array([x, y, math.atan2(b[1] - a[1], b[0] - a[0])])
