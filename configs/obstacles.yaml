# Paper Table 2: three static obstacles in front of the straight target.
#
# Which target: the paper's failing cells report position errors of 0.765-0.914 m. A robot held
# back by the (1.0, 0) obstacle stops where its keep-out circle (0.15 + 0.10 + 0.05 = 0.30 m)
# begins, at about (0.7, 0): 0.8 m from (1.5, 0). The turning targets are never blocked (their
# straight lines pass 0.35 m from the nearest centre), so an average over all three targets would
# be near 0.27 m, not 0.78 m. The table is therefore the straight target alone. The paper's Fig. 1
# (all three targets at dt 0.5, N 20) is the variant fig1.
# Its variants (`configs/obstacles.yaml:NAME`, docs/scenarios.md#variants): the fast controller,
# a controller option that escapes, Fig. 1, the fast controller on a car, and the baselines.
extends: [base/vehicle.yaml, base/paper-controller.yaml, base/noise.yaml, base/thresholds.yaml]
name: obstacles
paper_table: 2
description: >
  Paper Table 2 (static obstacles). Start (0, 0, 0), target (1.5, 0, 0); obstacles of diameter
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
variants:
  # The fast controller (configs/base/fast-controller.yaml: real-time iteration on DAQP) instead
  # of the paper's IPOPT. Not the paper's setup (the file's own scenario is).
  fast:
    extends: base/fast-controller.yaml
    name: obstacles-fast
    description: >
      Fast variant (RTI on DAQP) of paper Table 2 (static obstacles). Start (0, 0, 0), target (1.5, 0, 0); obstacles of diameter
      0.2 m at (0.8, 0.3), (0.8, -0.3), (1.0, 0.0); robot diameter 0.3 m; safety margin 0.05 m;
      10 % control noise, 0.02 m localisation noise; 10 s of simulated time.
  # A controller option that changes the outcome at dt 0.5, N 20 and 25 (not the paper's
  # controller). Same scenario otherwise.
  escape:
    name: obstacles-escape
    description: >
      Paper Table 2 with a terminal cost and multi-start initial guesses. Start (0, 0, 0), target (1.5, 0, 0); obstacles of diameter
      0.2 m at (0.8, 0.3), (0.8, -0.3), (1.0, 0.0); robot diameter 0.3 m; safety margin 0.05 m;
      10 % control noise, 0.02 m localisation noise; 10 s of simulated time.
    controller:
      # Not the paper: a terminal cost on x_N (50 x Q) and four initial guesses per step, the
      # least-cost successful solve applied. See docs/results.md, "Table 2 at dt 0.5, N 20 and 25".
      terminal_Q: [50.0, 250.0, 5.0]
      initial_guesses: [shifted, zero, reverse_left, reverse_right]
  # The paper's Fig. 1: the three targets (left, straight, right) past the three obstacles at the
  # paper's chosen dt 0.5 s, N 20.
  fig1:
    remove: paper_table  # three targets: not the paper's Table 2
    name: obstacles-fig1
    description: >
      Paper Fig. 1: targets (1.5, 1.5), (1.5, 0), (1.5, -1.5) past the Table 2 obstacles, dt 0.5 s, N 20.
    grid:
      cases:
        - {dt_s: 0.5, horizon: 20}
    targets:
      - [1.5, 1.5, 0.0]
      - [1.5, 0.0, 0.0]
      - [1.5, -1.5, 0.0]
  # The fast variant on a car-like vehicle (docs/vehicles.md). jit falls back to the Python SQP
  # on daqp (docs/vehicles.md#fallback).
  bicycle-fast:
    extends: [base/bicycle.yaml, base/fast-controller.yaml]
    name: ackermann-obstacles-fast
    description: >
      Ackermann (kinematic bicycle) variant of configs/obstacles-fast.yaml.
      Fast variant (RTI on DAQP) of paper Table 2 (static obstacles). Start (0, 0, 0), target (1.5, 0, 0); obstacles of diameter
      0.2 m at (0.8, 0.3), (0.8, -0.3), (1.0, 0.0); robot diameter 0.3 m; safety margin 0.05 m;
      10 % control noise, 0.02 m localisation noise; 10 s of simulated time.
  # The baselines on this task, on a subset of its cells (the NMPC's own runs: results/obstacles):
  # one study with a controller axis, as table1.yaml:baselines. results/baselines.md.
  baselines:
    extends: base/baseline-controllers.yaml
    remove: controller
    name: baselines-table2
    grid:
      controller: [mppi, dwa, pure-pursuit]
      cases:
        - {dt_s: 0.1, horizon: 20}
        - {dt_s: 0.5, horizon: 10}
        - {dt_s: 0.5, horizon: 20}
