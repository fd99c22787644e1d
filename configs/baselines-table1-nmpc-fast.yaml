# The fast NMPC (configs/table1-fast.yaml: compiled RTI on DAQP) on the baselines' Table 1 cells.
# Part of the baselines study: results/baselines.md.
extends: [base/vehicle.yaml, base/fast-controller.yaml, base/noise.yaml, base/thresholds.yaml]
name: baselines-table1-nmpc-fast
paper_table: 1
description: >
  Fast variant (RTI on DAQP) of paper Table 1 (obstacle-free). Start (0, 0, 0); targets (1.5, 1.5), (1.5, 0), (1.5, -1.5) with
  heading 0; 10 % control noise, 0.02 m localisation noise; 10 s of simulated time.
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
