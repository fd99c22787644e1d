# Paper Table 1: obstacle-free, dt x N grid, three targets, noise as in the paper's Python runs.
# Its variants (`configs/table1.yaml:NAME`, docs/scenarios.md#variants): the fast controller, the
# fast controller on a car, `recommend`'s search, the baselines, and MPPI's own parameters.
extends: [base/vehicle.yaml, base/paper-controller.yaml, base/noise.yaml, base/thresholds.yaml]
name: table1
paper_table: 1
description: >
  Paper Table 1 (obstacle-free). Start (0, 0, 0); targets (1.5, 1.5), (1.5, 0), (1.5, -1.5) with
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
variants:
  # The fast controller (configs/base/fast-controller.yaml: real-time iteration on DAQP) instead
  # of the paper's IPOPT. Not the paper's setup (the file's own scenario is).
  fast:
    extends: base/fast-controller.yaml
    name: table1-fast
    description: >
      Fast variant (RTI on DAQP) of paper Table 1 (obstacle-free). Start (0, 0, 0); targets (1.5, 1.5), (1.5, 0), (1.5, -1.5) with
      heading 0; 10 % control noise, 0.02 m localisation noise; 10 s of simulated time.
  # The fast variant on a car-like vehicle (docs/vehicles.md): the same controller, limits and
  # grid; the vehicle is a kinematic bicycle, and a fourth target, (0, 0.5, 0) half a metre to
  # the side, lies inside the start's minimum-turning circles (a unicycle turns on the spot for
  # it; a car must manoeuvre). jit: the compiled RTI has no bicycle, so these runs take the same
  # Gauss-Newton SQP on CasADi's daqp plugin (docs/vehicles.md#fallback).
  bicycle-fast:
    extends: [base/bicycle.yaml, base/fast-controller.yaml]
    name: ackermann-table1-fast
    description: >
      Ackermann (kinematic bicycle) variant of configs/table1-fast.yaml.
      Fast variant (RTI on DAQP) of paper Table 1 (obstacle-free). Start (0, 0, 0); targets (1.5, 1.5), (1.5, 0), (1.5, -1.5), (0, 0.5) with
      heading 0; 10 % control noise, 0.02 m localisation noise; 10 s of simulated time.
    targets:
      - [1.5, 1.5, 0.0]
      - [1.5, 0.0, 0.0]
      - [1.5, -1.5, 0.0]
      - [0.0, 0.5, 0.0]      # inside the minimum-turning circles
  # `seater-bench recommend` on the fast variant (docs/recommend.md): which (dt, N) of the paper's
  # grid meets the pass rate at the least position error and time to goal. The grid is what
  # `sweep` runs; `search:` is what `recommend` searches.
  recommend-fast:
    extends: base/fast-controller.yaml
    name: recommend-table1-fast
    description: >
      Fast variant (RTI on DAQP) of paper Table 1 (obstacle-free). Start (0, 0, 0); targets (1.5, 1.5), (1.5, 0), (1.5, -1.5) with
      heading 0; 10 % control noise, 0.02 m localisation noise; 10 s of simulated time.
    search:
      dt_s: [0.01, 0.05, 0.1, 0.5]
      horizon: [5, 10, 15, 20, 25]
      min_pass_rate: 0.95
      minimise: [position_error_m, time_to_goal_s]
      # At most the grid's 5 seeds per setting (each over the 3 targets), and 30 % of its 300 runs.
      max_runs: 90
      trials: 60
  # The baselines on this task, on a subset of its cells: one study with a controller axis
  # (base/baseline-controllers.yaml; runs.csv's controller_name), so `seater-bench leaderboard
  # results/baselines-table1` ranks them and `compare` pairs them by case id with the NMPC's.
  # Part of the baselines study: results/baselines.md.
  baselines:
    extends: base/baseline-controllers.yaml
    remove: controller
    name: baselines-table1
    grid:
      controller: [nmpc-fast, mppi, dwa, pure-pursuit]
      dt_s: [0.05, 0.1, 0.5]
      horizon: [10, 20]
  # MPPI's own parameters swept as the paper swept dt x N: the grid's dt is both the control
  # period and the rollout model's step, N the rollout's steps, and the controller axis the
  # sample count: samples x horizon x model dt, with the real-time verdict (per-step CPU time
  # within dt). results/mppi-sweep.md (benchmarks/mppi_sweep_report.py).
  mppi:
    remove: controller
    name: mppi-sweep
    controllers:                # rollout horizon = N steps of model dt = dt
      s250: {kind: mppi, params: {samples: 250}}
      s1000: {kind: mppi, params: {samples: 1000}}
      s4000: {kind: mppi, params: {samples: 4000}}
    grid:
      dt_s: [0.05, 0.1, 0.2]
      horizon: [10, 20, 40]
    noise:
      seeds: 2
