# Random discs at three densities (0.1, 0.25 and 0.5 discs per m², cycled through the world
# indices: worlds 0, 3, 6, ... are the sparsest), worlds of 20 x 20 m, start and goal drawn
# per world at least 10 m apart (docs/worlds.md). IPOPT is slow in clutter: 2 worlds here
# (configs/worlds-random-fast.yaml sweeps 50).
extends: [base/vehicle.yaml, base/paper-controller.yaml, base/noise.yaml, base/thresholds.yaml]
name: worlds-random
description: >
  Random discs (radius 0.1-0.4 m, 0.1 m apart, 1 m clear around start and goal) at 0.1, 0.25 and
  0.5 discs/m² on 20 x 20 m; 2 worlds (the first two densities); start and goal drawn per world.
controller:                # the paper's: single shooting on IPOPT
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
  world: 2
stop:
  max_time_s: 80.0
