# Paper Table 4 (waypoint map with a static obstacle, the paper's Fig. 3(b) and 4(b)) on the
# kinematic plant.
#
# The paper gives only the start (0, 3, -1.57) and an obstacle at (0, 0); its map, waypoints and
# obstacle size are not published. Our choices, and why:
# - The waypoints go down the y axis and round the obstacle on a rectangular detour 0.8 m to its
#   side, in the style of the paper's obstacle-free map (straight legs joined by quarter turns on
#   the spot, each turn a waypoint of its own), then back onto the axis to a goal at (0, -3, -1.57),
#   the start mirrored through the obstacle. Why 0.8 m: the paper's minimum centre distances,
#   0.758, 0.825 and 0.896 m, vary by 0.14 m between trials, so the obstacle did not push the
#   vehicle (a binding keep-out would give the same distance every time): the planned path itself
#   passed it at about 0.8 m, and the trials scattered about that.
# - The obstacle is 0.5 m across (a bin or a traffic cone's base): its keep-out, 0.15 + 0.25 + the
#   0.05 m margin of Table 2 = 0.45 m, stays clear of a path 0.8 m away, so the controller has the
#   constraint but does not need it unless the vehicle strays 0.35 m off its path.
# - Everything else as configs/waypoints.yaml (switching rule, tolerances, noise, dt 0.5 s, N 20).
# The path is 1.5 + 0.8 + 3 + 0.8 + 1.5 = 7.6 m and four quarter turns (about 21 s); 120 s of
# simulated time, as for the other map.
# Its variants (`configs/waypoints-obstacle.yaml:NAME`, docs/scenarios.md#variants) are those of
# configs/waypoints.yaml (read its comments): mujoco, ros, ros2, bicycle and baselines.
extends:
  - base/vehicle.yaml
  - base/paper-controller.yaml
  - base/noise-gazebo.yaml
  - base/thresholds.yaml
name: waypoints-obstacle
paper_table: 4
description: >
  Paper Table 4 (waypoint following past a static obstacle) on the kinematic plant: start
  (0, 3, -1.57), obstacle 0.5 m across at (0, 0), a detour 0.8 m to its side to the goal
  (0, -3, -1.57); dt 0.5 s, N 20; 15 % control noise, 0.04 m localisation noise; 3 trials.
grid:
  cases:
    - {dt_s: 0.5, horizon: 20}
start: [0.0, 3.0, -1.57]
waypoints:
  - [0.0, 1.5, -1.57]    # down the axis towards the obstacle
  - [0.0, 1.5, 0.0]      # quarter turn left
  - [0.8, 1.5, 0.0]      # step 0.8 m to the side
  - [0.8, 1.5, -1.57]    # quarter turn right
  - [0.8, -1.5, -1.57]   # past the obstacle, 0.8 m from its centre
  - [0.8, -1.5, 3.14]    # quarter turn right
  - [0.0, -1.5, 3.14]    # back to the axis
  - [0.0, -1.5, -1.57]   # quarter turn left
  - [0.0, -3.0, -1.57]   # the goal
waypoint_switch:
  acceptance_radius_m: 0.2
  heading_tol_rad: 0.3
obstacles:
  - {x: 0.0, y: 0.0, diameter_m: 0.5}
safety_margin_m: 0.05
noise:
  seeds: [0, 1, 2]
plant:
  type: kinematic
  integrator: euler
stop:
  max_time_s: 120.0
variants:
  mujoco:
    extends: base/mujoco.yaml
    remove: plant.integrator
    name: waypoints-obstacle-mujoco
    description: >
      Paper Table 4 (waypoint following past a static obstacle) on the MuJoCo plant (wheel odometry): start
      (0, 3, -1.57), obstacle 0.5 m across at (0, 0), a detour 0.8 m to its side to the goal
      (0, -3, -1.57); dt 0.5 s, N 20; 15 % control noise, 0.04 m localisation noise; 3 trials.
  ros:  # bags: results/waypoints-obstacle-ros/bags/
    extends: base/mujoco.yaml
    remove: plant.integrator
    name: waypoints-obstacle-ros
    description: >
      Paper Table 4 (waypoint following past a static obstacle) over ROS (realtime, MuJoCo plant, wheel odometry): start
      (0, 3, -1.57), obstacle 0.5 m across at (0, 0), a detour 0.8 m to its side to the goal
      (0, -3, -1.57); dt 0.5 s, N 20; 15 % control noise, 0.04 m localisation noise; 3 trials.
    transport: ros
    ros: &realtime
      mode: realtime
      odom_rate_hz: 50.0
      watchdog_s: 1.0  # 2 dt: a cmd_vel comes every 0.5 s
  ros2:  # bags (rosbag2's layout, MCAP): results/waypoints-obstacle-ros2/bags/
    extends: base/mujoco.yaml
    remove: plant.integrator
    name: waypoints-obstacle-ros2
    description: >
      Paper Table 4 (waypoint following past a static obstacle) over ROS 2 (realtime, MuJoCo plant, wheel odometry): start
      (0, 3, -1.57), obstacle 0.5 m across at (0, 0), a detour 0.8 m to its side to the goal
      (0, -3, -1.57); dt 0.5 s, N 20; 15 % control noise, 0.04 m localisation noise; 3 trials.
    transport: ros2
    ros: *realtime
  # On a car: the detour is four quarter turns on the spot, which a car cannot make.
  bicycle:
    extends: base/bicycle.yaml
    name: ackermann-waypoints-obstacle
    description: >
      Ackermann (kinematic bicycle) variant of configs/waypoints-obstacle.yaml.
      Paper Table 4 (waypoint following past a static obstacle) on the kinematic plant: start
      (0, 3, -1.57), obstacle 0.5 m across at (0, 0), a detour 0.8 m to its side to the goal
      (0, -3, -1.57); dt 0.5 s, N 20; 15 % control noise, 0.04 m localisation noise; 3 trials.
  baselines:  # results/baselines-table4, beside the NMPC's results/waypoints-obstacle
    extends: base/baseline-controllers.yaml
    remove: controller
    name: baselines-table4
    grid:
      controller: [mppi, dwa, pure-pursuit]
