"""A plain rclpy program that knows nothing of seater-bench: standard messages only, its own QoS.
The interoperability tests run it in the ROS 2 environment against seater-bench's nodes.

    ros2_foreign.py controller COMMANDS_JSON DT   answers each odom with the next command of the
        list (geometry_msgs/Twist on cmd_vel); after the last, publishes std_msgs/Bool on
        seater_bench/done; prints every odom pose received, one JSON [x, y, yaw] a line
    ros2_foreign.py sim START_JSON DT             plays the simulator: odom (nav_msgs/Odometry)
        of the unicycle x += dt v cos(yaw), y += dt v sin(yaw), yaw += dt omega (wrapped),
        stamped k dt; waits for each cmd_vel; stops on seater_bench/done; prints every pose
"""

import json
import math
import sys
import time

import rclpy
from geometry_msgs.msg import Twist
from nav_msgs.msg import Odometry
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import Bool

RELIABLE = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
LATCHED = QoSProfile(
    depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL
)
LIMIT_S = 60.0


def yaw_of(q):
    return math.atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z))


def controller(commands, dt):
    node = rclpy.create_node("foreign_controller")
    cmd = node.create_publisher(Twist, "cmd_vel", RELIABLE)
    done = node.create_publisher(Bool, "seater_bench/done", LATCHED)
    state = {"k": 0, "finished": False}

    def on_odom(msg):
        p = msg.pose.pose
        print(json.dumps([p.position.x, p.position.y, yaw_of(p.orientation)]), flush=True)
        if state["k"] < len(commands):
            twist = Twist()
            twist.linear.x, twist.angular.z = commands[state["k"]]
            cmd.publish(twist)
            state["k"] += 1
        elif not state["finished"]:
            done.publish(Bool(data=True))
            state["finished"] = True

    node.create_subscription(Odometry, "odom", on_odom, RELIABLE)
    deadline = time.monotonic() + LIMIT_S
    while not state["finished"] and time.monotonic() < deadline:
        rclpy.spin_once(node, timeout_sec=0.05)
    time.sleep(0.5)  # let the latched done reach the sim
    return 0 if state["finished"] else 1


def sim(start, dt):
    node = rclpy.create_node("foreign_sim")
    odom = node.create_publisher(Odometry, "odom", RELIABLE)
    x, y, yaw = start
    inbox, state = [], {"done": False}
    node.create_subscription(Twist, "cmd_vel", lambda m: inbox.append((m.linear.x, m.angular.z)), RELIABLE)
    node.create_subscription(Bool, "seater_bench/done", lambda m: state.update(done=True), LATCHED)
    deadline = time.monotonic() + LIMIT_S
    while odom.get_subscription_count() < 1 and time.monotonic() < deadline:
        time.sleep(0.02)
    k = 0
    while time.monotonic() < deadline:
        msg = Odometry()
        msg.header.frame_id, msg.child_frame_id = "odom", "base_link"
        msg.header.stamp.sec, msg.header.stamp.nanosec = (
            int(k * dt),
            int(round((k * dt % 1) * 1e9)) % 1_000_000_000,
        )
        msg.pose.pose.position.x, msg.pose.pose.position.y = x, y
        msg.pose.pose.orientation.z, msg.pose.pose.orientation.w = math.sin(yaw / 2), math.cos(yaw / 2)
        odom.publish(msg)
        print(json.dumps([x, y, yaw]), flush=True)
        while not inbox and not state["done"] and time.monotonic() < deadline:
            rclpy.spin_once(node, timeout_sec=0.02)
        if state["done"]:
            return 0
        if not inbox:
            return 1
        v, omega = inbox.pop(0)
        x, y, yaw = x + dt * v * math.cos(yaw), y + dt * v * math.sin(yaw), yaw + dt * omega
        yaw = math.atan2(math.sin(yaw), math.cos(yaw))
        k += 1
    return 1


if __name__ == "__main__":
    rclpy.init()
    role, data, dt = sys.argv[1], json.loads(sys.argv[2]), float(sys.argv[3])
    sys.exit(controller(data, dt) if role == "controller" else sim(data, dt))
