"""What the ROS graph's nodes, the recorder and the bag reader agree on: topic names and the
fields of a step message. No rospy here, so reading a bag needs no ROS install.

Topic names are relative (remappable the ROS way, `name:=/other`); see nodes.py for the graph."""

from __future__ import annotations

ODOM_TOPIC = "odom"  # nav_msgs/Odometry, measured: + localisation noise
TRUTH_TOPIC = "ground_truth/odom"  # nav_msgs/Odometry, the true pose (simulator only)
WHEEL_ODOM_TOPIC = "wheel_odom"
CMD_VEL_TOPIC = "cmd_vel"  # geometry_msgs/Twist
CMD_VEL_APPLIED_TOPIC = "cmd_vel_applied"  # what the simulator applied, after control noise
PLAN_TOPIC = "plan"  # nav_msgs/Path
STEP_TOPIC = "seater_bench/step"  # std_msgs/Float64MultiArray per control step, STEP_FIELDS
DONE_TOPIC = "seater_bench/done"  # std_msgs/Bool, latched: the goal is reached
TF_TOPIC = "tf"
# tf2_msgs/TFMessage, odom -> base_link. ROS 2's tf2_ros broadcasts on the absolute /tf
# (ros2/geometry2 tf2_ros_py/tf2_ros/transform_broadcaster.py, branch jazzy, 646342c).
ROS2_TF_TOPIC = "/tf"
GOAL_TOPIC_ROS2 = (
    "goal_pose"  # geometry_msgs/PoseStamped, RViz2's "2D Goal Pose" (ROS 1: move_base_simple/goal)
)

# ROS_DOMAIN_ID values ROS 2 accepts on Linux (DDS maps each to UDP ports; 102-232 collide with
# the ephemeral port range, docs.ros.org "The ROS_DOMAIN_ID"); a run picks its own in
# ROS2_RUN_DOMAIN_IDS, which leaves 0 (every ROS 2 user's default graph) alone.
ROS2_DOMAIN_IDS = (0, 101)
ROS2_RUN_DOMAIN_IDS = (1, 101)

# The fields of a STEP_TOPIC message, in order.
STEP_FIELDS = (
    "k",
    "solve_time_s",
    "iterations",
    "success",
    "waypoint_index",
    "latency_s",
    "deadline_miss",
    "odom_stamp_s",
    "odom_gaps",
    "v",
    "omega",
    "cpu_time_s",
)

# What a run's recorder writes to its bag (everything bag_metrics reads, and the plan and TF).
RECORDED = (
    ODOM_TOPIC,
    TRUTH_TOPIC,
    WHEEL_ODOM_TOPIC,
    CMD_VEL_TOPIC,
    CMD_VEL_APPLIED_TOPIC,
    PLAN_TOPIC,
    STEP_TOPIC,
    DONE_TOPIC,
    TF_TOPIC,
)

# The message types a bag's topics must have to be read (rosbags' names, for ROS 1 and ROS 2
# alike). The path and command topics may be renamed (--odom-topic, --cmd-topic); the rest are
# seater-bench's own.
ODOMETRY_TYPES: tuple[str, ...] = ("nav_msgs/msg/Odometry",)
COMMAND_TYPES = ("geometry_msgs/msg/Twist", "geometry_msgs/msg/TwistStamped")
MESSAGE_TYPES: dict[str, tuple[str, ...]] = {
    ODOM_TOPIC: ODOMETRY_TYPES,
    TRUTH_TOPIC: ODOMETRY_TYPES,
    WHEEL_ODOM_TOPIC: ODOMETRY_TYPES,
    CMD_VEL_TOPIC: COMMAND_TYPES,
    CMD_VEL_APPLIED_TOPIC: ("geometry_msgs/msg/TwistStamped",),
    STEP_TOPIC: ("std_msgs/msg/Float64MultiArray",),
    DONE_TOPIC: ("std_msgs/msg/Bool",),
}
