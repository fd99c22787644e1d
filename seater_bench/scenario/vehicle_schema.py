"""The car-like vehicle: `vehicle.model: unicycle | bicycle` and the kinematic
bicycle's wheelbase, steering limit and steering-rate limit (docs/vehicles.md).

A mixin of the Vehicle model (schema.py), so that its fields and checks live here.
"""

from __future__ import annotations

import math
from typing import Annotated, Literal, Self

from pydantic import Field, model_validator

from .schema_base import Frozen, Length, PlainNumber, TurnRate

SteeringAngle = Annotated[float, PlainNumber, Field(gt=0, lt=math.pi / 2, allow_inf_nan=False)]

# The defaults: a personal-mobility-sized car (wheelbase 0.5 m, 0.6 rad lock, 1 rad/s steering).
BICYCLE_DEFAULTS = {
    "model": "unicycle",
    "wheelbase_m": 0.5,
    "max_steering_rad": 0.6,
    "max_steering_rate_radps": 1.0,
}


class BicycleFields(Frozen):
    """The vehicle's kinematic model, and the bicycle's geometry and steering limits."""

    model: Literal["unicycle", "bicycle"] = "unicycle"
    """`unicycle` (differential drive, the paper) or `bicycle` (kinematic bicycle: Ackermann
    steering, front wheel steered, reference point on the rear axle; docs/vehicles.md). The command
    stays (v, omega), as cmd_vel of an Ackermann base; the bicycle's plant turns omega into a
    steering angle within the limits below."""
    wheelbase_m: Length = 0.5
    """Bicycle only: distance between the axles L [m]."""
    max_steering_rad: SteeringAngle = 0.6
    """Bicycle only: steering lock, |delta| <= max_steering, in (0, pi/2) [rad]."""
    max_steering_rate_radps: TurnRate = 1.0
    """Bicycle only: the steering angle changes by at most this rate [rad/s]."""

    @property
    def is_bicycle(self) -> bool:
        return self.model == "bicycle"

    @property
    def min_turning_radius_m(self) -> float:
        """L / tan(max_steering) for the bicycle; 0 for the unicycle (it turns on the spot)."""
        return self.wheelbase_m / math.tan(self.max_steering_rad) if self.is_bicycle else 0.0

    @model_validator(mode="after")
    def _bicycle_keys_only_for_bicycle(self) -> Self:
        # A unicycle with other bicycle values would hash differently for the same result.
        given = [k for k, v in BICYCLE_DEFAULTS.items() if k != "model" and getattr(self, k) != v]
        if given and not self.is_bicycle:
            raise ValueError(f"{given[0]} needs model: bicycle")
        return self


def vehicle_fits(vehicle: BicycleFields, plant_type: str, transport: str) -> None:
    """The bicycle runs on the kinematic plant, in process (a ValueError naming the key otherwise)."""
    if not vehicle.is_bicycle:
        return
    if plant_type != "kinematic":
        raise ValueError("vehicle.model bicycle needs plant type kinematic (MuJoCo models a diff drive)")
    if transport != "inprocess":
        raise ValueError("vehicle.model bicycle needs transport inprocess")
