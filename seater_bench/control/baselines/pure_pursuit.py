"""Pure pursuit, with the regulations of Regulated Pure Pursuit.

Coulter, "Implementation of the pure pursuit path tracking algorithm", CMU-RI-TR-92-01, 1992:
steer on the arc through the point of the path at distance L (the lookahead) from the robot,
curvature kappa = 2 sin(alpha) / L, alpha the point's bearing in the robot's frame; omega =
kappa * v. Macenski, Singh, Martin and Gines, "Regulated pure pursuit for robot path tracking",
Autonomous Robots 47, 2023: the speed is scaled by min(1, min_radius / r) on tight arcs (r =
1 / |kappa|) and by distance / approach_distance near the goal; the robot rotates in place while
the lookahead point is more than rotate_threshold off its heading, and, within goal_radius of
the goal, to the goal's heading.

The path is a polyline: the segment from the last target (the run's start, then each reached
waypoint) to the current target, or the world's shortest path where the world has one.

Regulated pure pursuit is natively a car-like follower: it commands a curvature, and Macenski
et al. run it on Ackermann robots. For a bicycle (vehicle.model: bicycle) the curvature is
clipped to tan(max_steering) / wheelbase and it never rotates in place: where the unicycle
would (the lookahead point more than rotate_threshold off the heading), it drives the tightest
arc towards that side, and it stops within goal_radius of the goal (a car cannot turn to a
heading on the spot).

Per step this is a few dozen float operations, done in plain math on Python floats: NumPy's
per-call overhead on 2-vectors was most of the old 65 us.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import cast

import numpy as np

from ...scenario.controller_kinds import PurePursuitParams
from ...scenario.schema import Vehicle
from ...scenario.spec import RunSpec
from ..interface import Decision, Observation, timed
from .common import Segment, curvature_limit, start_segment

Point = tuple[float, float]
# Longer paths (a world's shortest path) find their nearest segment vectorised.
_VECTORISED_FROM = 16


@dataclass(frozen=True)
class PursuitState:
    segment: Segment
    world_path: tuple[Point, ...] | None = None  # world.guidance path: follow the world's path
    goal: tuple[float, float, float] | None = (
        None  # ... to the run's goal (the loop's target is a carrot on it)
    )
    arrived: bool = False  # within goal_radius_m of the current target (rotating to its heading)
    path: tuple[Point, ...] = ()  # the segment as a path (rebuilt when the segment changes)


def _nearest(path: Sequence[Point], px: float, py: float) -> tuple[int, float]:
    """The segment of the polyline nearest to (px, py) (the first of equals) and the nearest
    point's place along it, in [0, 1]."""
    if len(path) > _VECTORISED_FROM:
        points = np.asarray(path)
        starts, seg = points[:-1], points[1:] - points[:-1]
        length_sq = np.einsum("ij,ij->i", seg, seg)
        rel = np.array([px, py]) - starts
        t = np.clip(np.einsum("ij,ij->i", rel, seg) / np.where(length_sq > 0, length_sq, 1), 0, 1)
        i = int(np.argmin(np.hypot(*(starts + t[:, None] * seg - (px, py)).T)))
        return i, float(t[i])
    best, nearest, place = math.inf, 0, 0.0
    for i in range(len(path) - 1):
        (ax, ay), (bx, by) = path[i], path[i + 1]
        sx, sy = bx - ax, by - ay
        length_sq = sx * sx + sy * sy
        t = min(max(((px - ax) * sx + (py - ay) * sy) / length_sq, 0.0), 1.0) if length_sq > 0 else 0.0
        distance = math.hypot(ax + t * sx - px, ay + t * sy - py)
        if distance < best:
            best, nearest, place = distance, i, t
    return nearest, place


def _lookahead(path: Sequence[Point], px: float, py: float, lookahead: float) -> Point:
    nearest, place = _nearest(path, px, py)
    for i in range(nearest, len(path) - 1):
        # Where |start + s * seg - position| = lookahead, s in [0, 1]: the larger root.
        (ax, ay), (bx, by) = path[i], path[i + 1]
        sx, sy, dx, dy = bx - ax, by - ay, ax - px, ay - py
        a, b, c = sx * sx + sy * sy, 2 * (dx * sx + dy * sy), dx * dx + dy * dy - lookahead**2
        disc = b * b - 4 * a * c
        if a > 0 and disc >= 0:
            s = (-b + math.sqrt(disc)) / (2 * a)
            if (i > nearest or s >= place) and 0 <= s <= 1:
                return ax + s * sx, ay + s * sy
    return path[-1]


def lookahead_point(path: np.ndarray, position: np.ndarray, lookahead: float) -> np.ndarray:
    """The point the robot steers to: along the polyline (n, 2) from the point nearest to the
    robot, the first at Euclidean distance `lookahead` from it (the path's end if none is)."""
    points = [(float(x), float(y)) for x, y in np.asarray(path, dtype=float)]
    return np.array(_lookahead(points, float(position[0]), float(position[1]), lookahead))


def _command(
    pose: Sequence[float],
    path: Sequence[Point],
    goal: Sequence[float],
    params: PurePursuitParams,
    vehicle: Vehicle,
    arrived: bool,
) -> tuple[float, float]:
    x, y, theta = pose
    to_goal = math.hypot(goal[0] - x, goal[1] - y)
    omega_max, kappa_max = vehicle.omega_max_radps, curvature_limit(vehicle)
    if to_goal < params.goal_radius_m * (2.0 if arrived else 1.0):  # at the goal: turn to its heading
        if kappa_max is not None:
            return 0.0, 0.0  # a car cannot turn on the spot: stop
        error = math.remainder(goal[2] - theta, math.tau)
        return 0.0, min(max(params.heading_gain * error, -omega_max), omega_max)
    point = _lookahead(path, x, y, params.lookahead_m)
    px, py = point[0] - x, point[1] - y
    distance = max(math.hypot(px, py), 1e-9)
    alpha = math.remainder(math.atan2(py, px) - theta, math.tau)
    curvature = 2.0 * math.sin(alpha) / distance
    if abs(alpha) > params.rotate_threshold_rad:  # face the path first: on the spot, or a car's tightest arc
        if kappa_max is None:
            return 0.0, min(max(params.heading_gain * alpha, -omega_max), omega_max)
        curvature = math.copysign(kappa_max, alpha)  # 2 sin(alpha) / L vanishes as the point falls behind
    elif kappa_max is not None:
        curvature = min(max(curvature, -kappa_max), kappa_max)
    speed = min(params.speed_mps or vehicle.v_max_mps, vehicle.v_max_mps)
    if params.regulated:
        if abs(curvature) > 1.0 / params.min_radius_m:
            speed *= 1.0 / (params.min_radius_m * abs(curvature))
        if to_goal < params.approach_distance_m:
            speed = max(speed * to_goal / params.approach_distance_m, params.min_approach_speed_mps)
        speed = min(speed, to_goal / 0.5)  # do not overshoot the goal radius within half a second
    omega = curvature * speed
    if abs(omega) > omega_max:  # keep the arc, slow down along it
        speed *= omega_max / abs(omega)
        omega = math.copysign(omega_max, omega)
    return speed, omega


def pursuit_command(
    pose: np.ndarray,
    path: np.ndarray,
    goal: np.ndarray,
    params: PurePursuitParams,
    vehicle: Vehicle,
    arrived: bool = False,
) -> np.ndarray:
    """(v, omega) of one step towards the lookahead point of `path`, regulated. arrived: the
    robot came within goal_radius_m before; it keeps turning to the goal's heading until it is
    twice that away (measurement noise alone does not send it driving again)."""
    points = [(float(x), float(y)) for x, y in np.asarray(path, dtype=float)]
    return np.array(
        _command(np.asarray(pose).tolist(), points, np.asarray(goal).tolist(), params, vehicle, arrived)
    )


def _as_path(points: np.ndarray) -> tuple[Point, ...]:
    return tuple((float(x), float(y)) for x, y in np.asarray(points, dtype=float).reshape(-1, 2))


class PurePursuit:
    """The pure pursuit baseline; one instance serves many runs (the run's state: its segment)."""

    replayable = True  # compute() builds a new state and leaves the one it is given

    def __init__(self, params: PurePursuitParams):
        self.params = params

    def start(self, spec: RunSpec) -> PursuitState:
        world_path = None
        if spec.world is not None and spec.world.guidance == "path":
            world_path = _as_path(
                np.vstack([np.asarray(spec.world.path, dtype=float).reshape(-1, 2), spec.target[:2]])
            )
        segment = start_segment(spec.start, np.array(spec.target, dtype=float))
        goal = cast(tuple[float, float, float], tuple(float(g) for g in spec.target))
        return PursuitState(
            segment, world_path, goal, path=_as_path(np.vstack([segment.origin, segment.target[:2]]))
        )

    def compute(self, observation: Observation, state: object) -> Decision:
        return timed(self._step, observation, cast(PursuitState, state))

    def _step(self, obs: Observation, state: PursuitState) -> tuple[np.ndarray, PursuitState, None, float]:
        segment = state.segment
        if state.world_path is not None:
            assert state.goal is not None
            path, goal = state.world_path, state.goal
        else:
            segment = segment.follow(obs.target)
            if segment is not state.segment:
                path = _as_path(np.vstack([segment.origin, segment.target[:2]]))
            else:
                path = state.path
            goal = obs.target.tolist()
        arrived = state.arrived and segment is state.segment
        pose = obs.measured.tolist()
        v, omega = _command(pose, path, goal, self.params, obs.vehicle, arrived)
        turning = (
            v == 0.0 and math.hypot(goal[0] - pose[0], goal[1] - pose[1]) < 2 * self.params.goal_radius_m
        )
        new_state = PursuitState(segment, state.world_path, state.goal, turning, path)
        return np.array([v, omega]), new_state, None, math.nan


def pure_pursuit_factory(options: Mapping[str, object]) -> PurePursuit:
    return PurePursuit(PurePursuitParams.model_validate(dict(options)))
