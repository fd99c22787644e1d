# The baselines on the task of configs/worlds-random-fast.yaml (same vehicle, targets, noise, seeds, stop and
# thresholds), on 10 of its worlds (the fast NMPC's own runs: results/worlds-random-fast): one
# study with a controller axis (base/baseline-controllers.yaml; runs.csv's controller_name), so
# `seater-bench leaderboard results/baselines-worlds-random` ranks them and `compare` pairs them by case id
# with the NMPC's. Part of the baselines study: results/baselines.md.
extends: [base/vehicle.yaml, base/noise.yaml, base/thresholds.yaml, base/baseline-controllers.yaml]
name: baselines-worlds-random
description: >
  Random discs (radius 0.1-0.4 m, 0.1 m apart, 1 m clear around start and goal) at 0.1, 0.25 and
  0.5 discs/m² on 20 x 20 m; 50 worlds over the three densities; start and goal drawn per world.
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
controllers:        # the 8 discs nearest the predicted path, as the NMPC's
  mppi: {max_obstacles: 8}
  dwa: {max_obstacles: 8}
  pure-pursuit: {max_obstacles: 8}
grid:
  controller: [mppi, dwa, pure-pursuit]
  dt_s: [0.2]
  horizon: [20]
  world: 10
stop:
  max_time_s: 80.0
