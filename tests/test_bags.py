"""`seater-bench bag-metrics` on bags written here with rosbags (ROS 2: sqlite3 and mcap), and the
CLI's one-line errors. No ROS install needed (the ROS 1 bags of real runs: tests/test_ros.py)."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

rosbags = pytest.importorskip("rosbags")

ROOT = Path(__file__).resolve().parents[1]
SB = [sys.executable, "-m", "seater_bench"]

SCENARIO = """
name: bag-test
grid: {cases: [{dt_s: 0.5, horizon: 10}]}
start: [0.0, 0.0, 0.0]
targets: [[1.0, 0.0, 0.0]]
obstacles: [{x: 0.5, y: 0.5, diameter_m: 0.2}]
"""


def write_ros2_bag(path: Path, storage: str, with_odom: bool = True) -> None:
    """Five odometry poses along x, 0.5 s apart, the last (1.0, 0.02) within the goal
    tolerance; four cmd_vel messages (v 0.5, 0.5, 0.5, 0.3; omega 0, 0.1, 0, 0)."""
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS2_HUMBLE)
    Odometry, Twist = store.types["nav_msgs/msg/Odometry"], store.types["geometry_msgs/msg/Twist"]
    Header, Time = store.types["std_msgs/msg/Header"], store.types["builtin_interfaces/msg/Time"]
    Pose, PoseCov = store.types["geometry_msgs/msg/Pose"], store.types["geometry_msgs/msg/PoseWithCovariance"]
    Point, Quat = store.types["geometry_msgs/msg/Point"], store.types["geometry_msgs/msg/Quaternion"]
    Vec, TwistCov = (
        store.types["geometry_msgs/msg/Vector3"],
        store.types["geometry_msgs/msg/TwistWithCovariance"],
    )
    import numpy as np

    plugin = StoragePlugin.MCAP if storage == "mcap" else StoragePlugin.SQLITE3
    with Writer(path, version=9, storage_plugin=plugin) as writer:
        odom = writer.add_connection("/odom", Odometry.__msgtype__, typestore=store) if with_odom else None
        cmd = writer.add_connection("/cmd_vel", Twist.__msgtype__, typestore=store)
        xs, ys = [0.0, 0.25, 0.5, 0.75, 1.0], [0.0, 0.0, 0.0, 0.0, 0.02]
        for k, (x, y) in enumerate(zip(xs, ys)):
            t_ns = 1_000_000_000 + k * 500_000_000
            if odom is not None:
                msg = Odometry(
                    header=Header(stamp=Time(sec=t_ns // 10**9, nanosec=t_ns % 10**9), frame_id="odom"),
                    child_frame_id="base_link",
                    pose=PoseCov(
                        pose=Pose(
                            position=Point(x=x, y=y, z=0.0), orientation=Quat(x=0.0, y=0.0, z=0.0, w=1.0)
                        ),
                        covariance=np.zeros(36),
                    ),
                    twist=TwistCov(
                        twist=Twist(linear=Vec(x=0.0, y=0.0, z=0.0), angular=Vec(x=0.0, y=0.0, z=0.0)),
                        covariance=np.zeros(36),
                    ),
                )
                writer.write(odom, t_ns, store.serialize_cdr(msg, msg.__msgtype__))
            if k < 4:
                v, w = (0.5, 0.5, 0.5, 0.3)[k], (0.0, 0.1, 0.0, 0.0)[k]
                twist = Twist(linear=Vec(x=v, y=0.0, z=0.0), angular=Vec(x=0.0, y=0.0, z=w))
                writer.write(cmd, t_ns + 1000, store.serialize_cdr(twist, twist.__msgtype__))


def bag_metrics_cli(bag: Path, scenario: Path, *extra):
    return subprocess.run(
        SB + ["bag-metrics", str(bag), "--scenario", str(scenario), *extra],
        capture_output=True,
        text=True,
        timeout=60,
    )


@pytest.mark.parametrize("storage", ["sqlite3", pytest.param("mcap", marks=pytest.mark.slow)])
def test_ros2_bag_gives_the_hand_computed_metrics(tmp_path, storage):
    bag = tmp_path / "run"
    write_ros2_bag(bag, storage)
    config = tmp_path / "bag-test.yaml"
    config.write_text(SCENARIO)
    out = bag_metrics_cli(bag, config, "--json")
    assert out.returncode == 0, out.stderr
    m = json.loads(out.stdout)
    assert m["position_error_m"] == pytest.approx(0.02)  # (1.0, 0.02) from (1, 0)
    assert m["rotation_error_rad"] == pytest.approx(0.0)
    assert m["reached"] is True and m["time_to_goal_s"] == pytest.approx(2.0)  # 5 poses 0.5 s apart
    assert m["steps"] == 4
    # The path's nearest point to the obstacle centre (0.5, 0.5) is (0.5, 0): 0.5 m; clearance
    # 0.5 - 0.15 (robot radius) - 0.1 (obstacle radius).
    assert m["min_obstacle_distance_m"] == pytest.approx(0.5)
    assert m["min_clearance_m"] == pytest.approx(0.25)
    assert m["cmd_count"] == 4
    assert m["cmd_v_mean_abs_mps"] == pytest.approx((0.5 * 3 + 0.3) / 4)
    assert m["cmd_v_max_abs_mps"] == pytest.approx(0.5)
    assert m["cmd_omega_max_abs_radps"] == pytest.approx(0.1)
    assert m["cmd_dv_mean_abs_mps"] == pytest.approx(0.2 / 3)
    assert m["cmd_domega_mean_abs_radps"] == pytest.approx(0.2 / 3)
    assert m["passed"] is True
    assert not any(k.startswith("ros_") for k in m)  # no timing topic in a foreign bag


@pytest.mark.slow
def test_bag_without_the_odom_topic_names_the_topics_it_has(tmp_path):
    bag = tmp_path / "cmd-only"
    write_ros2_bag(bag, "sqlite3", with_odom=False)
    config = tmp_path / "bag-test.yaml"
    config.write_text(SCENARIO)
    out = bag_metrics_cli(bag, config)
    assert out.returncode == 2
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1 and "no odometry topic 'odom'" in lines[0] and "it has: cmd_vel" in lines[0]
    missing = bag_metrics_cli(tmp_path / "nothing.bag", config)
    assert missing.returncode == 2 and "no such bag" in missing.stderr


def test_ros_cli_without_ros_says_how_to_install_it_and_exits_2(tmp_path):
    # PATH without rosmaster/rosbag: ROS counts as missing, whatever this machine has.
    bare = {"PATH": str(Path(sys.executable).parent), "HOME": str(tmp_path)}
    out = subprocess.run(
        SB + ["ros", "controller", str(ROOT / "configs" / "ci.yaml")],
        capture_output=True,
        text=True,
        timeout=60,
        env=bare,
    )
    assert out.returncode == 2
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1 and "make ros-deps" in lines[0] and "apt-get install ros-core" in lines[0]


def test_step_overhead_is_the_graphs_period_less_the_steps_solve_time():
    """Hand-computed: odometry received at 0, 0.1, 0.25 and 0.3 s; three steps solved in 10, 20
    and 5 ms: 0.1 - 0.01, 0.15 - 0.02, 0.05 - 0.005 s."""
    import numpy as np

    from seater_bench.ros.bags import BagData, step_overhead_s
    from seater_bench.ros.protocol import STEP_FIELDS

    steps = np.zeros((3, len(STEP_FIELDS)))
    steps[:, STEP_FIELDS.index("solve_time_s")] = [0.01, 0.02, 0.005]
    empty = np.zeros((0, 3))
    data = BagData(
        topics=["odom"], odom_topic="odom", cmd_topic="cmd_vel", poses=empty, pose_stamps=np.zeros(0),
        commands=np.zeros((0, 2)), command_stamps=np.zeros(0),
        receipt_s={"odom": np.array([0.0, 0.1, 0.25, 0.3])}, steps=steps,
    )  # fmt: skip
    assert step_overhead_s(data) == pytest.approx([0.09, 0.13, 0.045], abs=1e-12)


def test_the_steps_halves_split_the_period_where_the_command_was_received():
    """The same odometry and solves, cmd_vel received at 0.04, 0.2 and 0.26 s: the controller's
    side 0.04 - 0.01, 0.1 - 0.02, 0.01 - 0.005 s; the sim's 0.06, 0.05, 0.04 s; they sum to
    step_overhead_s."""
    import numpy as np

    from seater_bench.ros.bags import BagData, step_halves_s, step_overhead_s
    from seater_bench.ros.protocol import STEP_FIELDS

    steps = np.zeros((3, len(STEP_FIELDS)))
    steps[:, STEP_FIELDS.index("solve_time_s")] = [0.01, 0.02, 0.005]
    empty = np.zeros((0, 3))
    data = BagData(
        topics=["odom", "cmd_vel"], odom_topic="odom", cmd_topic="cmd_vel", poses=empty,
        pose_stamps=np.zeros(0), commands=np.zeros((0, 2)), command_stamps=np.zeros(0),
        receipt_s={"odom": np.array([0.0, 0.1, 0.25, 0.3]), "cmd_vel": np.array([0.04, 0.2, 0.26])},
        steps=steps,
    )  # fmt: skip
    controller, sim = step_halves_s(data)
    assert controller == pytest.approx([0.03, 0.08, 0.005], abs=1e-12)
    assert sim == pytest.approx([0.06, 0.05, 0.04], abs=1e-12)
    assert controller + sim == pytest.approx(step_overhead_s(data), abs=1e-12)
