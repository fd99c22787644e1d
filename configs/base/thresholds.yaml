# The paper's verdict: a run passes when it ends within 0.4 m and 0.4 rad of its goal, reached
# (within the stop rule's 0.05 m / 0.05 rad goal tolerances) without a collision, and every solve
# took at most dt. The simulated time (`stop: {max_time_s: ...}`) is each study's own.
stop:
  goal_position_tol_m: 0.05
  goal_rotation_tol_rad: 0.05
thresholds:
  position_error_m: 0.4
  rotation_error_rad: 0.4
  max_solve_fraction_of_dt: 1.0
  require_goal_reached: true
  require_no_collision: true
