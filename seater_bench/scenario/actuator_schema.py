"""The `plant.actuator:` section (and `controller.model_actuator:`): how the robot turns a
(v, omega) command into motion, per axis: deadband, gain, transport delay, first-order lag,
acceleration and deceleration limits, velocity noise (sim/actuator.py, docs/actuator.md).

A key given at the section's top applies to both axes; under `v:` or `omega:` to that axis
alone (a key may not be given both ways). Any number may be a list: a sweep axis, and the
study runs every combination; `plant.actuator` may also be a list of such sections, whose runs
are joined (each run's spec holds one section of single values). Omitted (the default): the
ideal actuator, the command is the velocity.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass
from typing import Annotated, Any, Self

from pydantic import Field, model_validator

from .schema_base import Acceleration, Frozen, NonNegativeDuration, NonNegativeFloat, PositiveFloat

# Per-axis parameters: name -> the value an omitted one takes (the ideal actuator's).
AXIS_DEFAULTS: dict[str, float | None] = {
    "deadband": 0.0,
    "gain": 1.0,
    "delay_s": 0.0,
    "tau_s": 0.0,
    "accel_max_per_s2": None,
    "decel_max_per_s2": None,
    "noise_sigma": 0.0,
}


def _axis(kind: object) -> object:
    return kind | Annotated[list[kind], Field(min_length=1, max_length=100)] | None  # type: ignore[valid-type]


class ActuatorAxis(Frozen):
    """One axis (v or omega) of the actuator; each number may be a list (a sweep axis)."""

    deadband: _axis(NonNegativeFloat) = None  # type: ignore[valid-type]
    """A command with |u| below this is 0 (a dead zone) [m/s or rad/s]; default 0."""
    gain: _axis(PositiveFloat) = None  # type: ignore[valid-type]
    """The robot drives gain x the command past the deadband; default 1."""
    delay_s: _axis(NonNegativeDuration) = None  # type: ignore[valid-type]
    """Transport delay [s] of the command (the drive's), on top of the `loop:` delays; default 0."""
    tau_s: _axis(NonNegativeDuration) = None  # type: ignore[valid-type]
    """Time constant [s] of the first-order lag from the delayed command to the velocity; default 0."""
    accel_max_per_s2: _axis(Acceleration) = None  # type: ignore[valid-type]
    """Largest rate [m/s^2 or rad/s^2] at which |velocity| grows; default unlimited."""
    decel_max_per_s2: _axis(Acceleration) = None  # type: ignore[valid-type]
    """Largest rate at which |velocity| shrinks; default accel_max_per_s2."""
    noise_sigma: _axis(NonNegativeFloat) = None  # type: ignore[valid-type]
    """Standard deviation of N(0, sigma^2) added to the driven velocity each plant step while
    the robot moves (gait sway) [m/s or rad/s]; default 0."""

    def given(self) -> dict[str, object]:
        values = ((name, getattr(self, name)) for name in AXIS_DEFAULTS)
        return {name: value for name, value in values if value is not None}


@dataclass(frozen=True)
class AxisParams:
    """One axis of one run's actuator, resolved: every parameter a single value."""

    deadband: float = 0.0
    gain: float = 1.0
    delay_s: float = 0.0
    tau_s: float = 0.0
    accel_max_per_s2: float | None = None
    decel_max_per_s2: float | None = None
    noise_sigma: float = 0.0

    @property
    def ideal(self) -> bool:
        return self == AxisParams()


class Actuator(ActuatorAxis):
    """The actuator (plant.actuator): the keys above for both axes, `v:` and `omega:` for one."""

    v: ActuatorAxis = Field(default_factory=ActuatorAxis)
    """The linear axis's own values."""
    omega: ActuatorAxis = Field(default_factory=ActuatorAxis)
    """The angular axis's own values."""

    @model_validator(mode="after")
    def _once(self) -> Self:
        both = set(ActuatorAxis.given(self))
        for axis in ("v", "omega"):
            twice = both & set(getattr(self, axis).given())
            if twice:
                name = sorted(twice)[0]
                raise ValueError(f"{name} is given for both axes and under {axis}: give it one way")
        for params in self.variants():
            for axis, resolved in zip(("v", "omega"), params.axes()):
                if resolved.decel_max_per_s2 is not None and resolved.accel_max_per_s2 is None:
                    raise ValueError(f"{axis}: decel_max_per_s2 needs accel_max_per_s2")
        return self

    def _flat(self) -> dict[str, object]:
        """Every given value by its place: (None, name) for both axes, (axis, name) for one."""
        flat: dict[str, object] = {name: value for name, value in ActuatorAxis.given(self).items()}
        for axis in ("v", "omega"):
            flat.update({f"{axis}.{name}": value for name, value in getattr(self, axis).given().items()})
        return flat

    def variants(self) -> list[Actuator]:
        """Every combination of the list-valued keys (in the order of the fields, the last fastest),
        each an Actuator of single values."""
        flat = self._flat()
        axes = [v if isinstance(v, list) else [v] for v in flat.values()]
        out = []
        for combo in itertools.product(*axes):
            both: dict[str, object] = {}
            per_axis: dict[str, dict[str, object]] = {"v": {}, "omega": {}}
            for key, value in zip(flat, combo):
                axis, _, name = key.rpartition(".")
                (per_axis[axis] if axis else both)[name] = value
            fields: dict[str, Any] = {**both, **{a: ActuatorAxis(**p) for a, p in per_axis.items()}}
            out.append(Actuator.model_construct(**fields))
        return out

    def axes(self) -> tuple[AxisParams, AxisParams]:
        """(v, omega) of a single-valued actuator, every omitted value at its default."""
        both = ActuatorAxis.given(self)
        resolved = []
        for axis in ("v", "omega"):
            values = {**AXIS_DEFAULTS, **both, **getattr(self, axis).given()}
            if values["decel_max_per_s2"] is None:
                values["decel_max_per_s2"] = values["accel_max_per_s2"]
            if any(isinstance(v, list) for v in values.values()):
                raise ValueError("axes() of an actuator with sweep axes: take one of variants()")
            resolved.append(AxisParams(**values))
        return resolved[0], resolved[1]

    @property
    def ideal(self) -> bool:
        return all(axis.ideal for axis in self.axes())

    def label(self) -> str:
        """Every value that differs from the ideal actuator's, as `name=value` (`v.`/`omega.`
        where the axes differ), in the fields' order: `delay_s=0.25 tau_s=0.2`; `ideal` if none."""
        v, omega = self.axes()
        parts = []
        for name, default in AXIS_DEFAULTS.items():
            if (
                name == "decel_max_per_s2"
                and v.decel_max_per_s2 == v.accel_max_per_s2
                and (omega.decel_max_per_s2 == omega.accel_max_per_s2)
            ):
                continue  # the default: decel as accel
            values = getattr(v, name), getattr(omega, name)
            if values[0] == values[1]:
                parts += [] if values[0] == default else [f"{name}={values[0]:g}"]
            else:
                parts += [
                    f"{axis}.{name}={value:g}"
                    for axis, value in zip(("v", "omega"), values)
                    if value != default
                ]
        return " ".join(parts) or "ideal"


ActuatorSection = Actuator | Annotated[list[Actuator], Field(min_length=1, max_length=100)]


def actuator_variants(section: ActuatorSection | None) -> list[Actuator | None]:
    """One run's actuator each: the combinations of a section's sweep axes, of each section of a
    list in turn (a combination given twice runs once); [None] without a section."""
    if section is None:
        return [None]
    sections = section if isinstance(section, list) else [section]
    unique: dict[str, Actuator] = {}
    for one in sections:
        for variant in one.variants():
            unique.setdefault(variant.model_dump_json(), variant)
    return list(unique.values())


def actuator_fits(section: ActuatorSection | None, v_range: float, omega_range: float, where: str) -> None:
    """A ValueError naming the key for an actuator no command can move: a deadband at least as
    wide as the command range (|v| <= v_range, |omega| <= omega_range)."""
    for variant in actuator_variants(section):
        if variant is None:
            continue
        for axis, params, limit in zip(("v", "omega"), variant.axes(), (v_range, omega_range)):
            if params.deadband >= limit:
                raise ValueError(
                    f"{where}.{axis} deadband {params.deadband:g} is as wide as the command range "
                    f"(|{axis}| <= {limit:g}): no command would move the robot"
                )
