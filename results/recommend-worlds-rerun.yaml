# The setting `seater-bench recommend configs/worlds-random.yaml:recommend-fast` recommends, as an ordinary sweep.
name: recommend-worlds-random-fast-recommended
description: "Random discs (radius 0.1-0.4 m, 0.1 m apart, 1 m clear around start\
  \ and goal) at 0.1, 0.25 and 0.5 discs/m\xB2 on 20 x 20 m; 50 worlds over the three\
  \ densities; start and goal drawn per world.\n"
paper_table: null
vehicle:
  diameter_m: 0.3
  v_min_mps: -0.6
  v_max_mps: 0.6
  omega_max_radps: 0.7853981633974483
controller:
  transcription: single_shooting
  Q:
  - 1.0
  - 1.0
  - 0.1
  R:
  - 0.1
  - 0.05
  terminal_Q: null
  solver: sqp_gn
  qp_solver: daqp
  sqp_max_iter: 1
  sqp_tol: 1.0e-06
  solver_options: []
  warm_start: true
  warm_start_duals: true
  jit: true
  initial_guesses:
  - shifted
  max_obstacles: 8
grid:
  dt_s:
  - 0.2
  horizon:
  - 20
  cases: []
  world: 50
start:
- 0.0
- 0.0
- 0.0
world:
  seed: 0
  cell_m: 0.05
  max_redraws: 20
  endpoints:
    mode: random
    min_distance_m: 10.0
    edge_margin_m: 1.0
  visibility_range_m: 5.0
  guidance: waypoints
  waypoint_spacing_m: 0.5
  lookahead_m: 0.6
  origin_m:
  - 0.0
  - 0.0
  size_m:
  - 20.0
  - 20.0
  generator: random_discs
  count: null
  density_per_m2:
  - 0.1
  - 0.25
  - 0.5
  radius_m:
  - 0.1
  - 0.4
  min_gap_m: 0.1
  clear_radius_m: 1.0
waypoints: null
waypoint_switch:
  acceptance_radius_m: 0.2
  heading_tol_rad: 0.3
targets: null
obstacles: []
safety_margin_m: 0.05
noise:
  control_rel: 0.1
  localisation_sigma_m: 0.02
  seeds:
  - 0
  - 1
plant:
  integrator: euler
  type: kinematic
  localisation: ground_truth
  mujoco:
    chassis_mass_kg: 6.0
    chassis_height_m: 0.1
    com_offset_m: -0.03
    wheel_radius_m: 0.05
    wheel_width_m: 0.03
    wheel_mass_kg: 0.3
    track_m: 0.25
    caster_radius_m: 0.02
    wheel_friction: 0.8
    wheel_kv_nms: 5.0
    wheel_torque_max_nm: 0.5
    timestep_s: 0.002
    odometry_rate_hz: 50.0
stop:
  max_time_s: 80.0
  goal_position_tol_m: 0.05
  goal_rotation_tol_rad: 0.05
thresholds:
  position_error_m: 0.4
  rotation_error_rad: 0.4
  max_solve_fraction_of_dt: 1.0
  require_goal_reached: true
  require_no_collision: true
  real_time_clock: cpu
  replay_steps: 5
  replay_repeats: 3
regression:
  position_error_m:
    abs: 0.001
    rel: 0.001
  rotation_error_rad:
    abs: 0.001
    rel: 0.001
  steps:
    abs: 2.0
    rel: 0.0
  solver_failures:
    abs: 1.0
    rel: 0.0
  min_clearance_m:
    abs: 0.001
    rel: 0.0
  min_obstacle_distance_m:
    abs: 0.001
    rel: 0.0
  solve_time_ratio:
    abs: 0.0
    rel: 0.6
transport: inprocess
ros:
  mode: lockstep
  odom_rate_hz: 50.0
  watchdog_s: 0.5
  lockstep_timeout_s: 30.0
