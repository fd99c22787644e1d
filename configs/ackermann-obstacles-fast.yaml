# configs/obstacles-fast.yaml (paper Table 2, fast controller) on a car-like vehicle
# (docs/vehicles.md). jit falls back to the Python SQP on daqp (docs/vehicles.md#fallback).
# Paper Table 2 with the fast controller (configs/base/fast-controller.yaml: real-time iteration
# on DAQP) instead of the paper's IPOPT. Not the paper's setup (configs/obstacles.yaml is).
# Paper Table 2: three static obstacles in front of the straight target.
#
# Which target: the paper's failing cells report position errors of 0.765-0.914 m. A robot held
# back by the (1.0, 0) obstacle stops where its keep-out circle (0.15 + 0.10 + 0.05 = 0.30 m)
# begins, at about (0.7, 0): 0.8 m from (1.5, 0). The turning targets are never blocked (their
# straight lines pass 0.35 m from the nearest centre), so an average over all three targets would
# be near 0.27 m, not 0.78 m. The table is therefore the straight target alone. The paper's Fig. 1
# (all three targets at dt 0.5, N 20) is configs/obstacles-fig1.yaml.
extends: [base/bicycle.yaml, base/fast-controller.yaml, base/noise.yaml, base/thresholds.yaml]
name: ackermann-obstacles-fast
paper_table: 2
description: >
  Ackermann (kinematic bicycle) variant of configs/obstacles-fast.yaml.
  Fast variant (RTI on DAQP) of paper Table 2 (static obstacles). Start (0, 0, 0), target (1.5, 0, 0); obstacles of diameter
  0.2 m at (0.8, 0.3), (0.8, -0.3), (1.0, 0.0); robot diameter 0.3 m; safety margin 0.05 m;
  10 % control noise, 0.02 m localisation noise; 10 s of simulated time.
grid:
  cases:
    - {dt_s: 0.1, horizon: 15}
    - {dt_s: 0.1, horizon: 20}
    - {dt_s: 0.1, horizon: 25}
    - {dt_s: 0.5, horizon: 5}
    - {dt_s: 0.5, horizon: 10}
    - {dt_s: 0.5, horizon: 15}
    - {dt_s: 0.5, horizon: 20}
    - {dt_s: 0.5, horizon: 25}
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
