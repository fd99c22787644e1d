# The baselines on the task of configs/table1.yaml (same vehicle, targets, noise, seeds, stop and
# thresholds), on a subset of its cells: one
# study with a controller axis (base/baseline-controllers.yaml; runs.csv's controller_name), so
# `seater-bench leaderboard results/baselines-table1` ranks them and `compare` pairs them by case id
# with the NMPC's. Part of the baselines study: results/baselines.md.
extends: [base/vehicle.yaml, base/noise.yaml, base/thresholds.yaml, base/baseline-controllers.yaml]
name: baselines-table1
paper_table: 1
description: >
  Paper Table 1 (obstacle-free). Start (0, 0, 0); targets (1.5, 1.5), (1.5, 0), (1.5, -1.5) with
  heading 0; 10 % control noise, 0.02 m localisation noise; 10 s of simulated time.
grid:
  controller: [nmpc-fast, mppi, dwa, pure-pursuit]
  dt_s: [0.05, 0.1, 0.5]
  horizon: [10, 20]
start: [0.0, 0.0, 0.0]
targets:
  - [1.5, 1.5, 0.0]
  - [1.5, 0.0, 0.0]
  - [1.5, -1.5, 0.0]
noise:
  seeds: 5
stop:
  max_time_s: 10.0
