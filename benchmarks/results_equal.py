"""Are two tables of the same sweep equal run for run, but for what timing decides?

For a change that moves run ids but should not move results (a MODEL_VERSION bump, a new id
scheme): `git show HEAD~1:results/table1/runs.csv > old.csv`, rerun the sweep, then

    python benchmarks/results_equal.py old.csv results/table1/runs.csv

Runs are paired by what they are (scenario, dt, N, target, seed and, on worlds, the world), not
by id. Every non-timing metric must be equal (NaN equals NaN); the timing metrics of the registry
are left out, and the verdict (`passed`, `fail_reasons`) is reported apart, since the real-time
rule reads a measured time. Exit 1 if anything else differs.
"""

from __future__ import annotations

import argparse
import sys

import numpy as np
import pandas as pd

from seater_bench.scenario.metric_registry import TIMING_METRICS

KEY = ["scenario", "dt_s", "horizon", "target_index", "target_x", "target_y", "target_theta", "seed"]
IDS = {"run_id", "case_id", "error"}
VERDICT = {"passed", "fail_reasons"}


def differences(old: pd.DataFrame, new: pd.DataFrame) -> tuple[list[str], list[str]]:
    """(lines for metrics that differ, lines for verdicts that differ), one per column."""
    key = [c for c in (*KEY, "world_generator", "world_index") if c in old.columns and c in new.columns]
    old, new = old.set_index(key).sort_index(), new.set_index(key).sort_index()
    if not old.index.equals(new.index):
        return [
            f"the runs differ: {len(old)} old, {len(new)} new, "
            f"{len(old.index.intersection(new.index))} common"
        ], []
    common = [c for c in old.columns if c in new.columns and c not in IDS and c not in TIMING_METRICS]
    metric_lines, verdict_lines = [], []
    for column in common:
        a, b = old[column], new[column]
        if pd.api.types.is_numeric_dtype(a) and pd.api.types.is_numeric_dtype(b):
            same = np.isclose(a.to_numpy(float), b.to_numpy(float), rtol=0.0, atol=0.0, equal_nan=True)
        else:
            same = (a.fillna("").astype(str) == b.fillna("").astype(str)).to_numpy()
        if not same.all():
            line = f"{column}: {int((~same).sum())} of {len(same)} runs differ"
            (verdict_lines if column in VERDICT else metric_lines).append(line)
    return metric_lines, verdict_lines


def main() -> int:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("old", help="runs.csv before")
    parser.add_argument("new", help="runs.csv after")
    args = parser.parse_args()
    old, new = pd.read_csv(args.old), pd.read_csv(args.new)
    metric_lines, verdict_lines = differences(old, new)
    added = sorted(set(new.columns) - set(old.columns))
    print(f"{args.new}: {len(new)} runs; new columns: {', '.join(added) or 'none'}")
    for line in metric_lines:
        print(f"  DIFFERS  {line}")
    for line in verdict_lines:
        print(f"  verdict  {line} (the real-time rule reads measured time)")
    if not metric_lines:
        print("  every non-timing metric equal run for run")
    return 1 if metric_lines else 0


if __name__ == "__main__":
    sys.exit(main())
