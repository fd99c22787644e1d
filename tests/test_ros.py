"""The controller on a real ROS 1 graph: each test starts its own rosmaster on a free loopback
port (seater_bench.ros.env.private_master), its nodes as processes, and stops them all; every
wait is bounded. Without ROS the tests skip with the install line, except under CI=true, where
a missing ROS fails them (CI installs it: `make ros-deps`)."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
import xmlrpc.client
from pathlib import Path

import numpy as np
import pytest

from seater_bench import parse_scenario
from seater_bench.ros import env
from seater_bench.ros.bags import read_bag
from seater_bench.ros.run import RECORDED, node_command
from seater_bench.runs.executors import local_pool
from seater_bench.runs.store import ResultStore
from seater_bench.runs.sweep import run_sweep
from seater_bench.scenario.metric_registry import TIMING_METRICS
from seater_bench.scenario.spec import expand
from seater_bench.sim.closed_loop import simulate

pytestmark = pytest.mark.ros
ROOT = Path(__file__).resolve().parents[1]
SB = [sys.executable, "-m", "seater_bench"]


@pytest.fixture(autouse=True)
def ros_installed():
    reason = env.missing()
    if reason and os.environ.get("CI") == "true":
        pytest.fail(f"CI must run the ROS tests: {reason}")
    if reason:
        pytest.skip(reason)


def scenario(extra: str = "", mode: str = "lockstep"):
    return parse_scenario(
        f"""
name: ros-test
grid: {{cases: [{{dt_s: 0.5, horizon: 10}}]}}
start: [0.0, 0.0, 0.0]
waypoints: [[1.0, 0.0, 0.0], [1.0, 0.0, 1.2], [1.2, 0.8, 1.5]]
obstacles: [{{x: 0.5, y: 0.45, diameter_m: 0.2}}]
noise: {{control_rel: 0.1, localisation_sigma_m: 0.02, seeds: [0, 1]}}
stop: {{max_time_s: 30.0, goal_position_tol_m: 0.08, goal_rotation_tol_rad: 0.1}}
transport: ros
ros: {{mode: {mode}}}
{extra}""",
        "ros-test.yaml",
    )


# A ROS run says "... over ros"; its commands agree with in-process to 1e-6, not bit for bit.
DETERMINISTIC_SKIP = set(TIMING_METRICS) | {"controller_impl", "command_hash"}


def assert_same_metrics(ros: dict, inprocess: dict) -> None:
    for name, expected in inprocess.items():
        if name in DETERMINISTIC_SKIP:
            continue
        got = ros[name]
        if isinstance(expected, float):
            assert got == pytest.approx(expected, abs=1e-6, nan_ok=True), name
        else:
            assert got == expected, name


def test_lockstep_runs_in_parallel_reach_the_goal_and_equal_the_inprocess_runs(tmp_path):
    """Two seeds on 2 workers at once: each run has its own master, and each equals the
    in-process run of its spec within 1e-6 m (a run that saw the other's odom or cmd_vel would
    not). The bag of each run gives its metrics again through `seater-bench bag-metrics`."""
    specs = expand(scenario())
    assert len(specs) == 2
    store = ResultStore(tmp_path)
    report = run_sweep(specs, store, local_pool(2), timeout_s=120)
    assert report.failed == 0, [r.error for r in report.failures]
    for spec in specs:
        record = store.load(spec.run_id)
        inprocess = simulate(spec.model_copy(update={"transport": "inprocess"})).metrics
        assert record.metrics["reached"] and inprocess["reached"]
        assert record.metrics["waypoints_reached"] == 3
        assert_same_metrics(record.metrics, inprocess)
        assert record.metrics["controller_impl"] == f"{inprocess['controller_impl']} over ros"
        assert record.metrics["ros_dropped_messages"] == 0
        bag = tmp_path / "bags" / f"{spec.run_id}.bag"
        data = read_bag(bag)
        assert len(data.steps) == record.metrics["steps"]
        config = tmp_path / "ros-test.yaml"
        config.write_text(scenario_text())
        out = subprocess.run(
            SB + ["bag-metrics", str(bag), "--scenario", str(config), "--json"],
            capture_output=True,
            text=True,
            timeout=60,
        )
        assert out.returncode == 0, out.stderr
        from_bag = json.loads(out.stdout)
        for name, value in record.metrics.items():
            if name in from_bag and name not in DETERMINISTIC_SKIP:
                if isinstance(value, float):
                    assert from_bag[name] == pytest.approx(value, abs=1e-9), name
                else:
                    assert from_bag[name] == value, name


def scenario_text() -> str:
    # The same scenario as a file, for the CLI (one seed: bag-metrics needs no seed).
    return """
name: ros-test
grid: {cases: [{dt_s: 0.5, horizon: 10}]}
start: [0.0, 0.0, 0.0]
waypoints: [[1.0, 0.0, 0.0], [1.0, 0.0, 1.2], [1.2, 0.8, 1.5]]
obstacles: [{x: 0.5, y: 0.45, diameter_m: 0.2}]
noise: {control_rel: 0.1, localisation_sigma_m: 0.02, seeds: [0, 1]}
stop: {max_time_s: 30.0, goal_position_tol_m: 0.08, goal_rotation_tol_rad: 0.1}
transport: ros
ros: {mode: lockstep}
"""


@pytest.mark.mujoco
def test_lockstep_mujoco_with_wheel_odometry_equals_inprocess(tmp_path):
    pytest.importorskip("mujoco")
    from seater_bench.ros.run import simulate_ros

    spec = expand(scenario("plant: {type: mujoco, localisation: odometry}"))[0]
    ros = simulate_ros(spec, timeout_s=120, bag_path=tmp_path / "run.bag")
    inprocess = simulate(spec.model_copy(update={"transport": "inprocess"}))
    assert ros.metrics["reached"]
    assert_same_metrics(ros.metrics, inprocess.metrics)
    assert "odometry_drift_max_m" in ros.metrics


def test_a_relative_bag_path_is_recorded_where_the_caller_means(tmp_path, monkeypatch):
    # rosbag runs in the master's own folder: a sweep's relative --out once lost every bag there.
    from seater_bench.ros.run import simulate_ros

    monkeypatch.chdir(tmp_path)
    spec = expand(scenario())[0]
    result = simulate_ros(spec, timeout_s=120, bag_path=Path("results") / "bags" / "run.bag")
    assert result.metrics["reached"] and (tmp_path / "results" / "bags" / "run.bag").stat().st_size > 0


class Graph:
    """A private master and the processes a test starts on it, all stopped at the end."""

    def __init__(self, master, folder: Path):
        self.master, self.folder, self.processes = master, folder, []

    def start(self, command, name):
        log = open(self.folder / f"{name}.log", "wb")  # noqa: SIM115 - closed when the test ends
        process = subprocess.Popen(
            command, env=self.master.env, stdout=log, stderr=subprocess.STDOUT, start_new_session=True
        )
        self.processes.append(process)
        return process

    def log(self, name) -> str:
        return (self.folder / f"{name}.log").read_text(errors="replace")

    def stop(self):
        for process in reversed(self.processes):
            env.stop_process(process)


@pytest.fixture
def graph(tmp_path):
    with env.private_master() as master:
        g = Graph(master, tmp_path)
        try:
            yield g
        finally:
            g.stop()


def wait_for(predicate, timeout_s: float, what: str):
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if predicate():
            return
        time.sleep(0.1)
    raise AssertionError(f"timed out waiting for {what}")


def realtime_spec(horizon: int, target: tuple[float, float]):
    """A target run at dt 0.2 s in realtime mode (odometry at 50 Hz, watchdog 0.5 s)."""
    return expand(
        parse_scenario(
            f"name: realtime\ngrid: {{cases: [{{dt_s: 0.2, horizon: {horizon}}}]}}\n"
            f"targets: [[{target[0]}, {target[1]}, 0.0]]\nstop: {{max_time_s: 60.0}}\n"
            "transport: ros\nros: {mode: realtime, odom_rate_hz: 50.0, watchdog_s: 0.5}\n"
        )
    )[0]


def test_a_run_handed_a_port_another_master_holds_starts_its_own(monkeypatch):
    # Two runs starting at once can get the same free port: the second master cannot bind it,
    # and its run must not take the first one's master for its own.
    with env.private_master() as first:
        taken, free_port = int(first.uri.rsplit(":", 1)[1].strip("/")), env.free_port
        ports = iter([taken])
        monkeypatch.setattr(env, "free_port", lambda: next(ports, None) or free_port())
        with env.private_master() as second:
            assert second.uri != first.uri
            assert xmlrpc.client.ServerProxy(second.uri).getPid("/test")[2] == second.process.pid


def spec_file(tmp_path, spec) -> Path:
    path = tmp_path / "spec.json"
    path.write_text(spec.model_dump_json())
    return path


def test_killed_controller_the_sim_watchdog_stops_the_vehicle_within_half_a_second(tmp_path, graph):
    spec = realtime_spec(horizon=10, target=(20.0, 0.0))  # far: still driving when killed
    path = spec_file(tmp_path, spec)
    bag = tmp_path / "watchdog.bag"
    recorder = graph.start(["rosbag", "record", "--quiet", "-O", str(bag), *RECORDED], "rosbag")
    controller = graph.start(node_command("controller", path, peers=0), "controller")
    graph.start(node_command("sim", path, peers=0), "sim")
    wait_for(
        lambda: (
            "seater_bench/step"
            in subprocess.run(
                ["rostopic", "list"], env=graph.master.env, capture_output=True, text=True, timeout=20
            ).stdout
        ),
        60,
        "the controller to advertise its topics",
    )
    time.sleep(2.0)  # let it drive a while
    controller.kill()  # SIGKILL: no shutdown hook, no zero twist: only the watchdog can stop it
    controller.wait(10)
    time.sleep(1.5)
    env.stop_recorder(recorder, bag)
    data = read_bag(bag, "ground_truth/odom")
    assert len(data.commands) >= 5, graph.log("controller")
    # The last cmd_vel the sim applied (its cmd_vel_applied, as recorded): SIGKILL can cut the
    # controller's last message to the recorder and not the one to the sim, so the recorder's
    # last cmd_vel may be a period before the one the watchdog counts from.
    applied_at = data.receipt_s["cmd_vel_applied"]
    last_cmd = max(t for t, (source, _v, _w) in zip(applied_at, data.applied) if source == "cmd_vel")
    assert np.max(np.abs(data.commands[:, 0])) > 0.1  # it was driving
    # The true pose (stamped by the sim on wall-clock time) does not move from 0.5 s after the
    # last cmd_vel on (+ 0.1 s: two 50 Hz odometry periods and a loaded machine's scheduling),
    # and the sim kept publishing it.
    after = data.pose_stamps > last_cmd + 0.5 + 0.1
    assert np.sum(after) > 25, "the sim stopped publishing"
    still = data.poses[after]
    assert np.max(np.abs(still - still[0])) == 0.0, "the vehicle still moved after the watchdog time"
    before = (data.pose_stamps > last_cmd - 0.5) & (data.pose_stamps < last_cmd)
    assert np.ptp(data.poses[before][:, 0]) > 0.05  # it was moving until the controller died
    stops = [a for a in data.applied if a[0] == "watchdog"]
    assert stops and stops[0][1:] == (0.0, 0.0)
    assert "watchdog stops the vehicle" in graph.log("sim")


def test_nan_odometry_never_reaches_cmd_vel_and_stale_odometry_gives_zero_twist(tmp_path, graph):
    spec = realtime_spec(horizon=8, target=(3.0, 1.0))
    path = spec_file(tmp_path, spec)
    bag = tmp_path / "probe.bag"
    recorder = graph.start(["rosbag", "record", "--quiet", "-O", str(bag), "cmd_vel", "odom"], "rosbag")
    controller = graph.start(node_command("controller", path, peers=0), "controller")
    good = "{header: {stamp: now, frame_id: odom}, pose: {pose: {orientation: {w: 1.0}}}}"
    bad = "{header: {stamp: now, frame_id: odom}, pose: {pose: {position: {x: .nan}, orientation: {w: 1.0}}}}"
    publish = ["rostopic", "pub", "-s", "-r", "10", "odom", "nav_msgs/Odometry"]
    good_pub = graph.start(publish + [good], "good")
    bad_pub = graph.start(publish + [bad], "bad")
    time.sleep(4.0)
    good_pub.kill()
    bad_pub.kill()
    stopped = time.time()
    time.sleep(2.0)
    env.stop_process(controller)  # SIGINT: its shutdown hook publishes a zero twist
    time.sleep(0.5)
    env.stop_recorder(recorder, bag)
    data = read_bag(bag, "odom")
    assert np.any(~np.isfinite(data.poses)), "the NaN odometry was not on the graph"
    assert len(data.commands) >= 5, graph.log("controller")
    assert np.all(np.isfinite(data.commands)), "NaN reached cmd_vel"
    assert np.max(np.abs(data.commands)) > 0.05, "the valid odometry was not used"
    times = data.receipt_s["cmd_vel"]
    stale = data.commands[times > stopped + 2 * spec.dt_s + 0.1]
    assert len(stale) >= 3 and np.all(stale == 0.0), "stale odometry did not give zero twist"
    assert np.all(data.commands[-1] == 0.0)
    log = graph.log("controller")
    assert "NaN or inf dropped" in log and "old (> 2 dt): zero twist" in log


def test_spec_keys_leave_inprocess_run_ids_alone():
    inprocess = expand(scenario().model_copy(update={"transport": "inprocess"}))[0]
    plain = expand(parse_scenario(scenario_text().replace("transport: ros\nros: {mode: lockstep}\n", "")))[0]
    assert inprocess.run_id == plain.run_id
    assert expand(scenario())[0].run_id != plain.run_id


def test_launch_file_with_remapped_topics_drives_to_a_goal_sent_on_move_base_simple(tmp_path, graph):
    """ros/seater_bench.launch as a user runs it (roslaunch, topics remapped under /robot); a
    goal published as RViz does replaces the scenario's far target and is reached."""
    config = tmp_path / "far.yaml"
    config.write_text(
        """
name: launch-test
grid: {cases: [{dt_s: 0.2, horizon: 10}]}
targets: [[6.0, 0.0, 0.0]]
stop: {max_time_s: 60.0, goal_position_tol_m: 0.05, goal_rotation_tol_rad: 0.1}
"""
    )
    run_env = dict(
        graph.master.env,
        ROS_PACKAGE_PATH=str(ROOT / "ros"),
        SEATER_BENCH=str(Path(sys.executable).parent / "seater-bench"),
    )
    graph.master.env = run_env
    bag = tmp_path / "launch.bag"
    recorder = graph.start(
        ["rosbag", "record", "--quiet", "-O", str(bag), "ground_truth/odom", "robot/cmd_vel"], "rosbag"
    )
    launch = [
        "roslaunch",
        str(ROOT / "ros" / "seater_bench.launch"),
        f"config:={config}",
        "odom:=/robot/odom",
        "cmd_vel:=/robot/cmd_vel",
    ]
    graph.start(launch, "roslaunch")

    def topics():
        return subprocess.run(
            ["rostopic", "list"], env=run_env, capture_output=True, text=True, timeout=20
        ).stdout

    wait_for(lambda: "/seater_bench/step" in topics() and "/robot/odom" in topics(), 90, "the launched nodes")
    goal = "{header: {frame_id: odom}, pose: {position: {x: 0.6, y: 0.4}, orientation: {z: 0.0, w: 1.0}}}"
    subprocess.run(
        ["rostopic", "pub", "-1", "move_base_simple/goal", "geometry_msgs/PoseStamped", goal],
        env=run_env,
        capture_output=True,
        timeout=30,
    )
    done = subprocess.run(
        ["rostopic", "echo", "-n", "1", "seater_bench/done"],
        env=run_env,
        capture_output=True,
        text=True,
        timeout=90,
    )
    assert "data: True" in done.stdout, graph.log("roslaunch")[-2000:]
    time.sleep(0.5)
    env.stop_recorder(recorder, bag)
    data = read_bag(bag, "ground_truth/odom", "robot/cmd_vel")
    assert len(data.commands) > 3
    assert np.hypot(data.poses[-1, 0] - 0.6, data.poses[-1, 1] - 0.4) < 0.1
    assert data.poses[:, 0].max() < 3.0  # it turned back long before the scenario's (6, 0)


def test_cli_nodes_started_by_hand_in_lockstep_find_each_other_and_reach_the_goal(tmp_path, graph):
    """`seater-bench ros controller|sim CONFIG --mode lockstep` without --peers: neither node may
    send its first message before the other listens (the sim would wait for an answer in vain)."""
    config = tmp_path / "target.yaml"
    config.write_text(
        "name: by-hand\ngrid: {cases: [{dt_s: 0.2, horizon: 10}]}\ntargets: [[1.0, 0.5, 0.0]]\n"
        "stop: {max_time_s: 30.0, goal_position_tol_m: 0.05, goal_rotation_tol_rad: 0.1}\n"
    )
    sb = [str(Path(sys.executable).parent / "seater-bench"), "ros"]
    graph.start(sb + ["controller", str(config), "--mode", "lockstep"], "controller")
    sim = graph.start(sb + ["sim", str(config), "--mode", "lockstep"], "sim")
    assert sim.wait(120) == 0, graph.log("sim")[-1000:]
    wait_for(lambda: "goal reached: True" in graph.log("controller"), 10, "the controller's done line")
