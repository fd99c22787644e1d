"""The scenario's `search:` section: what `seater-bench recommend` may vary (each axis a choice
list or a range), the pass-rate constraint, what to minimise and the search's budget
(docs/recommend.md). Only validated here; analysis/search_space.py turns it into candidates."""

from __future__ import annotations

from typing import Annotated, Any, Literal, Self

from pydantic import Field, Strict, ValidationInfo, field_validator, model_validator

from .schema_base import (
    MAX_LENGTH_M,
    MAX_PERIOD_S,
    MIN_PERIOD_S,
    FiniteFloat,
    Frozen,
    NonNegativeFloat,
    NonNegativeLength,
    Period,
    PositiveFloat,
)

# Metrics `minimise` may name: each a per-run number that is better when smaller.
OBJECTIVES = (
    "position_error_m",
    "rotation_error_rad",
    "time_to_goal_s",
    "solve_time_max_s",
    "solve_cpu_time_max_s",
    "solve_cpu_time_p95_s",
    "real_time_max_s",
    "solve_time_ratio",
)
# A study tells Optuna at most this many trials (each at least one run): a typo of 10^9 is refused.
MAX_TRIALS = 10_000
# A setting gets at most this many seeds (its seed list is built: a typo of 10^9 is refused).
MAX_SEEDS = 10_000
Objective = Literal[OBJECTIVES]  # type: ignore[valid-type]
AXES = ("dt_s", "horizon", "Q", "R", "safety_margin_m", "controller")


class FloatRange(Frozen):
    """A range of a real axis: `step` makes it a grid low, low + step, ..., <= high; `log`
    samples it on a log scale (no step then)."""

    low: FiniteFloat
    high: FiniteFloat
    step: PositiveFloat | None = None
    log: bool = False

    @model_validator(mode="after")
    def _ordered(self) -> Self:
        if self.low > self.high:
            raise ValueError(f"low {self.low} is above high {self.high}")
        if self.log and (self.step is not None or self.low <= 0):
            raise ValueError("log needs low > 0 and no step")
        return self


class IntRange(Frozen):
    """A range of horizons low, low + step, ..., <= high."""

    low: Annotated[int, Strict(), Field(ge=1, le=500)]
    high: Annotated[int, Strict(), Field(ge=1, le=500)]
    step: Annotated[int, Strict(), Field(ge=1)] = 1

    @model_validator(mode="after")
    def _ordered(self) -> Self:
        if self.low > self.high:
            raise ValueError(f"low {self.low} is above high {self.high}")
        return self


def _unique(values: list) -> list:
    if len({repr(v) for v in values}) != len(values):
        raise ValueError("the choices repeat a value")
    return values


class Search(Frozen):
    """What `seater-bench recommend` searches over and for (docs/recommend.md). Each axis is a
    list of choices or a range; an axis left out keeps the scenario's value."""

    dt_s: Annotated[list[Period], Field(min_length=1)] | FloatRange | None = None
    """Sampling times [s] to try: a list, or a range {low, high, step, log}."""
    horizon: (
        Annotated[list[Annotated[int, Strict(), Field(ge=1, le=500)]], Field(min_length=1)] | IntRange | None
    ) = None
    """Horizons N to try: a list, or a range {low, high, step}."""
    Q: (
        Annotated[list[tuple[NonNegativeFloat, NonNegativeFloat, NonNegativeFloat]], Field(min_length=1)]
        | None
    ) = None
    """State weights to try, each [q_x, q_y, q_theta]."""
    R: Annotated[list[tuple[NonNegativeFloat, NonNegativeFloat]], Field(min_length=1)] | None = None
    """Input weights to try, each [r_v, r_omega]."""
    safety_margin_m: Annotated[list[NonNegativeLength], Field(min_length=1)] | FloatRange | None = None
    """Safety margins [m] to try: a list, or a range."""
    controller: Annotated[list[dict[str, Any]], Field(min_length=1)] | None = None
    """Controller variants to try, each a partial `controller` section laid over the scenario's."""
    min_pass_rate: Annotated[float, Field(gt=0, le=1)] = 0.95
    """The constraint: a setting is accepted once the lower 95 % Wilson bound of its pass rate
    reaches this, rejected once the upper bound is below it."""
    real_time: bool = True
    """Count a run that missed the real-time rule (thresholds.max_solve_fraction_of_dt) as failed."""
    minimise: Annotated[list[Objective], Field(min_length=1, max_length=4)] = [
        "position_error_m",
        "time_to_goal_s",
    ]
    """Per-run metrics whose mean over a setting's runs is minimised (a Pareto front of them)."""
    min_seeds: Annotated[int, Strict(), Field(ge=1, le=MAX_SEEDS)] = 1
    """Seeds a new setting gets; only a setting on the estimated front gets more."""
    max_seeds: Annotated[int, Strict(), Field(ge=1, le=MAX_SEEDS)] | None = None
    """The most seeds a setting gets (each over all targets); default: the scenario's seed count."""
    trials: Annotated[int, Strict(), Field(ge=1, le=MAX_TRIALS)] = 40
    """Settings the optimiser proposes at most (a repeat of a tried one costs no run)."""
    max_runs: Annotated[int, Strict(), Field(ge=1)] | None = None
    """Stop before a trial would take the study past this many runs; default: no limit."""
    explore_share: Annotated[float, Field(gt=0, le=1)] = 0.4
    """Share of max_runs spent trying new settings (min_seeds each); the rest gives the
    settings on the estimated front their remaining seeds."""
    sampler: Literal["tpe", "nsga2"] = "tpe"
    """Optuna's multi-objective sampler."""
    sampler_seed: Annotated[int, Strict(), Field(ge=0)] = 0
    """Seed of the sampler: the same study proposes the same settings."""

    @field_validator("dt_s", "horizon", "Q", "R", "safety_margin_m")
    @classmethod
    def _distinct(cls, value: object) -> object:
        return _unique(value) if isinstance(value, list) else value

    @field_validator("controller")
    @classmethod
    def _distinct_variants(cls, variants: list[dict[str, Any]] | None) -> list[dict[str, Any]] | None:
        # Each variant's keys and values are checked laid over the scenario's controller
        # (analysis.search_space.check_variants): a partial section is not valid on its own.
        return _unique(variants) if variants else variants

    @field_validator("dt_s", "safety_margin_m")
    @classmethod
    def _range_in_bounds(cls, value: object, info: ValidationInfo) -> object:
        # A list's items are checked by their type; a range's ends here, within the same bounds.
        if isinstance(value, FloatRange):
            if info.field_name == "dt_s" and value.low <= 0:
                raise ValueError(f"a sampling time range needs low > 0, got {value.low}")
            if value.low < 0:
                raise ValueError(f"a safety margin range needs low >= 0, got {value.low}")
            bounds = (MIN_PERIOD_S, MAX_PERIOD_S) if info.field_name == "dt_s" else (0.0, MAX_LENGTH_M)
            if value.low < bounds[0] or value.high > bounds[1]:
                raise ValueError(f"expected a range within [{bounds[0]:g}, {bounds[1]:g}]")
        return value

    @model_validator(mode="after")
    def _some_axis(self) -> Self:
        if all(getattr(self, axis) is None for axis in AXES):
            raise ValueError(f"the search space is empty: give at least one of {', '.join(AXES)}")
        if self.max_seeds is not None and self.min_seeds > self.max_seeds:
            raise ValueError(f"min_seeds {self.min_seeds} is above max_seeds {self.max_seeds}")
        return self


_OPTIONS = {
    "min_pass_rate": "--min-pass-rate",
    "trials": "--trials",
    "max_runs": "--max-runs",
    "minimise": "--minimise",
}


def with_overrides(search: Search, overrides: dict[str, Any]) -> Search:
    """The section with command-line values (None: not given) in place of its own, validated."""
    from pydantic import ValidationError

    from ..errors import SeaterBenchError

    given = {key: value for key, value in overrides.items() if value is not None}
    try:
        return Search.model_validate({**search.model_dump(), **given})
    except ValidationError as exc:
        error = exc.errors()[0]
        key = str(error["loc"][0]) if error["loc"] else ""
        where = _OPTIONS.get(key, f"search.{key}")
        raise SeaterBenchError(f"{where}: {error['msg']}, got {error.get('input')!r}") from None
