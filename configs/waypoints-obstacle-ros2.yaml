# Paper Table 4 over a real ROS 2 graph: configs/waypoints-obstacle-ros.yaml (read its comments)
# run with `transport: ros2`: each run on a ROS 2 domain of its own (rclpy, Fast DDS, this host
# only), the MuJoCo plant in the simulator node (wheel odometry on `odom` at 50 Hz, + the same
# noise), the NMPC in the controller node on a wall-clock timer every dt (ros.mode realtime).
# Each run's bag (rosbag2's layout, MCAP) goes to results/waypoints-obstacle-ros2/bags/.
extends:
  - base/vehicle.yaml
  - base/paper-controller.yaml
  - base/noise-gazebo.yaml
  - base/thresholds.yaml
  - base/mujoco.yaml
name: waypoints-obstacle-ros2
paper_table: 4
description: >
  Paper Table 4 (waypoint following past a static obstacle) over ROS 2 (realtime, MuJoCo plant, wheel odometry): start
  (0, 3, -1.57), obstacle 0.5 m across at (0, 0), a detour 0.8 m to its side to the goal
  (0, -3, -1.57); dt 0.5 s, N 20; 15 % control noise, 0.04 m localisation noise; 3 trials.
grid:
  cases:
    - {dt_s: 0.5, horizon: 20}
start: [0.0, 3.0, -1.57]
waypoints:
  - [0.0, 1.5, -1.57]    # down the axis towards the obstacle
  - [0.0, 1.5, 0.0]      # quarter turn left
  - [0.8, 1.5, 0.0]      # step 0.8 m to the side
  - [0.8, 1.5, -1.57]    # quarter turn right
  - [0.8, -1.5, -1.57]   # past the obstacle, 0.8 m from its centre
  - [0.8, -1.5, 3.14]    # quarter turn right
  - [0.0, -1.5, 3.14]    # back to the axis
  - [0.0, -1.5, -1.57]   # quarter turn left
  - [0.0, -3.0, -1.57]   # the goal
waypoint_switch:
  acceptance_radius_m: 0.2
  heading_tol_rad: 0.3
obstacles:
  - {x: 0.0, y: 0.0, diameter_m: 0.5}
safety_margin_m: 0.05
noise:
  seeds: [0, 1, 2]
stop:
  max_time_s: 120.0
transport: ros2
ros:
  mode: realtime
  odom_rate_hz: 50.0
  watchdog_s: 1.0  # 2 dt: a cmd_vel comes every 0.5 s
