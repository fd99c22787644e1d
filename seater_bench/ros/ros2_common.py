"""rclpy helpers of the ROS 2 nodes and the recorder (ROS 2 environment only, rclpy imported
inside each function): the QoS profiles, stamps, the command type, waiting for subscribers, and
the check of ROS_DOMAIN_ID.

QoS, chosen for a control loop (QOS): cmd_vel reliable, keep last 1, volatile: the base acts on
the newest command only, and a stale one queued behind it must never be applied. odom and the
other state topics reliable, keep last 10 (the recorder must not lose one in a burst; the
controller uses the newest). done and obstacle_markers reliable, transient local, keep last 1
(ROS 1's latched). /tf reliable, volatile, keep last 100: tf2_ros's DynamicBroadcasterQoS
(ros2/geometry2 tf2_ros/include/tf2_ros/qos.hpp, branch jazzy, 646342c). The recorder
subscribes reliable, keep last 100: volatile, and transient local to done and the markers so it
gets the latched sample it joined after. Its depth is its own: moving markers come every step,
and a recorder slowed by a busy machine kept only the newest one at depth 1."""

from __future__ import annotations

import math
import time
from typing import Any

from ..scenario.spec import RunSpec
from .protocol import ROS2_DOMAIN_IDS

WAIT_S = 120.0  # wall-clock limit on waiting for the other nodes (the solver build included)
SPIN_S = 0.02  # one wait of a loop for a message
DISCOVERY_SETTLE_S = 0.5  # after the sim's writers see their subscribers, for the readers to match

# name -> (reliability, durability, depth); made into rclpy QoSProfiles by qos().
QOS = {
    "command": ("reliable", "volatile", 1),
    "state": ("reliable", "volatile", 10),
    "latched": ("reliable", "transient_local", 1),
    "tf": ("reliable", "volatile", 100),
    "record": ("reliable", "volatile", 100),
    "record_latched": ("reliable", "transient_local", 100),
}


def qos(name: str) -> Any:
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

    reliability, durability, depth = QOS[name]
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST,
        depth=depth,
        reliability=ReliabilityPolicy.RELIABLE
        if reliability == "reliable"
        else ReliabilityPolicy.BEST_EFFORT,
        durability=DurabilityPolicy.TRANSIENT_LOCAL
        if durability == "transient_local"
        else DurabilityPolicy.VOLATILE,
    )


def check_domain_id(value: str | None) -> int:
    """ROS_DOMAIN_ID as ROS 2 on Linux accepts it (ROS2_DOMAIN_IDS); ValueError (one line) if not."""
    if value is None or not value.strip():
        return 0
    low, high = ROS2_DOMAIN_IDS
    if not value.strip().isdigit() or not low <= int(value) <= high:
        raise ValueError(f"ROS_DOMAIN_ID {value!r}: expected an integer in {low}-{high}")
    return int(value)


def to_time(t: float) -> Any:
    from builtin_interfaces.msg import Time

    sec = math.floor(t)
    nanosec = min(round((t - sec) * 1e9), 999_999_999)
    return Time(sec=int(sec), nanosec=int(nanosec))


def from_time(stamp: Any) -> float:
    return stamp.sec + stamp.nanosec * 1e-9


def command_type(spec: RunSpec) -> Any:
    """cmd_vel's type: geometry_msgs/Twist, or TwistStamped (ros.cmd_vel_type, Nav2 Jazzy's)."""
    from geometry_msgs.msg import Twist, TwistStamped

    return TwistStamped if spec.ros.cmd_vel_type == "twist_stamped" else Twist


def executor_class() -> Any:
    """rclpy's EventsExecutor (rclpy.experimental, in Jazzy's rclpy since 7.1.4), else the
    SingleThreadedExecutor. The events executor dispatches in C++ the events the middleware
    pushes, where the single-threaded one rebuilds its wait set in Python on every spin_once:
    about 60 against 220 us of CPU per message here (docs/ros.md#per-step-overhead). Used through
    spin_once only: its spin() delivered no message to the controller here (rclpy 7.1.6)."""
    try:
        from rclpy.experimental import EventsExecutor
    except ImportError:
        from rclpy.executors import SingleThreadedExecutor

        return SingleThreadedExecutor
    return EventsExecutor


def executor_of(node: Any) -> Any:
    """An executor holding `node` for good (rclpy.spin_once(node) adds the node to the global
    executor and removes it again on every call, rclpy/__init__.py)."""
    executor = executor_class()()
    executor.add_node(node)
    return executor


def wait_subscribers(pairs: list[tuple[Any, int]], what: str, executor: Any = None) -> None:
    """Until each publisher has its count of subscribers (wall clock, at most WAIT_S). executor:
    serve its callbacks meanwhile (never from inside one: the controller waits in its odometry
    callback, and the counts come from discovery, not from spinning)."""
    deadline = time.monotonic() + WAIT_S
    while any(p.get_subscription_count() < n for p, n in pairs):
        if time.monotonic() > deadline:
            raise RuntimeError(f"{what}: the other nodes did not connect within {WAIT_S:g} s")
        if executor is not None:
            executor.spin_once(timeout_sec=SPIN_S)
        else:
            time.sleep(SPIN_S)
