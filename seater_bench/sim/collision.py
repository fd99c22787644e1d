"""The exact continuous-time collision check of a robot among moving discs, and the
space-time metrics built on it (formulas also in docs/metrics.md and docs/moving-obstacles.md).

Within plant step k, [t_k, t_k + dt], the robot's position is linear between its samples p_k and
p_{k+1}, and so is obstacle j's centre between c_jk and c_j(k+1) (exact for a `velocity`
obstacle; for a `path` obstacle exact unless a corner of its path falls inside the step). Their
difference d(s) = d0 + s e, s in [0, 1], d0 = p_k - c_jk, e = (p_{k+1} - c_j(k+1)) - d0, is then
linear too, so |d(s)|^2 is a convex quadratic whose minimum over the step is at
s* = clip(-(d0 . e) / (e . e), 0, 1): the closest approach, computed exactly. The discs touch
when |d(s*)| < R_j = r_robot + r_j. Everything is vectorised over steps and obstacles.
"""

from __future__ import annotations

import math

import numpy as np

from ..scenario.spec import RunSpec
from ..scenario.tracks import mean_speed
from ..scenario.tracks import positions as obstacle_positions


def relative_tracks(spec: RunSpec, robot: np.ndarray) -> np.ndarray:
    """(M, K+1, 2): robot position minus each obstacle's centre at each sample t_k = k dt."""
    robot = np.asarray(robot, dtype=float)[:, :2]
    t = np.arange(len(robot)) * spec.dt_s
    return robot[None, :, :] - obstacle_positions(spec.obstacles, t)


def _dot(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return a[..., 0] * b[..., 0] + a[..., 1] * b[..., 1]


def closest_approach(rel: np.ndarray) -> np.ndarray:
    """(M, S): min over each step of |d(s)| (see the module docstring); S = K steps, or one
    "step" at the single sample of a run of one sample."""
    if rel.shape[1] == 1:
        return np.sqrt(_dot(rel, rel))
    d0, e = rel[:, :-1], rel[:, 1:] - rel[:, :-1]
    ee = _dot(e, e)
    s = np.clip(-_dot(d0, e) / np.where(ee > 0, ee, 1.0), 0.0, 1.0)
    closest = d0 + s[..., None] * e
    return np.sqrt(_dot(closest, closest))


def contact_count(rel: np.ndarray, reach: np.ndarray) -> int:
    """Contacts: per obstacle, each step in which the discs start to overlap (overlapping at
    its closest approach but not at its start), plus one if they overlap at t = 0. Within one
    step the overlap is one interval (|d(s)|^2 is convex), so this counts each contact once."""
    touching = closest_approach(rel) < reach[:, None]
    start_apart = np.sqrt(_dot(rel, rel))[:, : touching.shape[1]] >= reach[:, None]
    at_zero = np.sqrt(_dot(rel[:, 0], rel[:, 0])) < reach
    return int(np.sum(touching & start_apart) + np.sum(at_zero))


def time_within(rel: np.ndarray, distance: np.ndarray, dt: float) -> float:
    """Seconds during which some obstacle j's centre is within distance_j of the robot's:
    per step the length of {s in [0, 1] : |d0 + s e|^2 < D^2}, the interval between the roots of
    (e.e) s^2 + 2 (d0.e) s + |d0|^2 - D^2, times dt; a step counts once however many obstacles."""
    if rel.shape[1] < 2:
        return 0.0
    d0, e = rel[:, :-1], rel[:, 1:] - rel[:, :-1]
    a, b = _dot(e, e), 2 * _dot(d0, e)
    c = _dot(d0, d0) - distance[:, None] ** 2
    with np.errstate(invalid="ignore", divide="ignore"):
        root = np.sqrt(np.maximum(b * b - 4 * a * c, 0.0))
        low = np.where(a > 0, (-b - root) / (2 * a), np.where(c < 0, 0.0, 1.0))
        high = np.where(a > 0, (-b + root) / (2 * a), np.where(c < 0, 1.0, 0.0))
    inside = (b * b - 4 * a * c > 0) | ((a == 0) & (c < 0))
    start, end = np.clip(low, 0, 1), np.clip(high, 0, 1)
    # The union over obstacles of each step's intervals: sorted by start, merged in one pass.
    start = np.where(inside, start, np.inf)
    end = np.where(inside, end, -np.inf)
    order = np.argsort(start, axis=0)
    start, end = np.take_along_axis(start, order, 0), np.take_along_axis(end, order, 0)
    covered = np.zeros(rel.shape[1] - 1)
    low, high = start[0], end[0]
    for j in range(1, rel.shape[0]):
        gap = start[j] > high
        covered += np.where(gap, np.maximum(high - low, 0.0), 0.0)
        low, high = np.where(gap, start[j], low), np.where(gap, end[j], np.maximum(high, end[j]))
    covered += np.maximum(high - low, 0.0)
    return float(np.sum(covered) * dt)


def time_to_collision(rel: np.ndarray, reach: np.ndarray, dt: float) -> float:
    """min over samples k and obstacles j of the time until contact if both kept the velocity
    of step k: the least t >= 0 with |d_k + t v_k| = R_j, v_k = (d_{k+1} - d_k) / dt; 0 while
    overlapping, inf if they never would touch."""
    if rel.shape[1] < 2:
        return 0.0 if np.any(np.sqrt(_dot(rel, rel)) < reach[:, None]) else math.inf
    d0, v = rel[:, :-1], (rel[:, 1:] - rel[:, :-1]) / dt
    a, b = _dot(v, v), 2 * _dot(d0, v)
    c = _dot(d0, d0) - reach[:, None] ** 2
    disc = b * b - 4 * a * c
    with np.errstate(invalid="ignore", divide="ignore"):
        ttc = np.where(
            (a > 0) & (b < 0) & (disc >= 0), (-b - np.sqrt(np.maximum(disc, 0.0))) / (2 * a), np.inf
        )
    ttc = np.where(c <= 0, 0.0, ttc)
    return float(np.min(ttc)) if ttc.size else math.inf


def reaches(spec: RunSpec) -> np.ndarray:
    """R_j = r_robot + r_j per obstacle (M,)."""
    return np.array([spec.vehicle.radius_m + o.diameter_m / 2 for o in spec.obstacles], dtype=float)


def spacetime_distances(robot: np.ndarray, spec: RunSpec) -> tuple[list[float], list[float]]:
    """metrics.obstacle_distances of a scene with moving obstacles: per obstacle the least
    centre-to-centre distance over space-time, min_k |d(s*)|, and that minus R_j."""
    if not spec.obstacles:
        return [], []
    closest = np.min(closest_approach(relative_tracks(spec, robot)), axis=1)
    return [float(d) for d in closest], [float(d - r) for d, r in zip(closest, reaches(spec))]


def spacetime_metrics(spec: RunSpec, robot: np.ndarray) -> dict[str, float | str]:
    """The space-time metrics of a run among moving obstacles (registry: metric_registry.py)."""
    scene: dict[str, float | str] = {
        "obstacle_speed_max_mps": max((mean_speed(o) for o in spec.obstacles), default=0.0),
        "obstacle_prediction": spec.controller.obstacle_prediction,
    }
    rel, reach = relative_tracks(spec, robot), reaches(spec)
    clearance = float(np.min(closest_approach(rel) - reach[:, None]))
    return {
        **scene,
        "spacetime_clearance_min_m": clearance,
        "spacetime_collisions": contact_count(rel, reach),
        "time_to_collision_min_s": time_to_collision(rel, reach, spec.dt_s),
        "safety_time_s": time_within(rel, reach + spec.safety_margin_m, spec.dt_s),
    }
