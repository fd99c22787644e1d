# configs/waypoints.yaml (paper Table 3, IPOPT) on a car-like vehicle
# (docs/vehicles.md): its waypoints include quarter turns on the spot, which a car cannot make.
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
# configs/waypoints-mujoco.yaml is the same study on the MuJoCo plant.
extends:
  - base/bicycle.yaml
  - base/paper-controller.yaml
  - base/noise-gazebo.yaml
  - base/thresholds.yaml
name: ackermann-waypoints
paper_table: 3
description: >
  Ackermann (kinematic bicycle) variant of configs/waypoints.yaml.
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
