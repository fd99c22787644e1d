# Moving obstacles (docs/moving-obstacles.md) in generated worlds, in the style of DynaBARN: three
# discs cross each run's straight start -> goal line at 0.2-0.6 m/s, among sparse static discs.
extends: [base/vehicle.yaml, base/fast-controller.yaml]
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
  obstacle_prediction: [static, constant_velocity, oracle]
safety_margin_m: 0.1
noise: {control_rel: 0.05, localisation_sigma_m: 0.01, seeds: 1}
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
