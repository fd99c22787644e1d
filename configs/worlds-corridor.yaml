# Walled corridors 1 m wide and 12 m long with two right-angle bends, each left or right at
# random; start and goal at the corridor's two ends (docs/worlds.md). Its variants
# (`configs/worlds-corridor.yaml:NAME`, docs/scenarios.md#variants): the fast controller on 20
# worlds, and the same without guidance.
extends: [base/vehicle.yaml, base/paper-controller.yaml, base/noise.yaml, base/thresholds.yaml]
name: worlds-corridor
description: >
  Corridors of touching 0.2 m discs, 1 m clear width, 12 m centre line, 2 bends; 2 worlds (IPOPT is slow; the variant fast sweeps 20).
controller:                # the paper's: single shooting on IPOPT
  max_obstacles: 8         # the 8 discs nearest the predicted path (docs/obstacle-selection.md)
safety_margin_m: 0.05
noise:
  seeds: 1
world:
  generator: corridor
  seed: 0
  width_m: 1.0
  length_m: 12.0
  bends: 2
  wall_disc_diameter_m: 0.2
grid:
  dt_s: [0.2, 0.5]
  horizon: [10, 20]
  world: 2
stop:
  max_time_s: 60.0
variants:
  # The fast controller (compiled RTI on DAQP, as table1.yaml:fast) on 20 worlds.
  fast:
    extends: base/fast-controller.yaml
    name: worlds-corridor-fast
    description: >
      Corridors of touching 0.2 m discs, 1 m clear width, 12 m centre line, 2 bends; 20 worlds.
    grid: {dt_s: [0.1, 0.2, 0.5], world: 20}
  # Without guidance (world.guidance: none: what the horizon alone can do).
  fast-none:
    extends: base/fast-controller.yaml
    name: worlds-corridor-fast-none
    description: >
      Corridors of touching 0.2 m discs, 1 m clear width, 12 m centre line, 2 bends; 20 worlds.
    grid: {dt_s: [0.1, 0.2, 0.5], world: 20}
    world:
      guidance: none          # the goal alone, no global path (docs/worlds.md#guidance)
