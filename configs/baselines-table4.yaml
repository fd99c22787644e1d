# The baselines on the task of configs/waypoints-obstacle.yaml (same vehicle, targets, noise, seeds, stop and
# thresholds), on all its cells (the NMPC's own runs: results/waypoints-obstacle): one
# study with a controller axis (base/baseline-controllers.yaml; runs.csv's controller_name), so
# `seater-bench leaderboard results/baselines-table4` ranks them and `compare` pairs them by case id
# with the NMPC's. Part of the baselines study: results/baselines.md.
extends: [base/vehicle.yaml, base/noise-gazebo.yaml, base/thresholds.yaml, base/baseline-controllers.yaml]
name: baselines-table4
paper_table: 4
description: >
  Paper Table 4 (waypoint following past a static obstacle) on the kinematic plant: start
  (0, 3, -1.57), obstacle 0.5 m across at (0, 0), a detour 0.8 m to its side to the goal
  (0, -3, -1.57); dt 0.5 s, N 20; 15 % control noise, 0.04 m localisation noise; 3 trials.
grid:
  controller: [mppi, dwa, pure-pursuit]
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
plant:
  type: kinematic
  integrator: euler
stop:
  max_time_s: 120.0
