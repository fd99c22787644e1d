# Nav2's MPPI latency benchmark (nav2_mppi_controller/benchmark/latency_benchmark.cpp in
# ros-navigation/navigation2, commit 1458110e), reproduced with our controllers: its swath path,
# its full plant grid, our MPPI without a delay model. benchmarks/nav2_latency.py runs the whole
# study from this file: its three paths x our controller configurations, and writes
# results/nav2-latency.md (docs/nav2-latency.md says what differs from Nav2's setup).
#
# From Nav2's source: control period and model step 0.05 s, 56 model steps, 1000 samples,
# sampling std (0.2, 0.4), vx in [-0.35, 0.5] m/s, |wz| <= 1.9 rad/s, goal tolerances 0.25 m and
# 0.25 rad, at most 4 L / 0.5 / 0.05 + 400 steps on a path of length L (swath: 32.17 m, 277 s);
# no obstacles; the plant's only noise is the legged plants' velocity noise.
# Ours, not Nav2's: the path is followed as waypoints (every pose of it, 0.05 m apart; a waypoint
# is passed within 0.5 m at any heading, so the controller aims about 0.5 m ahead), 3 seeds.
name: nav2-latency-swath-mppi
description: >
  Nav2's MPPI latency benchmark: the swath path, 14 plants (transport delay x first-order lag,
  and two legged-like plants), MPPI without a delay model; 3 seeds.
vehicle:
  diameter_m: 0.3
  v_min_mps: -0.35
  v_max_mps: 0.5
  omega_max_radps: 1.9
controller:
  kind: mppi
  params: {samples: 1000, horizon_steps: 56, model_dt_s: 0.05, noise_sigma: [0.2, 0.4]}
grid:
  cases:
    - {dt_s: 0.05, horizon: 20}   # N is the NMPC's horizon; MPPI's is its horizon_steps
path:
  kind: nav2_swath
waypoint_switch:
  acceptance_radius_m: 0.5
  heading_tol_rad: 3.141592653589793
noise:
  control_rel: 0.0
  localisation_sigma_m: 0.0
  seeds: [0, 1, 2]
plant:
  type: kinematic
  integrator: euler
  actuator:
    # Nav2's full grid: delay {0, 0.1, 0.25, 0.4} s x lag tau {0, 0.2, 0.4} s on both axes ...
    - delay_s: [0.0, 0.1, 0.25, 0.4]
      tau_s: [0.0, 0.2, 0.4]
    # ... and its legged-like plants: delay and lag 0.3 s, under-turning (angular gain 0.8),
    # deadbands 0.05 m/s and 0.1 rad/s, gait sway (velocity noise 0.03 m/s, 0.05 rad/s) ...
    - delay_s: 0.3
      tau_s: 0.3
      v: {deadband: 0.05, noise_sigma: 0.03}
      omega: {gain: 0.8, deadband: 0.1, noise_sigma: 0.05}
    # ... and the same without the deadbands (legged_no_db).
    - delay_s: 0.3
      tau_s: 0.3
      v: {noise_sigma: 0.03}
      omega: {gain: 0.8, noise_sigma: 0.05}
stop:
  goal_position_tol_m: 0.25
  goal_rotation_tol_rad: 0.25
  max_time_s: 277.0
thresholds:
  # Nav2's success is reaching the goal; it sets no real-time rule (its C++ MPPI takes a few ms).
  position_error_m: 0.25
  rotation_error_rad: 0.25
  max_solve_fraction_of_dt: 1000.0
  require_goal_reached: true
  require_no_collision: true
