"""Nav2's two stated assertions of its MPPI latency benchmark as rules on our results folders,
one group per plant (the runs' `actuator` column): `seater-bench check --rule`.

From the end of the swathsAndSCurves test of nav2_mppi_controller/benchmark/latency_benchmark.cpp
in ros-navigation/navigation2, commit 1458110e (docs/nav2-latency.md):

- `nav2-completes`: "With a delay model, every path is completed": in every plant group of the
  folder, every run reached its goal (Nav2: successes == runs of the delay_model configuration).
- `nav2-delay-model-halves-cte`: a delay model "tracks swaths far better": on each plant whose
  linear transport delay is at least 0.3 s and lag at least 0.2 s, every run of the folder (the
  delay model's) reached its goal and the mean of its runs' rms cross-track error is below half
  that of the same plant's runs in `against` (no delay model). Nav2 asserts it for its low
  acceleration configurations on the swath path; the folders say which runs it is applied to.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import pandas as pd

from ..errors import SeaterBenchError
from ..runs.runs_csv import load_results

COMPLETES, HALVES_CTE = "nav2-completes", "nav2-delay-model-halves-cte"
RULES = (COMPLETES, HALVES_CTE)
MIN_DELAY_S, MIN_TAU_S, CTE_RATIO = 0.3, 0.2, 0.5  # Nav2's thresholds


@dataclass(frozen=True)
class RuleOutcome:
    rule: str
    failures: list[str] = field(default_factory=list)  # one line per plant group that fails
    groups: int = 0  # plant groups the rule looked at

    @property
    def passed(self) -> bool:
        return not self.failures

    def summary(self) -> str:
        verdict = "PASS" if self.passed else "FAIL"
        return f"{self.rule}: {verdict} ({self.groups - len(self.failures)} of {self.groups} plants hold)"


def _plants(frame: pd.DataFrame, where: Path) -> pd.DataFrame:
    for column in ("actuator", "actuator_v_delay_s", "actuator_v_tau_s", "reached"):
        if column not in frame:
            raise SeaterBenchError(
                f"{where / 'runs.csv'}: no column {column} (expected the runs of a sweep with plant.actuator)"
            )
    frame = frame.copy()
    frame["reached"] = frame["reached"].map(lambda v: str(v).strip().lower() in ("true", "1", "1.0"))
    return frame


def completes(frame: pd.DataFrame, where: Path = Path(".")) -> RuleOutcome:
    """Every run of every plant reached its goal."""
    frame = _plants(frame, where)
    failures = [
        f"{plant}: {int(runs['reached'].sum())} of {len(runs)} runs reached the goal"
        for plant, runs in frame.groupby("actuator", sort=True)
        if not runs["reached"].all()
    ]
    return RuleOutcome(COMPLETES, failures, frame["actuator"].nunique())


def halves_cte(
    model: pd.DataFrame, against: pd.DataFrame, where: Path = Path("."), against_where: Path = Path(".")
) -> RuleOutcome:
    """On each plant with delay >= 0.3 s and lag >= 0.2 s: every model run reached, and the mean
    rms cross-track error of the model's runs < 0.5 x that of the `against` runs."""
    model, against = _plants(model, where), _plants(against, against_where)
    hard = model[(model["actuator_v_delay_s"] >= MIN_DELAY_S) & (model["actuator_v_tau_s"] >= MIN_TAU_S)]
    failures = []
    for plant, runs in hard.groupby("actuator", sort=True):
        others = against[against["actuator"] == plant]
        if others.empty:
            failures.append(f"{plant}: no runs of this plant to compare with")
            continue
        ours = float(runs["cross_track_error_rms_m"].mean())
        theirs = float(others["cross_track_error_rms_m"].mean())
        if not runs["reached"].all():
            failures.append(f"{plant}: {int(runs['reached'].sum())} of {len(runs)} runs reached the goal")
        elif not ours < CTE_RATIO * theirs:
            failures.append(
                f"{plant}: mean rms cross-track error {ours:.3f} m, not below 0.5 x {theirs:.3f} m"
            )
    return RuleOutcome(HALVES_CTE, failures, hard["actuator"].nunique())


def check_rule(rule: str, results: str | Path, against: str | Path | None = None) -> RuleOutcome:
    """One of RULES on the results folder (and, for HALVES_CTE, the folder to compare with)."""
    results = Path(results)
    if rule == COMPLETES:
        return completes(load_results(results), results)
    if rule == HALVES_CTE:
        if against is None:
            raise SeaterBenchError(f"rule {HALVES_CTE} needs --against: the results without a delay model")
        return halves_cte(load_results(results), load_results(against), results, Path(against))
    raise SeaterBenchError(f"rule {rule!r}: expected one of {', '.join(RULES)}")
