"""The slowdown margin of a cell (docs/delay.md#the-slowdown-margin): the largest s in [1, 64]
at which the (dt, N) cell still passes when every command waits s x its own solve time
(loop.compute_delay scaled), found by bisection in log s.

Each probe is a set of ordinary runs (the cell's specs with loop.slowdown = s), so a runner that
sweeps them into a results store (sweep_runner) caches every probe and reuses those already
run. Probe values are fixed by the bisection (s = sqrt(lo hi) to 4 significant digits from
[1, 64]), so a second margin over the same store runs nothing new. Bisection assumes a cell
that passes at s passes at every smaller s; under measured delays that holds up to timing noise.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

from ..errors import SeaterBenchError
from ..scenario.loop_schema import MAX_SLOWDOWN
from ..scenario.named_axes import variant_count
from ..scenario.schema import Scenario
from ..scenario.spec import RunSpec, iter_specs
from .cells import CellRule

if TYPE_CHECKING:
    from ..runs.executors import ExecutorFactory

# Stop when the bracket's high end is within 25 % of its low end: on 12 runs a cell, a measured
# margin reproduced a 25 % step on every day checked, a 10 % one not always
# (results/margin-validation.md).
DEFAULT_TOLERANCE = 0.25
# margin.csv written before its tolerance column was bisected with the default of then.
LEGACY_TOLERANCE = 0.1

# The runs of a probe -> whether each passed, by run id (a run that did not finish did not pass).
Runner = Callable[[list[RunSpec]], dict[str, bool]]


@dataclass(frozen=True)
class CellMargin:
    """margin: the largest probed s at which the cell passed (0.0: not even at s = 1); above:
    the smallest probed s at which it failed (inf: it passed at 64). The true margin is in
    [margin, above) when passing is monotone in s; tolerance: the bisection's."""

    dt_s: float
    horizon: int
    runs: int
    margin: float
    above: float
    probes: int
    tolerance: float = DEFAULT_TOLERANCE
    rule: CellRule = CellRule()

    @property
    def label(self) -> str:
        if self.margin == 0.0:
            return "<1x"
        return f">={MAX_SLOWDOWN:g}x" if math.isinf(self.above) else f"{self.margin:.3g}x"


def slowed(spec: RunSpec, slowdown: float) -> RunSpec:
    """The run with its commands delayed by slowdown x each solve (its other loop options kept)."""
    loop = spec.loop.model_copy(update={"compute_delay": "scaled", "delay_s": 0.0, "slowdown": slowdown})
    return spec.model_copy(update={"loop": loop})


def probe_value(low: float, high: float) -> float:
    """The next s between low and high: their geometric mean, to 4 significant digits."""
    middle = math.sqrt(low * high)
    return float(f"{middle:.4g}")


def cells_of(scenario: Scenario) -> dict[tuple[float, int], list[RunSpec]]:
    """The runs of each (dt, N) cell, with the loop's first combination of axes. A margin is of
    one controller and vehicle: a study of several named ones (named_axes.py) is refused."""
    if variant_count(scenario) > 1:
        raise SeaterBenchError(
            f"{scenario.name}: {variant_count(scenario)} (vehicle, controller) pairs of its named axes; "
            "a margin is of one: keep one name in grid.controller and grid.vehicle"
        )
    first = scenario.loop.first()
    cells: dict[tuple[float, int], list[RunSpec]] = {}
    for spec in iter_specs(scenario):
        if spec.loop == first:
            cells.setdefault((spec.dt_s, spec.horizon), []).append(spec)
    return cells


class _Bracket:
    def __init__(self, specs: Sequence[RunSpec]):
        self.specs, self.low, self.high, self.probes = list(specs), 0.0, math.inf, 0
        self.first: list[float] = [1.0, MAX_SLOWDOWN]

    def next_probe(self, tolerance: float) -> float | None:
        if self.first:
            return self.first[0]
        if self.low == 0.0 or math.isinf(self.high) or self.high <= self.low * (1.0 + tolerance):
            return None
        value = probe_value(self.low, self.high)
        return value if self.low < value < self.high else None

    def record(self, slowdown: float, passed: bool) -> None:
        self.probes += 1
        if self.first:
            self.first.pop(0)
            if slowdown == 1.0 and not passed:
                self.first = []  # fails on this computer: nothing to bisect
            elif slowdown == MAX_SLOWDOWN:
                self.first = []
        if passed:
            self.low = max(self.low, slowdown)
        else:
            self.high = min(self.high, slowdown)


def cell_margins(
    cells: dict[tuple[float, int], list[RunSpec]],
    runner: Runner,
    tolerance: float = DEFAULT_TOLERANCE,
    rule: CellRule = CellRule(),
    on_round: Callable[[int, int], None] | None = None,
) -> list[CellMargin]:
    """Bisect every cell's margin at once: each round runs one probe of every open cell through
    `runner` (so a parallel runner keeps its workers busy); on_round(round, runs) reports.
    A probe passes when `rule` passes the cell's runs at that s (default: the cell rule)."""
    brackets = {cell: _Bracket(specs) for cell, specs in cells.items()}
    round_number = 0
    while True:
        probes = {cell: s for cell, b in brackets.items() if (s := b.next_probe(tolerance)) is not None}
        if not probes:
            break
        batch = {cell: [slowed(spec, s) for spec in brackets[cell].specs] for cell, s in probes.items()}
        round_number += 1
        if on_round is not None:
            on_round(round_number, sum(len(specs) for specs in batch.values()))
        outcome = runner([spec for specs in batch.values() for spec in specs])
        for cell, specs in batch.items():
            passed = sum(bool(outcome.get(spec.run_id, False)) for spec in specs)
            brackets[cell].record(probes[cell], rule.passes(passed, len(specs)))
    return [
        CellMargin(dt, n, len(b.specs), b.low, b.high, b.probes, tolerance, rule)
        for (dt, n), b in sorted(brackets.items())
    ]


class SweepRunner:
    """A Runner that sweeps each probe into the results store `folder` (cached, resumable) on
    one pool kept for all probes (trial_runs.SweepEvaluator, as recommend's trials);
    `unfinished` counts the probe runs that did not finish (an error, a timeout): they count as
    failing, and margin reports them. close() ends the pool and writes the folder's runs.csv of
    every probe run."""

    def __init__(
        self, folder: str | Path, make_executor: ExecutorFactory | None = None, timeout_s: float | None = None
    ):
        from .trial_runs import SweepEvaluator

        self.evaluate = SweepEvaluator(folder, make_executor, timeout_s)
        self.unfinished = 0

    def __call__(self, specs: list[RunSpec]) -> dict[str, bool]:
        metrics = self.evaluate(specs)
        self.unfinished += sum(m is None for m in metrics)
        return {spec.run_id: bool(m is not None and m.get("passed")) for spec, m in zip(specs, metrics)}

    def close(self, terminate: bool = False) -> None:
        self.evaluate.close(terminate)


sweep_runner = SweepRunner


def margin_rows(margins: Iterable[CellMargin]) -> list[dict[str, object]]:
    """margin.csv's rows (docs/delay.md#the-slowdown-margin)."""
    return [
        {
            "dt_s": m.dt_s,
            "horizon": m.horizon,
            "runs": m.runs,
            "margin": m.margin,
            "failed_at": m.above,
            "probes": m.probes,
            "tolerance": m.tolerance,
            "label": m.label,
            "cell_rule": m.rule.label,
            "deterministic": False,  # measured solve times decide every probe
        }
        for m in margins
    ]


def check_points(m: CellMargin) -> tuple[float | None, float | None]:
    """Where to test a predicted margin on an emulated slower computer: (s that must still pass,
    s that must fail), each one bisection step (a factor 1 + tolerance) beyond the predicted
    bracket [margin, above), the first at least 1 (the second may pass 64: a run's slowdown goes
    to SLOWDOWN_LIMIT); None where the bracket's end is open (a cell failing at s = 1 has no s
    that must pass; one passing at 64 none that must fail). The prediction holds within one
    bisection step iff the emulated cell passes at the first and fails at the second: 2
    emulated probes per cell instead of a second bisection."""
    step = 1.0 + m.tolerance
    must_pass = None if m.margin == 0.0 else max(1.0, float(f"{m.margin / step:.4g}"))
    if m.margin == 0.0:
        must_fail: float | None = 1.0
    elif math.isinf(m.above):
        must_fail = None
    else:
        must_fail = float(f"{m.above * step:.4g}")
    return must_pass, must_fail
