# MPPI's own parameters swept as the paper swept dt x N: the grid's dt is both the control period
# and the rollout model's step, N the rollout's steps, and the controller axis the sample count:
# samples x horizon x model dt, with the real-time verdict (per-step CPU time within dt).
# results/mppi-sweep.md (benchmarks/mppi_sweep_report.py).
extends: [base/vehicle.yaml, base/noise.yaml, base/thresholds.yaml]
name: mppi-sweep
paper_table: 1
description: >
  Paper Table 1 (obstacle-free). Start (0, 0, 0); targets (1.5, 1.5), (1.5, 0), (1.5, -1.5) with
  heading 0; 10 % control noise, 0.02 m localisation noise; 10 s of simulated time.
controllers:                # rollout horizon = N steps of model dt = dt
  s250: {kind: mppi, params: {samples: 250}}
  s1000: {kind: mppi, params: {samples: 1000}}
  s4000: {kind: mppi, params: {samples: 4000}}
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
