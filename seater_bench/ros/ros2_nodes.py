"""The ROS 2 nodes (rclpy): the NMPC controller, a simulator around the project's plants, and the
run's recorder (rosbag2's layout, MCAP storage). The ROS 1 nodes' twins (nodes.py): the same
Steering, the same plants, the same random draws, so a lockstep run equals the in-process one.

These run in the ROS 2 environment (`make ros2-deps`: .venv-ros2, rclpy from PyPI), never in the
project's own venv: ROS 1's message modules (Debian's) and ROS 2's (PyPI) share their names.

Graph (topic names relative, remappable with `--ros-args -r odom:=/base/odom`):

    sim  --odom (nav_msgs/Odometry, measured: + localisation noise)-->  controller
    sim  <--cmd_vel (geometry_msgs/Twist, or TwistStamped: ros.cmd_vel_type)--  controller
    sim  --ground_truth/odom, wheel_odom, cmd_vel_applied (TwistStamped), obstacle_markers
         (visualization_msgs/MarkerArray, transient local), /clock (lockstep)
    controller --plan (nav_msgs/Path), seater_bench/step, seater_bench/done (transient local)
    controller <--goal_pose (geometry_msgs/PoseStamped, RViz2's "2D Goal Pose")

No /tf: tf2_msgs is not published on PyPI (see docs/ros.md).

QoS, chosen for a control loop (QOS below): cmd_vel reliable, keep last 1, volatile: the base
acts on the newest command only, and a stale one queued behind it must never be applied.
odom and the other state topics reliable, keep last 10 (the recorder must not lose one in a
burst; the controller uses the newest). done and obstacle_markers reliable, transient local,
keep last 1 (ROS 1's latched). The recorder subscribes reliable and volatile, which matches every
one of them.
"""

from __future__ import annotations

import json
import math
import os
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

from ..control.kinds import controller_for, implementation
from ..scenario.spec import RunSpec
from ..sim.closed_loop import Steering, noise_generators
from ..sim.plant import MujocoPlant, make_plant
from .obstacles import MARKER_HEIGHT_M, MARKER_RGBA, MARKERS_TOPIC
from .protocol import (
    CMD_VEL_APPLIED_TOPIC,
    CMD_VEL_TOPIC,
    DONE_TOPIC,
    GOAL_TOPIC_ROS2,
    ODOM_TOPIC,
    PLAN_TOPIC,
    ROS2_DOMAIN_IDS,
    STEP_TOPIC,
    TRUTH_TOPIC,
    WHEEL_ODOM_TOPIC,
)

WAIT_S = 120.0  # wall-clock limit on waiting for the other nodes (the solver build included)
SPIN_S = 0.02  # one wait of the sim's loop for a message

# name -> (reliability, durability, depth); made into rclpy QoSProfiles by qos().
QOS = {
    "command": ("reliable", "volatile", 1),
    "state": ("reliable", "volatile", 10),
    "latched": ("reliable", "transient_local", 1),
    "record": ("reliable", "volatile", 100),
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


def yaw_quaternion(theta: float) -> tuple[float, float, float, float]:
    return 0.0, 0.0, math.sin(theta / 2), math.cos(theta / 2)


def pose_of(msg: Any) -> np.ndarray:
    """(x, y, theta) of a nav_msgs/Odometry or geometry_msgs/PoseStamped."""
    pose = msg.pose.pose if hasattr(msg.pose, "pose") else msg.pose
    q = pose.orientation
    yaw = math.atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z))
    return np.array([pose.position.x, pose.position.y, yaw])


def to_time(t: float) -> Any:
    from builtin_interfaces.msg import Time

    sec = math.floor(t)
    nanosec = min(round((t - sec) * 1e9), 999_999_999)
    return Time(sec=int(sec), nanosec=int(nanosec))


def from_time(stamp: Any) -> float:
    return stamp.sec + stamp.nanosec * 1e-9


def command_type(spec: RunSpec) -> Any:
    from geometry_msgs.msg import Twist, TwistStamped

    return TwistStamped if spec.ros.cmd_vel_type == "twist_stamped" else Twist


def wait_subscribers(node: Any, pairs: list[tuple[Any, int]], what: str, spin: bool = True) -> None:
    """Until each publisher has its count of subscribers (wall clock, at most WAIT_S). spin:
    serve the node's callbacks meanwhile (never from inside one: the controller waits in its
    odometry callback, and the counts come from discovery, not from spinning)."""
    import rclpy

    deadline = time.monotonic() + WAIT_S
    while any(p.get_subscription_count() < n for p, n in pairs):
        if time.monotonic() > deadline:
            raise RuntimeError(f"{what}: the other nodes did not connect within {WAIT_S:g} s")
        if spin:
            rclpy.spin_once(node, timeout_sec=SPIN_S)
        else:
            time.sleep(SPIN_S)


class ControllerNode:
    """Subscribes odom, publishes cmd_vel once per dt (lockstep: once per odometry message;
    realtime: a wall-clock timer on the newest odometry). As the ROS 1 node: odometry with NaN or
    inf is dropped, odometry older than 2 dt (realtime) gives a zero twist, a non-finite solver
    output is never published. `peers`: subscribers cmd_vel must have before the first command.
    `info`: a JSON file the node writes its build time and implementation to (the run's
    provenance)."""

    def __init__(
        self, spec: RunSpec, peers: int = 0, info: Path | None = None, args: list[str] | None = None
    ):
        import rclpy
        from geometry_msgs.msg import PoseStamped
        from nav_msgs.msg import Odometry
        from nav_msgs.msg import Path as PathMsg
        from rclpy.parameter import Parameter
        from std_msgs.msg import Bool, Float64MultiArray

        self.lockstep = spec.ros.mode == "lockstep"
        self.spec, self.peers = spec, max(peers, 1) if self.lockstep else peers
        controller, build_time = controller_for(spec)  # as closed_loop.simulate builds it
        self.steering = Steering(spec, controller)
        if info is not None:
            info.write_text(
                json.dumps({"build_time_s": build_time, "controller_impl": implementation(controller, spec)})
            )
        rclpy.init(args=args)
        self.node = rclpy.create_node(
            "seater_controller",
            parameter_overrides=[Parameter("use_sim_time", value=self.lockstep)],
        )
        self._twist = command_type(spec)
        self._multi, self._path, self._pose, self._bool = Float64MultiArray, PathMsg, PoseStamped, Bool
        self.cmd_pub = self.node.create_publisher(self._twist, CMD_VEL_TOPIC, qos("command"))
        self.plan_pub = self.node.create_publisher(PathMsg, PLAN_TOPIC, qos("state"))
        self.step_pub = self.node.create_publisher(Float64MultiArray, STEP_TOPIC, qos("record"))
        self.done_pub = self.node.create_publisher(Bool, DONE_TOPIC, qos("latched"))
        self.k, self.done, self.gaps = 0, False, 0
        self._last_stamp: float | None = None
        self._latest: tuple[np.ndarray, float, float] | None = None
        self.node.create_subscription(PoseStamped, GOAL_TOPIC_ROS2, self.on_goal, qos("state"))
        self.node.create_subscription(Odometry, ODOM_TOPIC, self.on_odom, qos("state"))
        if not self.lockstep:
            self.node.create_timer(spec.dt_s, self.on_timer)
        self.node.get_logger().info(
            f"controller ready: dt {spec.dt_s:g} s, N {spec.horizon}, {spec.ros.mode}"
        )

    def twist(self, v: float, omega: float) -> Any:
        msg = self._twist()
        body = msg.twist if hasattr(msg, "twist") else msg
        if hasattr(msg, "header"):
            msg.header.frame_id = "base_link"
            msg.header.stamp = self.node.get_clock().now().to_msg()
        body.linear.x, body.angular.z = float(v), float(omega)
        return msg

    def on_odom(self, msg: Any) -> None:
        pose = pose_of(msg)
        if not np.all(np.isfinite(pose)):
            self.node.get_logger().warn(f"odom with NaN or inf dropped: {pose}", throttle_duration_sec=1.0)
            return
        stamp = from_time(msg.header.stamp)
        # No header.seq in ROS 2: lockstep odometry comes every dt of sim time, so a gap is a
        # stamp more than one period after the one before.
        if self.lockstep and self._last_stamp is not None:
            self.gaps += max(0, round((stamp - self._last_stamp) / self.spec.dt_s) - 1)
        self._last_stamp = stamp
        received = time.time()
        self._latest = (pose, stamp, received)
        if self.lockstep:
            self.control(pose, stamp, received, received)

    def on_goal(self, msg: Any) -> None:
        goal = pose_of(msg)
        if not np.all(np.isfinite(goal)):
            self.node.get_logger().warn("goal with NaN or inf ignored")
            return
        old = self.steering
        spec = self.spec.model_copy(update={"target": tuple(goal), "waypoints": ()})
        self.steering = Steering(spec, old.controller)
        self.steering.carry_over(old)
        self.spec, self.done = spec, False

    def on_timer(self) -> None:
        if self._latest is None:
            return
        pose, stamp, _received = self._latest
        now = time.time()
        if now - stamp > 2 * self.spec.dt_s:
            self.node.get_logger().warn("odom older than 2 dt: zero twist", throttle_duration_sec=1.0)
            self.cmd_pub.publish(self.twist(0.0, 0.0))
            return
        self.control(pose, stamp, stamp, now)

    def control(self, measured: np.ndarray, stamp: float, measured_wall: float, due_wall: float) -> None:
        """closed_loop.simulate's step k, as nodes.ControllerNode.control."""
        if self.done:
            return
        steering = self.steering
        reached = steering.observe(measured)
        if reached or self.k >= self.spec.max_steps:
            self.finish(bool(reached))
            return
        if self.k == 0 and self.peers:
            recorded = [(self.step_pub, 1), (self.plan_pub, 1)] if self.peers > 1 else []
            wait_subscribers(
                self.node,
                [(self.cmd_pub, self.peers), (self.done_pub, self.peers), *recorded],
                "controller",
                spin=False,
            )
            now = time.time()
            measured_wall, due_wall = max(measured_wall, now), max(due_wall, now)
        plan, controls = steering.solve(measured)
        u = np.asarray(controls[0], dtype=float)
        if not np.all(np.isfinite(u)):
            u = np.zeros(2)
        self.cmd_pub.publish(self.twist(u[0], u[1]))
        published = time.time()
        step = self._multi()
        step.data = [
            float(self.k),
            float(plan.solve_time_s),
            float(plan.iterations),
            float(plan.success),
            float(steering.index),
            published - measured_wall,
            float(published - due_wall > self.spec.dt_s),
            stamp,
            float(self.gaps),
            float(u[0]),
            float(u[1]),
            float(plan.cpu_time_s),
        ]
        self.step_pub.publish(step)
        self.publish_plan(measured, controls, stamp)
        self.k += 1

    def publish_plan(self, measured: np.ndarray, controls: np.ndarray, stamp: float) -> None:
        from ..control.model import INTEGRATORS

        path = self._path()
        path.header.frame_id, path.header.stamp = "odom", to_time(stamp)
        state = np.asarray(measured, dtype=float)
        for i, u in enumerate([np.zeros(2)] + list(controls)):
            if i:
                state = INTEGRATORS["euler"](state, u, self.spec.dt_s)
            pose = self._pose()
            pose.header = path.header
            pose.pose.position.x, pose.pose.position.y = float(state[0]), float(state[1])
            o = pose.pose.orientation
            o.x, o.y, o.z, o.w = yaw_quaternion(float(state[2]))
            path.poses.append(pose)
        self.plan_pub.publish(path)

    def finish(self, reached: bool) -> None:
        self.done = True
        if self.peers:
            wait_subscribers(self.node, [(self.done_pub, self.peers)], "controller", spin=False)
        self.done_pub.publish(self._bool(data=reached))
        if not self.lockstep:
            self.cmd_pub.publish(self.twist(0.0, 0.0))
        self.node.get_logger().info(f"done after {self.k} steps (goal reached: {reached})")

    def spin(self) -> None:
        import rclpy
        from rclpy.executors import ExternalShutdownException

        try:
            rclpy.spin(self.node)
        except (KeyboardInterrupt, ExternalShutdownException):
            pass
        finally:
            try:  # a zero twist on the way out, as a base expects
                self.cmd_pub.publish(self.twist(0.0, 0.0))
                time.sleep(0.1)
            except Exception:  # noqa: BLE001 - the context may already be shut down
                pass


class SimNode:
    """cmd_vel in, control noise, the plant, odom (+ localisation noise) out; as nodes.SimNode
    (the watchdog included), on rclpy."""

    def __init__(self, spec: RunSpec, peers: int = 0, args: list[str] | None = None):
        import rclpy
        from geometry_msgs.msg import TwistStamped
        from nav_msgs.msg import Odometry
        from rosgraph_msgs.msg import Clock
        from std_msgs.msg import Bool
        from visualization_msgs.msg import Marker, MarkerArray

        self.lockstep = spec.ros.mode == "lockstep"
        self.spec, self.peers = spec, max(peers, 1) if self.lockstep else peers
        self.localisation_rng, self.control_rng = noise_generators(spec)
        self.plant = make_plant(spec)
        self.sample = self.plant.reset(spec.start)
        rclpy.init(args=args)
        self.node = rclpy.create_node("seater_sim")
        self._odom, self._applied, self._clock = Odometry, TwistStamped, Clock
        self.odom_pub = self.node.create_publisher(Odometry, ODOM_TOPIC, qos("state"))
        self.truth_pub = self.node.create_publisher(Odometry, TRUTH_TOPIC, qos("state"))
        self.wheel_pub = self.node.create_publisher(Odometry, WHEEL_ODOM_TOPIC, qos("state"))
        self.applied_pub = self.node.create_publisher(TwistStamped, CMD_VEL_APPLIED_TOPIC, qos("state"))
        self.clock_pub = self.node.create_publisher(Clock, "/clock", qos("state")) if self.lockstep else None
        self.markers_pub = None
        if spec.obstacles:
            self.markers_pub = self.node.create_publisher(MarkerArray, MARKERS_TOPIC, qos("latched"))
            markers = []
            for index, obstacle in enumerate(spec.obstacles):
                marker = Marker(ns="obstacles", id=index, type=Marker.CYLINDER, action=Marker.ADD)
                marker.header.frame_id = "odom"
                marker.pose.position.x, marker.pose.position.y = float(obstacle.x), float(obstacle.y)
                marker.pose.position.z, marker.pose.orientation.w = MARKER_HEIGHT_M / 2, 1.0
                marker.scale.x = marker.scale.y = float(obstacle.diameter_m)
                marker.scale.z = MARKER_HEIGHT_M
                marker.color.r, marker.color.g, marker.color.b, marker.color.a = MARKER_RGBA
                markers.append(marker)
            self.markers = MarkerArray(markers=markers)
        self.commands: list[tuple[np.ndarray, float]] = []
        self.finished = False
        self.velocity = np.zeros(2)
        self.node.create_subscription(command_type(spec), CMD_VEL_TOPIC, self.on_cmd, qos("command"))
        self.node.create_subscription(Bool, DONE_TOPIC, self.on_done, qos("latched"))

    def on_cmd(self, msg: Any) -> None:
        body = msg.twist if hasattr(msg, "twist") else msg
        self.commands.append((np.array([body.linear.x, body.angular.z], dtype=float), time.monotonic()))

    def on_done(self, _msg: Any) -> None:
        self.finished = True

    def noisy(self, command: np.ndarray) -> np.ndarray:
        if not np.all(np.isfinite(command)):
            return np.zeros(2)
        return command * (1.0 + self.spec.control_noise_rel * self.control_rng.normal(0.0, 1.0, 2))

    def publish_state(self, t: float) -> None:
        spec, sample = self.spec, self.sample
        measured = (sample.odometry if spec.plant.localisation == "odometry" else sample.true).copy()
        measured[:2] += self.localisation_rng.normal(0.0, 1.0, 2) * spec.localisation_sigma_m
        stamp = to_time(t)
        if self.clock_pub is not None:
            self.clock_pub.publish(self._clock(clock=stamp))
        velocity = self.plant.body_velocity() if isinstance(self.plant, MujocoPlant) else self.velocity
        for publisher, pose in ((self.truth_pub, sample.true), (self.wheel_pub, sample.odometry)):
            publisher.publish(self.odometry(pose, velocity, stamp))
        self.odom_pub.publish(self.odometry(measured, velocity, stamp))  # last: the controller steps on it

    def odometry(self, pose: np.ndarray, velocity: np.ndarray, stamp: Any) -> Any:
        msg = self._odom()
        msg.header.stamp, msg.header.frame_id, msg.child_frame_id = stamp, "odom", "base_link"
        msg.pose.pose.position.x, msg.pose.pose.position.y = float(pose[0]), float(pose[1])
        o = msg.pose.pose.orientation
        o.x, o.y, o.z, o.w = yaw_quaternion(float(pose[2]))
        msg.twist.twist.linear.x, msg.twist.twist.angular.z = float(velocity[0]), float(velocity[1])
        return msg

    def publish_applied(self, u: np.ndarray, t: float, source: str = "cmd_vel") -> None:
        msg = self._applied()
        msg.header.stamp, msg.header.frame_id = to_time(t), source
        msg.twist.linear.x, msg.twist.angular.z = float(u[0]), float(u[1])
        self.applied_pub.publish(msg)

    def run(self) -> bool:
        """Until the controller says done (True) or the node times out (False)."""
        if self.peers:
            recorded = (
                [(self.truth_pub, 1), (self.wheel_pub, 1), (self.applied_pub, 1)] if self.peers > 1 else []
            )
            wait_subscribers(self.node, [(self.odom_pub, self.peers), *recorded], "sim")
        if self.markers_pub is not None:
            self.markers_pub.publish(self.markers)
        return self.run_lockstep() if self.lockstep else self.run_realtime()

    def run_lockstep(self) -> bool:
        import rclpy

        dt, k = self.spec.dt_s, 0
        while True:
            self.publish_state(k * dt)
            deadline = time.monotonic() + self.spec.ros.lockstep_timeout_s
            while not self.commands and not self.finished:
                if time.monotonic() > deadline:
                    self.node.get_logger().error(
                        f"no cmd_vel for {self.spec.ros.lockstep_timeout_s:.1f} s in lockstep: stopping"
                    )
                    return False
                rclpy.spin_once(self.node, timeout_sec=SPIN_S)
            if self.finished:
                return True
            u = self.noisy(self.commands.pop(0)[0])
            self.velocity = u
            self.publish_applied(u, k * dt)
            self.sample = self.plant.step(u, dt)
            k += 1

    def run_realtime(self) -> bool:
        import rclpy

        period = 1.0 / self.spec.ros.odom_rate_hz
        if isinstance(self.plant, MujocoPlant):
            steps = max(1, round(period / self.plant.params.timestep_s))
            period = steps * self.plant.params.timestep_s
        last_command, stopped = time.monotonic(), False
        self.publish_state(time.time())
        due = time.monotonic()
        while not self.finished:
            rclpy.spin_once(self.node, timeout_sec=0.0)
            for command, received in self.commands:
                self.velocity = self.noisy(command)
                self.publish_applied(self.velocity, time.time())
                last_command, stopped = received, False
            self.commands.clear()
            if self.finished:
                break
            if not stopped and time.monotonic() - last_command > self.spec.ros.watchdog_s:
                self.node.get_logger().warn(
                    f"no cmd_vel for {self.spec.ros.watchdog_s:.2f} s: watchdog stops"
                )
                self.velocity, stopped = np.zeros(2), True
                self.publish_applied(self.velocity, time.time(), "watchdog")
            self.sample = self.plant.step(self.velocity, period)
            self.publish_state(time.time())
            due += period
            while (left := due - time.monotonic()) > 0:
                rclpy.spin_once(self.node, timeout_sec=left)
                if self.finished:
                    break
        return True


# The recorder: what a run records and each topic's type (rclpy module, class).
def recorded_types(spec: RunSpec) -> dict[str, tuple[str, str]]:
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
    }
    if spec.obstacles:
        types[MARKERS_TOPIC] = ("visualization_msgs", "MarkerArray")
    return types


def record(spec: RunSpec, folder: Path, args: list[str] | None = None) -> int:
    """Record the run's topics, raw CDR as received, into `folder` (rosbag2's layout: the folder,
    metadata.yaml and one MCAP file; written by rosbags) until SIGINT/SIGTERM; 0 once closed."""
    import importlib
    import signal

    import rclpy
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import Stores, get_typestore

    typestore = get_typestore(Stores.ROS2_JAZZY)
    stop = {"now": False}

    def on_signal(_sig: int, _frame: Any) -> None:
        stop["now"] = True

    signal.signal(signal.SIGINT, on_signal)
    signal.signal(signal.SIGTERM, on_signal)
    from rclpy.signals import SignalHandlerOptions

    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    node = rclpy.create_node("seater_recorder")
    writer = Writer(folder, version=9, storage_plugin=StoragePlugin.MCAP)
    writer.open()
    try:
        for topic, (package, name) in recorded_types(spec).items():
            msg_class = getattr(importlib.import_module(f"{package}.msg"), name)
            connection = writer.add_connection(f"/{topic}", f"{package}/msg/{name}", typestore=typestore)

            def on_message(data: bytes, connection: Any = connection) -> None:
                writer.write(connection, time.time_ns(), data)

            durability = "latched" if topic in (DONE_TOPIC, MARKERS_TOPIC) else "record"
            node.create_subscription(msg_class, topic, on_message, qos(durability), raw=True)
        print("recorder ready", flush=True)
        while not stop["now"]:
            rclpy.spin_once(node, timeout_sec=0.05)
        # What is already queued is kept: a last spin without waiting.
        for _ in range(20):
            rclpy.spin_once(node, timeout_sec=0.0)
    finally:
        writer.close()
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


def main(argv: list[str] | None = None) -> int:
    """`python -m seater_bench.ros.ros2_nodes {controller,sim,record} SPEC.json [--peers N]
    [--info FILE] [--bag FOLDER] [--ros-args ...]`: the processes a ROS 2 run starts."""
    args = list(sys.argv[1:] if argv is None else argv)
    try:
        check_domain_id(os.environ.get("ROS_DOMAIN_ID"))
    except ValueError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    role, spec_path, rest = args[0], Path(args[1]), args[2:]
    options: dict[str, str] = {}
    while rest and rest[0] in ("--peers", "--info", "--bag"):
        options[rest[0]] = rest[1]
        rest = rest[2:]
    ros_args = ["seater_" + role, *rest]
    spec = RunSpec.model_validate_json(spec_path.read_text())
    peers = int(options.get("--peers", "0"))
    if role == "controller":
        info = Path(options["--info"]) if "--info" in options else None
        ControllerNode(spec, peers, info, ros_args).spin()
        return 0
    if role == "sim":
        ok = SimNode(spec, peers, ros_args).run()
        return 0 if ok else 1
    if role == "record":
        return record(spec, Path(options["--bag"]), ros_args)
    print(f"error: unknown role {role!r}: expected controller, sim or record", file=sys.stderr)
    return 2


if __name__ == "__main__":
    raise SystemExit(main())
