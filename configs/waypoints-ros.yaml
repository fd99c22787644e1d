# Paper Table 3 over a real ROS 1 graph: configs/waypoints-mujoco.yaml (read its comments) run with
# `transport: ros`: each run on its own rosmaster, the MuJoCo plant in the simulator node
# (wheel odometry on `odom` at 50 Hz, + the same noise), the NMPC in the controller node on a
# ROS timer every dt, on wall-clock time (ros.mode realtime), as on a real robot. Each run's
# bag goes to results/waypoints-ros/bags/. docs/ros.md describes the graph.
extends:
  - base/vehicle.yaml
  - base/paper-controller.yaml
  - base/noise-gazebo.yaml
  - base/thresholds.yaml
  - base/mujoco.yaml
name: waypoints-ros
paper_table: 3
description: >
  Paper Table 3 (obstacle-free waypoint following) over ROS (realtime, MuJoCo plant, wheel odometry): start (0, 0, 1.57),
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
transport: ros
ros:
  mode: realtime
  odom_rate_hz: 50.0
  watchdog_s: 1.0  # 2 dt: a cmd_vel comes every 0.5 s
