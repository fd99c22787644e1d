# The new question of docs/recommend.md: the best (dt, N, Q, R) for the random-disc worlds
# (configs/worlds-random-fast.yaml, the fast controller) at a pass rate >= 0.95 on the lower
# 95 % Wilson bound, the real-time rule included. `seater-bench recommend` this file.
# The fast controller (compiled RTI on DAQP, as configs/table1-fast.yaml) on the worlds of
# configs/worlds-random.yaml.
# Random discs at three densities (0.1, 0.25 and 0.5 discs per m², cycled through the world
# indices: worlds 0, 3, 6, ... are the sparsest), 50 worlds of 20 x 20 m, start and goal drawn
# per world at least 10 m apart (docs/worlds.md). A Table-1-like dt x N grid.
extends: [base/vehicle.yaml, base/fast-controller.yaml, base/noise.yaml, base/thresholds.yaml]
name: recommend-worlds-random-fast
description: >
  Random discs (radius 0.1-0.4 m, 0.1 m apart, 1 m clear around start and goal) at 0.1, 0.25 and
  0.5 discs/m² on 20 x 20 m; 50 worlds over the three densities; start and goal drawn per world.
controller:                # fast: the compiled real-time iteration (base/fast-controller.yaml)
  max_obstacles: 8         # the 8 discs nearest the predicted path (docs/obstacle-selection.md)
safety_margin_m: 0.05
noise:
  seeds: 1
world:
  generator: random_discs
  seed: 0
  size_m: [20.0, 20.0]
  density_per_m2: [0.1, 0.25, 0.5]
  radius_m: [0.1, 0.4]
  min_gap_m: 0.1
  clear_radius_m: 1.0
  endpoints: {mode: random, min_distance_m: 10.0}
grid:
  dt_s: [0.2, 0.5]
  horizon: [10, 20]
  world: 50
stop:
  max_time_s: 80.0
search:
  dt_s: [0.2, 0.5]
  horizon: [10, 20, 30]
  Q: [[1.0, 5.0, 0.1], [1.0, 1.0, 0.1]]
  R: [[0.5, 0.05], [0.1, 0.05]]
  min_pass_rate: 0.95
  minimise: [time_to_goal_s, position_error_m]
  # A seed is one run on each of the 50 worlds; 100/100 passed is the least that reaches 0.95.
  max_seeds: 2
  trials: 24
  max_runs: 1200
