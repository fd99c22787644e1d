"""The paper's metrics from a recorded bag: ROS 1 `.bag`, ROS 2 `.db3` / `.mcap` (via `rosbags`,
pure Python: no ROS install needed).

The path is the odometry topic's poses (nav_msgs/Odometry, by header stamp); the commands are the
cmd_vel topic (geometry_msgs/Twist or TwistStamped). A bag that seater-bench's own ROS run
recorded also has `seater_bench/step` (each control step's solve time, iterations, waypoint
index, latency), `seater_bench/done` (goal reached), `wheel_odom` and `cmd_vel_applied`; then
the metrics are exactly those of the run (metrics.compute_metrics on the same samples). Any
other bag (a real robot's) is scored whole by replaying the switching rule and goal test on its
poses: the final errors are those of the last pose, path errors, clearance and collisions cover
every pose, a step is a cmd_vel message, and the first pose within the goal tolerances gives the
time to goal and the first-reach errors.

What a bag must be (each a one-line SeaterBenchError otherwise): to be read (read_bag), every
topic read of its expected message type (protocol.MESSAGE_TYPES) and every message decodable; to
be scored (bag_metrics), the path's poses finite and their header stamps never going backwards.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import SeaterBenchError
from ..files import checked_file
from ..scenario.metric_registry import TIMING_METRICS
from ..scenario.spec import RunSpec
from ..sim.closed_loop import goal_reached, next_waypoint
from ..sim.metrics import compute_metrics, position_error, rotation_error
from ..sim.trajectory import Trajectory
from .protocol import (
    CMD_VEL_APPLIED_TOPIC,
    COMMAND_TYPES,
    DONE_TOPIC,
    MESSAGE_TYPES,
    ODOM_TOPIC,
    ODOMETRY_TYPES,
    STEP_FIELDS,
    STEP_TOPIC,
    TRUTH_TOPIC,
    WHEEL_ODOM_TOPIC,
)

# Read besides the path and command topics: what a seater-bench run records for its own metrics.
AUXILIARY_TOPICS = (STEP_TOPIC, DONE_TOPIC, ODOM_TOPIC, WHEEL_ODOM_TOPIC, CMD_VEL_APPLIED_TOPIC)
# Farther from the origin than any robot's odometry, and far below where the metrics' squared
# distances overflow (about 1e154 m): a larger coordinate is a damaged or uninitialised pose.
MAX_POSITION_M = 1e9
INSTALL_HINT = "reading bags needs the rosbags package: pip install 'seater-bench[ros]'"


def _yaw(q: Any) -> float:
    return math.atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z))


def _stamp(msg: Any, fallback_ns: int) -> float:
    header = getattr(msg, "header", None)
    if header is None:
        return fallback_ns * 1e-9
    return header.stamp.sec + header.stamp.nanosec * 1e-9


@dataclass
class BagData:
    """What bag-metrics reads from one bag: arrays in message order, stamps in seconds."""

    topics: list[str]
    odom_topic: str  # the path's topic
    cmd_topic: str
    poses: np.ndarray  # (n, 3) of the odometry topic
    pose_stamps: np.ndarray
    commands: np.ndarray  # (m, 2) v, omega of the cmd_vel topic
    command_stamps: np.ndarray
    receipt_s: dict[str, np.ndarray] = field(default_factory=dict)  # bag (receive) times per topic
    steps: np.ndarray | None = None  # (K, len(STEP_FIELDS)) from seater_bench/step
    reached: bool | None = None  # from seater_bench/done
    measured: np.ndarray | None = None  # the controller's odom, when the path is ground truth
    wheel: np.ndarray | None = None  # wheel_odom
    applied: list[tuple[str, float, float]] = field(default_factory=list)  # cmd_vel_applied


def _norm(topic: str) -> str:
    return topic.lstrip("/")


def _checked_bag(path: Path) -> None:
    """A bag file, or a ROS 2 bag folder whose files are each one (never a FIFO or device, which
    could block the reader, nor larger than the bag cap)."""
    if path.is_dir():
        for item in sorted(path.iterdir()):
            if not item.is_dir():  # rosbags reads none of a bag folder's subfolders
                checked_file(item, "bag")
    else:
        checked_file(path, "bag")


def _short(exc: BaseException) -> str:
    text = " ".join(str(exc).split()) or type(exc).__name__
    return text if len(text) <= 200 else text[:197] + "..."


def _check_types(path: Path, by_topic: dict[str, list], expected: dict[str, tuple[str, ...]]) -> None:
    for topic, types in expected.items():
        for connection in by_topic.get(topic, []):
            if connection.msgtype not in types:
                raise SeaterBenchError(
                    f"{path}: topic '{topic}' is {connection.msgtype}; expected {' or '.join(types)}"
                )


def _check_stamps(path: Path, topic: str, stamps: np.ndarray) -> None:
    backwards = np.flatnonzero(np.diff(stamps) < 0)
    if len(backwards):
        k = int(backwards[0]) + 1
        raise SeaterBenchError(
            f"{path}: topic '{topic}' header stamps go backwards at message {k} (from 0):"
            f" {stamps[k]:.9g} s after {stamps[k - 1]:.9g} s; bag-metrics needs poses in stamp order"
        )


def read_bag(path: str | Path, odom_topic: str | None = None, cmd_topic: str = "cmd_vel") -> BagData:
    """Read a bag; odom_topic None: ground_truth/odom where the bag has it, else odom.

    Raises SeaterBenchError (one line naming the topics the bag has) if the odometry topic is
    missing, and if the file is not a bag."""
    try:
        from rosbags.highlevel import AnyReader
        from rosbags.typesys import Stores, get_typestore
    except ImportError:
        raise SeaterBenchError(INSTALL_HINT) from None
    path = Path(path)
    if not path.exists():
        raise SeaterBenchError(f"{path}: no such bag file or folder")
    _checked_bag(path)
    try:
        reader = AnyReader([path], default_typestore=get_typestore(Stores.ROS1_NOETIC))
        reader.open()
    except Exception as exc:  # noqa: BLE001 - rosbags raises its own error types per format
        raise SeaterBenchError(f"{path}: cannot read as a ROS 1 or ROS 2 bag: {_short(exc)}") from None
    try:
        by_topic: dict[str, list] = {}
        for connection in reader.connections:
            by_topic.setdefault(_norm(connection.topic), []).append(connection)
        topics = sorted(by_topic)
        if odom_topic is None:
            odom_topic = TRUTH_TOPIC if TRUTH_TOPIC in by_topic else ODOM_TOPIC
        odom_topic, cmd_topic = _norm(odom_topic), _norm(cmd_topic)
        if odom_topic not in by_topic:
            raise SeaterBenchError(
                f"{path}: no odometry topic '{odom_topic}' in the bag; it has: {', '.join(topics) or 'none'}"
                " (choose one with --odom-topic)"
            )
        # The path and command topics first: `--odom-topic cmd_vel` is an odometry type error.
        expected: dict[str, tuple[str, ...]] = {odom_topic: ODOMETRY_TYPES}
        expected.setdefault(cmd_topic, COMMAND_TYPES)
        for topic in AUXILIARY_TOPICS:
            expected.setdefault(topic, MESSAGE_TYPES[topic])
        _check_types(path, by_topic, expected)
        if odom_topic == cmd_topic:
            raise SeaterBenchError(
                f"the odometry and command topics are both '{odom_topic}'; a path and its commands"
                " are different topics (--odom-topic, --cmd-topic)"
            )
        messages, receipt = _read_messages(path, reader, by_topic, list(expected))
    finally:
        reader.close()

    def poses(topic: str) -> tuple[np.ndarray, np.ndarray]:
        items = messages[topic]
        arr = np.array(
            [
                (m.pose.pose.position.x, m.pose.pose.position.y, _yaw(m.pose.pose.orientation))
                for m, _ in items
            ],
            dtype=float,
        ).reshape(-1, 3)
        return arr, np.array([_stamp(m, t) for m, t in items], dtype=float)

    def twist(msg: Any) -> tuple[float, float]:
        t = getattr(msg, "twist", msg)
        return t.linear.x, t.angular.z

    path_poses, path_stamps = poses(odom_topic)
    commands = np.array([twist(m) for m, _ in messages[cmd_topic]], dtype=float).reshape(-1, 2)
    data = BagData(
        topics=topics,
        odom_topic=odom_topic,
        cmd_topic=cmd_topic,
        poses=path_poses,
        pose_stamps=path_stamps,
        commands=commands,
        command_stamps=np.array([_stamp(m, t) for m, t in messages[cmd_topic]]),
        receipt_s={t: np.array(v) for t, v in receipt.items()},
    )
    if messages[STEP_TOPIC]:
        data.steps = _steps(path, messages[STEP_TOPIC])
    if messages[DONE_TOPIC]:
        data.reached = bool(messages[DONE_TOPIC][-1][0].data)
    if odom_topic != ODOM_TOPIC and messages[ODOM_TOPIC]:
        data.measured = poses(ODOM_TOPIC)[0]
    if messages[WHEEL_ODOM_TOPIC]:
        data.wheel = poses(WHEEL_ODOM_TOPIC)[0]
    data.applied = [
        (m.header.frame_id, m.twist.linear.x, m.twist.angular.z) for m, _ in messages[CMD_VEL_APPLIED_TOPIC]
    ]
    return data


def _read_messages(
    path: Path, reader: Any, by_topic: dict[str, list], wanted: list[str]
) -> tuple[dict[str, list], dict[str, list]]:
    """Each wanted topic's (message, bag time ns) and bag times in seconds, in bag order. A message
    that does not decode is one line naming its topic and index; so is damage in the bag's own
    structure (a chunk, an index, the database), then with the count of messages read."""
    messages: dict[str, list] = {t: [] for t in wanted}
    receipt: dict[str, list] = {t: [] for t in wanted}
    connections = [c for t in wanted for c in by_topic.get(t, [])]
    read = 0
    try:
        for connection, timestamp, raw in reader.messages(connections=connections):
            topic = _norm(connection.topic)
            try:
                msg = reader.deserialize(raw, connection.msgtype)
            except Exception as exc:  # noqa: BLE001 - each decoder fails in its own way
                raise SeaterBenchError(
                    f"{path}: topic '{topic}' message {len(messages[topic])} (from 0) is damaged:"
                    f" not a {connection.msgtype} ({_short(exc)})"
                ) from None
            messages[topic].append((msg, timestamp))
            receipt[topic].append(timestamp * 1e-9)
            read += 1
    except SeaterBenchError:
        raise
    except Exception as exc:  # noqa: BLE001 - rosbags raises its own error types per format
        raise SeaterBenchError(f"{path}: damaged bag after {read} messages read: {_short(exc)}") from None
    return messages, receipt


def _steps(path: Path, items: list) -> np.ndarray:
    rows = [list(m.data) for m, _ in items]
    bad = next((k for k, row in enumerate(rows) if len(row) != len(STEP_FIELDS)), None)
    if bad is not None:
        raise SeaterBenchError(
            f"{path}: topic '{STEP_TOPIC}' message {bad} (from 0) has {len(rows[bad])} values;"
            f" expected {len(STEP_FIELDS)} ({', '.join(STEP_FIELDS)})"
        )
    return np.array(rows, dtype=float).reshape(-1, len(STEP_FIELDS))


def _odom_receipts_and_solves(data: BagData) -> tuple[np.ndarray, np.ndarray]:
    """The recorder's receipt time of each odometry message and each step's solve time [s]."""
    if data.steps is None:
        raise SeaterBenchError(f"{STEP_TOPIC}: no messages: not a bag of a seater-bench run")
    odom = np.asarray(data.receipt_s.get(ODOM_TOPIC, ()), dtype=float)
    return odom, data.steps[:, STEP_FIELDS.index("solve_time_s")]


def step_overhead_s(data: BagData) -> np.ndarray:
    """Per control step of a lockstep run: the graph's period, the receipt of odom k+1 minus
    that of odom k (the recorder's clock), minus step k's solve time [s]
    (benchmarks/ros_overhead.py; docs/ros.md#measured-overhead)."""
    odom, solve = _odom_receipts_and_solves(data)
    n = max(0, min(len(odom) - 1, len(solve)))
    return np.diff(odom)[:n] - solve[:n]


def step_halves_s(data: BagData) -> tuple[np.ndarray, np.ndarray]:
    """step_overhead_s split where the command crosses (the recorder's receipts): per step k,
    the controller's side, cmd_vel k's receipt minus odom k's less step k's solve time, and the
    simulator's, odom k+1's receipt minus cmd_vel k's [s]."""
    odom, solve = _odom_receipts_and_solves(data)
    command = np.asarray(data.receipt_s.get(data.cmd_topic, ()), dtype=float)
    n = max(0, min(len(odom) - 1, len(command), len(solve)))
    return command[:n] - odom[:n] - solve[:n], odom[1 : n + 1] - command[:n]


def replay(spec: RunSpec, poses: np.ndarray) -> tuple[int, np.ndarray, int | None]:
    """The switching rule and goal test on each recorded pose: (final waypoint index, index per
    sample, first sample at which the goal is reached or None), over every pose: the recording
    goes on after the goal-reach."""
    index, indices, goal_at = 0, [], None
    for k, pose in enumerate(poses):
        if spec.waypoints:
            index = next_waypoint(index, pose, spec)
        indices.append(index)
        last = not spec.waypoints or index == len(spec.waypoints) - 1
        if goal_at is None and last and goal_reached(pose, spec):
            goal_at = k
    return index, np.array(indices, dtype=int), goal_at


def trajectory_from_bag(data: BagData, spec: RunSpec) -> Trajectory:
    """The samples of a bag as a closed_loop.Trajectory (see the module docstring)."""
    poses = data.poses
    if data.steps is not None:  # a seater-bench run: its own step records
        col = {name: i for i, name in enumerate(STEP_FIELDS)}
        steps = data.steps
        applied = np.array([(v, w) for source, v, w in data.applied if source != "watchdog"]).reshape(-1, 2)
        return Trajectory(
            dt_s=spec.dt_s,
            true_states=poses,
            measured_states=data.measured if data.measured is not None else poses,
            commanded=steps[:, [col["v"], col["omega"]]],
            applied=applied,
            solve_times=steps[:, col["solve_time_s"]],
            cpu_solve_times=steps[:, col["cpu_time_s"]],
            iterations=steps[:, col["iterations"]].astype(int),
            solver_success=steps[:, col["success"]].astype(bool),
            reached=bool(data.reached),
            odometry_states=data.wheel if data.wheel is not None else poses,
            waypoint_index=steps[:, col["waypoint_index"]].astype(int),
        )
    _index, indices, goal_at = replay(spec, poses)
    return Trajectory(
        dt_s=spec.dt_s,
        true_states=poses,
        measured_states=poses,
        commanded=data.commands,
        applied=data.commands,
        solve_times=np.zeros(0),
        iterations=np.zeros(0, dtype=int),
        solver_success=np.zeros(0, dtype=bool),
        reached=goal_at is not None,
        odometry_states=data.wheel if data.wheel is not None else poses,
        waypoint_index=indices,
    )


def control_stats(commands: np.ndarray) -> dict[str, float]:
    """Of the commands (v, omega): mean and max |v|, max |omega|, and the mean |change| between
    consecutive commands (smoothness)."""
    if len(commands) == 0:
        return {}
    # Commands near the float limit: their sums and changes are inf, without a warning.
    with np.errstate(over="ignore"):
        change = np.abs(np.diff(commands, axis=0)) if len(commands) > 1 else np.zeros((1, 2))
        return {
            "cmd_count": len(commands),
            "cmd_v_mean_abs_mps": float(np.mean(np.abs(commands[:, 0]))),
            "cmd_v_max_abs_mps": float(np.max(np.abs(commands[:, 0]))),
            "cmd_omega_max_abs_radps": float(np.max(np.abs(commands[:, 1]))),
            "cmd_dv_mean_abs_mps": float(np.mean(change[:, 0])),
            "cmd_domega_mean_abs_radps": float(np.mean(change[:, 1])),
        }


def ros_metrics(data: BagData, spec: RunSpec) -> dict:
    """Of a seater-bench run: odom -> cmd_vel latency (median, max), deadline misses, messages
    dropped (odometry gaps seen by the controller + commands the simulator never applied)."""
    if data.steps is None:
        return {}

    col = {name: i for i, name in enumerate(STEP_FIELDS)}
    steps = data.steps
    if len(steps) == 0:
        return {}
    latency = steps[:, col["latency_s"]]
    received = sum(1 for source, _v, _w in data.applied if source != "watchdog")
    gaps = int(steps[-1, col["odom_gaps"]]) if spec.ros.mode == "lockstep" else 0
    return {
        "ros_latency_median_s": float(np.median(latency)),
        "ros_latency_p95_s": float(np.percentile(latency, 95)),
        "ros_latency_max_s": float(np.max(latency)),
        "ros_deadline_misses": int(np.sum(steps[:, col["deadline_miss"]])),
        "ros_dropped_messages": gaps + max(0, len(steps) - received),
    }


def bag_metrics(
    path: str | Path, spec: RunSpec, odom_topic: str | None = None, cmd_topic: str = "cmd_vel"
) -> dict:
    """Every metric of metrics.compute_metrics from a bag, plus control statistics (and of a
    seater-bench run, the ROS-only ones). Timing metrics a bag cannot know are left out."""
    data = read_bag(path, odom_topic, cmd_topic)
    if len(data.poses) == 0:
        raise SeaterBenchError(f"{path}: the odometry topic has no messages")
    # Refused here, not in read_bag: a bag may record NaN odometry on purpose (a fault injected),
    # but a path with a NaN pose has no errors, clearance or goal-reach to score.
    finite = np.all(np.isfinite(data.poses), axis=1)
    bad = np.flatnonzero(~finite | np.any(np.abs(np.nan_to_num(data.poses[:, :2])) > MAX_POSITION_M, axis=1))
    if len(bad):
        raise SeaterBenchError(
            f"{path}: topic '{data.odom_topic}' message {int(bad[0])} (from 0): the pose"
            f" ({', '.join(f'{v:g}' for v in data.poses[bad[0]])}) is not finite or beyond"
            f" {MAX_POSITION_M:g} m; bag-metrics scores finite paths only"
        )
    _check_stamps(Path(path), data.odom_topic, data.pose_stamps)
    bad = np.flatnonzero(~np.all(np.isfinite(data.commands), axis=1))
    if len(bad):
        raise SeaterBenchError(
            f"{path}: topic '{data.cmd_topic}' message {int(bad[0])} (from 0): the command"
            f" (v {data.commands[bad[0], 0]:g}, omega {data.commands[bad[0], 1]:g}) is not finite"
        )
    trajectory = trajectory_from_bag(data, spec)
    metrics = compute_metrics(spec, trajectory, wall_time_s=math.nan, build_time_s=math.nan)
    if data.steps is None:  # a foreign bag: steps are cmd_vel messages, time from the stamps
        stamps = data.pose_stamps
        _index, _indices, goal_at = replay(spec, data.poses)
        reach_time = reach_position = reach_rotation = math.nan
        if goal_at is not None:
            first = data.poses[goal_at]
            reach_time = float(stamps[goal_at] - stamps[0])
            reach_position = position_error(first, spec.target)
            reach_rotation = rotation_error(first, spec.target)
        metrics.update(
            steps=len(data.commands),
            sim_time_s=float(stamps[-1] - stamps[0]),
            time_to_goal_s=reach_time,
            first_reach_position_error_m=reach_position,
            first_reach_rotation_error_rad=reach_rotation,
        )
        for name in TIMING_METRICS:  # no solver ran that the bag knows of
            metrics.pop(name, None)
        metrics.pop("real_time_clock", None)
        metrics.pop("solver_failures")
        metrics.pop("solver_iterations_total")
    metrics.pop("wall_time_s", None)
    metrics.pop("solver_build_time_s", None)
    metrics.update(control_stats(data.commands if data.steps is None else trajectory.commanded))
    metrics.update(ros_metrics(data, spec))
    return metrics
