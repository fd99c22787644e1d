# What limited sensing does to the fast controller on random worlds (docs/sensing.md): the same
# runs with perfect knowledge of every disc, with a range sensor (5 m, line of sight) and with a
# Jackal's lidar (720 rays over 270 deg, 30 m, into a 10 m rolling occupancy grid), one
# `world.sensing` axis. `make sensing-table` sweeps it (and the BARN-like worlds, see the
# Makefile) and writes results/sensing.md.
extends: [base/vehicle.yaml, base/fast-controller.yaml, base/noise.yaml, base/thresholds.yaml]
name: sensing
description: >
  Random discs (radius 0.1-0.4 m) at 0.1, 0.25 and 0.5 discs/m² on 20 x 20 m as worlds-random-fast,
  24 worlds, dt 0.2 s, N 20; the controller sees every disc, those a 5 m range sensor sees, or the
  discs of a Jackal-like lidar's local map.
controller:
  max_obstacles: 8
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
  sensing: [perfect, {kind: range, range_m: 5.0}, lidar]
grid:
  dt_s: [0.2]
  horizon: [20]
  world: 24
stop:
  max_time_s: 80.0
