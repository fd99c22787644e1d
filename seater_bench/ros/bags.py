"""The paper's metrics from a recorded bag: ROS 1 `.bag`, ROS 2 `.db3` / `.mcap` (via `rosbags`,
pure Python: no ROS install needed).

The path is the odometry topic's poses (nav_msgs/Odometry, by header stamp); the commands are the
cmd_vel topic (geometry_msgs/Twist or TwistStamped). A bag that seater-bench's own ROS run
recorded also has `seater_bench/step` (each control step's solve time, iterations, waypoint
index, latency), `seater_bench/done` (goal reached), `wheel_odom` and `cmd_vel_applied`; then
the metrics are exactly those of the run (metrics.compute_metrics on the same samples). Any
other bag (a real robot's) is scored by replaying the switching rule and goal test on its poses:
a step per cmd_vel message, time to goal from the first pose to the first pose within the goal
tolerances.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import SeaterBenchError
from ..scenario.metric_registry import TIMING_METRICS
from ..scenario.spec import RunSpec
from ..sim.closed_loop import goal_reached, next_waypoint
from ..sim.metrics import compute_metrics
from ..sim.trajectory import Trajectory
from .protocol import DONE_TOPIC, STEP_FIELDS, STEP_TOPIC, TRUTH_TOPIC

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
    try:
        reader = AnyReader([path], default_typestore=get_typestore(Stores.ROS1_NOETIC))
        reader.open()
    except Exception as exc:  # noqa: BLE001 - rosbags raises its own error types per format
        raise SeaterBenchError(f"{path}: cannot read as a ROS 1 or ROS 2 bag: {exc}") from None
    try:
        by_topic: dict[str, list] = {}
        for connection in reader.connections:
            by_topic.setdefault(_norm(connection.topic), []).append(connection)
        topics = sorted(by_topic)
        if odom_topic is None:
            odom_topic = TRUTH_TOPIC if TRUTH_TOPIC in by_topic else "odom"
        odom_topic, cmd_topic = _norm(odom_topic), _norm(cmd_topic)
        if odom_topic not in by_topic:
            raise SeaterBenchError(
                f"{path}: no odometry topic '{odom_topic}' in the bag; it has: {', '.join(topics) or 'none'}"
                " (choose one with --odom-topic)"
            )
        wanted = {odom_topic, cmd_topic, STEP_TOPIC, DONE_TOPIC, "odom", "wheel_odom", "cmd_vel_applied"}
        messages: dict[str, list] = {t: [] for t in wanted}
        receipt: dict[str, list] = {t: [] for t in wanted}
        connections = [c for t in wanted for c in by_topic.get(t, [])]
        for connection, timestamp, raw in reader.messages(connections=connections):
            topic = _norm(connection.topic)
            messages[topic].append((reader.deserialize(raw, connection.msgtype), timestamp))
            receipt[topic].append(timestamp * 1e-9)
    finally:
        reader.close()

    def poses(topic: str) -> tuple[np.ndarray, np.ndarray]:
        items = messages[topic]
        arr = np.array(
            [
                (m.pose.pose.position.x, m.pose.pose.position.y, _yaw(m.pose.pose.orientation))
                for m, _ in items
            ]
        )
        return arr.reshape(-1, 3), np.array([_stamp(m, t) for m, t in items])

    def twist(msg: Any) -> tuple[float, float]:
        t = getattr(msg, "twist", msg)
        return t.linear.x, t.angular.z

    path_poses, path_stamps = poses(odom_topic)
    commands = np.array([twist(m) for m, _ in messages[cmd_topic]], dtype=float).reshape(-1, 2)
    data = BagData(
        topics=topics,
        poses=path_poses,
        pose_stamps=path_stamps,
        commands=commands,
        command_stamps=np.array([_stamp(m, t) for m, t in messages[cmd_topic]]),
        receipt_s={t: np.array(v) for t, v in receipt.items()},
    )
    if messages[STEP_TOPIC]:
        data.steps = np.array([list(m.data) for m, _ in messages[STEP_TOPIC]], dtype=float)
    if messages[DONE_TOPIC]:
        data.reached = bool(messages[DONE_TOPIC][-1][0].data)
    if odom_topic != "odom" and messages["odom"]:
        data.measured = poses("odom")[0]
    if messages["wheel_odom"]:
        data.wheel = poses("wheel_odom")[0]
    data.applied = [
        (m.header.frame_id, m.twist.linear.x, m.twist.angular.z) for m, _ in messages["cmd_vel_applied"]
    ]
    return data


def replay(spec: RunSpec, poses: np.ndarray) -> tuple[int, np.ndarray, int | None]:
    """The switching rule and goal test on each recorded pose: (final waypoint index, index per
    sample, first sample at which the goal is reached or None)."""
    index, indices = 0, []
    for k, pose in enumerate(poses):
        if spec.waypoints:
            index = next_waypoint(index, pose, spec)
        indices.append(index)
        last = not spec.waypoints or index == len(spec.waypoints) - 1
        if last and goal_reached(pose, spec):
            return index, np.array(indices), k
    return index, np.array(indices), None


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
    if goal_at is not None:
        poses = poses[: goal_at + 1]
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
        waypoint_index=indices[: len(poses)],
    )


def control_stats(commands: np.ndarray) -> dict[str, float]:
    """Of the commands (v, omega): mean and max |v|, max |omega|, and the mean |change| between
    consecutive commands (smoothness)."""
    if len(commands) == 0:
        return {}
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
    trajectory = trajectory_from_bag(data, spec)
    metrics = compute_metrics(spec, trajectory, wall_time_s=math.nan, build_time_s=math.nan)
    if data.steps is None:  # a foreign bag: steps are cmd_vel messages, time from the stamps
        stamps = data.pose_stamps[: len(trajectory.true_states)]
        elapsed = float(stamps[-1] - stamps[0])
        metrics.update(
            steps=len(data.commands),
            sim_time_s=elapsed,
            time_to_goal_s=elapsed if trajectory.reached else math.nan,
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
