# Paper Table 3 over a real ROS 2 graph: the runs of configs/waypoints-ros.yaml with
# `transport: ros2`: each run on a ROS 2 domain of its own (rclpy, Fast DDS, this host only),
# the MuJoCo plant in the simulator node (wheel odometry on `odom` at 50 Hz, + the same noise),
# the NMPC in the controller node on a wall-clock timer every dt (ros.mode realtime). Each
# run's bag (rosbag2's layout, MCAP) goes to results/waypoints-ros2/bags/. docs/ros.md.
extends:
  - base/vehicle.yaml
  - base/paper-controller.yaml
  - base/noise-gazebo.yaml
  - base/thresholds.yaml
  - base/mujoco.yaml
name: waypoints-ros2
paper_table: 3
description: >
  Paper Table 3 (obstacle-free waypoint following) over ROS 2 (realtime, MuJoCo plant, wheel odometry): start (0, 0, 1.57),
  waypoints (0, 4.1, 1.57), (0, 4.1, 0), (17.2, 4.1, 0), (17.2, 4.1, 1.57), (17.2, 7.7, 1.57);
  dt 0.5 s, N 20; 15 % control noise, 0.04 m localisation noise; 3 trials.
grid:
  cases:
    - {dt_s: 0.5, horizon: 20}
start: [0.0, 0.0, 1.57]
waypoints:
  - [0.0, 4.1, 1.57]
  - [0.0, 4.1, 0.0]
  - [17.2, 4.1, 0.0]
  - [17.2, 4.1, 1.57]
  - [17.2, 7.7, 1.57]
waypoint_switch:
  acceptance_radius_m: 0.2
  heading_tol_rad: 0.3
noise:
  seeds: [0, 1, 2]
stop:
  max_time_s: 120.0
transport: ros2
ros:
  mode: realtime
  odom_rate_hz: 50.0
  watchdog_s: 1.0  # 2 dt: a cmd_vel comes every 0.5 s
