# The baselines on the task of configs/waypoints.yaml (same vehicle, targets, noise, seeds, stop and
# thresholds), on all its cells (the NMPC's own runs: results/waypoints): one
# study with a controller axis (base/baseline-controllers.yaml; runs.csv's controller_name), so
# `seater-bench leaderboard results/baselines-table3` ranks them and `compare` pairs them by case id
# with the NMPC's. Part of the baselines study: results/baselines.md.
extends: [base/vehicle.yaml, base/noise-gazebo.yaml, base/thresholds.yaml, base/baseline-controllers.yaml]
name: baselines-table3
paper_table: 3
description: >
  Paper Table 3 (obstacle-free waypoint following) on the kinematic plant: start (0, 0, 1.57),
  waypoints (0, 4.1, 1.57), (0, 4.1, 0), (17.2, 4.1, 0), (17.2, 4.1, 1.57), (17.2, 7.7, 1.57);
  dt 0.5 s, N 20; 15 % control noise, 0.04 m localisation noise; 3 trials.
grid:
  controller: [mppi, dwa, pure-pursuit]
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
plant:
  type: kinematic
  integrator: euler
stop:
  max_time_s: 120.0
