# The shipped room map (configs/maps/room.yaml, made by configs/maps/make_room.py): a 10 x 8 m
# room with an inner wall and a door, a table and a pillar. Fixed start, two targets: one on the
# start's side of the wall, one through the door (docs/worlds.md). Its variant
# `configs/worlds-map.yaml:fast` (docs/scenarios.md#variants): the fast controller.
extends: [base/vehicle.yaml, base/paper-controller.yaml, base/noise.yaml, base/thresholds.yaml]
name: worlds-map
description: >
  ROS map_server map of a 10 x 8 m room at 0.05 m, occupied cells grouped into 0.2 m discs;
  start (1, 1), targets (3.5, 5) and (8.5, 6.5), the second through a 1 m door.
controller:                # the paper's: single shooting on IPOPT
  max_obstacles: 8         # the 8 discs nearest the predicted path (docs/obstacle-selection.md)
safety_margin_m: 0.05
noise:
  seeds: 1
world:
  generator: map
  map_file: maps/room.yaml
  disc_cell_m: 0.2
start: [1.0, 1.0, 0.0]
targets:
  - [3.5, 5.0, 0.0]
  - [8.5, 6.5, 0.0]
grid:
  dt_s: [0.2, 0.5]
  horizon: [10, 20]
stop:
  max_time_s: 60.0
variants:
  # The fast controller (compiled RTI on DAQP, as table1.yaml:fast), one dt more.
  fast:
    extends: base/fast-controller.yaml
    name: worlds-map-fast
    grid: {dt_s: [0.1, 0.2, 0.5]}
