# MPPI's own parameters swept as the paper swept dt x N: 1000 samples; the grid's dt is
# both the control period and the rollout model's step, N the rollout's steps. With
# configs/mppi-sweep-s250.yaml and -s4000.yaml: samples x horizon x model dt, with the
# real-time verdict (per-step CPU time within dt). results/mppi-sweep.md.
extends: [base/vehicle.yaml, base/noise.yaml, base/thresholds.yaml]
name: mppi-sweep
paper_table: 1
description: >
  Paper Table 1 (obstacle-free). Start (0, 0, 0); targets (1.5, 1.5), (1.5, 0), (1.5, -1.5) with
  heading 0; 10 % control noise, 0.02 m localisation noise; 10 s of simulated time.
controller:
  kind: mppi
  params: {samples: 1000}   # rollout horizon = N steps of model dt = dt
grid:
  dt_s: [0.05, 0.1, 0.2]
  horizon: [10, 20, 40]
start: [0.0, 0.0, 0.0]
targets:
  - [1.5, 1.5, 0.0]
  - [1.5, 0.0, 0.0]
  - [1.5, -1.5, 0.0]
noise:
  seeds: 2
stop:
  max_time_s: 10.0
