# The paper's vehicle on the MuJoCo plant, the stand-in for its Gazebo runs (docs/mujoco-plant.md):
# the controller measures the wheel odometry, as the paper's Gazebo runs did ("using odometry data
# as localization feedback"); the metrics use the true pose read from the physics engine. The
# vehicle parameters are the defaults of `plant.mujoco`, written out.
plant:
  type: mujoco
  localisation: odometry
  mujoco:
    chassis_mass_kg: 6.0
    chassis_height_m: 0.10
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
