# Moving obstacles (docs/moving-obstacles.md), template 1 of 3: a pedestrian crosses the robot's
# straight path to (4, 0) from the right, at right angles. At 0.4 m/s it reaches the robot's line
# at t = 4 s, when a robot at full speed would be there too.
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
