"""The `loop:` section: what lies between the controller and the robot (docs/delay.md).

Computation delay (a command reaches the robot after its solve, the previous one holds
meanwhile), actuation delay, the odometry's rate and a robot that is not the model (wheel
radius, track, velocity limits, wheel friction). Every default is a loop without delays: a
scenario without `loop:` keeps its trajectories.

A scenario's `loop:` may give a list for any number: each list is a sweep axis, and the study
runs every combination (LoopSection.variants); one run's spec holds one LoopOptions.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Iterator
from typing import Annotated, Literal, Self

from pydantic import Field, field_validator, model_validator

from .schema_base import Frozen, NonNegativeDuration, PositiveFloat, Rate

# The scaled mode's slowdown is bisected in [1, MAX_SLOWDOWN] by the margin (analysis/margin.py);
# a run may go up to twice that, so a margin of 64 can be checked one bisection step (a factor
# 1 + tolerance, tolerance <= 1) beyond it (analysis.margin.check_points).
MAX_SLOWDOWN = 64.0
SLOWDOWN_LIMIT = 2.0 * MAX_SLOWDOWN
Slowdown = Annotated[float, Field(ge=1.0, le=SLOWDOWN_LIMIT)]
Scale = Annotated[PositiveFloat, Field(le=10.0)]
ComputeDelay = Literal["none", "fixed", "scaled"]


class LoopOptions(Frozen):
    """One run's loop (the fields of LoopSection, each a single value)."""

    compute_delay: ComputeDelay = "none"
    delay_s: NonNegativeDuration = 0.0
    slowdown: Slowdown = 1.0
    actuation_delay_s: NonNegativeDuration = 0.0
    odometry_rate_hz: Rate | None = None
    judge_deadline: bool = True
    wheel_radius_scale: Scale = 1.0
    track_width_scale: Scale = 1.0
    velocity_limit_scale: Scale = 1.0
    friction_scale: Scale = 1.0

    @model_validator(mode="after")
    def _used(self) -> Self:
        if self.delay_s and self.compute_delay != "fixed":
            raise ValueError("delay_s is used by compute_delay: fixed only")
        if self.slowdown != 1.0 and self.compute_delay != "scaled":
            raise ValueError("slowdown is used by compute_delay: scaled only")
        return self

    @property
    def delayed(self) -> bool:
        """Whether the run has a delay or an odometry rate in its loop (sim/hold.py)."""
        return (
            self.compute_delay != "none" or bool(self.actuation_delay_s) or self.odometry_rate_hz is not None
        )

    @property
    def mismatched(self) -> bool:
        return (self.wheel_radius_scale, self.track_width_scale, self.velocity_limit_scale) != (1.0, 1.0, 1.0)

    @property
    def deterministic(self) -> bool:
        """scaled delays are measured solve times: such a run's trajectory varies between runs."""
        return self.compute_delay != "scaled"


def _axis(kind: object) -> object:
    return kind | Annotated[list[kind], Field(min_length=1, max_length=100)]  # type: ignore[valid-type]


class LoopSection(Frozen):
    """The loop between controller and robot (docs/delay.md). Defaults: today's loop, in which
    each command acts at the instant of the measurement it came from. Any number may be a list:
    a sweep axis (every combination is run)."""

    compute_delay: ComputeDelay = "none"
    """`none` (the paper: the command acts at its measurement's instant), `fixed` (it reaches the
    robot delay_s later), `scaled` (slowdown x the step's own solve time later, on the clock
    thresholds.real_time_clock names: measured, so not deterministic). Until it arrives the
    previous command holds; a solve longer than dt delays the next one (an overrun)."""
    delay_s: _axis(NonNegativeDuration) = 0.0  # type: ignore[valid-type]
    """compute_delay fixed: the delay tau [s] from a measurement to its command."""
    slowdown: _axis(Slowdown) = 1.0  # type: ignore[valid-type]
    """compute_delay scaled: s in [1, 128], tau_k = s x the step's solve time (a computer s x slower)."""
    actuation_delay_s: _axis(NonNegativeDuration) = 0.0  # type: ignore[valid-type]
    """Added to every command's delay [s] (drives, bus); does not hold up the next solve."""
    odometry_rate_hz: _axis(Rate) | None = None  # type: ignore[valid-type]
    """Rate of the pose the controller sees [Hz]: it measures the latest sample, up to
    1 / rate old; omitted: the pose at the step's own instant. Kinematic plant only."""
    judge_deadline: bool = True
    """false: drop the real-time rule from the verdict (with a compute delay, overruns are in the
    loop and the run is judged by where it ends up)."""
    wheel_radius_scale: _axis(Scale) = 1.0  # type: ignore[valid-type]
    """Kinematic plant: the robot's wheel radius / the model's (v scales by it)."""
    track_width_scale: _axis(Scale) = 1.0  # type: ignore[valid-type]
    """Kinematic plant: the robot's track width / the model's (omega scales by radius / track)."""
    velocity_limit_scale: _axis(Scale) = 1.0  # type: ignore[valid-type]
    """Kinematic plant: the robot saturates at this x the vehicle's v and omega limits."""
    friction_scale: _axis(Scale) = 1.0  # type: ignore[valid-type]
    """MuJoCo plant: wheel-floor friction x this (below 1 the wheels slip more)."""

    @field_validator(
        "delay_s",
        "slowdown",
        "actuation_delay_s",
        "odometry_rate_hz",
        "wheel_radius_scale",
        "track_width_scale",
        "velocity_limit_scale",
        "friction_scale",
    )
    @classmethod
    def _distinct(cls, value: object) -> object:
        if isinstance(value, list) and len(set(value)) != len(value):
            raise ValueError(
                f"expected distinct values ({sorted({v for v in value if value.count(v) > 1})} repeated)"
            )
        return value

    @model_validator(mode="after")
    def _options_valid(self) -> Self:
        # LoopOptions' own checks tie one axis to compute_delay (a single value): each value of
        # each axis, with the other axes at their first, stands for every combination it is in
        # (O(values), where building every combination is the product of the axes' lengths).
        first = {name: axis[0] for name, axis in self._axes().items()}
        for name, axis in self._axes().items():
            for value in axis:
                LoopOptions.model_validate({**first, name: value})  # its ValueError names the field
        return self

    def _axes(self) -> dict[str, list]:
        return {name: v if isinstance(v, list) else [v] for name, v in self.model_dump().items()}

    def _combinations(self) -> Iterator[dict]:
        axes = self._axes()
        names = list(axes)
        return (dict(zip(names, combo)) for combo in itertools.product(*axes.values()))

    def variants(self) -> Iterator[LoopOptions]:
        """Every combination of the axes, in the order of the fields, the last fastest, one at a
        time (four 100-value axes are 10^8 of them: count() says so without building them)."""
        return (LoopOptions.model_validate(options) for options in self._combinations())

    def count(self) -> int:
        """How many combinations variants() gives: the product of the axes' lengths (each axis's
        values are distinct)."""
        return math.prod(len(axis) for axis in self._axes().values())

    def values(self, name: str) -> list:
        """The values axis `name` takes (one without a list)."""
        return self._axes()[name]

    def first(self) -> LoopOptions:
        return next(self.variants())


def loop_fits_plant(loop: LoopSection, plant_type: str) -> None:
    """What each plant can model: mismatch scales and the odometry rate on the kinematic
    plant, the friction scale on MuJoCo (a ValueError naming the key otherwise)."""
    if plant_type == "kinematic" and loop.values("friction_scale") != [1.0]:
        raise ValueError("loop.friction_scale needs plant type mujoco")
    if plant_type != "kinematic":
        scales = ("wheel_radius_scale", "track_width_scale", "velocity_limit_scale")
        if any(loop.values(name) != [1.0] for name in scales):
            raise ValueError("loop wheel_radius/track_width/velocity_limit scales need the kinematic plant")
        if loop.values("odometry_rate_hz") != [None]:
            raise ValueError(
                "loop.odometry_rate_hz needs the kinematic plant (MuJoCo: plant.mujoco.odometry_rate_hz)"
            )


def loop_columns(loop: LoopOptions) -> dict[str, float | str]:
    """A run's loop as result columns (metric_registry's loop_* entries): the sweep axes' values
    and whether the run is deterministic."""
    columns: dict[str, float | str] = {f"loop_{name}": value for name, value in loop.model_dump().items()}
    columns["loop_odometry_rate_hz"] = math.nan if loop.odometry_rate_hz is None else loop.odometry_rate_hz
    columns["loop_deterministic"] = loop.deterministic
    return columns
