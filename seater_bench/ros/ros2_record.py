"""The recorder of a ROS 2 run (rclpy; started by ros2_run as `ros2_nodes record`): every topic
of the run, raw CDR as received, into rosbag2's layout (the folder, metadata.yaml and one MCAP
file), written by rosbags' rosbag2 writer. Runs in the ROS 2 environment only."""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

from ..scenario.motion import any_moving
from ..scenario.spec import RunSpec
from .obstacles import MARKERS_TOPIC, OBSTACLES_TOPIC
from .protocol import (
    CMD_VEL_APPLIED_TOPIC,
    CMD_VEL_TOPIC,
    DONE_TOPIC,
    ODOM_TOPIC,
    PLAN_TOPIC,
    ROS2_TF_TOPIC,
    STEP_TOPIC,
    TRUTH_TOPIC,
    WHEEL_ODOM_TOPIC,
)
from .ros2_common import executor_of, qos

LATCHED_TOPICS = (DONE_TOPIC, MARKERS_TOPIC)


def recorded_types(spec: RunSpec) -> dict[str, tuple[str, str]]:
    """What a run records, and each topic's type (rclpy module, class)."""
    command = "TwistStamped" if spec.ros.cmd_vel_type == "twist_stamped" else "Twist"
    types = {
        ODOM_TOPIC: ("nav_msgs", "Odometry"),
        TRUTH_TOPIC: ("nav_msgs", "Odometry"),
        WHEEL_ODOM_TOPIC: ("nav_msgs", "Odometry"),
        CMD_VEL_TOPIC: ("geometry_msgs", command),
        CMD_VEL_APPLIED_TOPIC: ("geometry_msgs", "TwistStamped"),
        PLAN_TOPIC: ("nav_msgs", "Path"),
        STEP_TOPIC: ("std_msgs", "Float64MultiArray"),
        DONE_TOPIC: ("std_msgs", "Bool"),
        ROS2_TF_TOPIC: ("tf2_msgs", "TFMessage"),
    }
    if spec.obstacles:
        types[MARKERS_TOPIC] = ("visualization_msgs", "MarkerArray")
    if any_moving(spec.obstacles):
        types[OBSTACLES_TOPIC] = ("std_msgs", "Float64MultiArray")
    return types


def drain(executor: Any, written: dict[str, int], quiet_spins: int = 5, limit_s: float = 5.0) -> None:
    """Spin until `quiet_spins` spins in a row write nothing (or `limit_s` passes): what is
    already queued is kept, however far a busy machine left the recorder behind."""
    quiet, deadline = 0, time.monotonic() + limit_s
    while quiet < quiet_spins and time.monotonic() < deadline:
        before = written["count"]
        executor.spin_once(timeout_sec=0.01)
        quiet = quiet + 1 if written["count"] == before else 0


def record(spec: RunSpec, folder: Path, args: list[str] | None = None) -> int:
    """Record the run's topics into `folder` until SIGINT/SIGTERM; 0 once the bag is closed."""
    import importlib
    import signal

    import rclpy
    from rclpy.signals import SignalHandlerOptions
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import Stores, get_typestore

    typestore = get_typestore(Stores.ROS2_JAZZY)
    stop = {"now": False}
    written = {"count": 0}

    def on_signal(_sig: int, _frame: Any) -> None:
        stop["now"] = True

    signal.signal(signal.SIGINT, on_signal)
    signal.signal(signal.SIGTERM, on_signal)
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    node = rclpy.create_node("seater_recorder")
    executor = executor_of(node)
    writer = Writer(folder, version=9, storage_plugin=StoragePlugin.MCAP)
    writer.open()
    try:
        for topic, (package, name) in recorded_types(spec).items():
            msg_class = getattr(importlib.import_module(f"{package}.msg"), name)
            connection = writer.add_connection(
                "/" + topic.lstrip("/"), f"{package}/msg/{name}", typestore=typestore
            )

            def on_message(data: bytes, connection: Any = connection) -> None:
                writer.write(connection, time.time_ns(), data)
                written["count"] += 1

            profile = "record_latched" if topic in LATCHED_TOPICS else "record"
            node.create_subscription(msg_class, topic, on_message, qos(profile), raw=True)
        print("recorder ready", flush=True)
        while not stop["now"]:
            executor.spin_once(timeout_sec=0.05)
        drain(executor, written)
    finally:
        writer.close()
        node.destroy_node()
        rclpy.try_shutdown()
    return 0
