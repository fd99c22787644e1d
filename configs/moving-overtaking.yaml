# Moving obstacles (docs/moving-obstacles.md), template 3 of 3: overtaking in a corridor. A disc
# drives ahead of the robot along a corridor 2 m wide (two walls of discs); the robot, up to
# 0.6 m/s, must pass it. At 0.6 m/s it cannot: it can only follow.
extends: [base/vehicle.yaml, base/fast-controller.yaml]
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
grid:
  dt_s: [0.2, 0.5]
  horizon: [10, 20]
  obstacle_speed_mps: [0.2, 0.4, 0.6]
  obstacle_prediction: [static, constant_velocity, oracle]
start: [0.0, 0.0, 0.0]
safety_margin_m: 0.1
noise: {control_rel: 0.05, localisation_sigma_m: 0.01, seeds: 2}
stop: {max_time_s: 20.0}
