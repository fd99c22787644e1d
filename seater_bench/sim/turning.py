"""The bicycle's metrics (docs/vehicles.md, formulas in docs/metrics.md#bicycle): its minimum
turning radius, how often its steering sat at the lock, and the legs of a run whose end lies
within the minimum-turning circles beside their start, which a unicycle reaches by turning on
the spot but a car only by a manoeuvre (reversing) or not at all.
"""

from __future__ import annotations

import math

import numpy as np

from ..control.bicycle import steer
from ..scenario.spec import RunSpec
from .trajectory import Trajectory

# The verdict's reason for a failed bicycle run with such a leg.
TURNING_RADIUS_REASON = "turning_radius"


def steering_angles(spec: RunSpec, applied: np.ndarray) -> np.ndarray:
    """The plant's steering angle over each step, replayed from the applied commands with the
    plant's own rule (exact for the undelayed loop, which holds each command for dt)."""
    delta, out = 0.0, np.empty(len(applied))
    for k, command in enumerate(np.asarray(applied, dtype=float).reshape(-1, 2)):
        delta = steer(delta, command, spec.dt_s, spec.vehicle)
        out[k] = delta
    return out


def inside_turning_circles(start: tuple, end: tuple, radius_m: float) -> bool:
    """Whether `end`'s position is within (or on) either circle of radius R tangent to `start`'s
    heading at its position: centres start +- R (-sin theta, cos theta)."""
    x, y, theta = start
    normal = np.array([-math.sin(theta), math.cos(theta)])
    point = np.array(end[:2], dtype=float) - np.array([x, y])
    tolerance = 1e-9 * max(1.0, radius_m)
    return any(
        float(np.linalg.norm(point - side * radius_m * normal)) <= radius_m + tolerance for side in (1, -1)
    )


def tight_legs(spec: RunSpec) -> int:
    """Legs (start -> target, or start -> w_1 -> ... -> w_M) whose end is inside the start's
    minimum-turning circles."""
    poses = [tuple(spec.start), *(tuple(pose) for pose in (spec.waypoints or [spec.target]))]
    radius = spec.vehicle.min_turning_radius_m
    return sum(inside_turning_circles(a, b, radius) for a, b in zip(poses, poses[1:]))


def bicycle_metrics(spec: RunSpec, trajectory: Trajectory) -> dict[str, float]:
    """Only in bicycle runs, so unicycle runs keep exactly the metrics they had."""
    angles = steering_angles(spec, trajectory.applied)
    lock = spec.vehicle.max_steering_rad
    saturated = np.abs(angles) >= lock * (1.0 - 1e-9)
    return {
        "min_turning_radius_m": spec.vehicle.min_turning_radius_m,
        "steering_abs_max_rad": float(np.max(np.abs(angles), initial=0.0)),
        "steering_saturation_share": float(np.mean(saturated)) if len(angles) else 0.0,
        "tight_turn_legs": tight_legs(spec),
    }
