"""What the controller drives, behind one small interface:

    plant = make_plant(spec)           # fresh state, nothing shared between runs
    sample = plant.reset(start)        # PlantSample(true pose, odometry pose) at t = 0
    sample = plant.step(control, dt)   # hold (v, omega) for dt seconds; the poses at its end

The kinematic plant is the paper's Python simulation: the unicycle, eq. (1), integrated over dt
(Euler = eq. (3), the controller's own model). Its odometry is its true pose. With
vehicle.model bicycle it is the kinematic bicycle (BicyclePlant, docs/vehicles.md).

The MuJoCo plant stands in for the paper's Gazebo runs: a rigid two-wheeled vehicle with two ball
casters on a floor with friction, driven as Gazebo's diff-drive plugin drives one: (v, omega)
become wheel speed targets w_l, w_r = (v -/+ omega * track / 2) / wheel_radius for velocity
servos with a torque limit; the physics step is finer than dt. Its true pose is read from the
engine; its odometry integrates the wheel encoders (joint angles) and so drifts when wheels slip.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np

from ..control.bicycle import steer, yaw_rate
from ..control.model import INTEGRATORS, wrap_angle
from ..errors import SeaterBenchError
from ..scenario.loop_schema import LoopOptions
from ..scenario.schema import MujocoParams, Plant, Pose, Vehicle
from ..scenario.spec import RunSpec
from .mismatch import robot_velocity, slippery


@dataclass(frozen=True)
class PlantSample:
    true: np.ndarray  # (3,) x, y, theta: ground truth
    odometry: np.ndarray  # (3,) the pose the wheel encoders give


class PlantModel(Protocol):
    def reset(self, start: Pose) -> PlantSample: ...

    def step(self, control: np.ndarray, dt: float) -> PlantSample: ...


@dataclass
class KinematicPlant:
    """Unicycle kinematics integrated over one sampling period with the control held."""

    integrator: str = "euler"
    _state: np.ndarray = field(default_factory=lambda: np.zeros(3), repr=False)

    @classmethod
    def of(cls, config: Plant) -> KinematicPlant:
        return cls(config.integrator)

    def reset(self, start: Pose) -> PlantSample:
        self._state = np.asarray(start, dtype=float).copy()
        return PlantSample(self._state.copy(), self._state.copy())

    def advance(self, state: np.ndarray, control: np.ndarray, dt: float) -> np.ndarray:
        """The pose after holding `control` for dt from `state` (a pure function)."""
        new = INTEGRATORS[self.integrator](state, control, dt)
        new[2] = wrap_angle(new[2])
        return new

    def step(self, control: np.ndarray, dt: float) -> PlantSample:
        self._state = self.advance(self._state, control, dt)
        # Wheel encoders see exactly the commanded motion: no slip, odometry is the truth.
        return PlantSample(self._state.copy(), self._state.copy())


@dataclass
class MismatchedKinematicPlant(KinematicPlant):
    """The kinematic plant with the robot of mismatch.robot_velocity (loop.*_scale): it drives
    what the robot makes of a command; its odometry reads that back with the model's wheels."""

    loop: LoopOptions = field(default_factory=LoopOptions)
    vehicle: Vehicle = field(default_factory=Vehicle)
    _odometry: np.ndarray = field(default_factory=lambda: np.zeros(3), repr=False)

    def reset(self, start: Pose) -> PlantSample:
        sample = super().reset(start)
        self._odometry = sample.odometry.copy()
        return sample

    def step(self, control: np.ndarray, dt: float) -> PlantSample:
        driven = robot_velocity(control, self.loop, self.vehicle)
        self._state = self.advance(self._state, driven, dt)
        radius, track = self.loop.wheel_radius_scale, self.loop.track_width_scale
        read = np.array([driven[0] / radius, driven[1] * track / radius])  # encoders, model's r and b
        self._odometry = self.advance(self._odometry, read, dt)
        return PlantSample(self._state.copy(), self._odometry.copy())


@dataclass
class BicyclePlant(KinematicPlant):
    """The kinematic bicycle (reference point on the rear axle) driven by (v, omega) commands, as
    an Ackermann base's cmd_vel: omega becomes the steering angle delta = atan(omega L / v) (held
    at standstill), clamped to the lock and rate-limited (bicycle.steer); delta is then held over
    dt, so the pose integrates as the unicycle with omega = v tan(delta) / L, by the same
    integrator. `steering` is the plant's steering angle, part of its state."""

    vehicle: Vehicle = field(default_factory=lambda: Vehicle(model="bicycle"))
    steering: float = 0.0

    def reset(self, start: Pose) -> PlantSample:
        self.steering = 0.0  # wheels straight at t = 0
        return super().reset(start)

    def step(self, control: np.ndarray, dt: float) -> PlantSample:
        self.steering = steer(self.steering, control, dt, self.vehicle)
        v = float(control[0])
        return super().step(np.array([v, yaw_rate(v, self.steering, self.vehicle.wheelbase_m)]), dt)


def make_plant(spec: RunSpec) -> PlantModel:
    """A fresh plant for one run (never shared: no state can leak from one run to the next)."""
    if spec.vehicle.is_bicycle:
        if spec.plant.type != "kinematic" or spec.loop.mismatched:
            raise SeaterBenchError(
                "vehicle.model bicycle: needs the kinematic plant without loop mismatch scales"
            )
        return BicyclePlant(spec.plant.integrator, vehicle=spec.vehicle)
    if spec.plant.type == "mujoco":
        return MujocoPlant(slippery(spec.plant.mujoco, spec.loop), spec.vehicle)
    if spec.loop.mismatched:
        return MismatchedKinematicPlant(spec.plant.integrator, loop=spec.loop, vehicle=spec.vehicle)
    return KinematicPlant.of(spec.plant)


# --- MuJoCo -----------------------------------------------------------------------------------


def vehicle_xml(params: MujocoParams, vehicle: Vehicle) -> str:
    """MJCF of the vehicle on a floor. Body frame: origin on the wheel axle, x forward, z up.

    - Chassis: a solid cylinder of the vehicle's footprint (diameter) and `chassis_height_m`,
      its underside 1 cm above the floor, mass `chassis_mass_kg` with its centre of mass
      `com_offset_m` ahead of the axle (negative: behind), casters' mass included.
    - Wheels: solid cylinders (mass, inertia) on hinges `track_m` apart; each touches the floor
      through a massless sphere of the wheel's radius, one contact point in its mid-plane (a thin
      tyre: a flat cylinder would touch with both rim edges and scrub them when turning).
    - Casters: frictionless balls (contact without tangential force). The rear one carries part
      of the weight (three-point support, so the load split follows from statics); the front one
      sits 3 mm above the floor and only stops the vehicle tipping forward when it brakes.
    """
    p = params
    r, half_track = p.wheel_radius_m, p.track_m / 2
    body_radius, height, mass = vehicle.radius_m, p.chassis_height_m, p.chassis_mass_kg
    chassis_z = 0.01 - r + height / 2
    izz = mass * body_radius**2 / 2
    ixx = mass * (3 * body_radius**2 + height**2) / 12
    caster_x = body_radius - p.caster_radius_m - 0.01
    caster_z = p.caster_radius_m - r  # touching the floor when the wheels do
    mu = p.wheel_friction

    def wheel(side: str, y: float) -> str:
        return f"""
      <body name="{side}_wheel" pos="0 {y} 0">
        <joint name="{side}" type="hinge" axis="0 1 0"/>
        <geom name="{side}_wheel" type="cylinder" size="{r} {p.wheel_width_m / 2}" zaxis="0 1 0"
              mass="{p.wheel_mass_kg}" contype="0" conaffinity="0"/>
        <geom name="{side}_tyre" type="sphere" size="{r}" mass="0" friction="{mu} 0.005 0.0001"
              condim="3" priority="1"/>
      </body>"""

    wheels = wheel("left", half_track) + wheel("right", -half_track)
    return f"""
<mujoco model="seater">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="{p.timestep_s}" integrator="implicitfast" cone="elliptic" gravity="0 0 -9.81"/>
  <default>
    <geom solref="0.004 1" solimp="0.95 0.99 0.001"/>
  </default>
  <worldbody>
    <geom name="floor" type="plane" size="0 0 1" friction="{mu} 0.005 0.0001" condim="3"/>
    <body name="chassis" pos="0 0 {r}">
      <freejoint name="root"/>
      <inertial pos="{p.com_offset_m} 0 {chassis_z}" mass="{mass}" diaginertia="{ixx} {ixx} {izz}"/>
      <geom name="chassis" type="cylinder" size="{body_radius} {height / 2}" pos="0 0 {chassis_z}"
            contype="0" conaffinity="0"/>
      <geom name="rear_caster" type="sphere" size="{p.caster_radius_m}" pos="{-caster_x} 0 {caster_z}"
            condim="1" priority="2"/>
      <geom name="front_caster" type="sphere" size="{p.caster_radius_m}"
            pos="{caster_x} 0 {caster_z + 0.003}" condim="1" priority="2"/>{wheels}
    </body>
  </worldbody>
  <actuator>
    <velocity name="left" joint="left" kv="{p.wheel_kv_nms}"
              forcerange="{-p.wheel_torque_max_nm} {p.wheel_torque_max_nm}"/>
    <velocity name="right" joint="right" kv="{p.wheel_kv_nms}"
              forcerange="{-p.wheel_torque_max_nm} {p.wheel_torque_max_nm}"/>
  </actuator>
</mujoco>
"""


def _yaw(quaternion: np.ndarray) -> float:
    w, x, y, z = quaternion
    return math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


class MujocoPlant:
    """The MuJoCo vehicle (see the module docstring). One instance per run: a fresh MjModel and
    MjData, so no solver state (warm starts, contacts) carries over between runs."""

    SETTLE_S = 0.2  # let the contacts settle, wheels held still, before t = 0

    def __init__(self, params: MujocoParams, vehicle: Vehicle):
        try:
            import mujoco
        except ImportError as exc:  # pragma: no cover - depends on the install
            from ..errors import SeaterBenchError

            raise SeaterBenchError(
                "plant type mujoco needs the physics extra: pip install 'seater-bench[physics]'"
            ) from exc
        self._mujoco = mujoco
        self.params = params
        self.model = mujoco.MjModel.from_xml_string(vehicle_xml(params, vehicle))
        self.data = mujoco.MjData(self.model)
        self._root = self.model.joint("root").qposadr[0]
        self._left = self.model.joint("left").qposadr[0]
        self._right = self.model.joint("right").qposadr[0]
        self._left_actuator = self.model.actuator("left").id
        self._right_actuator = self.model.actuator("right").id
        # Encoder reads every `_encoder_steps` physics steps (at least every step).
        self._encoder_steps = max(1, round(1.0 / (params.odometry_rate_hz * params.timestep_s)))
        self._odometry = np.zeros(3)
        self._wheel_angles = np.zeros(2)

    # --- state ------------------------------------------------------------------------------

    def true_pose(self) -> np.ndarray:
        qpos = self.data.qpos[self._root : self._root + 7]
        return np.array([qpos[0], qpos[1], _yaw(qpos[3:7])])

    def wheel_angles(self) -> np.ndarray:
        return np.array([self.data.qpos[self._left], self.data.qpos[self._right]])

    def body_velocity(self) -> np.ndarray:
        """(v, omega) of the chassis in its own frame: forward speed and yaw rate."""
        qvel = self.data.qvel[0:6]  # free joint: linear velocity (world), angular velocity (body)
        theta = self.true_pose()[2]
        v = qvel[0] * math.cos(theta) + qvel[1] * math.sin(theta)
        return np.array([v, qvel[5]])

    def _sample(self) -> PlantSample:
        return PlantSample(self.true_pose(), self._odometry.copy())

    # --- interface --------------------------------------------------------------------------

    def reset(self, start: Pose) -> PlantSample:
        mujoco = self._mujoco
        mujoco.mj_resetData(self.model, self.data)
        x, y, theta = (float(v) for v in start)
        self.data.qpos[self._root : self._root + 7] = [
            x,
            y,
            self.params.wheel_radius_m,
            math.cos(theta / 2),
            0.0,
            0.0,
            math.sin(theta / 2),
        ]
        self.data.ctrl[:] = 0.0
        mujoco.mj_forward(self.model, self.data)
        mujoco.mj_step(self.model, self.data, nstep=max(1, round(self.SETTLE_S / self.params.timestep_s)))
        self.data.time = 0.0
        self._odometry = np.array([x, y, theta], dtype=float)
        self._wheel_angles = self.wheel_angles()
        return self._sample()

    def wheel_targets(self, control: np.ndarray) -> np.ndarray:
        """The diff-drive plugin's inverse kinematics: (v, omega) -> wheel speeds (left, right)."""
        v, omega = float(control[0]), float(control[1])
        half_track, r = self.params.track_m / 2, self.params.wheel_radius_m
        return np.array([(v - omega * half_track) / r, (v + omega * half_track) / r])

    def step(self, control: np.ndarray, dt: float) -> PlantSample:
        mujoco = self._mujoco
        targets = self.wheel_targets(control)
        self.data.ctrl[self._left_actuator] = targets[0]
        self.data.ctrl[self._right_actuator] = targets[1]
        remaining = round(dt / self.params.timestep_s)
        while remaining > 0:
            chunk = min(self._encoder_steps, remaining)
            mujoco.mj_step(self.model, self.data, nstep=chunk)
            remaining -= chunk
            self._read_encoders()
        return self._sample()

    def _read_encoders(self) -> None:
        """Dead reckoning from the wheel angle increments, midpoint rule (as ROS diff_drive):
        ds = r (dphi_r + dphi_l) / 2, dtheta = r (dphi_r - dphi_l) / track,
        x += ds cos(theta + dtheta / 2), y += ds sin(theta + dtheta / 2), theta += dtheta."""
        angles = self.wheel_angles()
        delta = (angles - self._wheel_angles) * self.params.wheel_radius_m
        self._wheel_angles = angles
        ds = 0.5 * (delta[0] + delta[1])
        dtheta = (delta[1] - delta[0]) / self.params.track_m
        heading = self._odometry[2] + 0.5 * dtheta
        self._odometry = np.array(
            [
                self._odometry[0] + ds * math.cos(heading),
                self._odometry[1] + ds * math.sin(heading),
                wrap_angle(self._odometry[2] + dtheta),
            ]
        )
