# Without guidance (world.guidance: none: what the horizon alone can do): the fast controller
# (compiled RTI on DAQP, as configs/table1-fast.yaml) on the worlds of
# configs/worlds-corridor.yaml.
# Walled corridors 1 m wide and 12 m long with two right-angle bends, each left or right at
# random; start and goal at the corridor's two ends (docs/worlds.md).
extends: [base/vehicle.yaml, base/fast-controller.yaml, base/noise.yaml, base/thresholds.yaml]
name: worlds-corridor-fast-none
description: >
  Corridors of touching 0.2 m discs, 1 m clear width, 12 m centre line, 2 bends; 20 worlds.
controller:                # fast: the compiled real-time iteration (base/fast-controller.yaml)
  max_obstacles: 8         # the 8 discs nearest the predicted path (docs/obstacle-selection.md)
safety_margin_m: 0.05
noise:
  seeds: 1
world:
  guidance: none          # the goal alone, no global path (docs/worlds.md#guidance)
  generator: corridor
  seed: 0
  width_m: 1.0
  length_m: 12.0
  bends: 2
  wall_disc_diameter_m: 0.2
grid:
  dt_s: [0.1, 0.2, 0.5]
  horizon: [10, 20]
  world: 20
stop:
  max_time_s: 60.0
