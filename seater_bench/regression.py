"""The metrics regression gate: a finished sweep against a committed baseline, run by run.

Runs are matched by case_id, a hash of the run's task: everything in its spec but the controller
(dt, N, start, target, obstacles, vehicle, noise, seed, stop rule, thresholds, model version).
So a changed controller, solver option or dependency is compared metric by metric, while a run
whose task changed has no match: it and the baseline run it replaced are "not comparable", which
fails the gate like a regression (never a silent pass) until the baseline is updated on purpose.

Per matched run:
- deterministic metrics (RegressionTolerances fields) move if |current - baseline| exceeds
  abs + rel * |baseline|; a move in the worse direction is a regression, in the better one an
  improvement;
- `reached` and the verdict `passed` are compared exactly; pass -> fail is always a regression;
- timing is never compared with numbers from another machine: it enters only through the
  verdict's real-time rule (max solve time < dt, measured in this job);
- a run that is no longer 'ok' (error, crashed, timeout) is a regression.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path

import pandas as pd
import yaml
from pydantic import ValidationError

from .errors import SeaterBenchError
from .schema import RegressionTolerances

# Metric -> +1 if larger is better, -1 if smaller is better.
DIRECTIONS = {
    "position_error_m": -1,
    "rotation_error_rad": -1,
    "min_clearance_m": +1,
    "min_obstacle_distance_m": +1,
    "steps": -1,
    "solver_failures": -1,
}
EXACT = {"reached": +1, "passed": +1}  # booleans: True is better
BASELINE_COLUMNS = [
    "case_id",
    "run_id",
    "scenario",
    "dt_s",
    "horizon",
    "target_index",
    "seed",
    "status",
    "fail_reasons",
    *EXACT,
    *DIRECTIONS,
]

REGRESSED, IMPROVED, UNCHANGED, NOT_COMPARABLE = "regressed", "improved", "unchanged", "not comparable"


@dataclass(frozen=True)
class Comparison:
    rows: pd.DataFrame  # one row per run: run_id, cell, outcome, changes

    def count(self, outcome: str) -> int:
        return int((self.rows["outcome"] == outcome).sum())

    @property
    def failed(self) -> bool:
        return self.count(REGRESSED) > 0 or self.count(NOT_COMPARABLE) > 0

    def summary(self) -> str:
        return ", ".join(f"{self.count(o)} {o}" for o in (REGRESSED, IMPROVED, UNCHANGED, NOT_COMPARABLE))


def baseline_frame(runs: pd.DataFrame) -> pd.DataFrame:
    """The columns of a sweep's runs.csv that a baseline keeps (no timings: they are per machine)."""
    return runs[[c for c in BASELINE_COLUMNS if c in runs]].copy()


class BaselineMismatch(SeaterBenchError):
    """The baseline file exists but lacks columns this version compares (an older format)."""


def load_baseline(path: Path) -> pd.DataFrame:
    try:
        baseline = pd.read_csv(path)
    except (OSError, ValueError) as exc:
        raise SeaterBenchError(f"{path}: cannot read baseline: {exc}") from None
    missing = [c for c in BASELINE_COLUMNS if c not in baseline]
    if missing:
        raise BaselineMismatch(f"{path}: not a baseline of this version (no column {', '.join(missing)})")
    return baseline


def load_tolerances(manifest: Path, override: Path) -> RegressionTolerances:
    """The scenario's `regression` tolerances as recorded in the sweep's manifest, overridden per
    metric by the YAML file `override` (e.g. ci.tolerances.yaml beside the baseline) if it exists."""
    try:
        values = dict(json.loads(manifest.read_text()).get("config", {}).get("regression", {}))
    except (OSError, ValueError):
        values = {}
    if override.exists():
        try:
            values.update(yaml.safe_load(override.read_text()) or {})
        except yaml.YAMLError as exc:
            raise SeaterBenchError(f"{override}: not valid YAML: {exc}") from None
    try:
        return RegressionTolerances.model_validate(values)
    except ValidationError as exc:
        error = exc.errors()[0]
        where = ".".join(str(p) for p in error["loc"])
        raise SeaterBenchError(f"{override}: {where}: {error['msg']}") from None


def _moved(current: float, baseline: float, tolerance) -> bool:
    if pd.isna(current) and pd.isna(baseline):
        return False
    if pd.isna(current) or pd.isna(baseline):
        return True
    if math.isinf(current) or math.isinf(baseline):
        return current != baseline
    return abs(current - baseline) > tolerance.abs + tolerance.rel * abs(baseline)


def _cell(row) -> str:
    dt, horizon, target, seed = row["dt_s"], int(row["horizon"]), int(row["target_index"]), int(row["seed"])
    return f"dt {dt:g} N {horizon} target {target} seed {seed}"


def _reasons(text) -> set[str]:
    return {r for r in str(text if not pd.isna(text) else "").split(";") if r}


def _as_bool(value) -> bool:
    return str(value).strip().lower() in ("true", "1", "1.0")


def compare_run(current, baseline, tolerances: RegressionTolerances) -> tuple[str, list[str]]:
    """Outcome of one run against its baseline and the list of what moved."""
    if current["status"] != "ok":
        if baseline["status"] == "ok":
            return REGRESSED, [f"status ok -> {current['status']}"]
        return UNCHANGED, []
    if baseline["status"] != "ok":
        return IMPROVED, [f"status {baseline['status']} -> ok"]
    worse, better = [], []
    for metric, direction in DIRECTIONS.items():
        now, then = float(current[metric]), float(baseline[metric])
        if _moved(now, then, getattr(tolerances, metric)):
            (better if (now - then) * direction > 0 else worse).append(f"{metric} {then:.6g} -> {now:.6g}")
    for metric in EXACT:
        now, then = _as_bool(current[metric]), _as_bool(baseline[metric])
        if now != then:
            (better if now else worse).append(f"{metric} {then} -> {now}")
    new_reasons = _reasons(current["fail_reasons"]) - _reasons(baseline["fail_reasons"])
    if new_reasons:
        worse.append("newly fails " + ", ".join(sorted(new_reasons)))
    if worse:
        return REGRESSED, worse + better
    return (IMPROVED, better) if better else (UNCHANGED, [])


def compare(current: pd.DataFrame, baseline: pd.DataFrame, tolerances: RegressionTolerances) -> Comparison:
    """Every run of either table: matched runs compared, unmatched ones not comparable."""
    now = current.set_index("case_id", drop=False)
    then = baseline.set_index("case_id", drop=False)
    rows = []
    for case_id, row in now.iterrows():
        if case_id not in then.index:
            rows.append(
                (row["run_id"], _cell(row), NOT_COMPARABLE, "not in the baseline (new or changed task)")
            )
            continue
        outcome, changes = compare_run(row, then.loc[case_id], tolerances)
        if then.loc[case_id, "run_id"] != row["run_id"]:
            changes.append("controller changed")
        rows.append((row["run_id"], _cell(row), outcome, "; ".join(changes)))
    for case_id, row in then.iterrows():
        if case_id not in now.index:
            rows.append(
                (row["run_id"], _cell(row), NOT_COMPARABLE, "in the baseline but not in these results")
            )
    return Comparison(pd.DataFrame(rows, columns=["run_id", "cell", "outcome", "changes"]))


def to_markdown(comparison: Comparison, title: str) -> str:
    lines = [f"## {title}", "", f"**{'FAIL' if comparison.failed else 'PASS'}**: {comparison.summary()}.", ""]
    changed = comparison.rows[comparison.rows["outcome"] != UNCHANGED]
    if not changed.empty:
        lines += ["| outcome | run | cell | what moved |", "|---|---|---|---|"]
        lines += [
            f"| {r.outcome} | `{r.run_id}` | {r.cell} | {r.changes or '—'} |" for r in changed.itertuples()
        ]
        lines.append("")
    return "\n".join(lines)
