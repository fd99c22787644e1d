# BARN's own worlds (Perille et al. 2020), imported as the-barn-challenge ships them: its world
# files (Gazebo cylinders) and path files, with BARN's start (-2.25, 3), goal (-2.25, 13), goal
# region (1 m, any heading), 100 s limit and reference path (barn_score's t*; docs/worlds.md#barn).
# The dataset is not shipped: clone the-barn-challenge beside this repository, so that
# dataset_dir (relative to this file's folder) is its jackal_helper/worlds/BARN folder:
#   git clone <the-barn-challenge's repository> ../the-barn-challenge   (from the repo's root)
# Without that folder, validate and sweep stop with one line naming it (exit 2).
extends: [base/vehicle.yaml, base/fast-controller.yaml, base/noise.yaml, base/thresholds.yaml]
name: worlds-barn-dataset
description: >
  Five of BARN's 300 static worlds (0, 50, 100, 150, 299) as BARN ships them, BARN's start, goal
  and 1 m goal region; the fast controller with the default guidance.
controller:                # fast: the compiled real-time iteration (base/fast-controller.yaml)
  max_obstacles: 8         # the 8 discs nearest the predicted path (docs/obstacle-selection.md)
safety_margin_m: 0.05
noise:
  seeds: 1
world:
  generator: barn
  dataset_dir: ../../the-barn-challenge/jackal_helper/worlds/BARN
stop:
  max_time_s: 100.0        # BARN's run.py: a trial times out at 100 s
  goal_position_tol_m: 1.0 # BARN's goal region: within 1 m of the goal, any heading
  goal_rotation_tol_rad: 3.1416
thresholds:
  position_error_m: 1.0
  rotation_error_rad: 3.1416
grid:
  dt_s: [0.2, 0.5]
  horizon: [10, 20]
  world: [0, 50, 100, 150, 299]
