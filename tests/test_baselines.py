"""The baselines: MPPI bit-reproducible across processes, DWA inside its dynamic window, pure
pursuit on a line and an arc within hand-computed bounds, each closing the loop."""

import hashlib
import math
import subprocess
import sys

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from seater_bench import expand, parse_scenario
from seater_bench.control.baselines.dwa import DWA, DwaState, dynamic_window
from seater_bench.control.baselines.pure_pursuit import lookahead_point, pursuit_command
from seater_bench.control.interface import Observation
from seater_bench.scenario.controller_kinds import DwaParams, PurePursuitParams
from seater_bench.scenario.schema import Vehicle
from seater_bench.sim.closed_loop import simulate
from tests.helpers import MINIMAL_YAML, PAPER_OBSTACLES, ROOT, fuzz_settings

NOISY = (
    MINIMAL_YAML.replace("[0.5]", "[0.1]").replace("[10]", "[20]")
    + "noise: {control_rel: 0.1, localisation_sigma_m: 0.02, seeds: [3]}\n"
)


def spec_of(kind: str, params: str = "{}", extra: str = ""):
    return expand(parse_scenario(NOISY + extra + f"controller: {{kind: {kind}, params: {params}}}\n"))[0]


TRAJECTORY_HASH = """
import hashlib, sys
from seater_bench import expand, parse_scenario
from seater_bench.sim.closed_loop import simulate
spec = expand(parse_scenario(sys.stdin.read()))[0]
t = simulate(spec).trajectory
print(hashlib.sha256(t.true_states.tobytes() + t.commanded.tobytes()).hexdigest())
"""


@pytest.mark.slow
def test_mppi_with_a_fixed_seed_is_bit_reproducible_across_processes():
    text = NOISY + "controller: {kind: mppi, params: {samples: 200}}\n"
    hashes = {
        subprocess.run(
            [sys.executable, "-c", TRAJECTORY_HASH],
            input=text,
            capture_output=True,
            text=True,
            check=True,
            cwd=ROOT,
            env={"PYTHONPATH": str(ROOT), "PATH": ""},
        ).stdout.strip()
        for _ in range(2)
    }
    here = simulate(expand(parse_scenario(text))[0]).trajectory
    hashes.add(hashlib.sha256(here.true_states.tobytes() + here.commanded.tobytes()).hexdigest())
    assert len(hashes) == 1
    other_seed = simulate(expand(parse_scenario(text.replace("seeds: [3]", "seeds: [4]")))[0]).trajectory
    assert not np.array_equal(other_seed.commanded, here.commanded)


@pytest.mark.parametrize("kind", ["mppi", "dwa", "pure_pursuit"])
def test_each_baseline_reaches_the_goal_within_the_input_limits(kind):
    result = simulate(spec_of(kind, "{samples: 500}" if kind == "mppi" else "{}"))
    vehicle = result.spec.vehicle
    commanded = result.trajectory.commanded
    assert result.metrics["reached"] and result.metrics["passed"]
    assert (commanded[:, 0] >= vehicle.v_min_mps - 1e-12).all() and (
        commanded[:, 0] <= vehicle.v_max_mps + 1e-12
    ).all()
    assert (np.abs(commanded[:, 1]) <= vehicle.omega_max_radps + 1e-12).all()
    assert np.isfinite(result.trajectory.cpu_solve_times).all()


def test_mppi_and_dwa_keep_out_of_the_paper_obstacles():
    import yaml

    obstacles = "obstacles: " + yaml.safe_dump(PAPER_OBSTACLES, default_flow_style=True)
    for kind in ("mppi", "dwa"):
        result = simulate(spec_of(kind, "{samples: 300}" if kind == "mppi" else "{}", obstacles))
        assert result.metrics["collision_count"] == 0, kind


VEHICLE = Vehicle()


@fuzz_settings(100)
@given(
    v0=st.floats(VEHICLE.v_min_mps, VEHICLE.v_max_mps),
    w0=st.floats(-VEHICLE.omega_max_radps, VEHICLE.omega_max_radps),
    dt=st.floats(0.001, 1.0),
    accel=st.tuples(st.floats(0.01, 5.0), st.floats(0.01, 10.0)),
    pose=st.tuples(st.floats(-3, 3), st.floats(-3, 3), st.floats(-4, 4)),
    target=st.tuples(st.floats(-3, 3), st.floats(-3, 3), st.floats(-3, 3)),
    obstacle=st.one_of(st.none(), st.tuples(st.floats(-3, 3), st.floats(-3, 3), st.floats(0.05, 1.0))),
)
def test_dwa_never_picks_a_velocity_outside_the_dynamic_window(v0, w0, dt, accel, pose, target, obstacle):
    params = DwaParams(v_accel_mps2=accel[0], omega_accel_radps2=accel[1], v_samples=7, omega_samples=5)
    obstacles = np.array([obstacle] if obstacle else [], dtype=float).reshape(-1, 3)
    observation = Observation(np.array(pose), np.array(target), obstacles, VEHICLE, dt, 0)
    decision = DWA(params).compute(observation, DwaState(np.array([v0, w0])))
    v, w = decision.command
    # The window, computed by hand: the last command +- accel * dt, inside the vehicle's limits.
    assert (
        max(VEHICLE.v_min_mps, v0 - accel[0] * dt) - 1e-12
        <= v
        <= min(VEHICLE.v_max_mps, v0 + accel[0] * dt) + 1e-12
    )
    w_max = VEHICLE.omega_max_radps
    assert max(-w_max, w0 - accel[1] * dt) - 1e-12 <= w <= min(w_max, w0 + accel[1] * dt) + 1e-12
    assert np.array_equal(decision.state.velocity, decision.command)
    low, high = dynamic_window(
        np.array([v0, w0]), dt, params, np.array([-0.6, -w_max]), np.array([0.6, w_max])
    )
    assert (low <= high).all()


def pursue(path, pose, steps, dt, params):
    """Kinematic Euler closed loop of pursuit_command along `path`: the poses visited."""
    poses = [np.array(pose, dtype=float)]
    goal = np.array([*path[-1], 0.0])
    for _ in range(steps):
        x, y, theta = poses[-1]
        v, w = pursuit_command(poses[-1], path, goal, params, VEHICLE)
        poses.append(np.array([x + v * math.cos(theta) * dt, y + v * math.sin(theta) * dt, theta + w * dt]))
    return np.array(poses)


def test_pure_pursuit_converges_to_a_straight_line_as_the_linearised_law_predicts():
    # Linearised about the line (y small): dtheta/ds = 2 sin(alpha) / L, alpha = -y / L - theta,
    # dy/ds = theta, so y'' + (2 / L) y' + (2 / L^2) y = 0: roots (-1 +- i) / L and, from
    # y(0) = y0, y'(0) = 0, y(s) = y0 e^(-s/L) (cos(s/L) + sin(s/L)): |y| <= sqrt(2) y0 e^(-s/L).
    lookahead, y0, speed, dt = 0.4, 0.05, 0.3, 0.01
    params = PurePursuitParams(lookahead_m=lookahead, speed_mps=speed, regulated=False)
    path = np.array([[0.0, 0.0], [20.0, 0.0]])
    poses = pursue(path, (0.0, y0, 0.0), 600, dt, params)
    s = np.arange(len(poses)) * speed * dt
    predicted = y0 * np.exp(-s / lookahead) * (np.cos(s / lookahead) + np.sin(s / lookahead))
    assert np.max(np.abs(poses[:, 1] - predicted)) <= 0.1 * y0  # linearisation and Euler error
    assert np.all(np.abs(poses[:, 1]) <= math.sqrt(2) * y0 * np.exp(-s / lookahead) + 0.1 * y0)
    assert abs(poses[-1, 1]) <= math.sqrt(2) * y0 * math.exp(-s[-1] / lookahead)


@pytest.mark.slow
def test_pure_pursuit_holds_an_arc_with_no_steady_state_error():
    # On a circle of radius R with the lookahead point on the circle at chord L: the commanded
    # curvature 2 sin(alpha) / L is exactly 1 / R (the chord L subtends sin(alpha) = L / (2 R)),
    # so the error is only Euler's: each straight move of length v dt leaves the circle outwards,
    # a drift c = v dt / (2 R) per metre. In the linearised law (y' = theta + c, theta' =
    # 2 (-y / L - theta) / L) that settles at y = c L: 1.2 mm here, allowed 20 % for the
    # second-order terms.
    radius, speed, dt = 1.0, 0.3, 0.02
    params = PurePursuitParams(lookahead_m=0.4, speed_mps=speed, regulated=False)
    angles = np.linspace(-math.pi / 2, math.pi, 2000)
    path = np.column_stack([radius * np.cos(angles), 1.0 + radius * np.sin(angles)])
    poses = pursue(path, (0.0, 0.0, 0.0), 600, dt, params)
    error = np.abs(np.hypot(poses[:, 0], poses[:, 1] - 1.0) - radius)
    settled = speed * dt / (2 * radius) * params.lookahead_m
    assert error.max() <= 1.2 * settled, error.max()
    # ... and it went round at its speed: 600 steps of 6 mm are 3.6 rad of the unit circle.
    travelled = math.atan2(poses[-1, 1] - 1.0, poses[-1, 0]) + math.pi / 2
    assert abs(math.remainder(travelled - 600 * speed * dt / radius, math.tau)) < 0.01


def test_the_lookahead_point_is_on_the_path_at_the_lookahead_distance():
    path = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0]])
    point = lookahead_point(path, np.array([0.9, 0.1]), 0.3)
    assert math.isclose(np.hypot(*(point - [0.9, 0.1])), 0.3) and math.isclose(point[0], 1.0)
    assert np.array_equal(lookahead_point(path, np.array([1.0, 0.9]), 0.5), path[-1])


@pytest.mark.ros
@pytest.mark.slow
def test_a_baseline_over_ros_lockstep_steers_as_in_process(tmp_path):
    """The ROS controller node builds a baseline as simulate() does (not the NMPC)."""
    from seater_bench.ros import env
    from seater_bench.runs.executors import local_pool
    from seater_bench.runs.store import ResultStore
    from seater_bench.runs.sweep import run_sweep

    if env.missing():
        pytest.skip(env.missing())
    spec = spec_of("pure_pursuit", "{}", "transport: ros\nros: {mode: lockstep}\n")
    store = ResultStore(tmp_path)
    report = run_sweep([spec], store, local_pool(1), timeout_s=120)
    assert report.failed == 0, [r.error for r in report.failures]
    ros = store.load(spec.run_id).metrics
    inprocess = simulate(spec.model_copy(update={"transport": "inprocess"})).metrics
    assert ros["reached"] and ros["steps"] == inprocess["steps"]
    assert ros["position_error_m"] == pytest.approx(inprocess["position_error_m"], abs=1e-6)


@pytest.mark.slow
def test_the_bench_rows_of_the_baselines_have_one_row_each_and_positive_times():
    sys.path.insert(0, str(ROOT / "benchmarks"))
    import baselines as bench_baselines

    lines = bench_baselines.baselines_section(rounds=1, dt=0.5, horizon=10)
    header = next(i for i, line in enumerate(lines) if line.startswith("| controller"))
    table = lines[header + 2 : lines.index("", header)]
    rows = [line.split("|") for line in table]
    assert [row[1].strip() for row in rows] == list(bench_baselines.BASELINES)
    assert all(float(row[3]) > 0 and float(row[4]) > 0 for row in rows)
    assert any(line.startswith("The plugin path adds") for line in lines)
    # The targets side by side: one row per target, each judged against its limit.
    start = next(i for i, line in enumerate(lines) if line.startswith("| target"))
    targets = [line.split("|") for line in lines[start + 2 : lines.index("", start)]]
    assert len(targets) == len(bench_baselines.TARGETS) + 1
    assert all((float(t[3]) <= float(t[2])) == (t[4].strip() == "yes") for t in targets)
    assert lines[-2].startswith("Load average at the end")


def test_the_observation_hands_moving_obstacles_predictions_to_the_controller():
    """With moving obstacles the loop's obstacle rows are (x, y, r, x_1, y_1, ..., x_N, y_N):
    the controller sees the first three as obstacles and the rest as (n, N, 2) predictions."""
    from seater_bench.control.interface import Observation

    rows = np.array([[1.0, 2.0, 0.3, 1.1, 2.0, 1.2, 2.0]])
    moving = Observation.of_rows(np.zeros(3), np.ones(3), rows, None, 0.5, 0, 0.0)
    still = Observation.of_rows(np.zeros(3), np.ones(3), rows[:, :3], None, 0.5, 1, 0.5)
    assert moving.obstacles.tolist() == [[1.0, 2.0, 0.3]]
    assert moving.predictions.tolist() == [[[1.1, 2.0], [1.2, 2.0]]]
    assert still.predictions is None and still.step == 1 and still.time_s == 0.5


@pytest.mark.parametrize("kind, replayed", [("dwa", True), ("pure_pursuit", True), ("mppi", False)])
def test_a_baseline_is_replayed_as_the_nmpc_is_where_it_declares_it(kind, replayed):
    """Replay is a capability the controller declares: DWA and pure pursuit leave the state they
    are given alone, so their slowest steps are timed again; MPPI draws from its generator."""
    spec = expand(parse_scenario(MINIMAL_YAML + f"controller: {{kind: {kind}}}\n"))[0]
    trajectory = simulate(spec).trajectory
    assert (len(trajectory.replay_steps) > 0) == replayed
    assert np.isfinite(trajectory.replay_times).all() and (trajectory.replay_times > 0).all()
