# Paper Table 4 on the MuJoCo plant: configs/waypoints-obstacle.yaml (read its comments) with the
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
name: waypoints-obstacle-mujoco
paper_table: 4
description: >
  Paper Table 4 (waypoint following past a static obstacle) on the MuJoCo plant (wheel odometry): start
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
