# Paper Table 3 over a real ROS 1 graph: configs/waypoints-mujoco.yaml (read its comments) run with
# `transport: ros`: each run on its own rosmaster, the MuJoCo plant in the simulator node
# (wheel odometry on `odom` at 50 Hz, + the same noise), the NMPC in the controller node on a
# ROS timer every dt, on wall-clock time (ros.mode realtime), as on a real robot. Each run's
# bag goes to results/waypoints-ros/bags/. docs/ros.md describes the graph.
name: waypoints-ros
paper_table: 3
description: >
  Paper Table 3 (obstacle-free waypoint following) over ROS (realtime, MuJoCo plant, wheel odometry): start (0, 0, 1.57),
  waypoints (0, 4.1, 1.57), (0, 4.1, 0), (17.2, 4.1, 0), (17.2, 4.1, 1.57), (17.2, 7.7, 1.57);
  dt 0.5 s, N 20; 15 % control noise, 0.04 m localisation noise; 3 trials.
vehicle:
  diameter_m: 0.3
  v_min_mps: -0.6
  v_max_mps: 0.6
  omega_max_radps: 0.7853981633974483
controller:
  transcription: single_shooting
  Q: [1.0, 5.0, 0.1]
  R: [0.5, 0.05]
  solver: ipopt
  warm_start: true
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
  control_rel: 0.15
  localisation_sigma_m: 0.04
  seeds: [0, 1, 2]
plant:
  type: mujoco
  localisation: odometry
  mujoco:
    chassis_mass_kg: 6.0
    chassis_height_m: 0.10
    com_offset_m: -0.03
    wheel_radius_m: 0.05
    wheel_width_m: 0.03
    wheel_mass_kg: 0.3
    track_m: 0.25
    caster_radius_m: 0.02
    wheel_friction: 0.8
    wheel_kv_nms: 5.0
    wheel_torque_max_nm: 0.5
    timestep_s: 0.002
    odometry_rate_hz: 50.0
stop:
  max_time_s: 120.0
  goal_position_tol_m: 0.05
  goal_rotation_tol_rad: 0.05
thresholds:
  position_error_m: 0.4
  rotation_error_rad: 0.4
  max_solve_fraction_of_dt: 1.0
  require_goal_reached: true
  require_no_collision: true
transport: ros
ros:
  mode: realtime
  odom_rate_hz: 50.0
  watchdog_s: 1.0  # 2 dt: a cmd_vel comes every 0.5 s
