"""Which runs a sweep computes, and in which batches: its specs streamed past the store's index
(a chunk at a time), the rest gathered in windows, longest first, and cut into batches."""

from __future__ import annotations

import itertools
from collections.abc import Callable, Iterable, Iterator
from typing import TYPE_CHECKING

import numpy as np

from ..scenario.spec import PlannedRun, RunSpec
from ..scenario.store_schema import KEEP_ALL, Retention
from .index import RUN_ID_BYTES, RunIndex
from .record import RunRecord
from .status import RunStatus
from .store import ResultStore

if TYPE_CHECKING:
    from .sweep import SweepReport


def cost_estimate(spec: RunSpec) -> float:
    """Rough relative cost of a run: steps x horizon x (1 + obstacles); longest go first."""
    return spec.max_steps * spec.horizon * (1 + len(spec.obstacles))


class RunOrder:
    """The run ids of a sweep in expansion order, 16 bytes each (runs.parquet's `order`)."""

    def __init__(self) -> None:
        self.ids = bytearray()

    def extend(self, ids: np.ndarray) -> None:
        self.ids += ids.tobytes()

    @property
    def count(self) -> int:
        return len(self.ids) // RUN_ID_BYTES

    def __iter__(self) -> Iterator[str]:
        data = bytes(self.ids)
        return (data[i : i + RUN_ID_BYTES].decode() for i in range(0, len(data), RUN_ID_BYTES))


# Specs read ahead of the workers: the longest of each window go first (a window, not the whole
# sweep, so that memory stays flat), and its batches are cut to BATCHES_PER_WORKER per worker.
WINDOW = 4096
BATCHES_PER_WORKER = 8
MAX_BATCH = 256


def pending(
    specs: Iterable[RunSpec | PlannedRun],
    store: ResultStore,
    force: bool,
    report: SweepReport,
    on_record: Callable[[RunRecord, bool], None] | None,
    order: RunOrder,
    code: dict,
    retention: Retention = KEEP_ALL,
) -> Iterator[list[RunSpec]]:
    """Windows of the specs without a finished result (longest first), settling the others.
    The specs are looked up in the index a chunk at a time (one vectorised search per chunk); a
    PlannedRun's spec is built only if it is to run. code: the code running now (computed_with):
    reused runs of other code are counted and warned of. retention: which trajectories the
    study keeps; a finished run whose trajectory it keeps but the store lacks is run again."""
    index, current = store.index(), code["code_hash"]
    window: list[RunSpec] = []
    iterator = iter(specs)
    while chunk := list(itertools.islice(iterator, WINDOW)):
        ids = np.array([item.run_id for item in chunk], dtype=f"S{RUN_ID_BYTES}")
        order.extend(ids)
        reused = np.zeros(len(chunk), dtype=bool)
        if not force and len(index):
            at = np.searchsorted(index.ids, ids).clip(max=len(index) - 1)
            reused = (index.ids[at] == ids) & index.finished[at]
            reused &= ~_trajectory_missing(chunk, at, reused, index, retention)
            report.reused += int(reused.sum())
            report.reused_from_other_code += int(np.sum(index.code_hash[at[reused]] != current))
        for item, done in zip(chunk, reused, strict=True):
            if not done:
                window.append(item.build() if isinstance(item, PlannedRun) else item)
            elif on_record:
                on_record(RunRecord(item.run_id, RunStatus.OK, {}), True)
        while len(window) >= WINDOW:
            yield sorted(window[:WINDOW], key=cost_estimate, reverse=True)
            window = window[WINDOW:]
    if window:
        yield sorted(window, key=cost_estimate, reverse=True)
    if report.reused_from_other_code:
        report.warnings.append(
            f"{report.reused_from_other_code} reused runs were computed by other code than this "
            f"(code hash {current}, commit {code['git_commit'] or 'unknown'}): "
            "rerun with --force to recompute them"
        )


def _trajectory_missing(
    chunk: list[RunSpec | PlannedRun],
    at: np.ndarray,
    reused: np.ndarray,
    index: RunIndex,
    retention: Retention,
) -> np.ndarray:
    """Which of a chunk's finished runs lack a trajectory that `retention` keeps (a sweep with a
    wider policy than the one that computed them): only their seeds, if the policy needs them,
    are read from a spec built here."""
    missing = reused & ~index.stored[at]
    if retention.policy == "none" or not missing.any():
        return np.zeros(len(chunk), dtype=bool)
    for position in np.flatnonzero(missing):
        item = chunk[position]
        seed = None
        if retention.needs_seed():
            seed = (item.build() if isinstance(item, PlannedRun) else item).seed
        passed = bool(index.passed[at[position]])
        missing[position] = retention.wants(item.run_id, seed, passed)
    return missing


def batch_plan(window: list[RunSpec], workers: int) -> list[list[RunSpec]]:
    """Cut a window of specs (longest first) into batches of about equal estimated cost,
    BATCHES_PER_WORKER per worker, each of at most MAX_BATCH runs: large enough that a task's
    overhead (a few milliseconds on Dask) stays small beside its runs, small enough that the
    workers finish together and a crash loses little."""
    costs = [cost_estimate(spec) for spec in window]
    target = sum(costs) / max(1, workers * BATCHES_PER_WORKER)
    plan: list[list[RunSpec]] = [[]]
    load = 0.0
    for spec, cost in zip(window, costs, strict=True):
        if plan[-1] and (load + cost > target * 1.0001 or len(plan[-1]) == MAX_BATCH):
            plan.append([])
            load = 0.0
        plan[-1].append(spec)
        load += cost
    return [batch for batch in plan if batch]
