# Moving obstacles (docs/moving-obstacles.md), template 2 of 3: a disc comes straight at the
# robot, 0.1 m off its line (exactly on it, which way to go is a tie).
extends: [base/vehicle.yaml, base/fast-controller.yaml]
name: moving-head-on
description: >
  A head-on approach: disc of diameter 0.5 m from (6, 0.1) moving -x at the swept speed; the
  robot drives from (0, 0, 0) to (4, 0, 0). Fast controller (Gauss-Newton RTI on DAQP).
targets: [[4.0, 0.0, 0.0]]
obstacles:
  - {x: 6.0, y: 0.1, diameter_m: 0.5, velocity: [-0.4, 0.0]}
grid:
  dt_s: [0.2, 0.5]
  horizon: [10, 20]
  obstacle_speed_mps: [0.2, 0.4, 0.6]
  obstacle_prediction: [static, constant_velocity, oracle]
start: [0.0, 0.0, 0.0]
safety_margin_m: 0.1
noise: {control_rel: 0.05, localisation_sigma_m: 0.01, seeds: 2}
stop: {max_time_s: 20.0}
