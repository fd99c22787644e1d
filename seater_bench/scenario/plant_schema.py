"""The scenario's `plant:` section: the simulated robot (kinematic unicycle or MuJoCo physics)."""

from __future__ import annotations

from typing import Literal, Self

from pydantic import Field, model_validator

from .actuator_schema import ActuatorSection, listed_problem
from .schema_base import FiniteFloat, Frozen, Length, Period, PositiveFloat, Rate


class MujocoParams(Frozen):
    """The MuJoCo vehicle: a two-wheeled differential drive of the SEATER's (Python-run) size.

    Not in the paper (its Gazebo model is not published); chosen for a 0.3 m robot of about 7 kg
    and documented in docs/mujoco-plant.md. Inertias follow from masses and shapes
    (solid cylinders and spheres), as MuJoCo computes them.
    """

    chassis_mass_kg: PositiveFloat = 6.0
    """Chassis mass [kg], casters included."""
    chassis_height_m: Length = 0.10
    """Height [m] of the chassis, a cylinder of the vehicle's diameter."""
    com_offset_m: FiniteFloat = -0.03
    """Chassis centre of mass ahead of the axle [m] (< 0: behind)."""
    wheel_radius_m: Length = 0.05
    """Drive wheel radius [m]."""
    wheel_width_m: Length = 0.03
    """Drive wheel width [m]."""
    wheel_mass_kg: PositiveFloat = 0.3
    """Mass of each drive wheel [kg]."""
    track_m: Length = 0.25
    """Wheel separation, centre to centre [m]."""
    caster_radius_m: Length = 0.02
    """Radius [m] of the frictionless ball casters, rear and (anti-tip) front."""
    wheel_friction: PositiveFloat = 0.8
    """Coulomb friction coefficient, rubber wheel on the floor."""
    wheel_kv_nms: PositiveFloat = 5.0
    """Gain of the wheel velocity servos [N m s/rad], as in Gazebo's diff-drive plugin:
    torque = kv (target - speed), clamped to wheel_torque_max_nm."""
    wheel_torque_max_nm: PositiveFloat = 0.5
    """Torque limit of each wheel servo [N m]."""
    timestep_s: Period = 0.002
    """Physics step [s]; must divide the control period dt."""
    odometry_rate_hz: Rate = 50.0
    """How often the wheel encoders are read [Hz]."""


class Plant(Frozen):
    """What the controller drives.

    type `kinematic`: the unicycle, eq. (1), integrated with `integrator` (`euler` is eq. (3),
    exactly what the controller predicts). type `mujoco`: a physics model of a differential-drive
    vehicle (`mujoco` parameters; `integrator` is not used). `localisation`: what the controller
    measures before noise is added: `ground_truth` (the true pose) or `odometry` (wheel encoders
    integrated from the start pose; drifts with slip; equal to the true pose on the kinematic plant).
    """

    integrator: Literal["euler", "rk4"] = "euler"
    """Integrator of the kinematic plant: euler (eq. 3, what the controller predicts) or rk4."""
    type: Literal["kinematic", "mujoco"] = "kinematic"
    """kinematic (the unicycle, eq. 1) or mujoco (a differential-drive physics model)."""
    localisation: Literal["ground_truth", "odometry"] = "ground_truth"
    """What the controller measures before noise: the true pose, or wheel odometry."""
    mujoco: MujocoParams = Field(default_factory=MujocoParams)
    """The MuJoCo vehicle (type mujoco only)."""
    actuator: ActuatorSection | None = None
    """The robot's actuator dynamics per axis (deadband, gain, delay, lag, rate limits, noise;
    docs/actuator.md), kinematic plant (and bicycle) only; omitted: the ideal actuator."""

    @model_validator(mode="after")
    def _joinable(self) -> Self:
        problem = listed_problem(self.actuator)
        if problem:
            raise ValueError(problem)
        return self
