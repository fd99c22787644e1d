"""Moving obstacles: the scenario keys, the tracks, the sweep axes, prediction, and
that static scenes are unchanged."""

import math

import numpy as np
import pandas as pd
import pytest
from hypothesis import given
from hypothesis import strategies as st
from typer.testing import CliRunner

from seater_bench import SeaterBenchError, expand, load_scenario, parse_scenario
from seater_bench.cli import app
from seater_bench.control.prediction import ObstaclePredictor
from seater_bench.control.protocol import StepProblem
from seater_bench.scenario.metric_registry import TIMING_METRICS
from seater_bench.scenario.schema import Obstacle
from seater_bench.scenario.spec import count_runs, first_run_spec
from seater_bench.scenario.tracks import position, positions
from seater_bench.sim.closed_loop import simulate
from tests.helpers import (
    CONFIGS,
    MINIMAL_YAML,
    ROOT,
    copy_pieces,
    fuzz_settings,
    moving_run_equals_inprocess,
    one_error_line,
    write,
)

runner = CliRunner()


def test_tracks_of_velocity_and_path_obstacles():
    walker = Obstacle(x=1.0, y=2.0, diameter_m=0.5, velocity=(0.5, -1.0))
    np.testing.assert_allclose(position(walker, np.array([0.0, 2.0])), [[1.0, 2.0], [2.0, 0.0]])
    path = [(1.0, 1.0, 0.0), (2.0, 1.0, 1.0)]
    t = np.array([0.0, 0.5, 1.5, 2.0, 3.0, 3.5])
    hold = Obstacle(x=0.0, y=0.0, diameter_m=0.2, path=path)
    np.testing.assert_allclose(position(hold, t), [[0, 0], [0.5, 0], [1, 0.5], [1, 1], [1, 1], [1, 1]])
    loop = hold.model_copy(update={"at_end": "loop"})
    np.testing.assert_allclose(position(loop, t)[4:], [[1, 0], [1, 0.5]])  # t 3 = 1 s into lap 2
    bounce = hold.model_copy(update={"at_end": "bounce"})
    np.testing.assert_allclose(position(bounce, t)[4:], [[1, 0], [0.5, 0]])  # on its way back to (0, 0)
    assert position(bounce, np.zeros((3, 4))).shape == (3, 4, 2)


def test_a_static_obstacle_serialises_as_before_so_ids_stay():
    assert Obstacle(x=0.8, y=0.3, diameter_m=0.2).model_dump_json() == '{"x":0.8,"y":0.3,"diameter_m":0.2}'
    committed = pd.read_csv(ROOT / "results/obstacles/runs.csv")
    assert {s.run_id for s in expand(load_scenario(CONFIGS / "obstacles.yaml"))} <= set(committed.run_id)


def test_static_results_are_unchanged():
    # One committed Table 2 run (dt 0.5, N 20) simulated again: every deterministic metric equal.
    committed = pd.read_csv(ROOT / "results/obstacles/runs.csv").set_index("run_id")
    spec = next(
        s for s in expand(load_scenario(CONFIGS / "obstacles.yaml")) if (s.dt_s, s.horizon) == (0.5, 20)
    )
    metrics, row = simulate(spec).metrics, committed.loc[spec.run_id]
    assert "spacetime_collisions" not in metrics  # the moving-obstacle metrics only where they mean something
    for name, value in metrics.items():
        if name in TIMING_METRICS or name in ("passed", "fail_reasons") or name not in row.index:
            continue
        missing = value == "" or (isinstance(value, float) and math.isnan(value))  # CSV: empty
        assert (missing and pd.isna(row[name])) or value == row[name], name


def test_speed_and_prediction_are_sweep_axes():
    scenario = load_scenario(CONFIGS / "moving.yaml")
    specs = expand(scenario)
    assert len(specs) == count_runs(scenario) == 4 * 3 * 3 * 2
    seen = {(round(math.hypot(*s.obstacles[0].velocity), 9), s.controller.obstacle_prediction) for s in specs}
    assert seen == {(v, m) for v in (0.2, 0.4, 0.6) for m in ("static", "constant_velocity", "oracle")}
    assert len({s.run_id for s in specs}) == len(specs)


def test_constant_velocity_predicts_a_straight_walker_exactly_without_noise():
    text = MINIMAL_YAML + "obstacles: [{x: 1.0, y: -1.0, diameter_m: 0.2, velocity: [0.0, 0.5]}]\n"
    spec = first_run_spec(parse_scenario(text))  # N 10, dt 0.5, no localisation noise
    predictor = ObstaclePredictor(spec)
    first, second = predictor.parameters(), predictor.parameters()
    np.testing.assert_allclose(first[0, 3:].reshape(-1, 2), [[1.0, -1.0]] * 10)  # no velocity seen yet
    stages = np.arange(1, 11) * 0.5
    np.testing.assert_allclose(second[0, 3:].reshape(-1, 2)[:, 1], -0.75 + 0.5 * stages)
    assert second[0, 2] == pytest.approx(0.15 + 0.1)  # keep-out radius: robot + obstacle


def _crossing_run(mode: str) -> dict:
    scenario = load_scenario(CONFIGS / "moving.yaml")
    spec = next(
        s
        for s in expand(scenario)
        if (s.dt_s, s.horizon, s.seed) == (0.5, 20, 0)
        and math.isclose(s.obstacles[0].velocity[1], 0.4)
        and s.controller.obstacle_prediction == mode
    )
    return simulate(spec).metrics


def test_oracle_prediction_avoids_the_crossing_pedestrian_that_static_mode_hits():
    static, oracle = _crossing_run("static"), _crossing_run("oracle")
    assert static["spacetime_collisions"] >= 1 and "collision" in static["fail_reasons"]
    assert static["min_clearance_m"] == static["spacetime_clearance_min_m"] < 0
    assert oracle["spacetime_collisions"] == 0 and oracle["spacetime_clearance_min_m"] > 0
    assert oracle["reached"]


def _bad(tmp_path, name: str, obstacle: str) -> str:
    path = write(tmp_path, name, MINIMAL_YAML + f"obstacles:\n  - {obstacle}\n")
    result = runner.invoke(app, ["validate", str(path)])
    assert result.exit_code == 2, result.output
    lines = [line for line in result.stderr.splitlines() if line.strip()]
    assert (
        len(lines) == 1
        and lines[0].startswith(f"error: {path}:9: obstacles[0]")
        and "Traceback" not in result.output
    )
    return lines[0]


def test_cli_refuses_path_times_that_do_not_increase(tmp_path):
    line = _bad(tmp_path, "times.yaml", "{x: 1, y: 1, diameter_m: 0.2, path: [[1, 2, 2], [1, 3, 3]]}")
    assert "increase" in line


def test_cli_refuses_a_non_finite_velocity(tmp_path):
    line = _bad(tmp_path, "velocity.yaml", "{x: 1, y: 1, diameter_m: 0.2, velocity: [.nan, 0]}")
    assert "velocity" in line


def test_cli_refuses_an_obstacle_that_starts_on_the_robot(tmp_path):
    line = _bad(tmp_path, "on_robot.yaml", "{x: 0.1, y: 0, diameter_m: 0.2, velocity: [0, 1]}")
    assert "overlaps the vehicle at start" in line


number = st.one_of(st.floats(allow_nan=True, allow_infinity=True, width=32), st.integers(-5, 5))


@fuzz_settings(60)
@given(
    velocity=st.one_of(st.none(), st.lists(number, min_size=1, max_size=3)),
    path=st.one_of(st.none(), st.lists(st.lists(number, min_size=3, max_size=3), min_size=0, max_size=4)),
    at_end=st.sampled_from(["hold", "loop", "bounce", "spin"]),
)
def test_any_motion_input_is_accepted_with_a_finite_track_or_refused_in_one_line(velocity, path, at_end):
    obstacle = {"x": 3.0, "y": 3.0, "diameter_m": 0.2, "at_end": at_end}
    obstacle |= {k: v for k, v in (("velocity", velocity), ("path", path)) if v is not None}
    text = (
        MINIMAL_YAML
        + "obstacles:\n  - "
        + str(obstacle).replace("'", '"').replace("nan", ".nan").replace("inf", ".inf")
        + "\n"
    )
    try:
        scenario = parse_scenario(text)
    except SeaterBenchError as error:
        assert "\n" not in str(error) and "obstacles[0]" in str(error)
        return
    moving = scenario.obstacles[0]
    track = position(moving, np.linspace(0.0, 30.0, 61))
    assert np.all(np.isfinite(track))
    assert tuple(track[0]) == (3.0, 3.0)
    for t, x, y in moving.path or []:
        if moving.at_end == "hold":
            np.testing.assert_allclose(position(moving, t), (x, y), atol=1e-9)


@fuzz_settings(60)
@given(data=st.lists(st.floats(allow_nan=True, allow_infinity=True), max_size=13))
def test_any_obstacles_message_off_the_graph_gives_finite_centres_or_is_ignored(data):
    """The `obstacles` topic is input from the graph (ROS 1 and ROS 2 controller nodes): any
    data gives its centres, all finite, or None (ignored), never an exception."""
    from seater_bench.ros.obstacles import centres_data, parse_centres

    parsed = parse_centres(data)
    if parsed is None:
        assert not data or (len(data) - 1) % 3 or not np.all(np.isfinite(data))
        return
    t, centres = parsed
    assert t == data[0] and centres.shape == ((len(data) - 1) // 3, 2) and np.all(np.isfinite(centres))
    spec = first_run_spec(
        parse_scenario(
            MINIMAL_YAML + "obstacles: [{x: 1.0, y: 2.0, diameter_m: 0.2, velocity: [0.5, 0.0]}]\n"
        )
    )
    assert parse_centres(centres_data(spec, 2.0))[1].tolist() == [[2.0, 2.0]]  # x + v t


def test_table_and_report_section_of_a_moving_sweep(tmp_path):
    from seater_bench.report.moving import GIF_NAME, markdown, moving_html, moving_table

    runs = pd.DataFrame(
        {
            "status": ["ok"] * 4,
            "dt_s": [0.5] * 4,
            "horizon": [20] * 4,
            "obstacle_speed_max_mps": [0.4] * 4,
            "obstacle_prediction": ["static", "static", "oracle", "constant_velocity"],
            "passed": [False, True, True, True],
            "spacetime_collisions": [2, 0, 0, 0],
        }
    )
    table = moving_table(runs)
    assert table.to_dict("records") == [
        {
            "dt_s": 0.5,
            "N": 20,
            "speed_mps": 0.4,
            "static": "1/2 (2)",
            "constant_velocity": "1/1 (0)",
            "oracle": "1/1 (0)",
        }
    ]
    assert markdown(table).splitlines()[2] == "| 0.5 | 20 | 0.4 | 1/2 (2) | 1/1 (0) | 1/1 (0) |"
    assert moving_html(tmp_path) == ""
    (tmp_path / GIF_NAME).write_bytes(b"GIF89a")
    assert 'src="data:image/gif;base64,R0lGODlh"' in moving_html(tmp_path)


@pytest.mark.ros
def test_lockstep_over_ros_with_moving_obstacles_equals_the_inprocess_run(tmp_path):
    from seater_bench.ros import env

    if env.missing():
        pytest.skip(env.missing())
    moving_run_equals_inprocess(tmp_path, "ros")


@pytest.mark.parametrize(
    ("transport", "mode", "refused"),
    [
        ("ros2", "realtime", True),
        ("ros", "realtime", True),
        ("ros2", "lockstep", False),
        ("ros", "lockstep", False),
        ("inprocess", "realtime", False),
    ],
)
def test_moving_obstacles_over_ros_in_realtime_are_refused_in_one_line(tmp_path, transport, mode, refused):
    """Their motion runs on sim time; a realtime ROS graph (1 or 2) stamps wall-clock time."""
    copy_pieces(tmp_path)
    text = (CONFIGS / "moving.yaml").read_text()
    config = write(
        tmp_path, "moving.yaml", text + f"transport: {transport}\nros: {{mode: {mode}, watchdog_s: 1.0}}\n"
    )
    result = CliRunner().invoke(app, ["validate", str(config)])
    if refused:
        expected = f"moving obstacles over transport {transport} need ros.mode lockstep"
        one_error_line(result, "moving.yaml", expected)
    else:
        assert result.exit_code == 0, result.output


def test_crossing_discs_of_a_world_cross_the_start_goal_line_at_their_speed():
    from seater_bench.scenario.crossing_discs import crossing_discs
    from seater_bench.scenario.world_config import MovingDiscs

    config = MovingDiscs(count=5, speed_mps=(0.2, 0.6), diameter_m=0.4, time_s=(2.0, 10.0))
    discs = crossing_discs(config, 0, 3, (0.0, 0.0, 0.0), (6.0, 0.0, 0.0), 0.25)
    assert discs == crossing_discs(config, 0, 3, (0.0, 0.0, 0.0), (6.0, 0.0, 0.0), 0.25)  # seeded
    assert discs != crossing_discs(config, 0, 4, (0.0, 0.0, 0.0), (6.0, 0.0, 0.0), 0.25)  # per world
    for disc in discs:
        obstacle = Obstacle(**disc)
        assert 0.2 <= math.hypot(*obstacle.velocity) <= 0.6
        assert math.hypot(obstacle.x, obstacle.y) >= 0.25 + 0.2
        # It crosses y = 0 (the line) between 20 % and 80 % of the way, within the time range.
        crossing = -obstacle.y / obstacle.velocity[1]
        assert 2.0 - 1e-9 <= crossing <= 10.0 + 1e-9
        assert 1.2 - 1e-9 <= position(obstacle, crossing)[0] <= 4.8 + 1e-9


def test_a_world_with_moving_discs_gives_runs_with_them():
    specs = expand(load_scenario(f"{CONFIGS}/moving.yaml:dynabarn"))
    assert all(sum(o.velocity is not None for o in s.obstacles) == 3 for s in specs)
    assert {s.controller.obstacle_prediction for s in specs} == {"static", "constant_velocity", "oracle"}


@pytest.mark.parametrize("transcription", ["single_shooting", "multiple_shooting"])
def test_every_transcription_keeps_out_of_the_predicted_centre_of_each_stage(transcription):
    from seater_bench.control.factory import build_controller
    from seater_bench.control.ocp import Structure

    text = MINIMAL_YAML + (
        f"controller: {{transcription: {transcription}}}\n"
        "obstacles: [{x: 5.0, y: 5.0, diameter_m: 0.2, velocity: [0.0, 0.1]}]\n"
    )
    spec = first_run_spec(parse_scenario(text))
    structure = Structure.of(spec)
    assert structure.moving and structure.obstacle_width == 3 + 2 * spec.horizon
    controller = build_controller(structure)
    measured, target = np.zeros(3), np.array(spec.target)
    far = np.array([[5.0, 5.0, 0.3, *([5.0, 5.0] * spec.horizon)]])
    straight = controller.solve(StepProblem(measured, target, far, spec.vehicle, None))
    # The obstacle is far away now, but predicted on the straight line at every stage from 3 on:
    # only a per-stage keep-out turns the plan off the line.
    ahead = far.copy()
    ahead[0, 3 + 4 :] = np.tile([0.9, 0.05], spec.horizon - 2)  # a little off: no tie
    detour = controller.solve(StepProblem(measured, target, ahead, spec.vehicle, None))
    assert straight.success and detour.success
    assert np.abs(straight.controls[:, 1]).max() < 1e-3 < np.abs(detour.controls[:, 1]).max()


def test_cli_refuses_a_speed_axis_without_a_moving_obstacle(tmp_path):
    text = MINIMAL_YAML.replace("  horizon: [10]\n", "  horizon: [10]\n  obstacle_speed_mps: [0.2]\n")
    path = write(tmp_path, "speed.yaml", text + "obstacles: [{x: 1, y: 1, diameter_m: 0.2}]\n")
    result = runner.invoke(app, ["validate", str(path)])
    lines = [line for line in result.stderr.splitlines() if line.strip()]
    assert result.exit_code == 2 and len(lines) == 1
    assert lines[0].startswith(f"error: {path}:5: grid.obstacle_speed_mps: expected a moving obstacle")


def _wait_for_subscriber(master_uri: str, topic: str, within_s: float = 30.0) -> None:
    import time

    import rosgraph

    master, name = rosgraph.Master("/seater_test", master_uri=master_uri), "/" + topic.lstrip("/")
    deadline = time.monotonic() + within_s
    while not any(subscribed == name for subscribed, _ in master.getSystemState()[1]):
        assert time.monotonic() < deadline, f"nothing subscribed to {name} within {within_s:g} s"
        time.sleep(0.05)


@pytest.mark.ros
def test_a_ros_run_publishes_the_obstacles_as_markers_at_their_centres(tmp_path):
    """On a real rosmaster: the sim's MarkerArray has one CYLINDER per obstacle, each at the
    obstacle's true centre at the markers' stamp, diameter_m wide, in the odometry's frame."""
    import subprocess

    from seater_bench.ros import env
    from seater_bench.ros.obstacles import MARKERS_TOPIC
    from seater_bench.ros.protocol import RECORDED
    from seater_bench.ros.run import node_command

    if env.missing():
        pytest.skip(env.missing())
    import rosbag

    text = (CONFIGS / "moving.yaml").read_text()
    text = text.replace(
        "  - {x: 2.0, y: -1.6,", "  - {x: 3.0, y: 1.0, diameter_m: 0.3}\n  - {x: 2.0, y: -1.6,"
    )
    text = text.replace("seeds: 2", "seeds: 1") + "transport: ros\n"
    spec = next(
        s for s in expand(parse_scenario(text, base_dir=CONFIGS)) if s.dt_s == 0.5 and s.horizon == 10
    )
    path, bag = tmp_path / "spec.json", tmp_path / "markers.bag"
    path.write_text(spec.model_dump_json())
    with env.private_master() as master:
        started = []
        try:
            for command in (
                ["rosbag", "record", "--quiet", "-O", str(bag), MARKERS_TOPIC, *RECORDED],
                node_command("controller", path, peers=2),
                node_command("sim", path, peers=2),
            ):
                started.append(subprocess.Popen(command, env=master.env, start_new_session=True))
                if len(started) == 1:  # a lockstep run lasts a second: rosbag subscribes first
                    _wait_for_subscriber(master.env["ROS_MASTER_URI"], MARKERS_TOPIC)
            assert started[2].wait(120) == 0
        finally:
            for process in reversed(started[1:]):
                env.stop_process(process)
            env.stop_recorder(started[0], bag)
    with rosbag.Bag(str(bag)) as recorded:
        arrays = [message for _topic, message, _t in recorded.read_messages(topics=[MARKERS_TOPIC])]
    assert len(arrays) > 5  # one per period: the crossing disc moves
    for array in arrays:
        t = array.markers[0].header.stamp.to_sec()
        centres = positions(spec.obstacles, np.array([t]))[:, 0]
        assert [m.id for m in array.markers] == [0, 1]
        for marker, obstacle, (x, y) in zip(array.markers, spec.obstacles, centres):
            assert (marker.type, marker.header.frame_id) == (marker.CYLINDER, "odom")
            assert (marker.pose.position.x, marker.pose.position.y) == pytest.approx((x, y), abs=1e-9)
            assert marker.scale.x == marker.scale.y == obstacle.diameter_m
    assert {round(a.markers[1].pose.position.y, 6) for a in arrays} != {-1.6}  # it moved
