# Paper Table 3 (obstacle-free waypoint map, the paper's Fig. 3(a) and 4(a)) on the kinematic plant.
#
# Start and waypoints are the paper's, (x, y, theta) with theta in radians as printed (1.57 for
# pi/2). dt 0.5 s and N 20 are the parameters the paper carried from its Python runs to Gazebo;
# 15 % control noise and 0.04 m localisation noise are its Gazebo values; 3 trials = seeds 0, 1, 2.
# The path is 4.1 + 17.2 + 3.6 = 24.9 m plus two quarter turns on the spot: about 45 s at 0.6 m/s
# and pi/4 rad/s, so 120 s of simulated time leave room (a 30 m path at 0.6 m/s takes 50 s).
#
# Not in the paper (our choices, made before any run and not tuned to its numbers):
# - the switching rule: a waypoint is passed when the measured pose is within 0.2 m of it (about
#   one vehicle diameter less a margin; 5 sigma of the localisation noise) and its heading within
#   0.3 rad (17 deg); the last waypoint is the goal, under the same 0.05 m / 0.05 rad goal
#   tolerances as Tables 1-2;
# - the vehicle limits and controller are those of Tables 1-2 (configs/table1.yaml).
# Its variants (`configs/waypoints.yaml:NAME`, docs/scenarios.md#variants): the same study on the
# MuJoCo plant, over ROS 1 and ROS 2 graphs, on a car, and with the baseline controllers.
extends:
  - base/vehicle.yaml
  - base/paper-controller.yaml
  - base/noise-gazebo.yaml
  - base/thresholds.yaml
name: waypoints
paper_table: 3
description: >
  Paper Table 3 (obstacle-free waypoint following) on the kinematic plant: start (0, 0, 1.57),
  waypoints (0, 4.1, 1.57), (0, 4.1, 0), (17.2, 4.1, 0), (17.2, 4.1, 1.57), (17.2, 7.7, 1.57);
  dt 0.5 s, N 20; 15 % control noise, 0.04 m localisation noise; 3 trials.
grid:
  cases:
    - {dt_s: 0.5, horizon: 20}
start: [0.0, 0.0, 1.57]
waypoints:
  - [0.0, 4.1, 1.57]
  - [0.0, 4.1, 0.0]
  - [17.2, 4.1, 0.0]
  - [17.2, 4.1, 1.57]
  - [17.2, 7.7, 1.57]
waypoint_switch:
  acceptance_radius_m: 0.2
  heading_tol_rad: 0.3
noise:
  seeds: [0, 1, 2]
plant:
  type: kinematic
  integrator: euler
stop:
  max_time_s: 120.0
variants:
  # The MuJoCo plant, the stand-in for the paper's Gazebo runs. The controller measures the
  # vehicle's wheel odometry, as the paper's Gazebo runs did ("using odometry data as localization
  # feedback"), plus the same 0.04 m noise; the metrics use the true pose read from the physics
  # engine. Vehicle parameters: the defaults of `plant.mujoco`, written out (docs/mujoco-plant.md).
  mujoco:
    extends: base/mujoco.yaml
    remove: plant.integrator
    name: waypoints-mujoco
    description: >
      Paper Table 3 (obstacle-free waypoint following) on the MuJoCo plant (wheel odometry): start (0, 0, 1.57),
      waypoints (0, 4.1, 1.57), (0, 4.1, 0), (17.2, 4.1, 0), (17.2, 4.1, 1.57), (17.2, 7.7, 1.57);
      dt 0.5 s, N 20; 15 % control noise, 0.04 m localisation noise; 3 trials.
  # The mujoco variant over a real ROS 1 graph (`transport: ros`): each run on its own rosmaster,
  # the MuJoCo plant in the simulator node (wheel odometry on `odom` at 50 Hz, + the same noise),
  # the NMPC in the controller node on a ROS timer every dt, on wall-clock time (ros.mode
  # realtime), as on a real robot. Each run's bag goes to results/waypoints-ros/bags/. docs/ros.md.
  ros:
    extends: base/mujoco.yaml
    remove: plant.integrator
    name: waypoints-ros
    description: >
      Paper Table 3 (obstacle-free waypoint following) over ROS (realtime, MuJoCo plant, wheel odometry): start (0, 0, 1.57),
      waypoints (0, 4.1, 1.57), (0, 4.1, 0), (17.2, 4.1, 0), (17.2, 4.1, 1.57), (17.2, 7.7, 1.57);
      dt 0.5 s, N 20; 15 % control noise, 0.04 m localisation noise; 3 trials.
    transport: ros
    ros: &realtime
      mode: realtime
      odom_rate_hz: 50.0
      watchdog_s: 1.0  # 2 dt: a cmd_vel comes every 0.5 s
  # The ros variant over a real ROS 2 graph (`transport: ros2`): each run on a ROS 2 domain of its
  # own (rclpy, Fast DDS, this host only), the NMPC on a wall-clock timer every dt. Each run's bag
  # (rosbag2's layout, MCAP) goes to results/waypoints-ros2/bags/. docs/ros.md.
  ros2:
    extends: base/mujoco.yaml
    remove: plant.integrator
    name: waypoints-ros2
    description: >
      Paper Table 3 (obstacle-free waypoint following) over ROS 2 (realtime, MuJoCo plant, wheel odometry): start (0, 0, 1.57),
      waypoints (0, 4.1, 1.57), (0, 4.1, 0), (17.2, 4.1, 0), (17.2, 4.1, 1.57), (17.2, 7.7, 1.57);
      dt 0.5 s, N 20; 15 % control noise, 0.04 m localisation noise; 3 trials.
    transport: ros2
    ros: *realtime
  # On a car-like vehicle (docs/vehicles.md): the waypoints include quarter turns on the spot,
  # which a car cannot make.
  bicycle:
    extends: base/bicycle.yaml
    name: ackermann-waypoints
    description: >
      Ackermann (kinematic bicycle) variant of configs/waypoints.yaml.
      Paper Table 3 (obstacle-free waypoint following) on the kinematic plant: start (0, 0, 1.57),
      waypoints (0, 4.1, 1.57), (0, 4.1, 0), (17.2, 4.1, 0), (17.2, 4.1, 1.57), (17.2, 7.7, 1.57);
      dt 0.5 s, N 20; 15 % control noise, 0.04 m localisation noise; 3 trials.
  # The baselines on this task, on all its cells (the NMPC's own runs: results/waypoints): one
  # study with a controller axis (base/baseline-controllers.yaml; runs.csv's controller_name), so
  # `seater-bench leaderboard results/baselines-table3` ranks them and `compare` pairs them by
  # case id with the NMPC's. Part of the baselines study: results/baselines.md.
  baselines:
    extends: base/baseline-controllers.yaml
    remove: controller
    name: baselines-table3
    grid:
      controller: [mppi, dwa, pure-pursuit]
