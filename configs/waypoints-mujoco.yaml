# Paper Table 3 on the MuJoCo plant: configs/waypoints.yaml (read its comments) with the
# kinematic plant replaced by the MuJoCo vehicle, the stand-in for the paper's Gazebo runs. The
# controller measures the vehicle's wheel odometry, as the paper's Gazebo runs did ("using odometry
# data as localization feedback"), plus the same 0.04 m noise; the metrics use the true pose read
# from the physics engine. Vehicle parameters: the defaults of `plant.mujoco`, written out here
# (see docs/mujoco-plant.md).
extends:
  - base/vehicle.yaml
  - base/paper-controller.yaml
  - base/noise-gazebo.yaml
  - base/thresholds.yaml
  - base/mujoco.yaml
name: waypoints-mujoco
paper_table: 3
description: >
  Paper Table 3 (obstacle-free waypoint following) on the MuJoCo plant (wheel odometry): start (0, 0, 1.57),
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
