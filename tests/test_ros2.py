"""The controller and the simulator on a live ROS 2 graph (rclpy from PyPI, in .venv-ros2 made by
`make ros2-deps`): each test's graph on a ROS 2 domain of its own, every process stopped with it.
Without ROS 2 the tests skip with the install line; under CI=true they fail instead."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
import uuid
from pathlib import Path

import numpy as np
import pytest

from seater_bench import parse_scenario
from seater_bench.ros import ros2_run
from seater_bench.ros.bags import read_bag
from seater_bench.runs.executors import local_pool
from seater_bench.runs.store import ResultStore
from seater_bench.runs.sweep import run_sweep
from seater_bench.scenario.spec import expand
from seater_bench.sim.closed_loop import simulate
from seater_bench.sim.plant import make_plant
from tests.helpers import moving_crossing_run, moving_run_equals_inprocess

pytestmark = pytest.mark.ros
ROOT = Path(__file__).resolve().parents[1]
FOREIGN = ROOT / "tests" / "ros2_foreign.py"
SB = [sys.executable, "-m", "seater_bench"]

SCENARIO = """
name: ros2-test
grid: {cases: [{dt_s: 0.5, horizon: 10}]}
start: [0.0, 0.0, 0.0]
waypoints: [[1.0, 0.0, 0.0], [1.0, 0.0, 1.2], [1.2, 0.8, 1.5]]
obstacles: [{x: 0.5, y: 0.45, diameter_m: 0.2}]
noise: {control_rel: NOISE, localisation_sigma_m: SIGMA, seeds: [0, 1]}
stop: {max_time_s: 30.0, goal_position_tol_m: 0.08, goal_rotation_tol_rad: 0.1}
transport: ros2
ros: {mode: lockstep}
"""


@pytest.fixture(autouse=True)
def ros2_installed():
    reason = ros2_run.missing()
    if reason and os.environ.get("CI") == "true":
        pytest.fail(f"CI must run the ROS 2 tests: {reason}")
    if reason:
        pytest.skip(reason)


def scenario_text(noise: float = 0.1, sigma: float = 0.02) -> str:
    return SCENARIO.replace("NOISE", str(noise)).replace("SIGMA", str(sigma))


def specs(noise: float = 0.1, sigma: float = 0.02, extra: str = ""):
    return expand(parse_scenario(scenario_text(noise, sigma) + extra, "ros2-test.yaml"))


def assert_same_path(a: dict, b: dict) -> None:
    for name in ("true_states", "measured_states", "commanded", "applied"):
        assert a[name].shape == b[name].shape, name
        assert np.max(np.abs(a[name] - b[name])) <= 1e-6, name


class Graph:
    """Processes of one test on one ROS 2 domain, all killed (their group) when the test ends."""

    def __init__(self, domain: int, folder: Path):
        self.env = ros2_run.ros2_env(domain, folder)
        self.folder, self.processes = folder, []

    def start(self, command: list[str], name: str) -> subprocess.Popen:
        process = subprocess.Popen(
            command, env=self.env, stdout=subprocess.PIPE, stderr=open(self.folder / f"{name}.log", "wb"),
            start_new_session=True, text=True,
        )  # fmt: skip
        self.processes.append(process)
        return process

    def stop(self) -> None:
        for process in self.processes:
            if process.poll() is None:
                os.killpg(process.pid, signal.SIGKILL)
            process.wait(10)


@pytest.fixture
def graph(tmp_path):
    with ros2_run.domain_lease() as domain:
        g = Graph(domain, tmp_path)
        try:
            yield g
        finally:
            g.stop()


PYTHON = str(ros2_run.ros2_python())


def node(role: str, spec_path: Path, *extra: str) -> list[str]:
    return [PYTHON, "-m", "seater_bench.ros.ros2_nodes", role, str(spec_path), *extra]


def test_lockstep_runs_in_parallel_equal_the_inprocess_runs_and_their_bags(tmp_path):
    """Two seeds on 2 workers at once, each on its own domain: each run's trajectory equals the
    in-process one to 1e-6 m (a run that saw the other's messages would not); the bag, a
    rosbag2 folder of MCAP, gives the run's metrics again (bag-metrics)."""
    runs = specs()
    store = ResultStore(tmp_path)
    report = run_sweep(runs, store, local_pool(2), timeout_s=120)
    assert report.failed == 0, [r.error for r in report.failures]
    config = tmp_path / "ros2-test.yaml"
    config.write_text(scenario_text())
    for spec in runs:
        record = store.load(spec.run_id)
        inprocess = simulate(spec.model_copy(update={"transport": "inprocess"}))
        assert record.metrics["reached"] and inprocess.metrics["reached"]
        assert record.metrics["controller_impl"] == f"{inprocess.metrics['controller_impl']} over ros2"
        assert record.metrics["ros_dropped_messages"] == 0
        assert_same_path(store.load_trajectory(spec.run_id), inprocess.trajectory.as_arrays())
        bag = tmp_path / "bags" / spec.run_id
        assert (bag / "metadata.yaml").is_file() and (bag / f"{spec.run_id}.mcap").is_file()
        out = subprocess.run(
            SB + ["bag-metrics", str(bag), "--scenario", str(config), "--json"],
            capture_output=True, text=True, timeout=60,
        )  # fmt: skip
        assert out.returncode == 0, out.stderr
        from_bag = json.loads(out.stdout)
        for name in ("position_error_m", "rotation_error_rad", "max_trajectory_error_m", "steps", "reached"):
            assert from_bag[name] == pytest.approx(record.metrics[name], abs=1e-9), name
    assert not list((tmp_path / "bags").glob(".*")), "a partial recording was left"


def test_the_mcap_folder_reads_back_with_the_mcap_and_rosbags_readers(tmp_path):
    spec = specs()[0]
    ros2_run.simulate_ros2(spec, timeout_s=120, bag_path=tmp_path / "run.bag")
    bag = tmp_path / "run"
    data = read_bag(bag)  # rosbags
    assert len(data.steps) == len(data.commands) > 0
    # mcap (with mcap-ros2-support's decoder), in the ROS 2 environment where it is installed.
    script = (
        "import sys, collections\n"
        "from mcap.reader import make_reader\n"
        "from mcap_ros2.decoder import DecoderFactory\n"
        "counts, poses = collections.Counter(), collections.defaultdict(list)\n"
        "with open(sys.argv[1], 'rb') as f:\n"
        "    reader = make_reader(f, decoder_factories=[DecoderFactory()])\n"
        "    for schema, channel, message, decoded in reader.iter_decoded_messages():\n"
        "        counts[channel.topic] += 1\n"
        "        if channel.topic == '/odom':\n"
        "            assert decoded.header.frame_id == 'odom'\n"
        "            p = decoded.pose.pose\n"
        "            poses['/odom'].append([p.position.x, p.position.y, p.orientation.z, p.orientation.w])\n"
        "        if channel.topic == '/tf':\n"
        "            (t,) = decoded.transforms\n"
        "            assert (t.header.frame_id, t.child_frame_id) == ('odom', 'base_link')\n"
        "            q, r = t.transform.translation, t.transform.rotation\n"
        "            poses['/tf'].append([q.x, q.y, r.z, r.w])\n"
        "print(repr((dict(counts), dict(poses))))\n"
    )
    out = subprocess.run(
        [PYTHON, "-c", script, str(bag / "run.mcap")], capture_output=True, text=True, timeout=60
    )
    assert out.returncode == 0, out.stderr
    counts, poses = eval(out.stdout)  # noqa: S307 - our own script's output
    assert counts["/cmd_vel"] == len(data.commands) and counts["/odom"] == len(data.steps) + 1
    assert counts["/obstacle_markers"] == 1
    # /tf (tf2_msgs/TFMessage, decoded with the upstream definition mcap carries): odom -> base_link
    # at the pose odom reports, one per odometry message.
    assert counts["/tf"] == counts["/odom"]
    assert np.array(poses["/tf"]) == pytest.approx(np.array(poses["/odom"]), abs=1e-12)
    # The plan (one Path message the controller fills again each step): N + 1 poses from the
    # step's odometry, stamped with it, the header on every pose.
    _, plans = read_topic(bag, "/plan")
    _, odoms = read_topic(bag, "/odom")
    assert len(plans) == len(data.steps)
    for plan, odom in zip(plans, odoms):
        assert len(plan.poses) == spec.horizon + 1
        assert (plan.header.stamp.sec, plan.header.stamp.nanosec) == (
            odom.header.stamp.sec, odom.header.stamp.nanosec
        )  # fmt: skip
        assert {(p.header.frame_id, p.header.stamp.nanosec) for p in plan.poses} == {
            ("odom", odom.header.stamp.nanosec)
        }
        first, measured = plan.poses[0].pose.position, odom.pose.pose.position
        assert (first.x, first.y) == (measured.x, measured.y)
    assert len({(p.poses[-1].pose.position.x, p.poses[-1].pose.position.y) for p in plans}) > 1
    metadata = (bag / "metadata.yaml").read_text()
    assert "storage_identifier: mcap" in metadata and "version: 9" in metadata


def test_a_foreign_controller_drives_the_simulator_node(tmp_path, graph):
    """A plain rclpy program (tests/ros2_foreign.py, standard messages only) answers each odom
    with its own commands; the odometry it reads is the plant's, to 1e-6 m."""
    spec = specs(noise=0.0, sigma=0.0)[0]
    spec_path = tmp_path / "spec.json"
    spec_path.write_text(spec.model_dump_json())
    commands = [[0.3, 0.0], [0.3, 0.4], [0.2, -0.3], [0.0, 0.5], [0.4, 0.1]]
    sim = graph.start(node("sim", spec_path, "--peers", "1"), "sim")
    foreign = graph.start([PYTHON, str(FOREIGN), "controller", json.dumps(commands), "0.5"], "foreign")
    out, _ = foreign.communicate(timeout=90)
    assert foreign.returncode == 0, (tmp_path / "foreign.log").read_text()
    assert sim.wait(30) == 0, (tmp_path / "sim.log").read_text()
    poses = np.array([json.loads(line) for line in out.splitlines()])
    plant = make_plant(spec)
    expected = [plant.reset(spec.start).true]
    for u in commands:
        expected.append(plant.step(np.array(u), spec.dt_s).true)
    assert poses.shape == (len(commands) + 1, 3)
    assert np.max(np.abs(poses - np.array(expected))) <= 1e-6


def test_a_foreign_simulator_plays_the_plant_for_the_controller_node(tmp_path, graph):
    """The controller node against a plain rclpy simulator of the same unicycle (Euler): the
    path equals the in-process run's to 1e-6 m."""
    spec = specs(noise=0.0, sigma=0.0)[0]
    spec_path = tmp_path / "spec.json"
    spec_path.write_text(spec.model_dump_json())
    foreign = graph.start(
        [PYTHON, str(FOREIGN), "sim", json.dumps(list(spec.start)), str(spec.dt_s)], "foreign"
    )
    controller = graph.start(node("controller", spec_path, "--peers", "1"), "controller")
    out, _ = foreign.communicate(timeout=120)
    assert foreign.returncode == 0, (tmp_path / "controller.log").read_text()
    assert controller.poll() is None  # it spins until stopped
    poses = np.array([json.loads(line) for line in out.splitlines()])
    inprocess = simulate(spec.model_copy(update={"transport": "inprocess"}))
    assert inprocess.metrics["reached"]
    expected = inprocess.trajectory.true_states
    assert poses.shape == expected.shape
    assert np.max(np.abs(poses - expected)) <= 1e-6


LIST_TOPICS = (
    "import sys, time, rclpy\n"
    "rclpy.init(); n = rclpy.create_node('lister'); time.sleep(float(sys.argv[1]))\n"
    "print(sorted(t for t, _ in n.get_topic_names_and_types()))\n"
)


def test_two_runs_domains_never_see_each_other(tmp_path):
    """Two leases at once get two domains; a node on one sees the other's topics not at all."""
    with ros2_run.domain_lease() as first, ros2_run.domain_lease() as second:
        assert first != second
        spec = specs()[0]
        spec_path = tmp_path / "spec.json"
        spec_path.write_text(spec.model_dump_json())
        a, b = Graph(first, tmp_path), Graph(second, tmp_path)
        try:
            a.start(node("sim", spec_path, "--peers", "1"), "sim")  # waits for a controller: publishes odom
            mine = a.start([PYTHON, "-c", LIST_TOPICS, "5"], "mine")
            theirs = b.start([PYTHON, "-c", LIST_TOPICS, "5"], "theirs")
            seen_here, _ = mine.communicate(timeout=60)
            seen_there, _ = theirs.communicate(timeout=60)
        finally:
            a.stop()
            b.stop()
    assert "/odom" in seen_here
    assert "/odom" not in seen_there and "/ground_truth/odom" not in seen_there


def fake_python(tmp_path: Path, role: str, action: str) -> Path:
    """An interpreter that runs the real one, except for `role`'s node, which runs `action`."""
    script = tmp_path / "python"
    script.write_text(
        f'#!/bin/sh\ncase "$*" in *"ros2_nodes {role} "*) {action} ;; esac\nexec {PYTHON} "$@"\n'
    )
    script.chmod(0o755)
    return script


def own_processes(marker: str) -> list[int]:
    found = []
    for proc in Path("/proc").iterdir():
        try:
            if proc.name.isdigit() and marker.encode() in (proc / "environ").read_bytes():
                found.append(int(proc.name))
        except OSError:
            pass
    return [pid for pid in found if pid != os.getpid()]


def test_a_node_that_hangs_fails_its_run_within_the_bound(tmp_path, monkeypatch):
    marker = f"SEATER_TEST_MARK={uuid.uuid4().hex}"
    monkeypatch.setenv("SEATER_BENCH_ROS2_PYTHON", str(fake_python(tmp_path, "controller", "exec sleep 600")))
    monkeypatch.setenv(*marker.split("="))
    monkeypatch.setattr(ros2_run, "STARTUP_S", 5.0)
    started = time.monotonic()
    with pytest.raises(ros2_run.RunTimeout):
        ros2_run.simulate_ros2(specs()[0], timeout_s=5.0)
    assert time.monotonic() - started < 30
    deadline = time.monotonic() + 10
    while own_processes(marker.split("=")[1]) and time.monotonic() < deadline:
        time.sleep(0.1)
    assert own_processes(marker.split("=")[1]) == []


def test_a_node_that_dies_fails_its_run_at_once(tmp_path, monkeypatch):
    monkeypatch.setenv("SEATER_BENCH_ROS2_PYTHON", str(fake_python(tmp_path, "controller", "exit 3")))
    started = time.monotonic()
    with pytest.raises(ros2_run.NodeCrashed, match="controller node exited with 3"):
        ros2_run.simulate_ros2(specs()[0], timeout_s=60.0)
    assert time.monotonic() - started < 30


def test_sigkill_of_the_sweep_leaves_no_process(tmp_path):
    """The sweep (2 workers, ROS 2 graphs up) is SIGKILLed: every node of every run is gone."""
    config = tmp_path / "ros2-test.yaml"
    config.write_text(scenario_text().replace("max_time_s: 30.0", "max_time_s: 300.0"))
    mark = uuid.uuid4().hex
    env = dict(os.environ, SEATER_TEST_MARK=mark)
    sweep = subprocess.Popen(
        SB + ["sweep", str(config), "--workers", "2", "--out", str(tmp_path / "out")],
        env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True,
    )  # fmt: skip
    try:
        deadline = time.monotonic() + 60

        def nodes() -> list[int]:
            return [
                p for p in own_processes(mark) if b"ros2_nodes" in Path(f"/proc/{p}/cmdline").read_bytes()
            ]

        while len(nodes()) < 3 and time.monotonic() < deadline:
            time.sleep(0.2)
        assert len(nodes()) >= 3, "the runs' nodes never started"
        os.kill(sweep.pid, signal.SIGKILL)
        sweep.wait(10)
        deadline = time.monotonic() + 20
        while own_processes(mark) and time.monotonic() < deadline:
            time.sleep(0.2)
        left = own_processes(mark)
        assert left == [], [Path(f"/proc/{p}/cmdline").read_bytes() for p in left]
    finally:
        for pid in own_processes(mark):
            try:
                os.kill(pid, signal.SIGKILL)
            except OSError:
                pass


def test_lockstep_with_moving_obstacles_over_ros2_equals_the_inprocess_run(tmp_path):
    """The sim publishes the obstacles' centres each period (and their moving markers); the
    controller solves each odometry with the centres of its time: every metric equals the
    in-process run's to 1e-6."""
    over, spec = moving_run_equals_inprocess(tmp_path, "ros2")
    data = read_bag(tmp_path / "bags" / spec.run_id)
    assert len(data.steps) == over["steps"]


def read_topic(bag: Path, topic: str) -> tuple[str, list]:
    """A ROS 2 bag's topic: its type and its messages, decoded by rosbags."""
    from rosbags.highlevel import AnyReader

    with AnyReader([bag]) as reader:
        (connection,) = [c for c in reader.connections if c.topic == topic]
        messages = [reader.deserialize(raw, c.msgtype) for c, _, raw in reader.messages([connection])]
        return connection.msgtype, messages


def test_a_moving_obstacles_markers_move_with_it(tmp_path):
    spec = moving_crossing_run("ros2")
    ros2_run.simulate_ros2(spec, timeout_s=120, bag_path=tmp_path / "run.bag")
    kind, markers = read_topic(tmp_path / "run", "/obstacle_markers")
    assert kind == "visualization_msgs/msg/MarkerArray" and len(markers) > 2
    ys = [m.markers[0].pose.position.y for m in markers]
    stamps = [m.markers[0].header.stamp.sec + m.markers[0].header.stamp.nanosec * 1e-9 for m in markers]
    obstacle = spec.obstacles[0]
    assert ys == pytest.approx([obstacle.y + obstacle.velocity[1] * t for t in stamps], abs=1e-9)


MARKER_BURST = """
import sys, time, rclpy
from visualization_msgs.msg import Marker, MarkerArray
from seater_bench.ros.ros2_common import qos
rclpy.init()
node = rclpy.create_node("marker_burst")
publisher = node.create_publisher(MarkerArray, "obstacle_markers", qos("latched"))  # as the sim's
deadline = time.monotonic() + 30
while publisher.get_subscription_count() < 1 and time.monotonic() < deadline:
    time.sleep(0.05)
time.sleep(0.5)
for k in range(int(sys.argv[1])):  # as fast as Python goes: far faster than the recorder spins
    marker = Marker(id=k)
    marker.pose.position.y = float(k)
    publisher.publish(MarkerArray(markers=[marker]))
time.sleep(1.0)
"""


def test_the_recorder_keeps_every_marker_of_a_burst(tmp_path, graph):
    """Moving markers come every step on a latched topic; a recorder that falls behind (a busy
    machine) still records each one, not only the newest (it once kept 1 of 20 in CI)."""
    spec = moving_crossing_run("ros2")
    spec_path = tmp_path / "spec.json"
    spec_path.write_text(spec.model_dump_json())
    recorder = graph.start(node("record", spec_path, "--bag", str(tmp_path / "bag")), "record")
    assert recorder.stdout.readline() == "recorder ready\n"
    burst = subprocess.run(
        [PYTHON, "-c", MARKER_BURST, "200"], env=graph.env, capture_output=True, text=True, timeout=60
    )
    assert burst.returncode == 0, burst.stderr
    recorder.send_signal(signal.SIGINT)
    assert recorder.wait(30) == 0
    _, markers = read_topic(tmp_path / "bag", "/obstacle_markers")
    assert [m.markers[0].pose.position.y for m in markers] == [float(k) for k in range(200)]


def test_twist_stamped_cmd_vel_over_ros2_equals_the_inprocess_run(tmp_path):
    """ros.cmd_vel_type twist_stamped (Nav2 Jazzy's default): the same path to 1e-6 m, and
    cmd_vel is geometry_msgs/TwistStamped in frame base_link, stamped on sim time."""
    spec = next(s for s in specs() if s.seed == 0)
    spec = spec.model_copy(update={"ros": spec.ros.model_copy(update={"cmd_vel_type": "twist_stamped"})})
    result = ros2_run.simulate_ros2(spec, timeout_s=120, bag_path=tmp_path / "run.bag")
    inprocess = simulate(spec.model_copy(update={"transport": "inprocess"}))
    assert result.metrics["reached"] and result.metrics["ros_dropped_messages"] == 0
    assert_same_path(result.trajectory.as_arrays(), inprocess.trajectory.as_arrays())
    kind, commands = read_topic(tmp_path / "run", "/cmd_vel")
    assert kind == "geometry_msgs/msg/TwistStamped"
    assert {c.header.frame_id for c in commands} == {"base_link"}
    stamps = [c.header.stamp.sec + c.header.stamp.nanosec * 1e-9 for c in commands]
    assert stamps == sorted(stamps) and 0.0 <= stamps[0] and stamps[-1] <= result.metrics["sim_time_s"] + 1e-9


def test_realtime_over_ros2_reaches_the_goal_on_time_and_its_bag_gives_its_metrics(tmp_path):
    """ros.mode realtime: the controller's wall-clock timer every dt on the newest 50 Hz
    odometry; the run reaches the goal, its median command inside its period, and
    bag-metrics of its bag equals the run's record."""
    text = scenario_text().replace(
        "ros: {mode: lockstep}", "ros: {mode: realtime, odom_rate_hz: 50.0, watchdog_s: 1.0}"
    )
    config = tmp_path / "ros2-test.yaml"
    config.write_text(text)
    spec = [s for s in expand(parse_scenario(text, "ros2-test.yaml")) if s.seed == 0]
    store = ResultStore(tmp_path)
    report = run_sweep(spec, store, local_pool(1), timeout_s=120)
    assert report.failed == 0, [r.error for r in report.failures]
    record = store.load(spec[0].run_id).metrics
    assert record["reached"] and record["controller_impl"].endswith(" over ros2")
    assert 0 < record["ros_latency_median_s"] < spec[0].dt_s
    assert record["ros_deadline_misses"] <= max(1, record["steps"] // 10)  # a loaded machine is late at times
    data = read_bag(tmp_path / "bags" / spec[0].run_id)
    stamps = data.receipt_s["odom"]
    assert len(stamps) > 10 * record["steps"]  # odometry at 50 Hz, commands at 2 Hz
    out = subprocess.run(
        SB + ["bag-metrics", str(tmp_path / "bags" / spec[0].run_id), "--scenario", str(config), "--json"],
        capture_output=True, text=True, timeout=60,
    )  # fmt: skip
    assert out.returncode == 0, out.stderr
    from_bag = json.loads(out.stdout)
    for name in ("position_error_m", "rotation_error_rad", "max_trajectory_error_m", "steps", "reached"):
        assert from_bag[name] == pytest.approx(record[name], abs=1e-9), name


def test_realtime_sim_watchdog_stops_the_vehicle_when_the_controller_is_killed(tmp_path, graph):
    """Realtime, nodes started by hand: the controller drives a far target, is SIGKILLed (no zero
    twist on the way out), and the sim's watchdog (ros.watchdog_s 1 s) stops the vehicle: the
    true pose does not move from 1 s after the last applied cmd_vel on."""
    text = scenario_text().replace("ros: {mode: lockstep}", "ros: {mode: realtime, watchdog_s: 1.0}")
    spec = next(s for s in expand(parse_scenario(text, "ros2-test.yaml")) if s.seed == 0)
    spec = spec.model_copy(update={"target": (20.0, 0.0, 0.0), "waypoints": ()})  # far: still driving
    spec_path = tmp_path / "spec.json"
    spec_path.write_text(spec.model_dump_json())
    recorder = graph.start(node("record", spec_path, "--bag", str(tmp_path / "bag")), "record")
    assert "recorder ready" in recorder.stdout.readline(), (tmp_path / "record.log").read_text()
    controller = graph.start(node("controller", spec_path), "controller")
    sim = graph.start(node("sim", spec_path), "sim")
    deadline = time.monotonic() + 90
    while b"controller ready" not in (tmp_path / "controller.log").read_bytes():
        assert time.monotonic() < deadline and controller.poll() is None, "the controller did not start"
        time.sleep(0.1)
    time.sleep(4.0)  # let it drive a while
    os.killpg(controller.pid, signal.SIGKILL)
    controller.wait(10)
    time.sleep(2.5)
    os.killpg(recorder.pid, signal.SIGINT)
    assert recorder.wait(30) == 0, (tmp_path / "record.log").read_text()
    assert sim.poll() is None  # still publishing, the vehicle stopped
    data = read_bag(tmp_path / "bag", "ground_truth/odom")
    driven = [
        t
        for t, (source, v, _w) in zip(data.receipt_s["cmd_vel_applied"], data.applied)
        if source == "cmd_vel"
    ]
    assert driven and max(abs(v) for source, v, _w in data.applied if source == "cmd_vel") > 0.1, (
        "it never drove"
    )
    stops = [a for a in data.applied if a[0] == "watchdog"]
    assert stops and stops[0][1:] == (0.0, 0.0)
    after = data.pose_stamps > max(driven) + spec.ros.watchdog_s + 0.2  # + a loaded machine's wake-ups
    assert np.sum(after) > 10, "the sim stopped publishing"
    still = data.poses[after]
    assert np.max(np.abs(still - still[0])) == 0.0, "the vehicle still moved after the watchdog time"


# --- bad input: one line, exit 2 ------------------------------------------------------------


def one_line_exit_2(out: subprocess.CompletedProcess) -> str:
    assert out.returncode == 2, (out.stdout, out.stderr)
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in out.stderr, out.stderr
    return lines[0]


def test_a_ros2_environment_without_one_message_package_says_how_to_install(tmp_path):
    shadow = tmp_path / "shadow" / "visualization_msgs"
    shadow.mkdir(parents=True)
    (shadow / "__init__.py").write_text("raise ImportError('No module named visualization_msgs')\n")
    python = tmp_path / "python"
    python.write_text(f'#!/bin/sh\nPYTHONPATH={shadow.parent} exec {PYTHON} "$@"\n')
    python.chmod(0o755)
    config = tmp_path / "ros2-test.yaml"
    config.write_text(scenario_text())
    env = dict(os.environ, SEATER_BENCH_ROS2_PYTHON=str(python))
    out = subprocess.run(
        SB + ["sweep", str(config), "--out", str(tmp_path / "out")],
        env=env,
        capture_output=True,
        text=True,
        timeout=120,
    )
    line = one_line_exit_2(out)
    assert "make ros2-deps" in line and "visualization_msgs" in line


def test_a_ros_domain_id_out_of_range_is_one_line(tmp_path):
    spec_path = tmp_path / "spec.json"
    spec_path.write_text(specs()[0].model_dump_json())
    env = dict(ros2_run.ros2_env(0, tmp_path), ROS_DOMAIN_ID="300")
    out = subprocess.run(node("sim", spec_path), env=env, capture_output=True, text=True, timeout=60)
    assert "ROS_DOMAIN_ID '300'" in one_line_exit_2(out)


def test_a_bag_from_a_foreign_graph_with_other_topics_is_one_line(tmp_path):
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS2_JAZZY)
    bag = tmp_path / "foreign"
    with Writer(bag, version=9, storage_plugin=StoragePlugin.MCAP) as writer:
        odom = writer.add_connection("/robot/base/odometry", "nav_msgs/msg/Odometry", typestore=store)
        msg = store.types["nav_msgs/msg/Odometry"]
        header = store.types["std_msgs/msg/Header"](store.types["builtin_interfaces/msg/Time"](0, 0), "odom")
        pose = store.types["geometry_msgs/msg/PoseWithCovariance"](
            store.types["geometry_msgs/msg/Pose"](
                store.types["geometry_msgs/msg/Point"](0.0, 0.0, 0.0),
                store.types["geometry_msgs/msg/Quaternion"](0.0, 0.0, 0.0, 1.0),
            ),
            np.zeros(36),
        )
        twist = store.types["geometry_msgs/msg/TwistWithCovariance"](
            store.types["geometry_msgs/msg/Twist"](
                store.types["geometry_msgs/msg/Vector3"](0.0, 0.0, 0.0),
                store.types["geometry_msgs/msg/Vector3"](0.0, 0.0, 0.0),
            ),
            np.zeros(36),
        )
        writer.write(odom, 1, store.serialize_cdr(msg(header, "base_link", pose, twist), msg.__msgtype__))
    config = tmp_path / "ros2-test.yaml"
    config.write_text(scenario_text())
    out = subprocess.run(
        SB + ["bag-metrics", str(bag), "--scenario", str(config)], capture_output=True, text=True, timeout=60
    )
    line = one_line_exit_2(out)
    assert "robot/base/odometry" in line


# The type hash a real Jazzy install gives tf2_msgs/msg/TFMessage: it is in the key expressions
# rmw_zenoh gives /tf and /tf_static on live Jazzy graphs
# ("tf2_msgs::msg::dds_::TFMessage_/RIHS01_e369d0f0...": in public code declaring rmw_zenoh's
# liveliness tokens for /tf, and in two independent captures of a live Jazzy graph's keys).
JAZZY_TFMESSAGE_HASH = "RIHS01_e369d0f05a23ae52508854b66f6aa0437f3449d652e8cbf22d5abe85d020f087"
TYPE_HASHES = """
import sys, time, rclpy
from geometry_msgs.msg import TransformStamped
from tf2_msgs.msg import TFMessage
rclpy.init()
node = rclpy.create_node("type_hashes")
node.create_publisher(TFMessage, "/tf", 1)
node.create_publisher(TransformStamped, "transform", 1)
deadline = time.monotonic() + 20
while len(node.get_publishers_info_by_topic("/tf")) < 1 and time.monotonic() < deadline:
    time.sleep(0.05)
for topic in ("/tf", "/transform"):
    for info in node.get_publishers_info_by_topic(topic):
        print(info.topic_type, info.topic_type_hash)
"""


def test_the_built_tf2_msgs_has_jazzys_own_type_hash(tmp_path):
    """build_tf2_msgs.py's TFMessage announces on the graph the type hash Jazzy's own tf2_msgs
    has (ros2/geometry2, jazzy), beside the PyPI wheel's TransformStamped it is made of."""
    with ros2_run.domain_lease() as domain:
        out = subprocess.run(
            [PYTHON, "-c", TYPE_HASHES], env=ros2_run.ros2_env(domain, tmp_path),
            capture_output=True, text=True, timeout=60,
        )  # fmt: skip
    assert out.returncode == 0, out.stderr
    hashes = dict(line.split() for line in out.stdout.splitlines())
    assert hashes["tf2_msgs/msg/TFMessage"] == JAZZY_TFMESSAGE_HASH
    assert hashes["geometry_msgs/msg/TransformStamped"].startswith("RIHS01_")


def test_the_nodes_spin_on_rclpys_events_executor():
    """The nodes and the recorder use rclpy's EventsExecutor (ros2_common.executor_of), which the
    pinned rclpy has; the SingleThreadedExecutor only where it is missing."""
    check = (
        "import rclpy\n"
        "from seater_bench.ros.ros2_common import executor_class, executor_of\n"
        "from rclpy.experimental import EventsExecutor\n"
        "rclpy.init()\n"
        "executor = executor_of(rclpy.create_node('probe'))\n"
        "print(executor_class() is EventsExecutor, type(executor).__name__)\n"
    )
    with ros2_run.domain_lease() as domain:
        env = ros2_run.ros2_env(domain, None)
        out = subprocess.run([PYTHON, "-c", check], env=env, capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stderr
    assert out.stdout.split() == ["True", "EventsExecutor"]
