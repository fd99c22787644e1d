# BARN's goal rule (the-barn-challenge's run.py at bf5a226: a trial succeeds on coming within
# 1 m of the goal, any heading, without a collision, before the time limit): the run ends on
# reaching the region, and the region has no heading (docs/metrics.md#the-goal-rule). The time
# limit (BARN's 100 s) is each study's own `stop.max_time_s`.
stop:
  goal_position_tol_m: 1.0
  goal_rotation_tol_rad: 3.1416
thresholds:
  position_error_m: 1.0
  rotation_error_rad: null
  require_goal_reached: true
  require_no_collision: true
