"""Global-path guidance (`world.guidance`, docs/worlds.md#guidance): the guide waypoints and the
carrot on hand-made paths, and real closed loops through a corridor with one bend."""

import math
import textwrap

import numpy as np
import pytest

from seater_bench import parse_scenario
from seater_bench.errors import SeaterBenchError
from seater_bench.runs.record import world_columns
from seater_bench.scenario.guidance import PathCarrot, guide_waypoints, with_room
from seater_bench.scenario.shortest_path import disc_obstacles
from seater_bench.scenario.spec import first_run_spec
from seater_bench.scenario.world_config import DEFAULT_GUIDANCE
from seater_bench.sim.closed_loop import simulate

L_PATH = np.array([(0.0, 0.0), (3.0, 0.0), (3.0, 3.0)])
GOAL = (3.0, 3.0, 1.0)


def test_guide_waypoints_are_the_path_resampled_facing_the_way_it_arrives():
    waypoints = guide_waypoints(L_PATH, GOAL, 1.0)
    assert [w[:2] for w in waypoints] == [(1, 0), (2, 0), (3, 0), (3, 1), (3, 2), (3, 3)]
    assert [w[2] for w in waypoints[:-1]] == pytest.approx([0, 0, 0, math.pi / 2, math.pi / 2])
    assert waypoints[-1] == GOAL  # the goal keeps its own heading


def test_guide_waypoints_spacing_is_even_and_close_to_the_asked_one():
    waypoints = guide_waypoints(L_PATH, GOAL, 0.7)  # 6 m: 9 gaps of 0.667 m
    points = np.array([(0.0, 0.0)] + [w[:2] for w in waypoints])
    along = np.abs(np.diff(points, axis=0)).sum(axis=1)  # the legs are axis-aligned
    assert len(waypoints) == 9
    assert along == pytest.approx(np.full(9, 6 / 9), abs=1e-6)


def test_a_path_shorter_than_the_spacing_is_the_goal_alone():
    assert guide_waypoints(np.array([(0.0, 0.0), (0.2, 0.0)]), (0.2, 0.0, 0.0), 1.0) == ((0.2, 0.0, 0.0),)


def test_with_room_moves_the_path_off_the_keep_out_but_never_nearer_anything():
    # A path along y = 0 that touches a grown disc (centre (0, 0.5), radius 0.5) at the origin.
    obstacles = disc_obstacles(np.array([[0.0, 0.5, 0.3]]), 0.2)
    path = np.column_stack((np.linspace(-2.0, 2.0, 17), np.zeros(17)))
    roomy = with_room(path, obstacles, 0.1)
    gaps = np.hypot(roomy[:, 0], roomy[:, 1] - 0.5) - 0.5
    before = np.hypot(path[:, 0], path[:, 1] - 0.5) - 0.5
    assert gaps[8] == pytest.approx(0.1, abs=0.03) and (gaps >= np.minimum(before, 0.1) - 1e-12).all()
    assert (roomy[[0, -1]] == path[[0, -1]]).all()  # start and goal stay
    assert (roomy[np.abs(path[:, 0]) > 1.5] == path[np.abs(path[:, 0]) > 1.5]).all()  # room enough there
    # Between two grown discs 0.06 m apart (less than twice the room): the middle, 0.03 from each.
    pair = disc_obstacles(np.array([[0.0, 0.53, 0.3], [0.0, -0.53, 0.3]]), 0.2)
    squeezed = with_room(np.array([[-2.0, 0.0], [0.0, 0.02], [2.0, 0.0]]), pair, 0.1)
    assert squeezed[1] == pytest.approx([0.0, 0.0], abs=0.01)


def straight(length: float = 10.0) -> np.ndarray:
    return np.column_stack(
        (np.linspace(0.0, length, int(length / 0.25) + 1), np.zeros(int(length / 0.25) + 1))
    )


def test_the_carrot_is_the_lookahead_past_the_nearest_path_point():
    carrot = PathCarrot(straight(), (10.0, 0.0, 0.5), 1.0)
    assert carrot.target(np.array([2.1, 0.3, 0.0])) == pytest.approx([3.0, 0.0, 0.0])
    # round a corner: the lookahead is measured along the path, facing along its second leg
    carrot = PathCarrot(L_PATH, GOAL, 1.5)
    assert carrot.target(np.array([2.6, -0.2, 0.0])) == pytest.approx([3.0, 1.5, math.pi / 2])


def test_the_carrot_is_the_goal_once_the_goal_is_within_the_lookahead():
    carrot = PathCarrot(straight(), (10.0, 0.0, 0.5), 1.0)
    for x in (2.0, 4.0, 6.0, 8.0):  # progress is at most 2 lookaheads per step
        assert carrot.target(np.array([x, 0.0, 0.0])) == pytest.approx([x + 1.0, 0.0, 0.0])
    assert carrot.target(np.array([9.2, 0.0, 0.0])) == pytest.approx([10.0, 0.0, 0.5])


def test_the_carrot_never_goes_back_nor_jumps_to_a_later_stretch_across_a_wall():
    # A U: out along y = 0, back along y = 1 (a wall between them, say).
    path = np.array([(0.0, 0.0), (4.0, 0.0), (4.0, 1.0), (0.0, 1.0)])
    dense = np.array([path[0]])
    for a, b in zip(path[:-1], path[1:]):
        dense = np.vstack((dense, np.linspace(a, b, int(np.abs(b - a).sum() / 0.25) + 1)[1:]))
    carrot = PathCarrot(dense, (0.0, 1.0, math.pi), 1.0)
    # Nearer to the return leg (y = 1) than to the first: still the first leg's point.
    assert carrot.target(np.array([0.5, 0.9, 0.0])) == pytest.approx([1.5, 0.0, 0.0])
    carrot.target(np.array([2.0, 0.0, 0.0]))
    carrot.target(np.array([3.5, 0.0, 0.0]))
    # Pushed back to the start: progress is kept, the carrot stays ahead, round the U's bend.
    assert carrot.target(np.array([0.0, 0.0, 0.0])) == pytest.approx([4.0, 0.5, math.pi / 2])


CORRIDOR = textwrap.dedent(
    """\
    name: bend
    vehicle: {diameter_m: 0.3, v_min_mps: -0.6, v_max_mps: 0.6, omega_max_radps: 0.7853981633974483}
    controller:
      Q: [1.0, 5.0, 0.1]
      R: [0.5, 0.05]
      solver: sqp_gn
      qp_solver: daqp
      jit: true
      warm_start: true
      warm_start_duals: true
      max_obstacles: 8
    safety_margin_m: 0.05
    noise: {control_rel: 0.1, localisation_sigma_m: 0.02, seeds: 1}
    thresholds: {position_error_m: 0.4, rotation_error_rad: 0.4}
    world: {generator: corridor, seed: SEED, width_m: 1.0, length_m: 8.0, bends: 1, GUIDANCE}
    grid: {dt_s: [0.5], horizon: [20]}
    stop: {max_time_s: 60.0}
    """
)


def corridor_run(guidance: str | None):
    text = CORRIDOR.replace("SEED", "0").replace(
        ", GUIDANCE", "" if guidance is None else f", guidance: {guidance}"
    )
    return simulate(first_run_spec(parse_scenario(text, "bend.yaml")))


@pytest.mark.slow
def test_a_corridor_with_one_bend_is_passed_with_the_default_guidance_not_without():
    guided, alone = corridor_run(None), corridor_run("none")
    assert guided.spec.world.guidance == DEFAULT_GUIDANCE != "none"
    assert guided.metrics["passed"], guided.metrics["fail_reasons"]
    assert not alone.metrics["passed"]
    assert "not_reached" in alone.metrics["fail_reasons"]


@pytest.mark.slow
def test_path_guidance_passes_the_corridor_on_the_compiled_controller():
    run = corridor_run("path")
    assert run.spec.world.lookahead_m == 0.6 and not run.spec.waypoints
    assert run.metrics["passed"], run.metrics["fail_reasons"]


def test_guide_waypoints_become_the_run_waypoints_and_the_table_names_the_guidance():
    spec = first_run_spec(
        parse_scenario(CORRIDOR.replace("SEED", "0").replace("GUIDANCE", "guidance: waypoints"), "b.yaml")
    )
    assert spec.waypoints[-1] == spec.target
    assert math.dist(spec.waypoints[0][:2], spec.start[:2]) == pytest.approx(0.5, abs=0.05)
    assert world_columns(spec.world.model_dump())["world_guidance"] == "waypoints"
    unguided = first_run_spec(
        parse_scenario(CORRIDOR.replace("SEED", "0").replace("GUIDANCE", "guidance: none"), "b.yaml")
    )
    assert unguided.waypoints == () and unguided.run_id != spec.run_id


def test_guidance_and_the_scenarios_own_waypoints_are_refused():
    text = (
        "name: w\ngrid: {dt_s: [0.5], horizon: [20]}\n"
        "world: {generator: random_discs, count: 3, guidance: waypoints}\n"
        "waypoints: [[2, 2, 0], [5, 5, 0]]\n"
    )
    with pytest.raises(SeaterBenchError, match="leave out waypoints or set world.guidance: none") as error:
        parse_scenario(text, "w.yaml")
    assert "\n" not in str(error.value)
