"""Bags of every kind a user can hand `bag-metrics`: wrong message types, damaged payloads,
stamps out of order, and a foreign bag scored whole. First the named cases (each through the real
CLI), then a Hypothesis property over ROS 1 and ROS 2 bags written here with rosbags."""

from __future__ import annotations

import json
import math
import resource
import subprocess
import sys
import time
import warnings
from pathlib import Path

import pytest
from hypothesis import event, example, given
from hypothesis import strategies as st
from typer.testing import CliRunner

rosbags = pytest.importorskip("rosbags")

from seater_bench.cli import app  # noqa: E402 - after the importorskip
from tests.helpers import fuzz_settings  # noqa: E402

SB = [sys.executable, "-m", "seater_bench"]
ODOMETRY, TWIST, TWIST_STAMPED, STRING = (
    "nav_msgs/msg/Odometry",
    "geometry_msgs/msg/Twist",
    "geometry_msgs/msg/TwistStamped",
    "std_msgs/msg/String",
)
STORAGES = ("ros1", "sqlite3", "mcap")
# Each named case starts the CLI (about a CPU second): make test-fast runs it on the first storage
# or value, make test on all of them.
FIRST_FAST = ("ros1", *(pytest.param(s, marks=pytest.mark.slow) for s in STORAGES[1:]))
SCENARIO = """
name: bag-fuzz
grid: {cases: [{dt_s: 0.5, horizon: 10}]}
start: [0.0, 0.0, 0.0]
targets: [[1.0, 0.0, 0.0]]
obstacles: [{x: 1.5, y: 0.0, diameter_m: 0.2}]
"""
# Along x to the target (1, 0), within the goal tolerances at index 4, then on to x = 1.6, into
# the obstacle at (1.5, 0).
GOAL_THEN_ON = [(0.0, 0.0), (0.25, 0.0), (0.5, 0.0), (0.75, 0.0), (1.0, 0.02), (1.3, 0.0), (1.6, 0.0)]


def message(store, msgtype: str, x: float, y: float, t_ns: int, v: float = 0.5, w: float = 0.0):
    """A message of `msgtype` in `store` (a pose, a command or a string)."""
    types = store.types
    Vec, Twist = types["geometry_msgs/msg/Vector3"], types["geometry_msgs/msg/Twist"]
    Header, Time = types["std_msgs/msg/Header"], types["builtin_interfaces/msg/Time"]
    fields = {"stamp": Time(sec=t_ns // 10**9, nanosec=t_ns % 10**9), "frame_id": "odom"}
    if "seq" in Header.__dataclass_fields__:  # ROS 1
        fields["seq"] = 0
    header = Header(**fields)
    twist = Twist(linear=Vec(x=v, y=0.0, z=0.0), angular=Vec(x=0.0, y=0.0, z=w))
    if msgtype == TWIST:
        return twist
    if msgtype == TWIST_STAMPED:
        return types[TWIST_STAMPED](header=header, twist=twist)
    if msgtype == STRING:
        return types[STRING](data="not a pose")
    import numpy as np

    Pose, Point, Quat = (types[f"geometry_msgs/msg/{name}"] for name in ("Pose", "Point", "Quaternion"))
    return types[ODOMETRY](
        header=header,
        child_frame_id="base_link",
        pose=types["geometry_msgs/msg/PoseWithCovariance"](
            pose=Pose(position=Point(x=x, y=y, z=0.0), orientation=Quat(x=0.0, y=0.0, z=0.0, w=1.0)),
            covariance=np.zeros(36),
        ),
        twist=types["geometry_msgs/msg/TwistWithCovariance"](twist=twist, covariance=np.zeros(36)),
    )


def write_bag(
    path: Path,
    storage: str,
    poses=GOAL_THEN_ON,
    odom_type: str = ODOMETRY,
    cmd_type: str = TWIST,
    stamp_order: list[int] | None = None,
    damage: tuple[str, int, int] | None = None,
    commands: list[tuple[float, float]] | None = None,
    steps: list[list[float]] | None = None,
) -> Path:
    """A bag of `poses` on odom, 0.5 s apart (stamps in `stamp_order`, default increasing), and a
    cmd_vel message after each but the last (v, omega from `commands`, default 0.5, 0).
    damage (topic, index, cut): that message's payload cut to `cut` bytes, or with its last
    `-cut` bytes flipped when cut < 0. steps: seater_bench/step messages (as if recorded by a
    seater-bench run), one after each pose while they last."""
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS1_NOETIC if storage == "ros1" else Stores.ROS2_HUMBLE)
    serialize = store.serialize_ros1 if storage == "ros1" else store.serialize_cdr
    order = stamp_order if stamp_order is not None else list(range(len(poses)))

    def payload(topic: str, index: int, msg) -> bytes:
        data = bytes(serialize(msg, msg.__msgtype__))
        if damage is None or damage[:2] != (topic, index):
            return data
        cut = damage[2]
        return data[:cut] if cut >= 0 else data[:cut] + bytes(b ^ 0xFF for b in data[cut:])

    if storage == "ros1":
        from rosbags.rosbag1 import Writer as Ros1Writer

        path = path.with_suffix(".bag")
        writer = Ros1Writer(path)
    else:
        from rosbags.rosbag2 import StoragePlugin, Writer

        plugin = StoragePlugin.MCAP if storage == "mcap" else StoragePlugin.SQLITE3
        writer = Writer(path, version=9, storage_plugin=plugin)
    with writer:
        odom = writer.add_connection("/odom", odom_type, typestore=store)
        cmd = writer.add_connection("/cmd_vel", cmd_type, typestore=store)
        step_type = "std_msgs/msg/Float64MultiArray"
        step = writer.add_connection("/seater_bench/step", step_type, typestore=store) if steps else None
        for k, (x, y) in enumerate(poses):
            t_ns = 1_000_000_000 + k * 500_000_000  # when recorded: always increasing
            stamp_ns = 1_000_000_000 + order[k] * 500_000_000
            writer.write(odom, t_ns, payload("odom", k, message(store, odom_type, x, y, stamp_ns)))
            if k < len(poses) - 1:
                v, w = commands[k] if commands is not None and k < len(commands) else (0.5, 0.0)
                command = message(store, cmd_type, 0, 0, t_ns, v, w)
                writer.write(cmd, t_ns + 1000, payload("cmd_vel", k, command))
            if step is not None and k < len(steps):
                import numpy as np

                layout = store.types["std_msgs/msg/MultiArrayLayout"](dim=[], data_offset=0)
                record = store.types[step_type](layout=layout, data=np.array(steps[k], dtype=float))
                writer.write(step, t_ns + 2000, bytes(serialize(record, step_type)))
    return path


def damage_file(path: Path, where: float, length: int) -> None:
    """The bag's own bytes damaged (of a ROS 2 bag folder: its storage file): from `where` (a
    fraction of the size) on, `length` bytes flipped, or the file cut there when length < 0."""
    if path.is_dir():
        path = next(p for p in sorted(path.iterdir()) if p.suffix in (".db3", ".mcap"))
    data = bytearray(path.read_bytes())
    start = int(where * len(data))
    if length < 0:
        del data[start:]
    else:
        data[start : start + length] = bytes(b ^ 0xFF for b in data[start : start + length])
    path.write_bytes(bytes(data))


def scenario_file(folder: Path) -> Path:
    config = folder / "bag-fuzz.yaml"
    config.write_text(SCENARIO)
    return config


def cli(bag: Path, config: Path, *extra: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        SB + ["bag-metrics", str(bag), "--scenario", str(config), *extra],
        capture_output=True,
        text=True,
        timeout=60,
    )


def one_error_line(out: subprocess.CompletedProcess) -> str:
    assert out.returncode == 2, out.stderr
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in out.stderr, out.stderr
    return lines[0]


# --- the named cases -------------------------------------------------------------------------


@pytest.mark.parametrize("storage", FIRST_FAST)
def test_odom_of_the_wrong_type_names_topic_type_and_expected_type(tmp_path, storage):
    bag = write_bag(tmp_path / "string-odom", storage, odom_type=STRING)
    line = one_error_line(cli(bag, scenario_file(tmp_path)))
    assert "'odom'" in line and "std_msgs/msg/String" in line and "nav_msgs/msg/Odometry" in line


def test_cmd_vel_of_the_wrong_type_names_topic_type_and_expected_types(tmp_path):
    bag = write_bag(tmp_path / "odometry-cmd", "sqlite3", cmd_type=ODOMETRY)
    line = one_error_line(cli(bag, scenario_file(tmp_path)))
    assert "'cmd_vel'" in line and "nav_msgs/msg/Odometry" in line and TWIST in line and TWIST_STAMPED in line


def test_odom_topic_naming_the_command_topic_is_a_type_error(tmp_path):
    bag = write_bag(tmp_path / "bag", "ros1")
    line = one_error_line(cli(bag, scenario_file(tmp_path), "--odom-topic", "cmd_vel"))
    assert "'cmd_vel'" in line and TWIST in line and "expected nav_msgs/msg/Odometry" in line


def test_odom_topic_that_is_also_the_command_topic_is_refused(tmp_path):
    bag = write_bag(tmp_path / "bag", "ros1", cmd_type=ODOMETRY)
    line = one_error_line(cli(bag, scenario_file(tmp_path), "--odom-topic", "cmd_vel"))
    assert "both 'cmd_vel'" in line


@pytest.mark.parametrize("storage", FIRST_FAST)
@pytest.mark.parametrize("cut", [10, pytest.param(100, marks=pytest.mark.slow)])
def test_damaged_message_names_its_topic_and_index(tmp_path, storage, cut):
    bag = write_bag(tmp_path / "damaged", storage, damage=("odom", 2, cut))
    line = one_error_line(cli(bag, scenario_file(tmp_path)))
    assert "'odom'" in line and "message 2" in line


@pytest.mark.parametrize("storage", FIRST_FAST[:2])
def test_stamps_that_go_backwards_are_refused(tmp_path, storage):
    # Recorded in order, but the header stamps of poses 3 and 4 are swapped: 1.5 s before 1.0 s
    # would otherwise give a negative time to goal.
    bag = write_bag(tmp_path / "shuffled", storage, stamp_order=[0, 1, 3, 2, 4, 5, 6])
    line = one_error_line(cli(bag, scenario_file(tmp_path)))
    assert "'odom'" in line and "backwards" in line and "message 3" in line


@pytest.mark.parametrize(
    "bad", [math.nan, *(pytest.param(bad, marks=pytest.mark.slow) for bad in (math.inf, 1e308))]
)
def test_a_non_finite_or_huge_pose_is_refused_naming_its_index(tmp_path, bad):
    bag = write_bag(tmp_path / "bad", "mcap", poses=[(0.0, 0.0), (bad, 0.0), (1.0, 0.0)])
    line = one_error_line(cli(bag, scenario_file(tmp_path)))
    assert "'odom'" in line and "message 1" in line and "not finite or beyond" in line


def test_a_non_finite_command_is_refused_naming_its_index(tmp_path):
    bag = write_bag(tmp_path / "bad", "ros1", commands=[(0.5, 0.0), (0.5, 0.0), (0.5, math.inf)])
    line = one_error_line(cli(bag, scenario_file(tmp_path)))
    assert "'cmd_vel'" in line and "message 2" in line and "not finite" in line


@pytest.mark.parametrize("storage", FIRST_FAST[:2])
def test_foreign_bag_is_scored_whole_with_the_first_goal_reach_apart(tmp_path, storage):
    bag = write_bag(tmp_path / "overshoot", storage)
    out = cli(bag, scenario_file(tmp_path), "--json")
    assert out.returncode == 0, out.stderr
    m = json.loads(out.stdout)
    # The final errors: the last pose (1.6, 0), not the first within the tolerances (1.0, 0.02).
    assert m["position_error_m"] == pytest.approx(0.6)
    # The first goal-reach: pose 4, 2.0 s after the first pose.
    assert m["reached"] is True and m["time_to_goal_s"] == pytest.approx(2.0)
    assert m["first_reach_position_error_m"] == pytest.approx(0.02)
    assert m["first_reach_rotation_error_rad"] == pytest.approx(0.0)
    assert m["sim_time_s"] == pytest.approx(3.0)  # 7 poses 0.5 s apart
    # The obstacle at (1.5, 0) is passed through after the goal-reach: a collision.
    assert m["min_obstacle_distance_m"] == pytest.approx(0.0, abs=1e-9)
    assert m["min_clearance_m"] < 0
    assert m["passed"] is False


def test_foreign_bag_that_never_reaches_the_goal_has_no_first_reach_errors(tmp_path):
    bag = write_bag(tmp_path / "short", "sqlite3", poses=GOAL_THEN_ON[:3])
    out = cli(bag, scenario_file(tmp_path), "--json")
    assert out.returncode == 0, out.stderr
    m = json.loads(out.stdout)
    assert m["reached"] is False and m["time_to_goal_s"] is None
    assert m["first_reach_position_error_m"] is None and m["first_reach_rotation_error_rad"] is None
    assert m["position_error_m"] == pytest.approx(0.5)


# --- the property ----------------------------------------------------------------------------

runner = CliRunner()
MESSAGE_TYPES = (ODOMETRY, TWIST, TWIST_STAMPED, STRING)
# Near the path to the goal (reached, overshot, collided) or anywhere, now and then not finite.
pose = st.one_of(
    st.sampled_from(GOAL_THEN_ON),
    st.tuples(st.floats(-0.5, 2.0), st.floats(-0.5, 0.5)),
    st.tuples(st.floats(-1e6, 1e6), st.floats(-1e6, 1e6)),
    st.tuples(st.sampled_from([math.nan, math.inf, -math.inf, 1e308]), st.floats(-1.0, 1.0)),
    st.tuples(st.floats(allow_nan=False), st.floats(allow_nan=False)),
)


any_float = st.floats(allow_subnormal=False)


# A step record of the right length (12 fields), usually plausible, or of any length.
step_record = st.one_of(
    st.lists(st.floats(0.0, 3.0), min_size=12, max_size=12),
    st.lists(any_float, min_size=12, max_size=12),
    st.lists(st.floats(0.0, 3.0), max_size=15),
)


def mostly(value, other: st.SearchStrategy) -> st.SearchStrategy:
    """`value` about three times in four, else `other`: each fault alone, often a valid bag."""
    return st.one_of(st.just(value), st.just(value), st.just(value), other)


@st.composite
def bags(draw):
    n = draw(st.integers(min_value=0, max_value=7))
    damage = st.tuples(
        st.sampled_from(["odom", "cmd_vel"]),
        st.integers(min_value=0, max_value=max(n - 1, 0)),
        st.integers(min_value=-40, max_value=80),
    )
    file_damage = st.tuples(st.floats(0.0, 1.0), st.integers(min_value=-64, max_value=64))
    return {
        "storage": draw(st.sampled_from(STORAGES)),
        "poses": draw(st.lists(pose, min_size=n, max_size=n)),
        "steps": draw(mostly(None, st.lists(step_record, max_size=n + 1))),
        "commands": draw(mostly(None, st.lists(st.tuples(any_float, any_float), max_size=n))),
        "odom_type": draw(mostly(ODOMETRY, st.sampled_from(MESSAGE_TYPES))),
        "cmd_type": draw(mostly(TWIST, st.sampled_from(MESSAGE_TYPES))),
        "stamp_order": draw(mostly(None, st.permutations(list(range(n))))),
        "damage": draw(mostly(None, damage)),
        "file_damage": draw(mostly(None, file_damage)),
    }


@fuzz_settings(25)
@given(bag=bags(), odom_topic=mostly(None, st.sampled_from(["odom", "cmd_vel", "nothing"])))
@example(
    bag={
        "storage": "ros1",
        "poses": GOAL_THEN_ON,
        "odom_type": STRING,
        "cmd_type": ODOMETRY,
        "stamp_order": None,
        "damage": None,
    },
    odom_topic=None,
)
@example(  # found by Hypothesis: cmd_vel is an Odometry, read as the path and as the commands
    bag={
        "storage": "ros1",
        "poses": [(0.0, 0.0), (0.0, 0.0)],
        "odom_type": ODOMETRY,
        "cmd_type": ODOMETRY,
        "stamp_order": None,
        "damage": None,
    },
    odom_topic="cmd_vel",
)
@example(  # found by hand: coordinates near the float limit overflow the path metrics
    bag={
        "storage": "ros1",
        "poses": [(1e308, 0.0), (-1e308, 0.5), (1e308, 1e308)],
        "odom_type": ODOMETRY,
        "cmd_type": TWIST,
        "stamp_order": None,
        "damage": None,
    },
    odom_topic=None,
)
@example(  # found by hand: commands that are not finite, or whose changes overflow
    bag={
        "storage": "sqlite3",
        "poses": GOAL_THEN_ON,
        "commands": [(math.inf, 0.0), (math.inf, -math.inf), (math.nan, 1e308), (-1e308, 1.0)],
        "odom_type": ODOMETRY,
        "cmd_type": TWIST,
        "stamp_order": None,
        "damage": None,
    },
    odom_topic=None,
)
@example(
    bag={
        "storage": "mcap",
        "poses": GOAL_THEN_ON,
        "commands": [(1e308, 0.0), (-1e308, -1e308), (1e308, 1e308)],
        "odom_type": ODOMETRY,
        "cmd_type": TWIST_STAMPED,
        "stamp_order": None,
        "damage": None,
    },
    odom_topic=None,
)
def test_any_bag_gives_metrics_or_one_error_line(tmp_path_factory, bag, odom_topic):
    folder = tmp_path_factory.mktemp("bag")
    bag = dict(bag)
    file_damage = bag.pop("file_damage", None)
    path = write_bag(folder / "fuzz", **bag)
    if file_damage is not None:
        damage_file(path, *file_damage)
    args = ["bag-metrics", str(path), "--scenario", str(scenario_file(folder)), "--json"]
    if odom_topic is not None:
        args += ["--odom-topic", odom_topic]
    started, peak_kb = time.perf_counter(), resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")  # each would be two more lines on a real stderr
        result = runner.invoke(app, args)
    elapsed = time.perf_counter() - started
    event(f"exit {result.exit_code}")  # --hypothesis-show-statistics: how often each outcome
    assert result.exit_code in (0, 2), (result.exc_info, result.stderr)
    assert "Traceback" not in result.output
    assert caught == [], [str(w.message) for w in caught]
    assert len(result.stderr.strip().splitlines()) <= 3, result.stderr
    assert elapsed <= 5.0
    # The bag's own memory: how far it raised this process's peak (ru_maxrss only grows; the
    # process's whole peak is what the tests before this one left, 566 MB in one CI run).
    assert resource.getrusage(resource.RUSAGE_SELF).ru_maxrss - peak_kb < 200_000  # KiB
    if result.exit_code == 0:
        json.loads(result.stdout)
