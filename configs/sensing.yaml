# What limited sensing does to the fast controller (docs/sensing.md): the same runs with perfect
# knowledge of every disc, with a range sensor (line of sight; 5 m and remembered, 1 m and
# forgotten) and with a Jackal's lidar (720 rays over 270 deg, 30 m, into a 10 m rolling occupancy
# grid of 0.05 m or 0.02 m cells), one `world.sensing` axis. On random discs as
# worlds-random.yaml:fast (this file) and on BARN-like worlds as worlds-barn.yaml:fast (its
# variant `configs/sensing.yaml:barn`, docs/scenarios.md#variants). `make sensing-table` sweeps
# both and writes results/sensing.md (benchmarks/sensing_table.py).
extends: [base/vehicle.yaml, base/fast-controller.yaml, base/noise.yaml, base/thresholds.yaml]
name: sensing
description: >
  Random discs (radius 0.1-0.4 m) at 0.1, 0.25 and 0.5 discs/m² on 20 x 20 m as worlds-random-fast,
  24 worlds, dt 0.2 s, N 20; the controller sees every disc, those a range sensor sees, or the
  discs of a Jackal-like lidar's local map.
controller:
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
  sensing: &sensing
    - perfect                                   # every disc (the default)
    - {kind: range, range_m: 5.0}               # in sight within 5 m, remembered once seen
    - {kind: range, range_m: 1.0, memory_s: 0}  # in sight within 1 m, forgotten out of sight
    - lidar                                     # a Jackal's: 720 rays, 270 deg, 30 m; 0.05 m cells
    - {kind: lidar, map_cell_m: 0.02}           # the same lidar into a finer local map
grid:
  dt_s: [0.2]
  horizon: [20]
  world: 24
stop:
  max_time_s: 80.0
variants:
  # The same sensings on BARN-like cellular worlds, drawn as worlds-barn.yaml:fast draws them.
  barn:
    remove: world
    name: sensing-barn
    description: >
      Cellular-automaton worlds (fill 0.3, 4 smoothing passes) on 9 x 9 m as worlds-barn-fast, 24
      worlds, dt 0.2 s, N 20; the controller sees every disc, those a range sensor sees, or the
      discs of a Jackal-like lidar's local map.
    world:
      generator: cellular
      seed: 0
      size_m: [9.0, 9.0]
      automaton_cell_m: 0.3
      fill_ratio: 0.3
      smoothing_passes: 4
      endpoints: {mode: random, min_distance_m: 6.0, edge_margin_m: 0.5}
      sensing: *sensing
    stop:
      max_time_s: 60.0
