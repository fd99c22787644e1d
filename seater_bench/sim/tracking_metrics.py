"""Nav2's tracking metrics (its MPPI latency benchmark, nav2_mppi_controller/benchmark/
latency_benchmark.cpp in ros-navigation/navigation2), by its formulas; docs/metrics.md has each.

Notation: p_k, theta_k the true pose at sample k = 0..K; u_k = (v_k, omega_k) the applied
command of step k = 0..K-1 (u_{-1} = 0: the robot starts at rest); dt the sampling time; P the
reference path: the polyline start -> w_1 -> ... -> w_M of a waypoint run, start -> target
otherwise.
"""

from __future__ import annotations

import hashlib
import math

import numpy as np

from ..control.model import wrap_angle
from ..scenario.spec import RunSpec
from .actuator import reachable
from .polyline import polyline_distances
from .trajectory import Trajectory

PREDICTION_STEPS = 20  # Nav2's kPredictionSteps: how far ahead the plan's prediction is scored
_ACCEL_EPS = 1e-4  # Nav2's slack on the reachable range [m/s, rad/s]


def reference_path(spec: RunSpec) -> np.ndarray:
    """P: (M+1, 2) positions of start, the waypoints (or the target)."""
    ends = spec.waypoints if spec.waypoints else (spec.target,)
    return np.array([spec.start[:2]] + [w[:2] for w in ends], dtype=float)


def cross_track_errors(spec: RunSpec, trajectory: Trajectory) -> dict[str, float]:
    """e_k = distance of p_k to P (segments included); sqrt(mean_k e_k^2) and max_k e_k."""

    errors = polyline_distances(reference_path(spec), np.asarray(trajectory.true_states)[:, :2])
    return {
        "cross_track_error_rms_m": float(math.sqrt(np.mean(errors**2))),
        "cross_track_error_max_m": float(np.max(errors)),
    }


def goal_overshoot(spec: RunSpec, trajectory: Trajectory) -> float:
    """Nav2's overshoot of the final rotation onto the goal heading: over the samples within
    the goal's position tolerance, e_k = wrap(theta^r - theta_k), s the sign of the first such
    e_k; max(0, max_k -s e_k) (0 if no sample is that close)."""
    states = np.asarray(trajectory.true_states)
    near = (
        np.hypot(states[:, 0] - spec.target[0], states[:, 1] - spec.target[1]) < spec.stop.goal_position_tol_m
    )
    if not near.any():
        return 0.0
    errors = np.array([wrap_angle(spec.target[2] - theta) for theta in states[near, 2]])
    sign = math.copysign(1.0, errors[0])
    return float(max(0.0, np.max(-sign * errors)))


def command_jitter(commands: np.ndarray) -> dict[str, float]:
    """Per axis, sqrt(mean_k (u_k - 2 u_{k-1} + u_{k-2})^2) over k = 2..K-1 (0 with fewer than 3)."""
    u = np.asarray(commands, dtype=float).reshape(-1, 2)
    if len(u) < 3:
        return {"command_jitter_v_mps": 0.0, "command_jitter_omega_radps": 0.0}
    with np.errstate(over="ignore", invalid="ignore"):  # commands near 1e308 (a bag's): inf, quietly
        second = u[2:] - 2.0 * u[1:-1] + u[:-2]
        rms = np.sqrt(np.mean(second**2, axis=0))
    return {"command_jitter_v_mps": float(rms[0]), "command_jitter_omega_radps": float(rms[1])}


def accel_limit_violations(spec: RunSpec, commands: np.ndarray) -> int:
    """#{k : some axis's u_k outside reachable(u_{k-1}, a, a', dt) widened by 1e-4}, a and a' the
    robot's (plant.actuator's) acceleration and deceleration limits of that axis."""
    actuator = spec.plant.actuator
    if actuator is None or isinstance(actuator, list):
        return 0
    u = np.asarray(commands, dtype=float).reshape(-1, 2)
    count, previous = 0, (0.0, 0.0)
    limits = actuator.axes()
    for row in u:
        outside = False
        for axis, params in enumerate(limits):
            if params.accel_max_per_s2 is None:
                continue
            decel = params.decel_max_per_s2 or params.accel_max_per_s2
            low, high = reachable(previous[axis], params.accel_max_per_s2, decel, spec.dt_s)
            outside |= not low - _ACCEL_EPS <= row[axis] <= high + _ACCEL_EPS
        count += outside
        previous = (float(row[0]), float(row[1]))
    return count


def time_to_speed(spec: RunSpec, trajectory: Trajectory, fraction: float = 0.9) -> float:
    """Nav2's time to speed: k dt for the first k with ||p_{k+1} - p_k|| / dt >= 0.9 v_max
    (vehicle.v_max_mps); NaN if never."""
    states = np.asarray(trajectory.true_states)
    speeds = np.hypot(np.diff(states[:, 0]), np.diff(states[:, 1])) / spec.dt_s
    fast = np.flatnonzero(speeds >= fraction * spec.vehicle.v_max_mps - 1e-12)
    return float(fast[0] * spec.dt_s) if len(fast) else math.nan


def command_hash(commands: np.ndarray) -> str:
    """SHA-256 (16 hex digits) of every applied command u_0 .. u_{K-1}, as little-endian float64
    (v_0, omega_0, v_1, ...): equal hashes mean bit-identical commands."""
    u = np.ascontiguousarray(np.asarray(commands, dtype="<f8").reshape(-1, 2))
    return hashlib.sha256(u.tobytes()).hexdigest()[:16]


def prediction_error(true_states: np.ndarray, predictions: dict[int, tuple[float, float]], k: int) -> float:
    """mean_j ||p_{j+k} - p^_j(k)|| over the solved steps j with j + k <= K, p^_j(k) the position
    the plan of step j predicted k steps ahead; NaN if there is none."""
    states = np.asarray(true_states)
    errors = [
        math.hypot(states[j + k, 0] - x, states[j + k, 1] - y)
        for j, (x, y) in predictions.items()
        if j + k < len(states)
    ]
    return float(np.mean(errors)) if errors else math.nan


def predicted_position(measured: np.ndarray, controls: np.ndarray, dt: float, k: int) -> tuple[float, float]:
    """The plan's position k steps ahead: its controls rolled out from the measured pose by the
    controller's model (the unicycle, Euler: eq. 3)."""
    x, y, theta = (float(c) for c in measured[:3])
    for v, omega in np.asarray(controls, dtype=float)[:k]:
        x += dt * v * math.cos(theta)
        y += dt * v * math.sin(theta)
        theta += dt * omega
    return x, y


def tracking_metrics(spec: RunSpec, trajectory: Trajectory) -> dict[str, float | str]:
    """Every run's: cross-track errors, goal overshoot, command jitter, time to speed, hash; with
    plant.actuator also the acceleration-limit violations."""
    applied = np.asarray(trajectory.applied, dtype=float).reshape(-1, 2)
    metrics: dict[str, float | str] = {
        **cross_track_errors(spec, trajectory),
        "goal_overshoot_rad": goal_overshoot(spec, trajectory),
        **command_jitter(applied),
        "time_to_speed_s": time_to_speed(spec, trajectory),
        "command_hash": command_hash(applied),
    }
    if spec.plant.actuator is not None:
        metrics["accel_limit_violations"] = accel_limit_violations(spec, applied)
    return metrics
