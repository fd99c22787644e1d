"""What the ROS 1 nodes (nodes.py) and the ROS 2 nodes (ros2_nodes.py) share: the controller's
build, the simulator's noise draws and measured pose, the step record, the plan's rollout, and
the filling of standard messages. No rospy and no rclpy here: the messages are filled by their
field names, which ROS 1's and ROS 2's geometry_msgs/nav_msgs agree on (only the stamp's type
differs, and each transport passes its own)."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ..control.protocol import Plan
from ..scenario.spec import RunSpec
from ..sim.plant import MujocoPlant, PlantModel, PlantSample
from ..sim.steering import Steering

ODOM_FRAME = "odom"
BASE_FRAME = "base_link"


def yaw_quaternion(theta: float) -> tuple[float, float, float, float]:
    """(x, y, z, w) of a rotation by theta about z."""
    return 0.0, 0.0, math.sin(theta / 2), math.cos(theta / 2)


def quaternion_yaw(x: float, y: float, z: float, w: float) -> float:
    return math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


def pose_of(msg: Any) -> np.ndarray:
    """(x, y, theta) of a nav_msgs/Odometry or geometry_msgs/PoseStamped."""
    pose = msg.pose.pose if hasattr(msg.pose, "pose") else msg.pose
    q = pose.orientation
    return np.array([pose.position.x, pose.position.y, quaternion_yaw(q.x, q.y, q.z, q.w)])


def set_pose(pose: Any, state: np.ndarray) -> None:
    """A geometry_msgs/Pose at (x, y, theta)."""
    pose.position.x, pose.position.y = float(state[0]), float(state[1])
    o = pose.orientation
    o.x, o.y, o.z, o.w = yaw_quaternion(float(state[2]))


def retarget(spec: RunSpec, steering: Steering, goal: np.ndarray) -> tuple[RunSpec, Steering]:
    """A new goal (RViz's goal tool): steer to it alone; the warm start carries over."""
    spec = spec.model_copy(update={"target": tuple(goal), "waypoints": ()})
    new = Steering(spec, steering.controller)
    new.carry_over(steering)
    return spec, new


def finite_command(controls: np.ndarray) -> np.ndarray:
    """The first control, or zero if the solver returned NaN or inf: never command those."""
    u = np.asarray(controls[0], dtype=float)
    return u if np.all(np.isfinite(u)) else np.zeros(2)


def step_record(
    k: int,
    plan: Plan,
    steering: Steering,
    latency_s: float,
    missed: bool,
    stamp: float,
    gaps: int,
    u: np.ndarray,
) -> list[float]:
    """The data of one seater_bench/step message, protocol.STEP_FIELDS in order."""
    return [
        float(k),
        float(plan.solve_time_s),
        float(plan.iterations),
        float(plan.success),
        float(steering.index),
        float(latency_s),
        float(missed),
        float(stamp),
        float(gaps),
        float(u[0]),
        float(u[1]),
        float(plan.cpu_time_s),
    ]


def plan_states(measured: np.ndarray, controls: np.ndarray, dt: float) -> list[np.ndarray]:
    """The predicted path: the controller's own model (Euler) rolled out over the plan."""
    from ..control.model import INTEGRATORS

    states = [np.asarray(measured, dtype=float)]
    for u in controls:
        states.append(INTEGRATORS["euler"](states[-1], u, dt))
    return states


def measured_pose(spec: RunSpec, sample: PlantSample, rng: np.random.Generator) -> np.ndarray:
    """What `odom` carries: wheel odometry or the true pose, + one localisation draw."""
    measured = (sample.odometry if spec.plant.localisation == "odometry" else sample.true).copy()
    measured[:2] += rng.normal(0.0, 1.0, 2) * spec.localisation_sigma_m
    return measured


def noisy_command(spec: RunSpec, rng: np.random.Generator, command: np.ndarray) -> np.ndarray:
    """What the plant gets of a cmd_vel: one control-noise draw; zero for NaN or inf."""
    if not np.all(np.isfinite(command)):
        return np.zeros(2)
    return command * (1.0 + spec.control_noise_rel * rng.normal(0.0, 1.0, 2))


def body_velocity(plant: PlantModel, applied: np.ndarray) -> np.ndarray:
    """The twist odometry reports: MuJoCo's measured one, else the applied command."""
    return plant.body_velocity() if isinstance(plant, MujocoPlant) else applied


def realtime_period(plant: PlantModel, spec: RunSpec) -> float:
    """The realtime sim's step: 1 / odom_rate_hz, in whole physics steps for MuJoCo."""
    period = 1.0 / spec.ros.odom_rate_hz
    if isinstance(plant, MujocoPlant):
        period = max(1, round(period / plant.params.timestep_s)) * plant.params.timestep_s
    return period


def fill_odometry(msg: Any, pose: np.ndarray, velocity: np.ndarray, stamp: Any) -> Any:
    """A nav_msgs/Odometry in odom, child base_link, at pose with body twist velocity."""
    msg.header.stamp, msg.header.frame_id, msg.child_frame_id = stamp, ODOM_FRAME, BASE_FRAME
    set_pose(msg.pose.pose, pose)
    msg.twist.twist.linear.x, msg.twist.twist.angular.z = float(velocity[0]), float(velocity[1])
    return msg


def fill_transform(msg: Any, pose: np.ndarray, stamp: Any) -> Any:
    """A geometry_msgs/TransformStamped odom -> base_link at pose (what /tf carries)."""
    msg.header.stamp, msg.header.frame_id, msg.child_frame_id = stamp, ODOM_FRAME, BASE_FRAME
    msg.transform.translation.x, msg.transform.translation.y = float(pose[0]), float(pose[1])
    r = msg.transform.rotation
    r.x, r.y, r.z, r.w = yaw_quaternion(float(pose[2]))
    return msg


def fill_twist(msg: Any, u: np.ndarray, stamp: Any = None, frame_id: str = BASE_FRAME) -> Any:
    """A geometry_msgs/Twist, or a TwistStamped (stamp and frame_id then set) of (v, omega)."""
    body = msg.twist if hasattr(msg, "twist") else msg
    if hasattr(msg, "header"):
        msg.header.frame_id = frame_id
        if stamp is not None:
            msg.header.stamp = stamp
    body.linear.x, body.angular.z = float(u[0]), float(u[1])
    return msg


def twist_of(msg: Any) -> np.ndarray:
    """(v, omega) of a geometry_msgs/Twist or TwistStamped."""
    body = msg.twist if hasattr(msg, "twist") else msg
    return np.array([body.linear.x, body.angular.z], dtype=float)
