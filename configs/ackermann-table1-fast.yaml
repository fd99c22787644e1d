# configs/table1-fast.yaml on a car-like vehicle (docs/vehicles.md): the same
# controller, limits and grid; the vehicle is a kinematic bicycle, and a fourth target,
# (0, 0.5, 0) half a metre to the side, lies inside the start's minimum-turning circles (a
# unicycle turns on the spot for it; a car must manoeuvre). jit: the compiled RTI has no bicycle,
# so these runs take the same Gauss-Newton SQP on CasADi's daqp plugin (docs/vehicles.md#fallback).
# Paper Table 1 with the fast controller (configs/base/fast-controller.yaml: real-time iteration
# on DAQP) instead of the paper's IPOPT. Not the paper's setup (configs/table1.yaml is).
# Paper Table 1: obstacle-free, dt x N grid, three targets, noise as in the paper's Python runs.
extends: [base/bicycle.yaml, base/fast-controller.yaml, base/noise.yaml, base/thresholds.yaml]
name: ackermann-table1-fast
paper_table: 1
description: >
  Ackermann (kinematic bicycle) variant of configs/table1-fast.yaml.
  Fast variant (RTI on DAQP) of paper Table 1 (obstacle-free). Start (0, 0, 0); targets (1.5, 1.5), (1.5, 0), (1.5, -1.5), (0, 0.5) with
  heading 0; 10 % control noise, 0.02 m localisation noise; 10 s of simulated time.
grid:
  dt_s: [0.01, 0.05, 0.1, 0.5]
  horizon: [5, 10, 15, 20, 25]
start: [0.0, 0.0, 0.0]
targets:
  - [1.5, 1.5, 0.0]
  - [1.5, 0.0, 0.0]
  - [1.5, -1.5, 0.0]
  - [0.0, 0.5, 0.0]      # inside the minimum-turning circles
noise:
  seeds: 5
stop:
  max_time_s: 10.0
