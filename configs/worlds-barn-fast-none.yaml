# Without guidance (world.guidance: none: what the horizon alone can do): the fast controller
# (compiled RTI on DAQP, as configs/table1-fast.yaml) on the worlds of
# configs/worlds-barn.yaml.
# BARN-style worlds (Perille et al. 2020): a cellular automaton on 0.3 m cells over 9 x 9 m
# (BARN: 0.15 m cells on a 4.5 m square for a 0.5 m wide Jackal; scaled here by our 0.3 m robot's
# needs), start and goal drawn per world at least 6 m apart (docs/worlds.md).
extends: [base/vehicle.yaml, base/fast-controller.yaml, base/noise.yaml, base/thresholds.yaml]
name: worlds-barn-fast-none
description: >
  Cellular-automaton worlds (fill 0.3, 4 smoothing passes, fill at >= 5 and clear at <= 1 filled
  neighbours) on 9 x 9 m; 30 worlds; start and goal drawn per world.
controller:                # fast: the compiled real-time iteration (base/fast-controller.yaml)
  max_obstacles: 8         # the 8 discs nearest the predicted path (docs/obstacle-selection.md)
safety_margin_m: 0.05
noise:
  seeds: 1
world:
  guidance: none          # the goal alone, no global path (docs/worlds.md#guidance)
  generator: cellular
  seed: 0
  size_m: [9.0, 9.0]
  automaton_cell_m: 0.3
  fill_ratio: 0.3
  smoothing_passes: 4
  endpoints: {mode: random, min_distance_m: 6.0, edge_margin_m: 0.5}
grid:
  dt_s: [0.2, 0.5]
  horizon: [10, 20]
  world: 30
stop:
  max_time_s: 60.0
