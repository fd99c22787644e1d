"""The scenario's `store:` section: what a sweep keeps of each run in its results folder.

It belongs to the study, not to a run: it is not part of any RunSpec (spec._STUDY_FIELDS), so
it never changes a run id. Metrics are always kept; `trajectories` says whose arrays are too.
"""

from __future__ import annotations

import hashlib
from typing import Annotated, Literal, Self

from pydantic import Field, Strict, model_validator

from .schema_base import Frozen, PlainNumber

TrajectoryPolicy = Literal["all", "failed", "sample", "none"]


class StoreSection(Frozen):
    """What a sweep keeps of each run (docs/results-store.md#what-a-sweep-keeps)."""

    trajectories: TrajectoryPolicy = "all"
    """Whose trajectories are kept: all; failed (runs that finished without passing); sample (a
    seeded share of the runs, or the first seeds of each cell); none. Metrics are always kept."""
    share: Annotated[float, PlainNumber, Field(gt=0, le=1, allow_inf_nan=False)] | None = None
    """With trajectories: sample: the share of runs kept, drawn from each run's id and `seed`."""
    first_seeds: Annotated[int, Strict(), Field(ge=1)] | None = None
    """With trajectories: sample: keep the runs of the first this many seeds of each cell."""
    seed: Annotated[int, Strict(), Field(ge=0)] = 0
    """With share: the seed of the draw (another seed keeps another share)."""

    @model_validator(mode="after")
    def _sample_needs_one_rule(self) -> Self:
        given = [name for name in ("share", "first_seeds") if getattr(self, name) is not None]
        if self.trajectories == "sample" and len(given) != 1:
            raise ValueError("trajectories: sample needs exactly one of share or first_seeds")
        if self.trajectories != "sample" and given:
            raise ValueError(f"{given[0]} is for trajectories: sample, not {self.trajectories}")
        return self

    def drawn(self, run_id: str) -> bool:
        """Whether a run is in the seeded share (a pure function of its id and `seed`)."""
        assert self.share is not None
        digest = hashlib.blake2b(f"{self.seed}:{run_id}".encode(), digest_size=8).digest()
        return int.from_bytes(digest, "big") < self.share * 2**64


class Retention:
    """The store section of one study, with its seeds resolved: which runs keep their arrays."""

    def __init__(self, section: StoreSection, seeds: list[int]):
        self.section = section
        first = section.first_seeds
        self.kept_seeds = frozenset(seeds[:first]) if first is not None else None

    @property
    def policy(self) -> str:
        return self.section.trajectories

    def needs_seed(self) -> bool:
        return self.kept_seeds is not None

    def wants(self, run_id: str, seed: int | None, passed: bool | None) -> bool:
        """Whether a finished run's trajectory is kept: `seed` is needed by first_seeds only,
        `passed` by failed only (None: not known, counted as not passed)."""
        policy = self.section.trajectories
        if policy == "all":
            return True
        if policy == "none":
            return False
        if policy == "failed":
            return not passed
        if self.kept_seeds is not None:
            return seed in self.kept_seeds
        return self.section.drawn(run_id)


KEEP_ALL = Retention(StoreSection(), [])
