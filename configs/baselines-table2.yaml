# The baselines on the task of configs/obstacles.yaml (same vehicle, targets, noise, seeds, stop and
# thresholds), on a subset of its cells (the NMPC's own runs: results/obstacles): one
# study with a controller axis (base/baseline-controllers.yaml; runs.csv's controller_name), so
# `seater-bench leaderboard results/baselines-table2` ranks them and `compare` pairs them by case id
# with the NMPC's. Part of the baselines study: results/baselines.md.
extends: [base/vehicle.yaml, base/noise.yaml, base/thresholds.yaml, base/baseline-controllers.yaml]
name: baselines-table2
paper_table: 2
description: >
  Paper Table 2 (static obstacles). Start (0, 0, 0), target (1.5, 0, 0); obstacles of diameter
  0.2 m at (0.8, 0.3), (0.8, -0.3), (1.0, 0.0); robot diameter 0.3 m; safety margin 0.05 m;
  10 % control noise, 0.02 m localisation noise; 10 s of simulated time.
grid:
  controller: [mppi, dwa, pure-pursuit]
  cases:
    - {dt_s: 0.1, horizon: 20}
    - {dt_s: 0.5, horizon: 10}
    - {dt_s: 0.5, horizon: 20}
start: [0.0, 0.0, 0.0]
targets:
  - [1.5, 0.0, 0.0]
obstacles:
  - {x: 0.8, y: 0.3, diameter_m: 0.2}
  - {x: 0.8, y: -0.3, diameter_m: 0.2}
  - {x: 1.0, y: 0.0, diameter_m: 0.2}
safety_margin_m: 0.05
noise:
  seeds: 5
stop:
  max_time_s: 10.0
