# BARN-style worlds (Perille et al. 2020): a cellular automaton on 0.3 m cells over 9 x 9 m
# (BARN: 0.15 m cells on a 4.5 m square for a 0.5 m wide Jackal; scaled here by our 0.3 m robot's
# needs), start and goal drawn per world at least 6 m apart (docs/worlds.md). Its variants
# (`configs/worlds-barn.yaml:NAME`, docs/scenarios.md#variants): the fast controller on 30 worlds,
# the same without guidance, and BARN's own worlds.
extends: [base/vehicle.yaml, base/paper-controller.yaml, base/noise.yaml, base/thresholds.yaml]
name: worlds-barn
description: >
  Cellular-automaton worlds (fill 0.3, 4 smoothing passes, fill at >= 5 and clear at <= 1 filled
  neighbours) on 9 x 9 m; 2 worlds (IPOPT is slow in clutter; the variant fast sweeps 30); start and goal drawn per world.
controller:                # the paper's: single shooting on IPOPT
  max_obstacles: 8         # the 8 discs nearest the predicted path (docs/obstacle-selection.md)
safety_margin_m: 0.05
noise:
  seeds: 1
world:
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
  world: 2
stop:
  max_time_s: 60.0
variants:
  # The fast controller (compiled RTI on DAQP, as table1.yaml:fast) on 30 worlds.
  fast:
    extends: base/fast-controller.yaml
    name: worlds-barn-fast
    description: >
      Cellular-automaton worlds (fill 0.3, 4 smoothing passes, fill at >= 5 and clear at <= 1 filled
      neighbours) on 9 x 9 m; 30 worlds; start and goal drawn per world.
    grid: {world: 30}
  # Without guidance (world.guidance: none: what the horizon alone can do).
  fast-none:
    extends: base/fast-controller.yaml
    name: worlds-barn-fast-none
    description: >
      Cellular-automaton worlds (fill 0.3, 4 smoothing passes, fill at >= 5 and clear at <= 1 filled
      neighbours) on 9 x 9 m; 30 worlds; start and goal drawn per world.
    grid: {world: 30}
    world:
      guidance: none          # the goal alone, no global path (docs/worlds.md#guidance)
  # BARN's own worlds (Perille et al. 2020), imported as the-barn-challenge ships them: its world
  # files (Gazebo cylinders) and path files, with BARN's start (-2.25, 3), goal (-2.25, 13), goal
  # region (1 m, any heading), 100 s limit and reference path (barn_score's t*; docs/worlds.md#barn).
  # The dataset is not shipped: clone the-barn-challenge beside this repository, so that
  # dataset_dir (relative to this file's folder) is its jackal_helper/worlds/BARN folder:
  #   git clone <the-barn-challenge's repository> ../the-barn-challenge   (from the repo's root)
  # Without that folder, validate and sweep stop with one line naming it (exit 2).
  dataset:
    extends: base/fast-controller.yaml
    remove: world
    name: worlds-barn-dataset
    description: >
      Five of BARN's 300 static worlds (0, 50, 100, 150, 299) as BARN ships them, BARN's start, goal
      and 1 m goal region; the fast controller with the default guidance.
    world:
      generator: barn
      dataset_dir: ../../the-barn-challenge/jackal_helper/worlds/BARN
    stop:
      max_time_s: 100.0        # BARN's run.py: a trial times out at 100 s
      goal_position_tol_m: 1.0 # BARN's goal region: within 1 m of the goal, any heading
      goal_rotation_tol_rad: 3.1416
    thresholds:
      position_error_m: 1.0
      rotation_error_rad: 3.1416
    grid:
      world: [0, 50, 100, 150, 299]
