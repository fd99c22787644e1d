"""The building blocks of the scenario schema that every section uses: the frozen model base and
the number types that refuse `true` and "0.5" where a number is meant."""

from __future__ import annotations

import re
from typing import Annotated

from pydantic import BaseModel, BeforeValidator, ConfigDict, Field

# PyYAML reads YAML 1.1, where 1e-3 (no dot) is a string, not a float: such strings are numbers.
_EXPONENT_FORM = re.compile(r"[-+]?(\d+\.?\d*|\.\d+)[eE][-+]?\d+")


def _plain_number(value: object) -> object:
    # pydantic's lax mode reads `true` as 1 and "0.5" as 0.5; a scenario must say what it means.
    if isinstance(value, bool) or (isinstance(value, str) and not _EXPONENT_FORM.fullmatch(value)):
        raise ValueError("expected a number")
    return value


PlainNumber = BeforeValidator(_plain_number)
PositiveFloat = Annotated[float, PlainNumber, Field(gt=0, allow_inf_nan=False)]
NonNegativeFloat = Annotated[float, PlainNumber, Field(ge=0, allow_inf_nan=False)]
FiniteFloat = Annotated[float, PlainNumber, Field(allow_inf_nan=False)]
Pose = tuple[FiniteFloat, FiniteFloat, FiniteFloat]

# Bounds from physical sense on every float that sizes work (docs/validation.md#physical-bounds):
# a personal mobility vehicle's study is at most a kilometre across, resolved to a millimetre,
# at most 50 m/s, stepped at most at 100 kHz and at least every 10 s, for at most a day.
MAX_LENGTH_M = 1000.0
MIN_RESOLUTION_M = 0.001
MAX_RESOLUTION_M = 100.0
MAX_SPEED_MPS = 50.0
MAX_TURN_RATE_RADPS = 100.0
MAX_ACCELERATION = 1000.0
MAX_RATE_HZ = 100_000.0
MIN_PERIOD_S = 1e-5
MAX_PERIOD_S = 10.0
MAX_DURATION_S = 86_400.0
Length = Annotated[PositiveFloat, Field(le=MAX_LENGTH_M)]
"""A width, gap, range, radius or distance [m] > 0."""
NonNegativeLength = Annotated[NonNegativeFloat, Field(le=MAX_LENGTH_M)]
# Built on PositiveFloat, so a value <= 0 is told "greater than 0" first, as everywhere else.
Resolution = Annotated[PositiveFloat, Field(ge=MIN_RESOLUTION_M, le=MAX_RESOLUTION_M)]
"""A cell size or a spacing [m]: how finely something is sampled."""
Speed = Annotated[PositiveFloat, Field(le=MAX_SPEED_MPS)]
TurnRate = Annotated[PositiveFloat, Field(le=MAX_TURN_RATE_RADPS)]
Acceleration = Annotated[PositiveFloat, Field(le=MAX_ACCELERATION)]
Rate = Annotated[PositiveFloat, Field(le=MAX_RATE_HZ)]
Period = Annotated[PositiveFloat, Field(ge=MIN_PERIOD_S, le=MAX_PERIOD_S)]
"""A control or physics step [s]."""
Duration = Annotated[PositiveFloat, Field(le=MAX_DURATION_S)]
NonNegativeDuration = Annotated[NonNegativeFloat, Field(le=MAX_DURATION_S)]


class Frozen(BaseModel):
    # A string right below a field is its description: docs/scenario-reference.md is made from
    # it (reference.py reads it from the source; not use_attribute_docstrings, which reads each
    # model's source at import, a fifth of a second of every command's start-up).
    model_config = ConfigDict(extra="forbid", frozen=True)


def sorted_pairs(options: object, names: str) -> object:
    """An options mapping as sorted (name, value) pairs, so the same options give the same run
    id whatever their order; pairs given as a list stay as they are (the model checks them)."""
    if isinstance(options, dict):
        return tuple(sorted(options.items()))
    if isinstance(options, (list, tuple)):
        return options
    raise ValueError(f"expected a mapping of {names} to values")
