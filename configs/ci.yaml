# The regression gate's sweep (make regress): 16 short runs, passing and failing cells of the
# paper's tables, with and without obstacles. Straight target = Table 2's; the left target passes
# beside the obstacles (the paper's Fig. 1). The dt 0.01 cell guards real time: its verdict is
# taken on this thread's CPU time (the default real_time_clock), which a loaded CI machine does not
# inflate, and the gate compares each run's solve_time_ratio (max CPU solve time / a reference NLP
# timed in the same job), so a 2x slower controller fails the gate and a slower machine does not.
name: ci
description: >
  CI regression sweep: Table 1 cells dt 0.1/N 15 (passes) and dt 0.05/N 5 (the left target is
  not reached in 10 s: too short a horizon) without obstacles; Table 2 cell dt 0.5/N 20 with the three obstacles (the straight
  target fails in front of them, the left one passes); Table 1 cell dt 0.01/N 10 without obstacles
  (real time on the CPU clock). 2 targets x 2 seeds per cell.
grid:
  cases:
    - {dt_s: 0.1, horizon: 15, obstacles: []}
    - {dt_s: 0.05, horizon: 5, obstacles: []}
    - {dt_s: 0.5, horizon: 20}
    - {dt_s: 0.01, horizon: 10, obstacles: []}
start: [0.0, 0.0, 0.0]
targets:
  - [1.5, 0.0, 0.0]
  - [1.5, 1.5, 0.0]
obstacles:
  - {x: 0.8, y: 0.3, diameter_m: 0.2}
  - {x: 0.8, y: -0.3, diameter_m: 0.2}
  - {x: 1.0, y: 0.0, diameter_m: 0.2}
safety_margin_m: 0.05
noise:
  control_rel: 0.10
  localisation_sigma_m: 0.02
  seeds: 2
regression:
  position_error_m: {abs: 1.0e-3, rel: 1.0e-3}
  rotation_error_rad: {abs: 1.0e-3, rel: 1.0e-3}
  min_clearance_m: {abs: 1.0e-3}
  steps: {abs: 2}
