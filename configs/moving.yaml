# Moving obstacles (docs/moving-obstacles.md), template 1 of 3: a pedestrian crosses the robot's
# straight path to (4, 0) from the right, at right angles. At 0.4 m/s it reaches the robot's line
# at t = 4 s, when a robot at full speed would be there too.
# Its variants (`configs/moving.yaml:NAME`, docs/scenarios.md#variants): templates 2 and 3,
# head-on and overtaking, and generated worlds with crossing discs in the style of DynaBARN.
extends: [base/vehicle.yaml, base/fast-controller.yaml]
name: moving-crossing
description: >
  A crossing pedestrian: disc of diameter 0.5 m from (2, -1.6) moving +y at the swept speed;
  the robot drives from (0, 0, 0) to (4, 0, 0). Fast controller (Gauss-Newton RTI on DAQP).
targets: [[4.0, 0.0, 0.0]]
obstacles:
  - {x: 2.0, y: -1.6, diameter_m: 0.5, velocity: [0.0, 0.4]}
grid:
  dt_s: [0.2, 0.5]
  horizon: [10, 20]
  obstacle_speed_mps: [0.2, 0.4, 0.6]
  obstacle_prediction: [static, constant_velocity, oracle]
start: [0.0, 0.0, 0.0]
safety_margin_m: 0.1
noise: {control_rel: 0.05, localisation_sigma_m: 0.01, seeds: 2}
stop: {max_time_s: 20.0}
variants:
  # Template 2 of 3: a disc comes straight at the robot, 0.1 m off its line (exactly on it,
  # which way to go is a tie).
  head-on:
    name: moving-head-on
    description: >
      A head-on approach: disc of diameter 0.5 m from (6, 0.1) moving -x at the swept speed; the
      robot drives from (0, 0, 0) to (4, 0, 0). Fast controller (Gauss-Newton RTI on DAQP).
    obstacles:
      - {x: 6.0, y: 0.1, diameter_m: 0.5, velocity: [-0.4, 0.0]}
  # Template 3 of 3: overtaking in a corridor. A disc drives ahead of the robot along a corridor
  # 2 m wide (two walls of discs); the robot, up to 0.6 m/s, must pass it. At 0.6 m/s it cannot:
  # it can only follow.
  overtaking:
    name: moving-overtaking
    description: >
      Overtaking in a corridor: a disc of diameter 0.4 m from (1.0, 0) moving +x at the swept speed,
      between two walls of discs (inner edges at y = +-1.0 m); the robot drives from (0, 0, 0) to
      (6, 0, 0). The controller sees the 5 obstacles nearest its path (max_obstacles). Fast
      controller (Gauss-Newton RTI on DAQP).
    targets: [[6.0, 0.0, 0.0]]
    obstacles:
      - {x: 1.0, y: 0.0, diameter_m: 0.4, velocity: [0.2, 0.0]}
      - {x: -0.7, y: -1.5, diameter_m: 1.0}
      - {x: 0.0, y: -1.5, diameter_m: 1.0}
      - {x: 0.7, y: -1.5, diameter_m: 1.0}
      - {x: 1.4, y: -1.5, diameter_m: 1.0}
      - {x: 2.1, y: -1.5, diameter_m: 1.0}
      - {x: 2.8, y: -1.5, diameter_m: 1.0}
      - {x: 3.5, y: -1.5, diameter_m: 1.0}
      - {x: 4.2, y: -1.5, diameter_m: 1.0}
      - {x: 4.9, y: -1.5, diameter_m: 1.0}
      - {x: 5.6, y: -1.5, diameter_m: 1.0}
      - {x: 6.3, y: -1.5, diameter_m: 1.0}
      - {x: -0.7, y: 1.5, diameter_m: 1.0}
      - {x: 0.0, y: 1.5, diameter_m: 1.0}
      - {x: 0.7, y: 1.5, diameter_m: 1.0}
      - {x: 1.4, y: 1.5, diameter_m: 1.0}
      - {x: 2.1, y: 1.5, diameter_m: 1.0}
      - {x: 2.8, y: 1.5, diameter_m: 1.0}
      - {x: 3.5, y: 1.5, diameter_m: 1.0}
      - {x: 4.2, y: 1.5, diameter_m: 1.0}
      - {x: 4.9, y: 1.5, diameter_m: 1.0}
      - {x: 5.6, y: 1.5, diameter_m: 1.0}
      - {x: 6.3, y: 1.5, diameter_m: 1.0}
    controller:
      max_obstacles: 5
  # In generated worlds, in the style of DynaBARN: three discs cross each run's straight start ->
  # goal line at 0.2-0.6 m/s, among sparse static discs.
  dynabarn:
    remove: [targets, obstacles, start, grid.obstacle_speed_mps]
    name: moving-dynabarn
    description: >
      Random static discs (0.1 discs/m² on 10 x 10 m, start and goal drawn 6 m apart) plus three
      crossing discs per world (world.moving_discs, 0.4 m, 0.2-0.6 m/s, crossing at 2-10 s); 4 worlds;
      the three prediction modes. Fast controller, the 8 obstacles nearest its path.
    controller:
      max_obstacles: 8
    grid:
      dt_s: [0.5]
      horizon: [20]
      world: 4
    noise: {seeds: 1}
    stop: {max_time_s: 30.0}
    world:
      generator: random_discs
      seed: 0
      size_m: [10.0, 10.0]
      density_per_m2: 0.1
      radius_m: [0.1, 0.3]
      min_gap_m: 0.3
      clear_radius_m: 1.0
      endpoints: {mode: random, min_distance_m: 6.0}
      moving_discs: {count: 3, speed_mps: [0.2, 0.6], diameter_m: 0.4, time_s: [2.0, 10.0]}
