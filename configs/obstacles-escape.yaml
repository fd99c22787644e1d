# Table 2 with a controller option that changes its outcome at dt 0.5, N 20 and 25 (not the
# paper's controller; configs/obstacles.yaml is). Same scenario otherwise.
extends: [base/vehicle.yaml, base/paper-controller.yaml, base/noise.yaml, base/thresholds.yaml]
name: obstacles-escape
paper_table: 2
description: >
  Paper Table 2 with a terminal cost and multi-start initial guesses. Start (0, 0, 0), target (1.5, 0, 0); obstacles of diameter
  0.2 m at (0.8, 0.3), (0.8, -0.3), (1.0, 0.0); robot diameter 0.3 m; safety margin 0.05 m;
  10 % control noise, 0.02 m localisation noise; 10 s of simulated time.
controller:
  # Not the paper: a terminal cost on x_N (50 x Q) and four initial guesses per step, the
  # least-cost successful solve applied. See docs/results.md, "Table 2 at dt 0.5, N 20 and 25".
  terminal_Q: [50.0, 250.0, 5.0]
  initial_guesses: [shifted, zero, reverse_left, reverse_right]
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
