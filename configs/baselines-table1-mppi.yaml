# MPPI on the task of configs/table1.yaml (same vehicle, targets, noise, seeds, stop
# and thresholds: `seater-bench compare` matches its runs with the NMPC's by case id),
# on a subset of its cells. Part of the baselines study: results/baselines.md.
extends: [base/vehicle.yaml, base/noise.yaml, base/thresholds.yaml]
name: baselines-table1-mppi
paper_table: 1
description: >
  Paper Table 1 (obstacle-free). Start (0, 0, 0); targets (1.5, 1.5), (1.5, 0), (1.5, -1.5) with
  heading 0; 10 % control noise, 0.02 m localisation noise; 10 s of simulated time.
controller:
  kind: mppi               # defaults: 1000 samples, rollout horizon N, model dt = dt
grid:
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
