"""The navigation metrics every peer benchmark reports (BARN, Bench-MR, MRPB, Nav2's
planner benchmark), from the trajectory and every obstacle of the run (never only the K the
controller saw). Formulas also in docs/metrics.md.

Notation: p_k, theta_k the true pose at sample k = 0..K; (v_k, omega_k) the applied control of
step k = 0..K-1 (held over dt, so it is the velocity of the kinematic plant); L the driven path
length, L* the exact shortest path's length (shortest_path_length: docs/metrics.md#the-shortest-path);
success = reached the goal with no collision (min body clearance >= 0 along the continuous path,
to the discs, or on a map world to its occupied cells).
"""

from __future__ import annotations

import functools
import math

import numpy as np

from ..control.model import wrap_angle
from ..control.obstacle_slots import segment_distances
from ..scenario.cells import path_cell_distances, point_cell_distances
from ..scenario.motion import is_moving
from ..scenario.schema import Obstacle
from ..scenario.shortest_path import disc_obstacles, shortest_path
from ..scenario.spec import RunSpec
from ..scenario.world_config import MapCells
from .trajectory import Trajectory


def shortest_path_length(spec: RunSpec) -> float:
    """L*: the exact shortest path's length (NaN where there is none: shortest_path_reason says
    why). A run on a world: the world's (its record's `shortest_path_m`); else among the run's
    static obstacles grown by the robot's radius + the safety margin, start -> target (a waypoint
    run: through every waypoint in turn, the sum of the legs' shortest paths)."""
    return _shortest(spec)[0]


def shortest_path_reason(spec: RunSpec) -> str:
    """Why the run has no shortest path ("" when it has one)."""
    return _shortest(spec)[1]


def _shortest(spec: RunSpec) -> tuple[float, str]:
    known = getattr(getattr(spec, "world", None), "shortest_path_m", None)
    if known is not None:
        return float(known), ""
    corners = [spec.start, *spec.waypoints] if spec.waypoints else [spec.start, spec.target]
    discs = tuple((o.x, o.y, o.diameter_m / 2) for o in spec.obstacles if not is_moving(o))
    inflation = spec.vehicle.radius_m + spec.safety_margin_m
    return _legs(tuple((float(c[0]), float(c[1])) for c in corners), discs, float(inflation))


@functools.lru_cache(maxsize=256)
def _legs(
    corners: tuple[tuple[float, float], ...],
    discs: tuple[tuple[float, float, float], ...],
    inflation_m: float,
) -> tuple[float, str]:
    """The summed exact shortest paths corner to corner among the discs grown by inflation_m
    (cached: every run of a case shares them)."""
    obstacles = disc_obstacles(np.array(discs, dtype=float).reshape(-1, 3), inflation_m)
    total = 0.0
    for leg, (a, b) in enumerate(zip(corners[:-1], corners[1:])):
        found = shortest_path(obstacles, np.array(a), np.array(b))
        if found.reason:
            where = "" if len(corners) == 2 else f" (leg {leg + 1}, to waypoint {leg + 1})"
            return math.nan, found.reason + where
        total += found.length_m
    return total, ""


def path_length(positions: np.ndarray) -> float:
    """L = sum_k ||p_{k+1} - p_k||."""
    steps = np.diff(np.asarray(positions, dtype=float)[:, :2], axis=0)
    return float(np.sum(np.hypot(steps[:, 0], steps[:, 1])))


def integrated_jerk(rates: np.ndarray, dt: float) -> float:
    """sum_k j_k^2 dt, j_k = (a_{k+1} - a_k) / dt, a_k = (r_{k+1} - r_k) / dt, over a sequence of
    rates r_k held for dt each (0 with fewer than three)."""
    jerk = np.diff(np.asarray(rates, dtype=float), n=2) / dt**2
    return float(np.sum(jerk * jerk) * dt)


def mean_curvature(states: np.ndarray, length: float) -> float:
    """sum_k |wrap(theta_{k+1} - theta_k)| / L: turning per metre driven (NaN if L = 0)."""
    turning = float(np.sum(np.abs(wrap_angle(np.diff(np.asarray(states, dtype=float)[:, 2])))))
    return turning / length if length > 0 else math.nan


def control_effort(applied: np.ndarray, dt: float) -> float:
    """sum_k (v_k^2 + omega_k^2) dt: the integral of ||u||^2 (the paper's control cost, R = I)."""
    controls = np.asarray(applied, dtype=float).reshape(-1, 2)
    return float(np.sum(controls * controls) * dt)


def judged_discs(spec: RunSpec) -> tuple[Obstacle, ...]:
    """The obstacles judged as discs: every one, but on a map world only those that are not the
    map's own (its crossing discs): its cells judge instead (judged_by)."""
    return tuple(spec.obstacles[_map_discs(spec) :])


def _discs(spec: RunSpec) -> tuple[np.ndarray, np.ndarray]:
    """The judged discs' centres (M, 2) and body radius + the robot's (M, 1)."""
    judged = judged_discs(spec)
    centres = np.array([(o.x, o.y) for o in judged], dtype=float).reshape(-1, 2)
    reach = np.array([o.diameter_m / 2 + spec.vehicle.radius_m for o in judged], dtype=float)
    return centres, reach.reshape(-1, 1)


def _map_discs(spec: RunSpec) -> int:
    """How many of the run's obstacles are its map's discs (the first ones; 0 off a map)."""
    world = getattr(spec, "world", None)
    return world.obstacles if world is not None and world.cells is not None else 0


def judged_by(spec: RunSpec) -> str:
    """The geometry that judges clearance and collisions: `map_cells` on a map world (its
    occupied cells; its discs are only the controller's constraints), else `discs`."""
    return "map_cells" if _cells(spec) is not None else "discs"


def _cells(spec: RunSpec) -> MapCells | None:
    world = getattr(spec, "world", None)
    return world.cells if world is not None else None


def segment_clearances(spec: RunSpec, positions: np.ndarray) -> np.ndarray:
    """(M, S): body clearance to every judged obstacle j on every segment p_k -> p_{k+1} (a single
    sample: at it), distance to the centre - r_robot - r_j; < 0 is a collision. On a map world
    the first row is the clearance to the occupied cells (distance to them - r_robot), the
    other rows those of its crossing discs."""
    centres, reach = _discs(spec)
    points = np.asarray(positions, dtype=float)[:, :2]
    discs = segment_distances(centres, points) - reach
    cells = _cells(spec)
    if cells is None:
        return discs
    to_cells = path_cell_distances(cells, points) - spec.vehicle.radius_m
    return np.vstack((to_cells[None], discs))


def collision_count(clearances: np.ndarray) -> int:
    """Contacts: per obstacle (a map's cells: one), the number of maximal runs of consecutive
    segments whose clearance is < 0, summed over obstacles (grazing two discs at once is two)."""
    colliding = np.asarray(clearances) < 0
    starts = colliding[:, 1:] & ~colliding[:, :-1]
    return int(np.sum(colliding[:, :1]) + np.sum(starts))


def sample_clearances(spec: RunSpec, positions: np.ndarray) -> np.ndarray:
    """Body clearance of each sample k = 0..K to the nearest judged obstacle (inf without any)."""
    centres, reach = _discs(spec)
    points = np.asarray(positions, dtype=float)[:, :2]
    clearance = np.full(len(points), math.inf)
    if len(centres):
        gaps = np.hypot(points[:, 0] - centres[:, :1], points[:, 1] - centres[:, 1:2]) - reach
        clearance = np.min(gaps, axis=0)
    cells = _cells(spec)
    if cells is not None:
        clearance = np.minimum(clearance, point_cell_distances(cells, points) - spec.vehicle.radius_m)
    return clearance


def safety_time_share(spec: RunSpec, positions: np.ndarray) -> float:
    """MRPB's safety metric: the share of samples k = 0..K whose body clearance to the nearest
    judged obstacle is below the safety distance (the scenario's safety_margin_m); 0 without
    obstacles."""
    if not spec.obstacles and _cells(spec) is None:
        return 0.0
    return float(np.mean(sample_clearances(spec, positions) < spec.safety_margin_m))


# BARN's optimal time is its reference path's length at this speed [m/s] (the-barn-challenge
# run.py: optimal_time = path_length / 2), whatever the robot: the score is the Jackal's.
BARN_SPEED_MPS = 2.0
# What BARN's optimal time is measured on: our exact L*, but on a world imported from BARN its
# own reference path (its start, the path file's points, its goal: WorldInfo.reference_path_m).
BARN_REFERENCE = "shortest_path"
BARN_OWN_REFERENCE = "barn_path_file"


def barn_reference(spec: RunSpec, shortest_m: float) -> tuple[float, str]:
    """The path length barn_score's t* is measured on, and which path it is."""
    own = getattr(getattr(spec, "world", None), "reference_path_m", None)
    if own is not None:
        return float(own), BARN_OWN_REFERENCE
    return shortest_m, BARN_REFERENCE


def barn_score(success: bool, time_s: float, path_length_m: float) -> float:
    """BARN's navigation metric (the-barn-challenge run.py): success x t* / clip(t, 2 t*, 8 t*),
    t* = path_length / 2; NaN if t* is not > 0 (or not known)."""
    optimal_time_s = path_length_m / BARN_SPEED_MPS
    if not optimal_time_s > 0:
        return math.nan
    if not success:
        return 0.0
    return optimal_time_s / float(np.clip(time_s, 2 * optimal_time_s, 8 * optimal_time_s))


def time_efficiency(reached: bool, time_s: float, shortest_m: float, v_max_mps: float) -> float:
    """(L* / v_max) / time to goal: the least time the robot needs over the time it took, no clip
    (NaN if the goal was not reached or L* is not known)."""
    if not reached or not time_s > 0 or not math.isfinite(shortest_m):
        return math.nan
    return shortest_m / v_max_mps / time_s


def distance_to_cells(spec: RunSpec, positions: np.ndarray) -> float:
    """On a map world: the least distance from the driven path (segments included) to its
    occupied cells, exact to the cells' boundary (the judged min_obstacle_distance_m)."""
    cells = _cells(spec)
    assert cells is not None
    return float(np.min(path_cell_distances(cells, np.asarray(positions, dtype=float))))


def navigation_metrics(
    spec: RunSpec, trajectory: Trajectory, min_clearance_m: float
) -> dict[str, float | str]:
    """Every navigation metric of one run (docs/metrics.md)."""
    # A bag's commands may be anything (bag-metrics): an overflow gives inf, not a warning.
    with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
        return _navigation_metrics(spec, trajectory, min_clearance_m)


def _navigation_metrics(
    spec: RunSpec, trajectory: Trajectory, min_clearance_m: float
) -> dict[str, float | str]:
    positions = np.asarray(trajectory.true_states, dtype=float)
    applied = np.asarray(trajectory.applied, dtype=float).reshape(-1, 2)
    dt, length = spec.dt_s, path_length(positions)
    shortest, missing = _shortest(spec)
    success = bool(trajectory.reached) and min_clearance_m >= 0
    travel_time = len(applied) * dt
    known = math.isfinite(shortest)
    barn_length, barn_path = barn_reference(spec, shortest)
    return {
        "path_length_m": length,
        "shortest_path_m": shortest,
        "shortest_path_reason": missing,
        "path_length_ratio": length / shortest if known and shortest > 0 else math.nan,
        "spl": float(success) * shortest / max(length, shortest)
        if known and max(length, shortest) > 0
        else math.nan,
        "integrated_linear_jerk": integrated_jerk(applied[:, 0], dt),
        "integrated_angular_jerk": integrated_jerk(applied[:, 1], dt),
        "mean_curvature_radpm": mean_curvature(positions, length),
        "control_effort": control_effort(applied, dt),
        "safety_time_share": safety_time_share(spec, positions),
        "collision_count": collision_count(segment_clearances(spec, positions)),
        "collision_geometry": judged_by(spec),
        "barn_score": barn_score(success, travel_time, barn_length),
        "barn_reference": barn_path,
        "time_efficiency": time_efficiency(
            bool(trajectory.reached), travel_time, shortest, spec.vehicle.v_max_mps
        ),
    }
