"""The navigation metrics (sim/navigation.py) on hand-computed trajectories."""

import math
from types import SimpleNamespace

import numpy as np
import pytest

from seater_bench import expand, parse_scenario
from seater_bench.control.guesses import keep_outs
from seater_bench.control.obstacle_slots import ObstacleSlots
from seater_bench.scenario.loading import load_scenario
from seater_bench.scenario.metric_registry import BY_NAME
from seater_bench.scenario.spec import first_run_spec
from seater_bench.sim.metrics import compute_metrics
from seater_bench.sim.navigation import (
    barn_score,
    navigation_metrics,
    shortest_path_length,
    shortest_path_reason,
)
from seater_bench.sim.trajectory import Trajectory
from tests.helpers import CONFIGS, MINIMAL_YAML, map_yaml

# Straight along x from (0, 0) to the target (1.5, 0) in five steps of 0.3 m (dt 0.5 s).
STRAIGHT = [(0.3 * k, 0.0) for k in range(6)]


def spec(obstacles=(), extra=""):
    text = MINIMAL_YAML + extra
    if obstacles:
        text += "safety_margin_m: 0.05\nobstacles:\n" + "".join(
            f"  - {{x: {x}, y: {y}, diameter_m: {d}}}\n" for x, y, d in obstacles
        )
    return expand(parse_scenario(text))[0]


def trajectory(positions, applied=None, headings=None, reached=True, dt=0.5):
    positions = np.asarray(positions, dtype=float)
    headings = np.zeros(len(positions)) if headings is None else np.asarray(headings, dtype=float)
    states = np.column_stack([positions, headings])
    steps = len(positions) - 1
    applied = np.full((steps, 2), (0.6, 0.0)) if applied is None else np.asarray(applied, dtype=float)
    return Trajectory(
        dt_s=dt,
        true_states=states,
        measured_states=states.copy(),
        commanded=applied.copy(),
        applied=applied,
        solve_times=np.full(len(applied), 1e-3),
        iterations=np.ones(len(applied), dtype=int),
        solver_success=np.ones(len(applied), dtype=bool),
        reached=reached,
    )


def metrics_of(run_spec, traj):
    return compute_metrics(run_spec, traj, wall_time_s=0.1, build_time_s=0.0)


def test_a_straight_run_to_the_goal_has_the_shortest_path_and_barns_score_of_its_time():
    m = metrics_of(spec(), trajectory(STRAIGHT))
    assert m["path_length_m"] == pytest.approx(1.5)
    assert m["shortest_path_m"] == pytest.approx(1.5) and m["shortest_path_reason"] == ""
    assert m["path_length_ratio"] == pytest.approx(1.0)
    assert m["spl"] == pytest.approx(1.0)
    # BARN: t* = 1.5 m / 2 m/s = 0.75 s; t = 5 x 0.5 = 2.5 s lies within [2 t*, 8 t*]: t* / t.
    assert m["time_to_goal_s"] == pytest.approx(2.5)
    assert m["barn_score"] == pytest.approx(0.75 / 2.5) and m["barn_reference"] == "shortest_path"
    # At v_max all the way: L* / v_max = 2.5 s, the time it took.
    assert m["time_efficiency"] == pytest.approx(1.0)
    assert m["collision_count"] == 0 and m["safety_time_share"] == 0.0
    assert m["collision_geometry"] == "discs"
    assert m["integrated_linear_jerk"] == 0.0 and m["integrated_angular_jerk"] == 0.0
    assert m["mean_curvature_radpm"] == 0.0
    assert m["control_effort"] == pytest.approx(5 * 0.36 * 0.5)


def test_barns_score_saturates_below_twice_its_optimal_time_and_bottoms_out_at_eight_times():
    # A 2 m/s robot (BARN's Jackal) at full speed: t = 2 x 0.5 = 1 s <= 2 t* = 1.5 s, so BARN
    # clips t up to 2 t*: 0.5, the most any run can score; time_efficiency, not clipped: 0.75.
    fast = spec(extra="vehicle: {v_min_mps: -2.0, v_max_mps: 2.0}\n")
    quick = navigation_metrics(fast, trajectory([(0, 0), (0.75, 0), (1.5, 0)]), math.inf)
    assert quick["barn_score"] == pytest.approx(0.5)
    assert quick["time_efficiency"] == pytest.approx((1.5 / 2.0) / 1.0)
    # 50 steps of 0.5 s = 25 s, over 8 t* = 6 s: clipped down to 8 t*, 1/8 however slow.
    slow = navigation_metrics(spec(), trajectory(STRAIGHT, applied=np.zeros((50, 2))), math.inf)
    assert slow["barn_score"] == pytest.approx(1 / 8)
    assert slow["time_efficiency"] == pytest.approx((1.5 / 0.6) / 25.0)
    # A failure: 0, whatever the time; time_efficiency needs the goal reached.
    failed = navigation_metrics(spec(), trajectory(STRAIGHT, reached=False), math.inf)
    assert failed["barn_score"] == 0.0 and math.isnan(failed["time_efficiency"])
    # The formula itself, from BARN's run.py: success x t* / clip(t, 2 t*, 8 t*), t* = L / 2.
    assert barn_score(True, 3.0, 1.5) == pytest.approx(0.75 / 3.0)
    assert barn_score(True, 1.0, 1.5) == 0.5 and barn_score(True, 60.0, 1.5) == 0.125
    assert barn_score(False, 3.0, 1.5) == 0.0 and math.isnan(barn_score(True, 3.0, math.nan))


def test_a_detour_scores_its_length_and_a_slow_run_barns_lower_bound():
    # (0,0) -> (0.75, 1) -> (1.5, 0): two segments of 1.25 m; 50 steps of 0.5 s = 25 s, above
    # 8 t* = 6 s (t* = 1.5 / 2), where BARN stops lowering the score.
    positions = [(0, 0), (0.75, 1.0), (1.5, 0)]
    m = navigation_metrics(spec(), trajectory(positions, applied=np.zeros((50, 2))), min_clearance_m=math.inf)
    assert m["path_length_m"] == pytest.approx(2.5)
    assert m["path_length_ratio"] == pytest.approx(2.5 / 1.5)
    assert m["spl"] == pytest.approx(1.5 / 2.5)
    assert m["barn_score"] == pytest.approx(0.75 / 6.0)  # t* / (8 t*)
    within = navigation_metrics(spec(), trajectory(positions, applied=np.zeros((8, 2))), math.inf)
    assert within["barn_score"] == pytest.approx(0.75 / 4.0)  # 4 s: t* / t


def test_a_failed_run_scores_zero_but_keeps_its_path_metrics():
    m = metrics_of(spec(), trajectory(STRAIGHT[:3], reached=False))
    assert m["spl"] == 0.0 and m["barn_score"] == 0.0
    assert m["path_length_m"] == pytest.approx(0.6)


def test_jerk_is_the_integral_of_the_squared_second_difference_of_the_rates():
    # v = 0, 1, 1, 0 -> a = 2, 0, -2 -> j = -4, -4 -> (16 + 16) x 0.5 = 16.
    # omega = 0, 0, 1, 1 -> a = 0, 2, 0 -> j = 4, -4 -> 16 as well; effort = (0 + 1 + 2 + 1) x 0.5.
    applied = [(0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0)]
    m = metrics_of(spec(), trajectory(STRAIGHT[:5], applied=applied))
    assert m["integrated_linear_jerk"] == pytest.approx(16.0)
    assert m["integrated_angular_jerk"] == pytest.approx(16.0)
    assert m["control_effort"] == pytest.approx(2.0)


def test_fewer_than_three_steps_have_no_jerk():
    m = metrics_of(spec(), trajectory(STRAIGHT[:3], applied=[(0.0, 0.0), (1.0, 1.0)], reached=False))
    assert m["integrated_linear_jerk"] == 0.0 and m["integrated_angular_jerk"] == 0.0


def test_curvature_is_the_wrapped_heading_turned_per_metre():
    # Headings 3.0 -> -3.0 turn 2 pi - 6 (wrapped, not 6); then back: twice that over 2 m.
    m = metrics_of(spec(), trajectory([(0, 0), (1, 0), (2, 0)], headings=[3.0, -3.0, 3.0], reached=False))
    assert m["mean_curvature_radpm"] == pytest.approx(2 * (2 * math.pi - 6.0) / 2.0)
    standing = metrics_of(spec(), trajectory([(0, 0)], applied=np.zeros((0, 2)), reached=False))
    assert math.isnan(standing["mean_curvature_radpm"]) and standing["path_length_m"] == 0.0


def test_safety_share_counts_the_samples_nearer_than_the_margin():
    # Disc of radius 0.1 at (0.75, 0.255), robot radius 0.15: clearance at x = 0.6 and 0.9 is
    # hypot(0.15, 0.255) - 0.25 = 0.046 < 0.05 (2 of 6 samples); 0.005 at x = 0.75, no collision.
    m = metrics_of(spec([(0.75, 0.255, 0.2)]), trajectory(STRAIGHT))
    assert m["safety_time_share"] == pytest.approx(2 / 6)
    assert m["collision_count"] == 0 and m["min_clearance_m"] > 0


def test_each_contact_with_each_disc_counts_once_segments_included():
    # Straight through a disc at (0.75, 0) (segments 0.3-1.2 touch it: one contact) and a disc at
    # (0.45, 0.1) touched by segments 0-0.9 (one contact): 2.
    assert (
        metrics_of(spec([(0.75, 0.0, 0.2), (0.45, 0.1, 0.2)]), trajectory(STRAIGHT))["collision_count"] == 2
    )
    # Into the disc, out, away, and back in: two contacts with one disc.
    path = [(0, 0), (0.75, 0), (0.75, 1), (0.75, 2), (0.75, 0.1)]
    assert metrics_of(spec([(0.75, 0.0, 0.2)]), trajectory(path, reached=False))["collision_count"] == 2
    # Between two samples only (no sample is inside): still a contact.
    between = [(0.5, 0.0), (1.0, 0.0)]
    assert metrics_of(spec([(0.75, 0.0, 0.2)]), trajectory(between, reached=False))["collision_count"] == 1


def test_a_collision_with_an_obstacle_outside_the_controllers_k_is_still_counted():
    # K = 1: the controller sees the disc on its straight line (index 0), not the one off it
    # (index 1), which the driven detour runs through.
    run = spec([(0.75, 0.0, 0.2), (0.75, 0.4, 0.1)], extra="controller: {max_obstacles: 1}\n")
    seen = ObstacleSlots(keep_outs(run), 1)
    seen.choose(np.array(run.start), None, np.array(run.target), run.dt_s)
    assert list(seen.slots) == [0]
    m = metrics_of(run, trajectory([(0, 0), (0.75, 0.4), (1.5, 0)]))
    assert m["obstacle_1_clearance_m"] < 0 and m["min_clearance_m"] < 0
    assert m["collision_count"] == 1
    assert "collision" in m["fail_reasons"].split(";")
    assert m["spl"] == 0.0 and m["barn_score"] == 0.0


def test_the_shortest_path_goes_round_the_obstacles_grown_by_the_robot_and_its_margin():
    # One disc of radius 0.1 in the middle; grown by the robot (0.15) and the margin (0.05): 0.3.
    # Two tangents from start and goal, 0.75 m from its centre, and the arc between them.
    run = spec([(0.75, 0.0, 0.2)])
    grown = 0.1 + run.vehicle.radius_m + run.safety_margin_m
    tangent = math.sqrt(0.75**2 - grown**2)
    expected = 2 * tangent + grown * (math.pi - 2 * math.acos(grown / 0.75))
    assert shortest_path_length(run) == pytest.approx(expected, abs=1e-9)
    m = metrics_of(run, trajectory(STRAIGHT))
    assert m["shortest_path_m"] == pytest.approx(expected, abs=1e-9)
    # Driven straight through the disc: shorter than L* (it collided), never scored by the line.
    assert m["path_length_ratio"] == pytest.approx(1.5 / expected) and m["spl"] == 0.0
    # Without obstacles, the straight line; a waypoint run, the legs through every waypoint.
    assert shortest_path_length(spec()) == pytest.approx(1.5)
    waypoints = "waypoints:\n  - [1.0, 0.0, 0.0]\n  - [1.0, 2.0, 0.0]\n"
    text = MINIMAL_YAML.replace("targets:\n  - [1.5, 0.0, 0.0]\n", waypoints)
    assert shortest_path_length(expand(parse_scenario(text))[0]) == pytest.approx(3.0)
    # A run on a world: the world's own (recorded when the world was built).
    with_world = SimpleNamespace(world=SimpleNamespace(shortest_path_m=4.25))
    assert shortest_path_length(with_world) == 4.25


def test_the_paper_table_2_shortest_path_goes_round_all_three_obstacles():
    # configs/obstacles.yaml: grown by 0.15 + 0.05 to radius 0.3, the discs at (0.8, +-0.3) touch
    # at (0.8, 0): no way between them. Round the top one: from (0, 0) a tangent to its circle, the
    # arc over it, and a tangent down to (1.5, 0), which clears the disc at (1.0, 0).
    run = first_run_spec(load_scenario(CONFIGS / "obstacles.yaml"))
    top = np.array([0.8, 0.3])
    start, goal = np.zeros(2), np.array([1.5, 0.0])
    legs = [np.linalg.norm(point - top) for point in (start, goal)]
    tangents = sum(math.sqrt(leg**2 - 0.09) for leg in legs)
    between = math.acos(np.dot(start - top, goal - top) / (legs[0] * legs[1]))
    arc = 0.3 * (2 * math.pi - between - sum(math.acos(0.3 / leg) for leg in legs))
    assert shortest_path_length(run) == pytest.approx(tangents + arc, abs=1e-9)
    assert shortest_path_length(run) > 1.5 + 0.3  # the straight line goes through the cylinders


def test_no_shortest_path_is_nan_and_says_why():
    # The start within the margin of a disc (0.27 m from its centre, 0.3 grown): no path, and the
    # scores that need L* are NaN, not the straight line.
    run = spec([(0.27, 0.0, 0.2)])
    m = metrics_of(run, trajectory(STRAIGHT))
    assert (
        math.isnan(m["shortest_path_m"])
        and m["shortest_path_reason"] == "the start is inside an inflated obstacle"
    )
    for name in ("path_length_ratio", "spl", "barn_score", "time_efficiency"):
        assert math.isnan(m[name]), name
    assert m["path_length_m"] == pytest.approx(1.5)
    # A waypoint run says which leg has none.
    waypoints = "waypoints:\n  - [1.0, 0.0, 0.0]\n  - [1.0, 2.0, 0.0]\n"
    text = MINIMAL_YAML.replace("targets:\n  - [1.5, 0.0, 0.0]\n", waypoints)
    text += "safety_margin_m: 0.05\nobstacles:\n  - {x: 1.27, y: 2.0, diameter_m: 0.2}\n"
    assert (
        shortest_path_reason(expand(parse_scenario(text))[0])
        == "the goal is inside an inflated obstacle (leg 2, to waypoint 2)"
    )


def test_every_navigation_metric_is_registered_and_computed_for_every_run():
    m = metrics_of(spec([(0.75, 0.5, 0.2)]), trajectory(STRAIGHT))
    names = list(navigation_metrics(spec(), trajectory(STRAIGHT), 0.0))
    assert names and all(name in BY_NAME and name in m for name in names)
    # Right after the verdict: every metric before it keeps its place in the record (Nav2's
    # tracking metrics come after them).
    at = list(m).index("passed")
    assert list(m)[at : at + 2 + len(names)] == ["passed", "fail_reasons", *names]


# --- a map world: judged by its cells --------------------------------------------------------------


def map_world_spec(tmp_path):
    """A 2 x 2 m map of 0.05 m cells with one 0.4 m block of occupied cells (x, y in 0.8 .. 1.2),
    made into discs of 0.2 m blocks; start (0.2, 1.36) and goal (1.8, 1.36), robot radius 0.15."""
    pixels = np.full((40, 40), 254, dtype=np.uint8)
    pixels[40 - 24 : 40 - 16, 16:24] = 0  # image rows run down: rows 16..23 from the bottom
    (tmp_path / "block.pgm").write_bytes(b"P5\n40 40\n255\n" + pixels.tobytes())
    (tmp_path / "block.yaml").write_text(map_yaml("block.pgm", resolution=0.05))
    text = MINIMAL_YAML.replace("start: [0.0, 0.0, 0.0]", "start: [0.2, 1.36, 0.0]").replace(
        "[1.5, 0.0, 0.0]", "[1.8, 1.36, 0.0]"
    )
    text += "safety_margin_m: 0.05\nworld: {generator: map, map_file: block.yaml, disc_cell_m: 0.2}\n"
    (tmp_path / "map.yaml").write_text(text)
    return first_run_spec(load_scenario(tmp_path / "map.yaml"))


def test_on_a_map_world_the_cells_judge_not_the_discs(tmp_path):
    run = map_world_spec(tmp_path)
    assert run.world.cells is not None and len(run.obstacles) == 4  # the block's four 0.2 m discs
    # Along y = 1.36: 0.16 m above the block's top edge (y = 1.2), so 0.01 m of body clearance to
    # the cells; the discs circumscribe 0.2 m blocks and bulge 0.041 m above that edge: a collision
    # with them, none with the cells, which the verdict follows.
    along = [(0.2 + 0.2 * k, 1.36) for k in range(9)]
    m = metrics_of(run, trajectory(along))
    assert m["collision_geometry"] == "map_cells"
    assert m["min_clearance_m"] == pytest.approx(0.01, abs=1e-12)
    assert m["min_obstacle_distance_m"] == pytest.approx(0.16, abs=1e-12)
    assert min(m[f"obstacle_{j}_clearance_m"] for j in range(4)) < 0  # the discs' own numbers
    assert "collision" not in m["fail_reasons"].split(";") and m["collision_count"] == 0
    # Samples within the 0.05 m margin of the cells: those above the block (x = 0.8, 1.0, 1.2).
    assert m["safety_time_share"] == pytest.approx(3 / 9)
    # Dipping to y = 1.25 over the block: 0.05 m from its edge, 0.1 m into the robot's body.
    dip = [(0.2, 1.36), (0.6, 1.36), (1.0, 1.25), (1.4, 1.36), (1.8, 1.36)]
    m = metrics_of(run, trajectory(dip))
    assert m["min_clearance_m"] == pytest.approx(0.05 - 0.15, abs=1e-12)
    assert m["collision_count"] == 1 and "collision" in m["fail_reasons"].split(";")
    # L* goes over the block (the robot grown by 0.2 m does not fit along y = 1.36).
    assert m["shortest_path_m"] == run.world.shortest_path_m > 1.6


def test_on_a_map_world_with_moving_discs_the_cells_and_the_moving_discs_judge(tmp_path):
    run = map_world_spec(tmp_path)
    text = (
        (tmp_path / "map.yaml")
        .read_text()
        .replace("disc_cell_m: 0.2}", "disc_cell_m: 0.2, moving_discs: {count: 1, time_s: [50, 60]}}")
    )
    (tmp_path / "map.yaml").write_text(text)
    moving = first_run_spec(load_scenario(tmp_path / "map.yaml"))
    assert len(moving.obstacles) == len(run.obstacles) + 1  # the map's four discs, one crossing
    # The dip into the block's margin: one contact with the cells; the crossing disc comes by
    # long after the run (50 s on), so it adds none, and the map's own discs count for nothing.
    dip = [(0.2, 1.36), (0.6, 1.36), (1.0, 1.25), (1.4, 1.36), (1.8, 1.36)]
    m = metrics_of(moving, trajectory(dip))
    assert m["collision_geometry"] == "map_cells" and m["collision_count"] == 1
    assert m["min_clearance_m"] == pytest.approx(0.05 - 0.15, abs=1e-12)
    assert m["spacetime_collisions"] == 0 and m["safety_time_share"] >= 1 / 5
