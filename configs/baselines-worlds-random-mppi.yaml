# MPPI on the task of configs/worlds-random-fast.yaml (same vehicle, targets, noise, seeds, stop
# and thresholds: `seater-bench compare` matches its runs with the NMPC's by case id),
# on a subset of its cells. Part of the baselines study: results/baselines.md.
extends: [base/vehicle.yaml, base/noise.yaml, base/thresholds.yaml]
name: baselines-worlds-random-mppi
description: >
  Random discs (radius 0.1-0.4 m, 0.1 m apart, 1 m clear around start and goal) at 0.1, 0.25 and
  0.5 discs/m² on 20 x 20 m; 50 worlds over the three densities; start and goal drawn per world.
controller:
  kind: mppi               # defaults: 1000 samples, rollout horizon N, model dt = dt
  max_obstacles: 8         # the 8 discs nearest the predicted path, as the NMPC's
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
  dt_s: [0.2]
  horizon: [20]
  world: 10
stop:
  max_time_s: 80.0
