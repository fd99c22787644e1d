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
import math
from collections.abc import Iterator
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
        for axis in ("v", "omega"):  # of every combination, from the keys alone (not built)
            given = {**ActuatorAxis.given(self), **getattr(self, axis).given()}
            if "decel_max_per_s2" in given and "accel_max_per_s2" not in given:
                raise ValueError(f"{axis}: decel_max_per_s2 needs accel_max_per_s2")
        return self

    def _flat(self) -> dict[str, object]:
        """Every given value by its place: (None, name) for both axes, (axis, name) for one."""
        flat: dict[str, object] = {name: value for name, value in ActuatorAxis.given(self).items()}
        for axis in ("v", "omega"):
            flat.update({f"{axis}.{name}": value for name, value in getattr(self, axis).given().items()})
        return flat

    def _axes(self) -> dict[str, list]:
        """Each given key's values, each once, in the order given."""
        return {k: list(dict.fromkeys(v if isinstance(v, list) else [v])) for k, v in self._flat().items()}

    def _combinations(self) -> Iterator[tuple]:
        axes = self._axes()
        return (tuple(zip(axes, combo)) for combo in itertools.product(*axes.values()))

    def count(self) -> int:
        """How many combinations variants() gives, without building them."""
        return math.prod(len(values) for values in self._axes().values())

    def variants(self) -> Iterator[Actuator]:
        """Every combination of the list-valued keys (in the order of the fields, the last fastest),
        each an Actuator of single values, one at a time."""
        return (_built(combo) for combo in self._combinations())

    def values(self, axis: str, name: str) -> list:
        """The values `name` takes on `axis` (v or omega): its own if given there, else the
        section's; [] if given neither way."""
        axes = self._axes()
        return axes.get(f"{axis}.{name}", axes.get(name, []))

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


# A list of sections is joined with each combination once: that needs the combinations of the
# earlier sections at hand, so a list of sections is bounded (one section's axes are not).
MAX_LISTED_COMBINATIONS = 100_000


def listed_problem(section: ActuatorSection | None) -> str | None:
    """What is wrong with a list of sections too large to join, or None (plant.actuator)."""
    if not isinstance(section, list):
        return None
    total = sum(one.count() for one in section)
    if total <= MAX_LISTED_COMBINATIONS:
        return None
    return (
        f"actuator: a list of sections with {total} combinations in all; expected at most "
        f"{MAX_LISTED_COMBINATIONS} (one section with lists has no such bound)"
    )


ActuatorSection = Actuator | Annotated[list[Actuator], Field(min_length=1, max_length=100)]


def _built(combo: tuple) -> Actuator:
    both: dict[str, object] = {}
    per_axis: dict[str, dict[str, object]] = {"v": {}, "omega": {}}
    for key, value in combo:
        axis, _, name = key.rpartition(".")
        (per_axis[axis] if axis else both)[name] = value
    fields: dict[str, Any] = {**both, **{a: ActuatorAxis(**p) for a, p in per_axis.items()}}
    return Actuator.model_construct(**fields)


def _unique_combinations(section: ActuatorSection) -> Iterator[tuple]:
    if not isinstance(section, list):
        yield from section._combinations()  # distinct: each key's values are
        return
    seen: set[tuple] = set()  # at most MAX_LISTED_COMBINATIONS
    for one in section:
        for combo in one._combinations():
            if combo not in seen:
                seen.add(combo)
                yield combo


def actuator_variants(section: ActuatorSection | None) -> Iterator[Actuator | None]:
    """One run's actuator each, one at a time: the combinations of a section's sweep axes, of
    each section of a list in turn (a combination given twice runs once); None alone without a
    section."""
    if section is None:
        return iter([None])
    return (_built(combo) for combo in _unique_combinations(section))


def actuator_count(section: ActuatorSection | None) -> int:
    """How many actuators actuator_variants gives: one section's without building them."""
    if section is None:
        return 1
    if not isinstance(section, list):
        return section.count()
    return sum(1 for _ in _unique_combinations(section))


def first_actuator(section: ActuatorSection | None) -> Actuator | None:
    return next(actuator_variants(section))


def actuator_fits(section: ActuatorSection | None, v_range: float, omega_range: float, where: str) -> None:
    """A ValueError naming the key for an actuator no command can move: a deadband at least as
    wide as the command range (|v| <= v_range, |omega| <= omega_range)."""
    sections = [] if section is None else section if isinstance(section, list) else [section]
    for one in sections:  # each deadband value on its own: the other keys do not change it
        for axis, limit in zip(("v", "omega"), (v_range, omega_range)):
            for deadband in one.values(axis, "deadband"):
                if deadband >= limit:
                    raise ValueError(
                        f"{where}.{axis} deadband {deadband:g} is as wide as the command range "
                        f"(|{axis}| <= {limit:g}): no command would move the robot"
                    )
