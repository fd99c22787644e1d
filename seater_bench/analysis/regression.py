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
- timing is never compared with numbers from another machine: it enters through the verdict's
  real-time rule (max solve time < dt on thresholds.real_time_clock, measured in this job) and
  through solve_time_ratio, a run's p95 CPU solve time divided by a fixed reference NLP timed in
  the same worker (machine.worker_reference): a 2x slower controller doubles it, a 2x slower
  machine does not move it. One run's ratio varies by +-35 % between identical sweeps, so the
  ratio is compared per (dt, N) cell, on the median of the cell's matched runs (one row per
  cell, RegressionTolerances.solve_time_ratio; not compared where either side has no ratio);
- a run that is no longer 'ok' (error, crashed, timeout) is a regression.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd
import yaml
from pydantic import ValidationError

from ..errors import SeaterBenchError
from ..files import atomic_write, read_text
from ..runs.runs_csv import read_runs_csv, read_sweep_table
from ..runs.status import RunStatus
from ..runs.store import ResultStore
from ..scenario.metric_registry import EXACT_METRICS, GATED_METRICS
from ..scenario.schema import RegressionTolerances, Tolerance
from ..text import markdown_table

# Metric -> +1 if larger is better, -1 if smaller is better (compared within a tolerance).
DIRECTIONS = {metric.name: metric.direction for metric in GATED_METRICS if not metric.timing}
# Measured (solve_time_ratio), so compared only where both sides measured it (module docstring).
RATIOS = {metric.name: metric.direction for metric in GATED_METRICS if metric.timing}
EXACT = {name: +1 for name in EXACT_METRICS}  # booleans: True is better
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
    *RATIOS,
]

# Kept in a baseline where the sweep has it; compared only when check demands bit-identical runs.
IDENTITY = "command_hash"

REGRESSED, IMPROVED, UNCHANGED, NOT_COMPARABLE = "regressed", "improved", "unchanged", "not comparable"


@dataclass(frozen=True)
class BaselineComparison:
    rows: pd.DataFrame  # one row per run, then one per cell's timing ratio: run_id, cell, outcome, changes
    cells: int = 0  # how many of the rows (the last ones) are cells

    def count(self, outcome: str, rows: pd.DataFrame | None = None) -> int:
        rows = self.rows if rows is None else rows
        return int((rows["outcome"] == outcome).sum())

    @property
    def failed(self) -> bool:
        return self.count(REGRESSED) > 0 or self.count(NOT_COMPARABLE) > 0

    def summary(self) -> str:
        runs = self.rows.iloc[: len(self.rows) - self.cells]
        text = ", ".join(
            f"{self.count(o, runs)} {o}" for o in (REGRESSED, IMPROVED, UNCHANGED, NOT_COMPARABLE)
        )
        if self.cells:
            cells = self.rows.iloc[len(self.rows) - self.cells :]
            moved = ", ".join(f"{self.count(o, cells)} {o}" for o in (REGRESSED, IMPROVED, UNCHANGED))
            text += f"; solve-time ratio per cell: {moved}"
        return text


def baseline_frame(runs: pd.DataFrame) -> pd.DataFrame:
    """The columns of a sweep's runs.csv that a baseline keeps (no timings: they are per machine)."""
    return runs[[c for c in (*BASELINE_COLUMNS, IDENTITY) if c in runs]].copy()


class BaselineMismatch(SeaterBenchError):
    """The baseline file exists but lacks columns this version compares (an older format)."""


def checked_runs(frame: pd.DataFrame, path: Path) -> pd.DataFrame:
    """`frame` (a runs.csv or a baseline read from `path`) if the gate can compare it: one row
    per case_id, a known status in every row, numbers in the metric columns of ok rows. Raises
    SeaterBenchError naming the file, the row (1-based, header = row 1) and the column."""

    def row_of(index: int) -> int:
        return int(index) + 2  # the header is the file's first row

    for column in ("case_id", "run_id", "status"):
        if column not in frame:
            raise SeaterBenchError(
                f"{path}: no column {column} (expected the runs.csv of a sweep or a baseline)"
            )
    missing_id = frame["case_id"].isna()
    if missing_id.any():
        raise SeaterBenchError(f"{path}: row {row_of(frame.index[missing_id][0])}: case_id is empty")
    repeated = frame[frame["case_id"].duplicated(keep=False)]
    if not repeated.empty:
        rows = ", ".join(str(row_of(i)) for i in repeated.index[:5])
        raise SeaterBenchError(
            f"{path}: rows {rows}: case_id {repeated['case_id'].iloc[0]} appears more than once "
            "(expected one row per run)"
        )
    known = frame["status"].isin(tuple(RunStatus))
    if not known.all():
        index = frame.index[~known][0]
        raise SeaterBenchError(
            f"{path}: row {row_of(index)}: status {frame.loc[index, 'status']!r}; "
            f"expected one of {', '.join(RunStatus)}"
        )
    ok = frame[frame["status"] == RunStatus.OK]
    for column in [c for c in DIRECTIONS if c in frame]:
        numbers = pd.to_numeric(ok[column], errors="coerce")
        bad = numbers.isna() & ok[column].notna()
        if bad.any():
            index = ok.index[bad][0]
            raise SeaterBenchError(
                f"{path}: row {row_of(index)}: {column} is {ok.loc[index, column]!r}; expected a number"
            )
    frame = frame.copy()
    for column in [c for c in DIRECTIONS if c in frame]:
        frame[column] = pd.to_numeric(frame[column], errors="coerce")
    return frame


def load_baseline(path: Path) -> pd.DataFrame:
    baseline = read_runs_csv(path, "baseline", kind="baseline")
    missing = [c for c in BASELINE_COLUMNS if c not in baseline]
    if missing:
        raise BaselineMismatch(f"{path}: not a baseline of this version (no column {', '.join(missing)})")
    return checked_runs(baseline, path)


def load_tolerances(store: ResultStore, override: Path) -> RegressionTolerances:
    """The scenario's `regression` tolerances as recorded in the sweep's manifest, overridden per
    metric by the YAML file `override` (e.g. ci.tolerances.yaml beside the baseline) if it exists.

    A manifest or override that cannot be read, or is not a mapping of metric -> tolerance, is
    SeaterBenchError (exit 2): the gate never falls back to the defaults in its place."""
    manifest_path = store.folder / "manifest.json"
    recorded = store.manifest().get("config", {}).get("regression", {})
    values, source = dict(recorded), {key: manifest_path for key in recorded}
    if override.exists() or override.is_symlink():
        try:
            overrides = yaml.safe_load(read_text(override, "tolerance file"))
        except yaml.YAMLError as exc:
            mark = getattr(exc, "problem_mark", None)
            line = f":{mark.line + 1}" if mark is not None else ""
            problem = getattr(exc, "problem", None) or type(exc).__name__
            raise SeaterBenchError(f"{override}{line}: not valid YAML ({problem})") from None
        except RecursionError:
            raise SeaterBenchError(f"{override}: nested too deeply; expected metric: tolerance") from None
        if overrides is not None and not isinstance(overrides, dict):
            raise SeaterBenchError(
                f"{override}: a YAML {type(overrides).__name__}; expected a mapping of metric: "
                "{abs: ..., rel: ...}"
            )
        for key in overrides or {}:
            if not isinstance(key, str):
                raise SeaterBenchError(f"{override}: key {key!r} is not a metric name")
        values.update(overrides or {})
        source.update({key: override for key in overrides or {}})
    try:
        return RegressionTolerances.model_validate(values)
    except ValidationError as exc:
        error = exc.errors()[0]
        where = ".".join(str(p) for p in error["loc"])
        origin = source.get(str(error["loc"][0]) if error["loc"] else "", override)
        prefix = "config.regression." if origin == manifest_path else ""
        raise SeaterBenchError(f"{origin}: {prefix}{where}: {error['msg']}") from None


def _moved(current: float, baseline: float, tolerance: Tolerance) -> bool:
    if pd.isna(current) and pd.isna(baseline):
        return False
    if pd.isna(current) or pd.isna(baseline):
        return True
    if math.isinf(current) or math.isinf(baseline):
        return current != baseline
    return abs(current - baseline) > tolerance.abs + tolerance.rel * abs(baseline)


def _cells(frame: pd.DataFrame) -> list[str]:
    """Each run's cell: dt, N, target and seed."""
    columns = (frame[c].tolist() for c in ("dt_s", "horizon", "target_index", "seed"))
    return [f"dt {dt:g} N {int(n)} target {int(t)} seed {int(s)}" for dt, n, t, s in zip(*columns)]


def _reasons(text: object) -> set[str]:
    return {r for r in str(text if not pd.isna(text) else "").split(";") if r}


def _as_bool(value: object) -> bool:
    return str(value).strip().lower() in ("true", "1", "1.0")


def compare_run(
    current: pd.Series, baseline: pd.Series, tolerances: RegressionTolerances
) -> tuple[str, list[str]]:
    """Outcome of one run against its baseline and the list of what moved."""
    if current["status"] != RunStatus.OK:
        if baseline["status"] == RunStatus.OK:
            return REGRESSED, [f"status ok -> {current['status']}"]
        return UNCHANGED, []
    if baseline["status"] != RunStatus.OK:
        return IMPROVED, [f"status {baseline['status']} -> ok"]
    worse: list[str] = []
    better: list[str] = []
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


def compare_speed(
    current: pd.DataFrame, baseline: pd.DataFrame, tolerances: RegressionTolerances
) -> list[tuple[str, str, str, str]]:
    """One row (run, cell, outcome, changes) per (dt, N) cell and timing ratio: the median of the
    ratio over the cell's runs that both sides measured, current against baseline."""
    matched = current.merge(baseline, on="case_id", suffixes=("", "_baseline"))
    rows = []
    for metric, direction in RATIOS.items():
        if metric not in matched or f"{metric}_baseline" not in matched:
            continue
        now = pd.to_numeric(matched[metric], errors="coerce")
        then = pd.to_numeric(matched[f"{metric}_baseline"], errors="coerce")
        measured = matched[np.isfinite(now) & np.isfinite(then)].assign(now=now, then=then)
        for (dt, horizon), cell in measured.groupby(["dt_s", "horizon"], sort=True):
            median_now, median_then = float(cell["now"].median()), float(cell["then"].median())
            moved = _moved(median_now, median_then, getattr(tolerances, metric))
            better = (median_now - median_then) * direction > 0
            outcome = UNCHANGED if not moved else IMPROVED if better else REGRESSED
            rows.append(
                (
                    f"median of {len(cell)}",
                    f"dt {dt:g} N {int(horizon)}",
                    outcome,
                    f"{metric} {median_then:.3g} -> {median_now:.3g}",
                )
            )
    return rows


def _moved_columns(now: pd.Series, then: pd.Series, tolerance: Tolerance) -> np.ndarray:
    """_moved over whole columns (the same rule, NaN and infinity included)."""
    a, b = (
        pd.to_numeric(now, errors="coerce").to_numpy(float),
        pd.to_numeric(then, errors="coerce").to_numpy(float),
    )
    with np.errstate(invalid="ignore"):
        finite = np.isfinite(a) & np.isfinite(b)
        moved = np.where(finite, np.abs(a - b) > tolerance.abs + tolerance.rel * np.abs(b), a != b)
    return moved & ~(np.isnan(a) & np.isnan(b))


def _maybe_moved(now: pd.DataFrame, then: pd.DataFrame, tolerances: RegressionTolerances) -> np.ndarray:
    """Rows of two aligned tables that compare_run may find moved: any difference in status, run
    id, failure reasons, an exact metric, or a gated metric beyond its tolerance. The others are
    unchanged without looking at them one by one (a 10^5-run sweep has mostly those)."""
    maybe = (now["status"].to_numpy() != then["status"].to_numpy()) | (
        now["run_id"].to_numpy() != then["run_id"].to_numpy()
    )
    # object first: an all-empty column is float64 (NaN), which a string fill value would not suit
    reasons = [side["fail_reasons"].astype(object).fillna("").astype(str) for side in (now, then)]
    maybe |= reasons[0].to_numpy() != reasons[1].to_numpy()
    for metric in EXACT:
        maybe |= now[metric].map(_as_bool).to_numpy() != then[metric].map(_as_bool).to_numpy()
    for metric in DIRECTIONS:
        maybe |= _moved_columns(now[metric], then[metric], getattr(tolerances, metric))
    return maybe


def not_identical(current: pd.DataFrame, baseline: pd.DataFrame) -> dict[str, str]:
    """case_id -> what changed, for each matched run whose command_hash differs (its commands
    are not bit-identical to the baseline's); an ok run without a hash counts as changed."""
    matched = current.merge(baseline, on="case_id", suffixes=("", "_baseline"))
    now = matched[IDENTITY].astype(object).fillna("").astype(str)
    then = matched[f"{IDENTITY}_baseline"].astype(object).fillna("").astype(str)
    differs = (now != then) | (now == "")
    return {
        case: f"{IDENTITY} {old or '(none)'} -> {new or '(none)'}: not bit-identical"
        for case, new, old in zip(matched["case_id"][differs], now[differs], then[differs])
    }


def compare_with_baseline(
    current: pd.DataFrame,
    baseline: pd.DataFrame,
    tolerances: RegressionTolerances,
    identical: bool = False,
) -> BaselineComparison:
    """Every run of either table: matched runs compared, unmatched ones not comparable. With
    `identical`, a matched run whose command_hash differs from its baseline's is a regression."""
    now = current.set_index("case_id", drop=False)
    then = baseline.set_index("case_id", drop=False)
    matched = now.index.isin(then.index)
    current_rows = pd.DataFrame(
        {"run_id": now["run_id"].to_numpy(), "cell": _cells(now), "outcome": NOT_COMPARABLE},
    )
    current_rows["changes"] = "not in the baseline (new or changed task)"
    pairs = now[matched], then.loc[now.index[matched]]
    maybe = _maybe_moved(*pairs, tolerances) if matched.any() else np.zeros(0, dtype=bool)
    positions = np.flatnonzero(matched)
    current_rows.loc[positions[~maybe], ["outcome", "changes"]] = (UNCHANGED, "")
    for position, row, old in zip(
        positions[maybe], pairs[0][maybe].itertuples(index=False), pairs[1][maybe].itertuples(index=False)
    ):
        outcome, changes = compare_run(pd.Series(row._asdict()), pd.Series(old._asdict()), tolerances)
        if old.run_id != row.run_id:
            changes.append("controller changed")
        current_rows.loc[position, ["outcome", "changes"]] = (outcome, "; ".join(changes))
    if identical:
        for case, change in not_identical(current, baseline).items():
            position = int(np.flatnonzero(now.index == case)[0])
            before = current_rows.loc[position, "changes"]
            current_rows.loc[position, ["outcome", "changes"]] = (
                REGRESSED,
                f"{before}; {change}" if before else change,
            )
    gone = then[~then.index.isin(now.index)]
    rows = list(current_rows.itertuples(index=False, name=None)) + [
        (run_id, cell, NOT_COMPARABLE, "in the baseline but not in these results")
        for run_id, cell in zip(gone["run_id"], _cells(gone))
    ]
    speed = compare_speed(current, baseline, tolerances)
    frame = pd.DataFrame(rows + speed, columns=["run_id", "cell", "outcome", "changes"])
    return BaselineComparison(frame, cells=len(speed))


def to_markdown(comparison: BaselineComparison, title: str) -> str:
    lines = [f"## {title}", "", f"**{'FAIL' if comparison.failed else 'PASS'}**: {comparison.summary()}.", ""]
    changed = comparison.rows[comparison.rows["outcome"] != UNCHANGED]
    if not changed.empty:
        body = [(r.outcome, f"`{r.run_id}`", r.cell, r.changes or "—") for r in changed.itertuples()]
        lines += markdown_table(("outcome", "run", "cell", "what moved"), body)
        lines.append("")
    return "\n".join(lines)


@dataclass(frozen=True)
class CheckOutcome:
    """What `check` found: the comparison (None when there was no baseline to compare with, or
    one of an older format being replaced) and, with update, how many runs the baseline got."""

    comparison: BaselineComparison | None
    baseline_written: int | None = None
    replaced_old_format: str = ""

    @property
    def failed(self) -> bool:
        """A regression or a run that is not comparable (never after an update)."""
        return self.baseline_written is None and self.comparison is not None and self.comparison.failed


def check(
    results: str | Path, baseline: str | Path, *, update: bool = False, identical: bool = False
) -> CheckOutcome:
    """The regression gate: the sweep in `results` against the baseline CSV `baseline`.

    Tolerances are the scenario's (from the manifest), overridden by `<baseline>.tolerances.yaml`
    if present. update=True writes the baseline from these results (after comparing with the old
    one if it is readable). identical=True also demands bit-identical commands, run by run (equal
    command_hash). Raises SeaterBenchError for a missing or malformed input."""
    results, baseline = Path(results), Path(baseline)
    store = ResultStore(results, create=False)
    current = baseline_frame(checked_runs(read_sweep_table(results), results / "runs.csv"))
    tolerances = load_tolerances(store, baseline.with_suffix(".tolerances.yaml"))
    old, replaced = None, ""
    if baseline.exists():
        try:
            old = load_baseline(baseline)
        except BaselineMismatch as exc:
            if not update:
                raise SeaterBenchError(f"{exc}; rewrite it with --update-baseline") from None
            replaced = str(exc)
    elif not update:
        raise SeaterBenchError(f"{baseline}: no baseline here (create one with --update-baseline)")
    if identical and old is not None:
        for table, where in ((current, results / "runs.csv"), (old, baseline)):
            if IDENTITY not in table:
                raise SeaterBenchError(
                    f"{where}: no column {IDENTITY} (identical needs the hash of every run's commands; "
                    "rerun the sweep, or rewrite the baseline with --update-baseline)"
                )
    comparison = compare_with_baseline(current, old, tolerances, identical) if old is not None else None
    if not update:
        return CheckOutcome(comparison)
    try:
        baseline.parent.mkdir(parents=True, exist_ok=True)
        atomic_write(baseline, lambda f: current.to_csv(f, index=False))
    except OSError as exc:
        raise SeaterBenchError(f"{baseline}: cannot write baseline: {exc.strerror}") from None
    return CheckOutcome(comparison, len(current), replaced)
