# The paper's vehicle as a car (docs/vehicles.md): the same footprint and limits on a kinematic
# bicycle, which cannot turn on the spot.
extends: vehicle.yaml
vehicle:
  model: bicycle           # the kinematic bicycle (docs/vehicles.md): an Ackermann car
  wheelbase_m: 0.5         # a personal-mobility-sized car
  max_steering_rad: 0.6    # lock: minimum turning radius L / tan(0.6) = 0.73 m
  max_steering_rate_radps: 1.0
