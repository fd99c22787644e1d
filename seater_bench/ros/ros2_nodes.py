"""The ROS 2 nodes (rclpy): the NMPC controller and a simulator around the project's plants; the
run's recorder is ros2_record.py. The ROS 1 nodes' twins (nodes.py): the same Steering, the same
plants, the same random draws (node_common.py), so a lockstep run equals the in-process one.

These run in the ROS 2 environment (`make ros2-deps`: .venv-ros2, rclpy from PyPI), never in the
project's own venv: ROS 1's message modules (Debian's) and ROS 2's (PyPI) share their names.

Graph (topic names relative, remappable with `--ros-args -r odom:=/base/odom`):

    sim  --odom (nav_msgs/Odometry, measured: + localisation noise)-->  controller
    sim  <--cmd_vel (geometry_msgs/Twist, or TwistStamped: ros.cmd_vel_type)--  controller
    sim  --obstacles (std_msgs/Float64MultiArray, moving obstacles' centres)-->  controller
    sim  --ground_truth/odom, wheel_odom, cmd_vel_applied (TwistStamped), /tf (tf2_msgs/
         TFMessage, odom -> base_link), obstacle_markers (visualization_msgs/MarkerArray,
         transient local; every period with moving obstacles), /clock (lockstep)
    controller --plan (nav_msgs/Path), seater_bench/step, seater_bench/done (transient local)
    controller <--goal_pose (geometry_msgs/PoseStamped, RViz2's "2D Goal Pose")

QoS: ros2_common.QOS. tf2_msgs is not on PyPI: `make ros2-deps` builds it
(ros/ros2/build_tf2_msgs.py).
"""

from __future__ import annotations

import json
import os
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

from ..control.kinds import controller_for, implementation
from ..scenario.motion import any_moving
from ..scenario.spec import RunSpec
from ..sim.closed_loop import Steering, noise_generators
from ..sim.plant import make_plant
from .node_common import (
    body_velocity,
    fill_odometry,
    fill_transform,
    fill_twist,
    finite_command,
    measured_pose,
    noisy_command,
    plan_states,
    pose_of,
    realtime_period,
    retarget,
    set_pose,
    step_record,
    twist_of,
)
from .obstacles import MARKERS_TOPIC, OBSTACLES_TOPIC, centres_data, fill_marker, parse_centres, place_markers
from .protocol import (
    CMD_VEL_APPLIED_TOPIC,
    CMD_VEL_TOPIC,
    DONE_TOPIC,
    GOAL_TOPIC_ROS2,
    ODOM_TOPIC,
    PLAN_TOPIC,
    ROS2_TF_TOPIC,
    STEP_TOPIC,
    TRUTH_TOPIC,
    WHEEL_ODOM_TOPIC,
)
from .ros2_common import (
    DISCOVERY_SETTLE_S,
    SPIN_S,
    check_domain_id,
    command_type,
    executor_of,
    from_time,
    qos,
    to_time,
    wait_subscribers,
)


class ControllerNode:
    """Subscribes odom, publishes cmd_vel once per dt (lockstep: once per odometry message;
    realtime: a wall-clock timer on the newest odometry). As the ROS 1 node: odometry with NaN or
    inf is dropped, odometry older than 2 dt (realtime) gives a zero twist, a non-finite solver
    output is never published. With moving obstacles it steps (lockstep) once it has both the
    odometry and the obstacles' centres of the same time. `peers`: subscribers cmd_vel must have
    before the first command. `info`: a JSON file the node writes its build time and
    implementation to (the run's provenance)."""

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
        self._command = self._twist()  # filled again every step, as the plan
        self._stamped = hasattr(self._command, "header")
        self._multi, self._pose, self._bool = Float64MultiArray, PoseStamped, Bool
        self.cmd_pub = self.node.create_publisher(self._twist, CMD_VEL_TOPIC, qos("command"))
        self.plan_pub = self.node.create_publisher(PathMsg, PLAN_TOPIC, qos("state"))
        self.step_pub = self.node.create_publisher(Float64MultiArray, STEP_TOPIC, qos("record"))
        self.done_pub = self.node.create_publisher(Bool, DONE_TOPIC, qos("latched"))
        self.k, self.done, self.gaps = 0, False, 0
        self._plan = PathMsg()  # filled again every step (a new one costs 20 PoseStamped)
        self._last_stamp: float | None = None
        self._latest: tuple[np.ndarray, float, float] | None = None
        # moving obstacles: the newest centres (t, (n, 2)); lockstep odometry waiting for them
        self.centres: tuple[float, np.ndarray] | None = None
        self._pending: tuple[np.ndarray, float, float] | None = None
        self.moving = self.steering.predictor is not None
        if self.moving:
            self.node.create_subscription(Float64MultiArray, OBSTACLES_TOPIC, self.on_obstacles, qos("state"))
        self.node.create_subscription(PoseStamped, GOAL_TOPIC_ROS2, self.on_goal, qos("state"))
        self.node.create_subscription(Odometry, ODOM_TOPIC, self.on_odom, qos("state"))
        if not self.lockstep:
            self.node.create_timer(spec.dt_s, self.on_timer)
        self.node.get_logger().info(
            f"controller ready: dt {spec.dt_s:g} s, N {spec.horizon}, {spec.ros.mode}"
        )

    def twist(self, u: np.ndarray) -> Any:
        stamp = self.node.get_clock().now().to_msg() if self._stamped else None
        return fill_twist(self._command, u, stamp)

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
            self._pending = (pose, stamp, received)
            self.step_when_ready()

    def on_obstacles(self, msg: Any) -> None:
        parsed = parse_centres(msg.data)
        if parsed is not None:  # another layout is ignored: the prediction keeps what it had
            self.centres = parsed
            if self.lockstep:
                self.step_when_ready()

    def step_when_ready(self) -> None:
        """Lockstep: solve the pending odometry once the centres of its time are here (the two
        topics' messages may arrive in either order)."""
        if self._pending is None:
            return
        pose, stamp, received = self._pending
        if self.moving and (self.centres is None or self.centres[0] < stamp - 1e-9):
            return
        self._pending = None
        self.control(pose, stamp, received, received)

    def on_goal(self, msg: Any) -> None:
        goal = pose_of(msg)
        if not np.all(np.isfinite(goal)):
            self.node.get_logger().warn("goal with NaN or inf ignored")
            return
        self.spec, self.steering = retarget(self.spec, self.steering, goal)
        self.done = False

    def on_timer(self) -> None:
        if self._latest is None:
            return
        pose, stamp, _received = self._latest
        now = time.time()
        if now - stamp > 2 * self.spec.dt_s:
            self.node.get_logger().warn("odom older than 2 dt: zero twist", throttle_duration_sec=1.0)
            self.cmd_pub.publish(self.twist(np.zeros(2)))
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
                [(self.cmd_pub, self.peers), (self.done_pub, self.peers), *recorded], "controller"
            )
            now = time.time()
            measured_wall, due_wall = max(measured_wall, now), max(due_wall, now)
        if self.moving:
            steering.obstacle_centres = None if self.centres is None else self.centres[1]
        plan, controls = steering.solve(measured)
        u = finite_command(controls)
        self.cmd_pub.publish(self.twist(u))
        published = time.time()
        missed = published - due_wall > self.spec.dt_s
        data = step_record(self.k, plan, steering, published - measured_wall, missed, stamp, self.gaps, u)
        self.step_pub.publish(self._multi(data=data))
        self.publish_plan(measured, controls, stamp)
        self.k += 1

    def publish_plan(self, measured: np.ndarray, controls: np.ndarray, stamp: float) -> None:
        """The predicted path, in the one Path message of the node: publish serialises it at
        once, so it is filled again, not built again, every step."""
        path = self._plan
        path.header.frame_id, path.header.stamp = "odom", to_time(stamp)
        states = plan_states(measured, controls, self.spec.dt_s)
        poses = path.poses
        del poses[len(states) :]
        poses.extend(self._pose() for _ in range(len(states) - len(poses)))
        for pose, state in zip(poses, states):
            pose.header = path.header
            set_pose(pose.pose, state)
        self.plan_pub.publish(path)

    def finish(self, reached: bool) -> None:
        self.done = True
        if self.peers:
            wait_subscribers([(self.done_pub, self.peers)], "controller")
        self.done_pub.publish(self._bool(data=reached))
        if not self.lockstep:
            self.cmd_pub.publish(self.twist(np.zeros(2)))
        self.node.get_logger().info(f"done after {self.k} steps (goal reached: {reached})")

    def spin(self) -> None:
        import rclpy
        from rclpy.executors import ExternalShutdownException

        try:
            executor = executor_of(self.node)
            while rclpy.ok():
                executor.spin_once(timeout_sec=SPIN_S)
        except (KeyboardInterrupt, ExternalShutdownException):
            pass
        finally:
            try:  # a zero twist on the way out, as a base expects
                self.cmd_pub.publish(self.twist(np.zeros(2)))
                time.sleep(0.1)
            except Exception:  # noqa: BLE001 - the context may already be shut down
                pass


class SimNode:
    """cmd_vel in, control noise, the plant, odom (+ localisation noise), /tf and the obstacles
    out; as nodes.SimNode (the watchdog included), on rclpy."""

    def __init__(self, spec: RunSpec, peers: int = 0, args: list[str] | None = None):
        import rclpy
        from geometry_msgs.msg import TransformStamped, TwistStamped
        from nav_msgs.msg import Odometry
        from rosgraph_msgs.msg import Clock
        from std_msgs.msg import Bool, Float64MultiArray
        from tf2_msgs.msg import TFMessage
        from visualization_msgs.msg import Marker, MarkerArray

        self.lockstep = spec.ros.mode == "lockstep"
        self.spec, self.peers = spec, max(peers, 1) if self.lockstep else peers
        self.localisation_rng, self.control_rng = noise_generators(spec)
        self.plant = make_plant(spec)
        self.sample = self.plant.reset(spec.start)
        rclpy.init(args=args)
        self.node = rclpy.create_node("seater_sim")
        self.executor = executor_of(self.node)
        self._multi = Float64MultiArray
        self.odom_pub = self.node.create_publisher(Odometry, ODOM_TOPIC, qos("state"))
        self.truth_pub = self.node.create_publisher(Odometry, TRUTH_TOPIC, qos("state"))
        self.wheel_pub = self.node.create_publisher(Odometry, WHEEL_ODOM_TOPIC, qos("state"))
        self.applied_pub = self.node.create_publisher(TwistStamped, CMD_VEL_APPLIED_TOPIC, qos("state"))
        self.tf_pub = self.node.create_publisher(TFMessage, ROS2_TF_TOPIC, qos("tf"))
        self.clock_pub = self.node.create_publisher(Clock, "/clock", qos("state")) if self.lockstep else None
        self.moving = any_moving(spec.obstacles)
        self.obstacles_pub = (
            self.node.create_publisher(Float64MultiArray, OBSTACLES_TOPIC, qos("state"))
            if self.moving
            else None
        )
        self.markers_pub, self.markers_sent = None, False
        if spec.obstacles:
            self.markers_pub = self.node.create_publisher(MarkerArray, MARKERS_TOPIC, qos("latched"))
            self.markers = MarkerArray(
                markers=[
                    fill_marker(Marker(), index, obstacle.diameter_m, Marker.CYLINDER, Marker.ADD)
                    for index, obstacle in enumerate(spec.obstacles)
                ]
            )
        # One message of each per topic, filled again for every publication (publish serialises
        # it at once): an Odometry built anew costs more than filling one (its covariances).
        self._msgs = {name: Odometry() for name in (ODOM_TOPIC, TRUTH_TOPIC, WHEEL_ODOM_TOPIC)}
        self._tf_msg = TFMessage(transforms=[TransformStamped()])
        self._applied_msg, self._clock_msg = TwistStamped(), Clock()
        self.commands: list[tuple[np.ndarray, float]] = []
        self.finished = False
        self.velocity = np.zeros(2)
        self.node.create_subscription(command_type(spec), CMD_VEL_TOPIC, self.on_cmd, qos("command"))
        self.node.create_subscription(Bool, DONE_TOPIC, self.on_done, qos("latched"))

    def on_cmd(self, msg: Any) -> None:
        self.commands.append((twist_of(msg), time.monotonic()))

    def on_done(self, _msg: Any) -> None:
        self.finished = True

    def publish_state(self, t: float) -> None:
        """At t: /clock and the obstacles' centres, then odom (the controller steps on it, with
        the clock and centres of its time), then what only observers read: ground truth, wheel
        odometry, /tf and the markers, published while the controller solves."""
        sample = self.sample
        measured = measured_pose(self.spec, sample, self.localisation_rng)
        stamp = to_time(t)
        if self.clock_pub is not None:
            self._clock_msg.clock = stamp
            self.clock_pub.publish(self._clock_msg)
        if self.obstacles_pub is not None:
            self.obstacles_pub.publish(self._multi(data=centres_data(self.spec, t)))
        velocity = body_velocity(self.plant, self.velocity)
        msgs = self._msgs
        self.odom_pub.publish(fill_odometry(msgs[ODOM_TOPIC], measured, velocity, stamp))
        for topic, publisher, pose in (
            (TRUTH_TOPIC, self.truth_pub, sample.true),
            (WHEEL_ODOM_TOPIC, self.wheel_pub, sample.odometry),
        ):
            publisher.publish(fill_odometry(msgs[topic], pose, velocity, stamp))
        fill_transform(self._tf_msg.transforms[0], measured, stamp)
        self.tf_pub.publish(self._tf_msg)
        if self.markers_pub is not None and (self.moving or not self.markers_sent):
            place_markers(self.markers.markers, self.spec, t, stamp)
            self.markers_pub.publish(self.markers)
            self.markers_sent = True

    def publish_applied(self, u: np.ndarray, t: float, source: str = "cmd_vel") -> None:
        self.applied_pub.publish(fill_twist(self._applied_msg, u, to_time(t), source))

    def run(self) -> bool:
        """Until the controller says done (True) or the node times out (False)."""
        if self.peers:
            recorded = (
                [self.truth_pub, self.wheel_pub, self.applied_pub, self.tf_pub] if self.peers > 1 else []
            )
            pairs = [(self.odom_pub, self.peers), *((p, 1) for p in recorded)]
            if self.obstacles_pub is not None:
                pairs.append((self.obstacles_pub, self.peers))
            wait_subscribers(pairs, "sim", self.executor)
            # DDS matches each side on its own: the sim's writer can see a subscriber whose reader
            # has not matched it yet, and that reader would miss the first messages.
            settle = time.monotonic() + DISCOVERY_SETTLE_S
            while (left := settle - time.monotonic()) > 0:
                self.executor.spin_once(timeout_sec=left)
        return self.run_lockstep() if self.lockstep else self.run_realtime()

    def run_lockstep(self) -> bool:

        dt, k, applied = self.spec.dt_s, 0, None
        while True:
            self.publish_state(k * dt)
            if applied is not None:  # only observers read it: after the odometry the loop waits for
                self.publish_applied(*applied)
            deadline = time.monotonic() + self.spec.ros.lockstep_timeout_s
            while not self.commands and not self.finished:
                if time.monotonic() > deadline:
                    self.node.get_logger().error(
                        f"no cmd_vel for {self.spec.ros.lockstep_timeout_s:.1f} s in lockstep: stopping"
                    )
                    return False
                self.executor.spin_once(timeout_sec=SPIN_S)
            if self.finished:
                return True
            u = noisy_command(self.spec, self.control_rng, self.commands.pop(0)[0])
            self.velocity, applied = u, (u, k * dt)
            self.sample = self.plant.step(u, dt)
            k += 1

    def run_realtime(self) -> bool:

        period = realtime_period(self.plant, self.spec)
        last_command, stopped = time.monotonic(), False
        self.publish_state(time.time())
        due = time.monotonic()
        while not self.finished:
            self.executor.spin_once(timeout_sec=0.0)
            for command, received in self.commands:
                self.velocity = noisy_command(self.spec, self.control_rng, command)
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
                self.executor.spin_once(timeout_sec=left)
                if self.finished:
                    break
        return True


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
        from .ros2_record import record

        return record(spec, Path(options["--bag"]), ros_args)
    print(f"error: unknown role {role!r}: expected controller, sim or record", file=sys.stderr)
    return 2


if __name__ == "__main__":
    raise SystemExit(main())
