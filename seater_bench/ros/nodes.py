"""The two ROS 1 nodes: the NMPC controller and a simulator around the project's plants.

Graph (topic names are relative, so `name:=/other` remaps them the ROS way):

    sim  --odom (nav_msgs/Odometry, measured: + localisation noise)-->  controller
    sim  <--cmd_vel (geometry_msgs/Twist)--  controller
    sim  --ground_truth/odom, wheel_odom, cmd_vel_applied, /tf (odom -> base_link), /clock
    controller --plan (nav_msgs/Path), seater_bench/step (timing), seater_bench/done (latched)
    controller <--move_base_simple/goal (geometry_msgs/PoseStamped, RViz's 2D Nav Goal)

seater_bench/step is a std_msgs/Float64MultiArray per control step, fields STEP_FIELDS.

Clocking (RosOptions.mode): in `lockstep` the simulator publishes /clock and the odometry of
period k, waits for that period's cmd_vel, applies it for dt; the controller steps once per
odometry message (the sim's clock is its timer). In `realtime` the controller's rospy.Timer fires
every dt on wall-clock time and uses the newest odometry; the sim integrates the last cmd_vel at
odom_rate_hz. The random draws are those of closed_loop.simulate (noise_generators): the sim
draws localisation noise once per odometry message and control noise once per cmd_vel it applies.
"""

from __future__ import annotations

import math
import queue
import threading
import time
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
)
from .obstacles import ObstacleListener, ObstacleMarkers, ObstaclePublisher
from .protocol import DONE_TOPIC, STEP_TOPIC

WAIT_S = 120.0  # wall-clock limit on waiting for the other nodes (the solver build included)


def _wait_connections(publishers: list, counts: list[int], what: str) -> None:
    import rospy

    deadline = time.monotonic() + WAIT_S
    while any(p.get_num_connections() < n for p, n in zip(publishers, counts)):
        if rospy.is_shutdown() or time.monotonic() > deadline:
            raise RuntimeError(f"{what}: the other nodes did not connect within {WAIT_S:g} s")
        time.sleep(0.01)  # wall clock: under use_sim_time rospy.sleep would wait for /clock


def _init_node(name: str, argv: list[str] | None) -> None:
    import rospy

    rospy.init_node(name, argv=argv, anonymous=False, disable_signals=False)


class ControllerNode:
    """Subscribes odom, publishes cmd_vel once per dt; see the module docstring.

    Safety: odometry with NaN or inf is dropped with a warning (never reaches the solver);
    odometry older than 2 dt (realtime) gives a zero twist and a warning; on shutdown a zero
    twist is published. `peers`: how many subscribers cmd_vel must have before the first command
    (lockstep; 0: don't wait)."""

    def __init__(self, spec: RunSpec, argv: list[str] | None = None, peers: int = 0):
        import rospy
        from geometry_msgs.msg import PoseStamped, Twist
        from nav_msgs.msg import Odometry, Path
        from std_msgs.msg import Bool, Float64MultiArray

        self.lockstep = spec.ros.mode == "lockstep"
        # Lockstep waits for its counterpart whatever it was told: a first message sent before the
        # other node subscribed would be lost, and the sim would wait for its answer in vain.
        self.spec, self.peers = spec, max(peers, 1) if self.lockstep else peers
        # as closed_loop.simulate builds it; before the graph waits on us
        controller, build_time = controller_for(spec)
        self.steering = Steering(spec, controller)
        _init_node("seater_controller", argv)
        rospy.set_param("~build_time_s", build_time)
        rospy.set_param("~controller_impl", implementation(controller, spec))  # the run's provenance
        self._twist, self._multi, self._path, self._pose = Twist, Float64MultiArray, Path, PoseStamped
        self.cmd_pub = rospy.Publisher("cmd_vel", Twist, queue_size=10)
        self.plan_pub = rospy.Publisher("plan", Path, queue_size=10)
        self.step_pub = rospy.Publisher(STEP_TOPIC, Float64MultiArray, queue_size=100)
        self.done_pub = rospy.Publisher(DONE_TOPIC, Bool, queue_size=1, latch=True)
        self._bool = Bool
        self.k, self.done, self.gaps, self._last_seq = 0, False, 0, None
        self._latest: tuple[np.ndarray, float, float] | None = None  # pose, stamp, receipt
        self._lock = threading.Lock()
        rospy.on_shutdown(self.stop_vehicle)
        rospy.Subscriber("move_base_simple/goal", PoseStamped, self.on_goal, queue_size=1)
        # moving obstacles: their centres as the sim publishes them (ros/obstacles.py)
        self.obstacles = ObstacleListener() if self.steering.predictor is not None else None
        rospy.Subscriber("odom", Odometry, self.on_odom, queue_size=100 if self.lockstep else 1)
        if not self.lockstep:
            self.timer = rospy.Timer(rospy.Duration.from_sec(spec.dt_s), self.on_timer)
        rospy.loginfo("controller ready: dt %g s, N %d, %s", spec.dt_s, spec.horizon, spec.ros.mode)

    # --- inputs -----------------------------------------------------------------------------

    def on_odom(self, msg: Any) -> None:
        import rospy

        pose = pose_of(msg)
        if not np.all(np.isfinite(pose)):
            rospy.logwarn_throttle(1.0, f"odom with NaN or inf dropped: {pose}")
            return
        if self._last_seq is not None and msg.header.seq > self._last_seq + 1:
            self.gaps += msg.header.seq - self._last_seq - 1
        self._last_seq = msg.header.seq
        received = time.time()
        with self._lock:
            self._latest = (pose, msg.header.stamp.to_sec(), received)
        if self.lockstep:
            self.control(pose, msg.header.stamp.to_sec(), received, received)

    def on_goal(self, msg: Any) -> None:
        """A new goal (RViz's 2D Nav Goal): steer to it; the warm start carries over."""
        import rospy

        goal = pose_of(msg)
        if not np.all(np.isfinite(goal)):
            rospy.logwarn("goal with NaN or inf ignored")
            return
        with self._lock:
            self.spec, self.steering = retarget(self.spec, self.steering, goal)
            self.done = False
        rospy.loginfo("new goal %s", goal)

    def on_timer(self, event: Any) -> None:
        import rospy

        with self._lock:
            latest = self._latest
        if latest is None:
            return
        pose, stamp, _received = latest
        age = rospy.Time.now().to_sec() - stamp
        if age > 2 * self.spec.dt_s:
            rospy.logwarn_throttle(1.0, f"odom is {age:.3f} s old (> 2 dt): zero twist")
            self.cmd_pub.publish(self._twist())
            return
        # Realtime odometry is stamped on wall-clock time when the sim measured it.
        self.control(pose, stamp, stamp, event.current_expected.to_sec())

    # --- one control step -------------------------------------------------------------------

    def control(self, measured: np.ndarray, stamp: float, measured_wall: float, due_wall: float) -> None:
        """closed_loop.simulate's step k: goal test, stop at max_steps, solve, command.

        Latency: wall-clock time from the measurement (realtime: the odometry's stamp; lockstep:
        its receipt, its stamp being sim time) to the cmd_vel's publication. Deadline miss: the
        command left more than dt after the step was due (the timer's expected time; lockstep:
        the receipt)."""
        if self.done:
            return
        steering = self.steering
        reached = steering.observe(measured)
        if reached or self.k >= self.spec.max_steps:
            self.finish(bool(reached))
            return
        if self.k == 0 and self.peers:
            recorded = [self.step_pub, self.plan_pub] if self.peers > 1 else []
            _wait_connections(
                [self.cmd_pub, self.done_pub] + recorded, [self.peers] * 2 + [1] * len(recorded), "controller"
            )
            now = time.time()  # latency: not the graph's start-up
            measured_wall, due_wall = max(measured_wall, now), max(due_wall, now)
        if self.obstacles is not None:
            wait = self.spec.ros.lockstep_timeout_s if self.lockstep else 0.0
            steering.obstacle_centres = self.obstacles.centres_at(stamp if self.lockstep else -math.inf, wait)
        plan, controls = steering.solve(measured)
        u = finite_command(controls)
        self.cmd_pub.publish(fill_twist(self._twist(), u))
        published = time.time()
        missed = published - due_wall > self.spec.dt_s
        data = step_record(self.k, plan, steering, published - measured_wall, missed, stamp, self.gaps, u)
        self.step_pub.publish(self._multi(data=data))
        self.publish_plan(measured, controls, stamp)
        self.k += 1

    def publish_plan(self, measured: np.ndarray, controls: np.ndarray, stamp: float) -> None:
        """The predicted path: the controller's own model (Euler) rolled out over the plan."""
        import rospy

        path = self._path()
        path.header.frame_id = "odom"
        path.header.stamp = rospy.Time.from_sec(stamp)
        for state in plan_states(measured, controls, self.spec.dt_s):
            pose = self._pose()
            pose.header = path.header
            set_pose(pose.pose, state)
            path.poses.append(pose)
        self.plan_pub.publish(path)

    def finish(self, reached: bool) -> None:
        import rospy

        self.done = True
        if self.peers:
            _wait_connections([self.done_pub], [self.peers], "controller")
        self.done_pub.publish(self._bool(data=reached))
        if not self.lockstep:
            self.cmd_pub.publish(self._twist())
        rospy.loginfo("done after %d steps (goal reached: %s)", self.k, reached)

    def stop_vehicle(self) -> None:
        self.cmd_pub.publish(self._twist())
        time.sleep(0.1)  # let the zero twist leave before the node's connections close


class SimNode:
    """cmd_vel in, control noise, the plant, odom (+ localisation noise) and TF out; a watchdog
    zeroes the command when no cmd_vel came for watchdog_s. `peers`: subscribers odom must have
    before the first message (0: don't wait)."""

    def __init__(self, spec: RunSpec, argv: list[str] | None = None, peers: int = 0):
        import rospy
        import tf2_ros
        from geometry_msgs.msg import TransformStamped, Twist, TwistStamped
        from nav_msgs.msg import Odometry
        from rosgraph_msgs.msg import Clock
        from std_msgs.msg import Bool

        self.lockstep = spec.ros.mode == "lockstep"
        self.spec, self.peers = spec, max(peers, 1) if self.lockstep else peers  # see ControllerNode
        self.localisation_rng, self.control_rng = noise_generators(spec)
        self.plant = make_plant(spec)
        self.sample = self.plant.reset(spec.start)
        _init_node("seater_sim", argv)
        self._odom, self._tf, self._twist_stamped, self._clock = (
            Odometry,
            TransformStamped,
            TwistStamped,
            Clock,
        )
        self.odom_pub = rospy.Publisher("odom", Odometry, queue_size=100)
        self.truth_pub = rospy.Publisher("ground_truth/odom", Odometry, queue_size=100)
        self.wheel_pub = rospy.Publisher("wheel_odom", Odometry, queue_size=100)
        self.applied_pub = rospy.Publisher("cmd_vel_applied", TwistStamped, queue_size=100)
        self.clock_pub = rospy.Publisher("/clock", Clock, queue_size=10) if self.lockstep else None
        self.tf = tf2_ros.TransformBroadcaster()
        self.commands: queue.Queue = queue.Queue()
        self.finished = threading.Event()
        self.velocity = np.zeros(2)  # the control being applied (after noise)
        rospy.Subscriber("cmd_vel", Twist, self.on_cmd, queue_size=100)
        rospy.Subscriber(DONE_TOPIC, Bool, self.on_done, queue_size=1)
        self.obstacles = ObstaclePublisher(spec) if any_moving(spec.obstacles) else None
        self.markers = ObstacleMarkers(spec) if spec.obstacles else None  # for RViz

    def on_cmd(self, msg: Any) -> None:
        self.commands.put((np.array([msg.linear.x, msg.angular.z], dtype=float), time.monotonic()))

    def on_done(self, _msg: Any) -> None:
        self.finished.set()
        self.commands.put(None)

    def noisy(self, command: np.ndarray) -> np.ndarray:
        return noisy_command(self.spec, self.control_rng, command)

    # --- outputs ----------------------------------------------------------------------------

    def publish_state(self, t: float) -> None:
        """odom (what the controller measures), ground truth, wheel odometry and the TF at t."""
        import rospy

        sample = self.sample
        measured = measured_pose(self.spec, sample, self.localisation_rng)
        stamp = rospy.Time.from_sec(t)
        if self.clock_pub is not None:
            self.clock_pub.publish(self._clock(clock=stamp))
        if self.obstacles is not None:  # before the odometry the controller steps on
            self.obstacles.publish(t)
        if self.markers is not None:
            self.markers.publish(t, stamp)
        velocity = body_velocity(self.plant, self.velocity)
        for publisher, pose in (
            (self.odom_pub, measured),
            (self.truth_pub, sample.true),
            (self.wheel_pub, sample.odometry),
        ):
            publisher.publish(fill_odometry(self._odom(), pose, velocity, stamp))
        self.tf.sendTransform(fill_transform(self._tf(), measured, stamp))

    def publish_applied(self, u: np.ndarray, t: float, source: str = "cmd_vel") -> None:
        """What the plant gets from now on; frame_id says why (a cmd_vel, or the watchdog)."""
        import rospy

        self.applied_pub.publish(fill_twist(self._twist_stamped(), u, rospy.Time.from_sec(t), source))

    # --- loops ------------------------------------------------------------------------------

    def run(self) -> bool:
        """Until the controller says done (True) or the node is shut down / times out (False)."""
        if self.peers:
            # peers > 1: a recorder listens too, and must not miss the first message of any topic.
            recorded = [self.truth_pub, self.wheel_pub, self.applied_pub] if self.peers > 1 else []
            moving = [self.obstacles.publisher] if self.obstacles is not None else []
            publishers = [self.odom_pub, *moving, *recorded]
            _wait_connections(publishers, [self.peers] + [1] * (len(moving) + len(recorded)), "sim")
        return self.run_lockstep() if self.lockstep else self.run_realtime()

    def run_lockstep(self) -> bool:
        import rospy

        dt, k = self.spec.dt_s, 0
        while not rospy.is_shutdown():
            self.publish_state(k * dt)
            try:
                item = self.commands.get(timeout=self.spec.ros.lockstep_timeout_s)
            except queue.Empty:
                rospy.logerr("no cmd_vel for %.1f s in lockstep: stopping", self.spec.ros.lockstep_timeout_s)
                return False
            if item is None:
                return True
            u = self.noisy(item[0])
            self.velocity = u
            self.publish_applied(u, k * dt)
            self.sample = self.plant.step(u, dt)
            k += 1
        return False

    def run_realtime(self) -> bool:
        import rospy

        period = realtime_period(self.plant, self.spec)
        rate = rospy.Rate(1.0 / period)
        last_command, stopped = time.monotonic(), False
        self.publish_state(time.time())
        while not rospy.is_shutdown() and not self.finished.is_set():
            while True:
                try:
                    item = self.commands.get_nowait()
                except queue.Empty:
                    break
                if item is None:
                    return True
                self.velocity = self.noisy(item[0])
                self.publish_applied(self.velocity, time.time())
                last_command, stopped = item[1], False
            if not stopped and time.monotonic() - last_command > self.spec.ros.watchdog_s:
                rospy.logwarn("no cmd_vel for %.2f s: watchdog stops the vehicle", self.spec.ros.watchdog_s)
                self.velocity, stopped = np.zeros(2), True
                self.publish_applied(self.velocity, time.time(), "watchdog")
            self.sample = self.plant.step(self.velocity, period)
            self.publish_state(time.time())
            try:
                rate.sleep()
            except rospy.ROSInterruptException:
                break
        return self.finished.is_set()


def main(argv: list[str] | None = None) -> int:
    """`python -m seater_bench.ros.nodes {controller,sim} SPEC.json [--peers N] [remaps...]`:
    the node processes a ROS run starts (the CLI's `seater-bench ros ...` builds the spec from a
    scenario file instead)."""
    import sys
    from pathlib import Path

    args = list(sys.argv[1:] if argv is None else argv)
    role, spec_path = args[0], args[1]
    rest = args[2:]
    peers = 0
    if "--peers" in rest:
        i = rest.index("--peers")
        peers = int(rest[i + 1])
        rest = rest[:i] + rest[i + 2 :]
    spec = RunSpec.model_validate_json(Path(spec_path).read_text())
    return run_node(role, spec, rest, peers)


def run_node(role: str, spec: RunSpec, ros_args: list[str], peers: int = 0) -> int:
    """Run the controller or the sim node until it is done or shut down; 0 if done."""
    import rospy

    argv = ["seater_" + role] + ros_args
    if role == "controller":
        ControllerNode(spec, argv, peers)
        rospy.spin()
        return 0
    ok = SimNode(spec, argv, peers).run()
    return 0 if ok else 1


if __name__ == "__main__":
    raise SystemExit(main())
