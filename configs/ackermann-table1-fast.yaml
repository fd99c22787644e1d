# configs/table1-fast.yaml on a car-like vehicle (docs/vehicles.md): the same
# controller, limits and grid; the vehicle is a kinematic bicycle, and a fourth target,
# (0, 0.5, 0) half a metre to the side, lies inside the start's minimum-turning circles (a
# unicycle turns on the spot for it; a car must manoeuvre). jit: the compiled RTI has no bicycle,
# so these runs take the same Gauss-Newton SQP on CasADi's daqp plugin (docs/vehicles.md#fallback).
# Paper Table 1 with the fast controller: real-time iteration (one Gauss-Newton QP per step,
# DAQP) instead of the paper's IPOPT. Not the paper's setup (configs/table1.yaml is); it gives
# the same PASS/FAIL verdict in every cell (see results/bench.md) about 15x faster.
# Paper Table 1: obstacle-free, dt x N grid, three targets, noise as in the paper's Python runs.
name: ackermann-table1-fast
paper_table: 1
description: >
  Ackermann (kinematic bicycle) variant of configs/table1-fast.yaml.
  Fast variant (RTI on DAQP) of paper Table 1 (obstacle-free). Start (0, 0, 0); targets (1.5, 1.5), (1.5, 0), (1.5, -1.5), (0, 0.5) with
  heading 0; 10 % control noise, 0.02 m localisation noise; 10 s of simulated time.
vehicle:
  model: bicycle           # the kinematic bicycle (docs/vehicles.md): an Ackermann car
  wheelbase_m: 0.5         # a personal-mobility-sized car
  max_steering_rad: 0.6    # lock: minimum turning radius L / tan(0.6) = 0.73 m
  max_steering_rate_radps: 1.0
  diameter_m: 0.3
  v_min_mps: -0.6          # not in the paper: CasADi MPC tutorial limits
  v_max_mps: 0.6
  omega_max_radps: 0.7853981633974483   # pi/4
controller:
  transcription: single_shooting
  Q: [1.0, 5.0, 0.1]
  R: [0.5, 0.05]
  solver: sqp_gn
  qp_solver: daqp
  sqp_max_iter: 1
  warm_start: true
  # The compiled real-time iteration (seater_bench/control/rti/): generated QP data + DAQP's C API,
  # the whole closed loop in one C call; the working set starts from the shifted solution's.
  # Same verdict as configs/table1.yaml in all 20 cells (docs/rti.md).
  jit: true
  warm_start_duals: true
grid:
  dt_s: [0.01, 0.05, 0.1, 0.5]
  horizon: [5, 10, 15, 20, 25]
start: [0.0, 0.0, 0.0]
targets:
  - [1.5, 1.5, 0.0]
  - [1.5, 0.0, 0.0]
  - [1.5, -1.5, 0.0]
  - [0.0, 0.5, 0.0]      # inside the minimum-turning circles
noise:
  control_rel: 0.10
  localisation_sigma_m: 0.02
  seeds: 5
stop:
  max_time_s: 10.0
  goal_position_tol_m: 0.05
  goal_rotation_tol_rad: 0.05
thresholds:
  position_error_m: 0.4
  rotation_error_rad: 0.4
  max_solve_fraction_of_dt: 1.0
  require_goal_reached: true
  require_no_collision: true
