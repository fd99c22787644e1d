# `seater-bench recommend` on Paper Table 1 with the fast controller (docs/recommend.md): which
# (dt, N) of the paper's grid meets the pass rate at the least position error and time to goal.
# The grid below is what `sweep` runs; `search:` is what `recommend` searches.
# Paper Table 1 with the fast controller (configs/base/fast-controller.yaml: real-time iteration
# on DAQP) instead of the paper's IPOPT. Not the paper's setup (configs/table1.yaml is).
# Paper Table 1: obstacle-free, dt x N grid, three targets, noise as in the paper's Python runs.
extends: [base/vehicle.yaml, base/fast-controller.yaml, base/noise.yaml, base/thresholds.yaml]
name: recommend-table1-fast
paper_table: 1
description: >
  Fast variant (RTI on DAQP) of paper Table 1 (obstacle-free). Start (0, 0, 0); targets (1.5, 1.5), (1.5, 0), (1.5, -1.5) with
  heading 0; 10 % control noise, 0.02 m localisation noise; 10 s of simulated time.
grid:
  dt_s: [0.01, 0.05, 0.1, 0.5]
  horizon: [5, 10, 15, 20, 25]
start: [0.0, 0.0, 0.0]
targets:
  - [1.5, 1.5, 0.0]
  - [1.5, 0.0, 0.0]
  - [1.5, -1.5, 0.0]
noise:
  seeds: 5
stop:
  max_time_s: 10.0
search:
  dt_s: [0.01, 0.05, 0.1, 0.5]
  horizon: [5, 10, 15, 20, 25]
  min_pass_rate: 0.95
  minimise: [position_error_m, time_to_goal_s]
  # At most the grid's 5 seeds per setting (each over the 3 targets), and 30 % of its 300 runs.
  max_runs: 90
  trials: 60
