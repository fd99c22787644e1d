"""Every metric of a run and the pass/fail rule, each defined once (formulas also in docs/metrics.md;
name, unit, direction and tolerance of each in metric_registry.METRICS).

Notation: p_k = (x_k, y_k) true position at sample k, theta_k true heading, (x^r, y^r, theta^r)
the target (of a waypoint run: the last waypoint), wrap(.) to (-pi, pi], t_k^solve the wall-clock
time of the k-th solver call, P the planned path of a waypoint run (the polyline start -> w_1 ->
... -> w_M through the waypoints' positions), o_k the odometry position at sample k.
"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass

import numpy as np

from ..control.model import wrap_angle
from ..scenario.loop_schema import LoopOptions, loop_columns
from ..scenario.metric_registry import METRICS, TIMING_METRICS  # noqa: F401 - re-exported: the registry
from ..scenario.motion import any_moving
from ..scenario.schema import Pose
from ..scenario.spec import RunSpec
from .collision import spacetime_distances, spacetime_metrics
from .navigation import (
    collision_count,
    distance_to_cells,
    judged_by,
    judged_discs,
    navigation_metrics,
    safety_time_share,
    segment_clearances,
)
from .polyline import polyline_distance, polyline_distances  # noqa: F401 - re-exported
from .probe import normalised_metrics
from .tracking_metrics import tracking_metrics
from .trajectory import Trajectory
from .turning import TURNING_RADIUS_REASON, bicycle_metrics, tight_legs


def position_error(state: np.ndarray, target: Pose) -> float:
    """Euclidean position error: || p_final - (x^r, y^r) ||_2 on the true final state."""
    return float(math.hypot(state[0] - target[0], state[1] - target[1]))


def rotation_error(state: np.ndarray, target: Pose) -> float:
    """Rotation error: | wrap(theta_final - theta^r) |, in [0, pi]."""
    return abs(wrap_angle(state[2] - target[2]))


def planned_path(spec: RunSpec) -> np.ndarray:
    """The planned path P of a waypoint run: (M+1, 2) positions of start, w_1, ..., w_M."""
    return np.array([spec.start[:2]] + [w[:2] for w in spec.waypoints], dtype=float)


def trajectory_errors(path: np.ndarray, planned: np.ndarray) -> np.ndarray:
    """Trajectory error of each sample: e_k = polyline_distance(P, p_k), the distance from the true
    position p_k to the nearest point of the planned polyline P (segments included), k = 0..K."""
    return polyline_distances(planned, np.asarray(path)[:, :2])


def waypoint_metrics(spec: RunSpec, trajectory: Trajectory) -> dict[str, float]:
    """Of a waypoint run: max_k e_k and (1 / (K+1)) sum_k e_k over every sample k = 0..K (the
    paper's Maximum and Average Trajectory Error), and how many waypoints were reached (the
    waypoints passed under the switching rule, plus the last one if the goal was reached)."""
    errors = trajectory_errors(trajectory.true_states, planned_path(spec))
    passed = int(trajectory.waypoint_index[-1]) if len(trajectory.waypoint_index) else 0
    return {
        "max_trajectory_error_m": float(np.max(errors)),
        "avg_trajectory_error_m": float(np.mean(errors)),
        "waypoints_reached": passed + int(bool(trajectory.reached)),
    }


def odometry_drift(true_states: np.ndarray, odometry_states: np.ndarray) -> dict[str, float]:
    """How far the wheel odometry has drifted from the truth: ||o_K - p_K||_2 at the end and
    max_k ||o_k - p_k||_2 over the run; the heading drift |wrap(theta^odo_K - theta_K)| at the end."""
    gaps = np.linalg.norm(odometry_states[:, :2] - true_states[:, :2], axis=1)
    return {
        "odometry_drift_final_m": float(gaps[-1]),
        "odometry_drift_max_m": float(np.max(gaps)),
        "odometry_heading_drift_rad": abs(wrap_angle(odometry_states[-1, 2] - true_states[-1, 2])),
    }


def obstacle_distances(path: np.ndarray, spec: RunSpec) -> tuple[list[float], list[float]]:
    """Per obstacle j: centre-to-centre distance d_j = polyline_distance(path, c_j) (the paper's
    "Minimum Euclidean Obstacle") and body clearance d_j - r_robot - r_j (< 0 means collision)."""
    centres = polyline_distances(path, np.array([(o.x, o.y) for o in spec.obstacles]).reshape(-1, 2)).tolist()
    clearances = [d - spec.vehicle.radius_m - o.diameter_m / 2 for d, o in zip(centres, spec.obstacles)]
    return centres, clearances


def timing_stats(solve_times: np.ndarray, prefix: str = "solve_time") -> dict[str, float]:
    """max, median and 95th percentile (numpy 'linear') of the per-step solve times t_k^solve
    (prefix solve_time: wall clock; solve_cpu_time: the thread's CPU time over the same calls)."""
    times = np.asarray(solve_times, dtype=float)
    if len(times) == 0:
        return {f"{prefix}_max_s": 0.0, f"{prefix}_median_s": 0.0, f"{prefix}_p95_s": 0.0}
    return {
        f"{prefix}_max_s": float(np.max(times)),
        f"{prefix}_median_s": float(np.median(times)),
        f"{prefix}_p95_s": float(np.percentile(times, 95)),
    }


def replay_max(solve_times: np.ndarray, replay_steps: np.ndarray, replay_times: np.ndarray) -> float:
    """max_k t_k^replay, where t_k^replay = min(t_k^solve, the minimum wall time of the step's
    re-solves) for the replayed steps (the K slowest) and t_k^solve for every other step, so a
    step that was not replayed still counts at its own wall time."""
    times = np.asarray(solve_times, dtype=float).copy()
    if len(times) == 0:
        return 0.0
    steps = np.asarray(replay_steps, dtype=int)
    times[steps] = np.minimum(times[steps], replay_times)
    return float(np.max(times))


def sqp_phase_totals(phase_times: np.ndarray) -> dict[str, float]:
    """sqp_gn: sums over the run of each step's wall seconds in linearisation (QP data at the
    iterate), in the QP solves, and in Python around them inside solve()."""
    totals = np.sum(np.asarray(phase_times, dtype=float).reshape(-1, 3), axis=0)
    return {
        "sqp_linearise_time_total_s": float(totals[0]),
        "sqp_qp_time_total_s": float(totals[1]),
        "sqp_python_time_total_s": float(totals[2]),
    }


# The metric each real-time clock's rule tests (thresholds.real_time_clock).
REAL_TIME_METRIC = {
    "wall": "solve_time_max_s",
    "cpu": "solve_cpu_time_max_s",
    "replay": "solve_time_replay_max_s",
    "normalised": "solve_cpu_time_normalised_max_s",  # sim/probe.py: with a marginal band
}


@dataclass(frozen=True)
class Verdict:
    passed: bool
    reasons: tuple[str, ...]  # the thresholds that failed, empty when passed
    clock: str = "wall"  # the clock whose max solve time the real-time rule tested


def real_time_deadline_s(spec: RunSpec) -> float:
    return spec.thresholds.max_solve_fraction_of_dt * spec.dt_s


# The reason of a run whose verdict would read a NaN or an infinity: it fails, never passes.
NON_FINITE_REASON = "non_finite"


def _finite(value: object) -> bool:
    return isinstance(value, numbers.Real) and not isinstance(value, bool) and math.isfinite(value)


def _least(values: list[float]) -> float:
    """min(values), NaN if any is NaN (Python's min may step over a NaN), +inf if there is none."""
    return math.nan if any(math.isnan(v) for v in values) else min(values, default=math.inf)


def non_finite_inputs(metrics: dict, spec: RunSpec) -> list[str]:
    """The metrics the verdict reads whose value is NaN or infinite (or missing, or not a
    number): the errors, the real-time rule's max solve time where the deadline is judged, and
    min_clearance_m where collisions are, which may be +inf only in a run with no obstacle."""
    t = spec.thresholds
    read = ["position_error_m"] + ([] if t.rotation_error_rad is None else ["rotation_error_rad"])
    clock_metric = REAL_TIME_METRIC[t.real_time_clock]
    # Under the normalised rule the verdict reads real_time_verdict, made from this metric.
    if spec.loop.judge_deadline and (t.real_time_clock != "normalised" or clock_metric in metrics):
        read.append(clock_metric)
    bad = [name for name in read if not _finite(metrics.get(name))]
    clearance = metrics.get("min_clearance_m")
    unobstructed = not spec.obstacles and clearance == math.inf  # no obstacle: +inf by definition
    if t.require_no_collision and not (_finite(clearance) or unobstructed):
        bad.append("min_clearance_m")
    return bad


def verdict(metrics: dict, spec: RunSpec) -> Verdict:
    """Pass iff every enabled threshold holds:
    position_error_m <= position threshold, rotation_error_rad <= rotation threshold (unless
    it is null: any heading),
    max solve time < fraction * dt on the clock thresholds.real_time_clock names (real time:
    REAL_TIME_METRIC), goal reached before max_time_s, no collision (min body clearance >= 0,
    measured continuously). A NaN or infinite value of any metric the rule reads fails the run
    with the reason non_finite (never a pass), in place of that metric's threshold; the one
    infinite value allowed is min_clearance_m of a run with no obstacle."""
    t = spec.thresholds
    judged = spec.loop.judge_deadline  # loop.judge_deadline false: the loop's delays judge instead
    clock_metric = REAL_TIME_METRIC[t.real_time_clock]
    bad = set(non_finite_inputs(metrics, spec))
    reasons = [NON_FINITE_REASON] if bad else []
    if "position_error_m" not in bad and not metrics["position_error_m"] <= t.position_error_m:
        reasons.append("position")
    heading = t.rotation_error_rad  # None: a goal region without heading
    judged_heading = heading is not None and "rotation_error_rad" not in bad
    if judged_heading and not metrics["rotation_error_rad"] <= heading:
        reasons.append("rotation")
    if t.real_time_clock == "normalised":  # a marginal run is not failed (sim/probe.py)
        late = metrics.get("real_time_verdict") == "fail"
    else:
        late = clock_metric not in bad and not metrics[clock_metric] < real_time_deadline_s(spec)
    if judged and late:
        reasons.append("real_time")
    if t.require_goal_reached and not metrics["reached"]:
        reasons.append("not_reached")
    clearance = metrics["min_clearance_m"]
    if t.require_no_collision and "min_clearance_m" not in bad and clearance < 0:
        reasons.append("collision")
    if reasons and spec.vehicle.is_bicycle and tight_legs(spec):
        # a leg ends inside the minimum-turning circles: no turn on the spot (docs/vehicles.md)
        reasons.append(TURNING_RADIUS_REASON)
    return Verdict(not reasons, tuple(reasons), t.real_time_clock)


def timing_metrics(
    spec: RunSpec, trajectory: Trajectory, normalised: dict | None = None
) -> dict[str, float | str]:
    """The measured-time metrics of a run: both clocks' statistics, deadline misses on each
    (steps whose time is >= fraction * dt), the replay max, and the max the real-time rule tests;
    under the normalised rule its metrics (`normalised`, sim/probe.py; without: inflation 1)."""
    wall = np.asarray(trajectory.solve_times, dtype=float)
    cpu = np.asarray(trajectory.cpu_solve_times, dtype=float)
    if len(cpu) != len(wall):
        cpu = np.full(len(wall), math.nan)
    deadline = real_time_deadline_s(spec)
    metrics: dict[str, float | str] = {
        **timing_stats(wall),
        **timing_stats(cpu, "solve_cpu_time"),
        "solve_time_replay_max_s": replay_max(wall, trajectory.replay_steps, trajectory.replay_times),
        "deadline_misses_wall": int(np.sum(wall >= deadline)),
        "deadline_misses_cpu": int(np.sum(~(cpu < deadline))),  # NaN counts as a miss
    }
    if spec.thresholds.real_time_clock == "normalised":
        if normalised is None:  # a loop that was not probed (compiled, delayed): inflation 1
            normalised = normalised_metrics(cpu, deadline, None, (math.nan, "none"))
        metrics.update(normalised)
    metrics["real_time_max_s"] = metrics[REAL_TIME_METRIC[spec.thresholds.real_time_clock]]
    metrics["real_time_clock"] = spec.thresholds.real_time_clock
    phases = trajectory.phase_times
    if len(phases) and len(phases) == len(wall):
        metrics.update(sqp_phase_totals(phases))
    return metrics


def compute_metrics(
    spec: RunSpec,
    trajectory: Trajectory,
    wall_time_s: float,
    build_time_s: float,
    normalised: dict | None = None,
) -> dict[str, float | str]:
    """All metrics of one finished closed loop (docs/metrics.md has each definition);
    normalised: the normalised rule's metrics, from the loop's probes (sim/probe.py)."""
    final = trajectory.true_states[-1]
    moving = any_moving(spec.obstacles)  # then measured in space-time (collision.py)
    centres, clearances = (spacetime_distances if moving else obstacle_distances)(
        trajectory.true_states, spec
    )
    nearest, least_clearance = _least(centres), _least(clearances)
    if judged_by(spec) == "map_cells":  # its occupied cells judge, not its discs (its crossing discs do)
        nearest = distance_to_cells(spec, trajectory.true_states)
        crossing = clearances[len(spec.obstacles) - len(judged_discs(spec)) :]
        least_clearance = _least([nearest - spec.vehicle.radius_m, *crossing])
    steps = len(trajectory.solve_times)
    metrics: dict[str, float | str] = {
        "position_error_m": position_error(final, spec.target),
        "rotation_error_rad": rotation_error(final, spec.target),
        "reached": bool(trajectory.reached),
        "steps": steps,
        "sim_time_s": steps * spec.dt_s,
        "time_to_goal_s": steps * spec.dt_s if trajectory.reached else math.nan,
        "solver_failures": int(np.sum(~trajectory.solver_success)),
        "solver_iterations_total": int(np.sum(trajectory.iterations)),
        "min_clearance_m": least_clearance,
        "min_obstacle_distance_m": nearest,
        "wall_time_s": wall_time_s,
        "solve_time_total_s": float(np.sum(trajectory.solve_times)),
        "solver_build_time_s": build_time_s,
        **timing_metrics(spec, trajectory, normalised),
    }
    for j, (centre, clearance) in enumerate(zip(centres, clearances)):
        metrics[f"obstacle_{j}_distance_m"] = centre
        metrics[f"obstacle_{j}_clearance_m"] = clearance
    # Only where they mean something, so the metrics of target runs on the kinematic plant stay
    # exactly as they were.
    # A world's guide waypoints are the controller's aid, not a path the task sets: their runs
    # are scored as goal runs (and tabulated per (dt, N) cell, not per trial).
    guided = spec.world is not None and spec.world.guidance == "waypoints"
    if spec.waypoints and not guided:
        metrics.update(waypoint_metrics(spec, trajectory))
    if spec.plant.type != "kinematic" or spec.loop.mismatched:
        metrics.update(odometry_drift(trajectory.true_states, trajectory.odometry_states))
    if spec.loop != LoopOptions():  # a loop: section's values, as columns (the default adds none)
        metrics.update(loop_columns(spec.loop))
    result = verdict(metrics, spec)
    metrics["passed"] = result.passed
    metrics["fail_reasons"] = ";".join(result.reasons)
    # After the verdict, so every metric before them keeps its place in the record.
    metrics.update(navigation_metrics(spec, trajectory, float(metrics["min_clearance_m"])))
    if moving:
        metrics.update(moving_metrics(spec, trajectory, float(metrics["sim_time_s"])))
    if spec.vehicle.is_bicycle:
        metrics.update(bicycle_metrics(spec, trajectory))
    metrics.update(tracking_metrics(spec, trajectory))  # Nav2's (tracking_metrics.py)
    return metrics


def moving_metrics(spec: RunSpec, trajectory: Trajectory, sim_time_s: float) -> dict[str, float | str]:
    """The space-time metrics of a run among moving obstacles (collision.py), and the two
    navigation metrics that need them: collision_count is the space-time contact count,
    safety_time_share the share of the run's time within the safety distance. On a map world the
    space-time metrics are those of its moving discs (its cells do not move), collision_count adds
    the contacts with the cells, and safety_time_share is the larger of the discs' share of time
    and the cells' share of samples."""
    states = trajectory.true_states
    map_world = judged_by(spec) == "map_cells"
    moving = spec.model_copy(update={"obstacles": judged_discs(spec)}) if map_world else spec
    extra: dict[str, float | str] = dict(spacetime_metrics(moving, states))
    extra["collision_count"] = extra["spacetime_collisions"]
    extra["safety_time_share"] = float(extra["safety_time_s"]) / sim_time_s if sim_time_s > 0 else 0.0
    if map_world:
        cells_only = spec.model_copy(update={"obstacles": ()})
        extra["collision_count"] = int(extra["collision_count"]) + collision_count(
            segment_clearances(cells_only, states)
        )
        extra["safety_time_share"] = max(
            float(extra["safety_time_share"]), safety_time_share(cells_only, states)
        )
    return extra
