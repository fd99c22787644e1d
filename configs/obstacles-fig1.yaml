# The paper's Fig. 1: the three targets (left, straight, right) past the three obstacles at the
# paper's chosen dt 0.5 s, N 20.
extends: base/noise.yaml
name: obstacles-fig1
description: >
  Paper Fig. 1: targets (1.5, 1.5), (1.5, 0), (1.5, -1.5) past the Table 2 obstacles, dt 0.5 s, N 20.
grid:
  cases:
    - {dt_s: 0.5, horizon: 20}
start: [0.0, 0.0, 0.0]
targets:
  - [1.5, 1.5, 0.0]
  - [1.5, 0.0, 0.0]
  - [1.5, -1.5, 0.0]
obstacles:
  - {x: 0.8, y: 0.3, diameter_m: 0.2}
  - {x: 0.8, y: -0.3, diameter_m: 0.2}
  - {x: 1.0, y: 0.0, diameter_m: 0.2}
safety_margin_m: 0.05
noise:
  seeds: 5
