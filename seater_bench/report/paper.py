"""The paper's Tables 1-4 as data (CSV files shipped in the package), and their verdicts.

The paper marks failing cells in grey, which its text does not reproduce; we derive each cell's
verdict from its own numbers under its stated thresholds instead: position error <= 0.4 m,
rotation error <= 0.4 rad, max iteration time < dt, and total iteration time < 10 s (the loop's
time limit: a cell at or above it ran out of time).
"""

from __future__ import annotations

from importlib import resources

import pandas as pd

PAPER_TIME_LIMIT_S = 10.0
PAPER_THRESHOLDS = {"position_error_m": 0.4, "rotation_error_rad": 0.4}


def paper_table(number: int) -> pd.DataFrame:
    """Paper table 1-4 as printed (Tables 3 and 4 include their 'average' row)."""
    if number not in (1, 2, 3, 4):
        raise ValueError(f"the paper has tables 1 to 4, not {number}")
    with resources.files(__package__).joinpath(f"paper_data/table{number}.csv").open() as handle:
        return pd.read_csv(handle)


def paper_fail_reasons(row: pd.Series) -> list[str]:
    """Thresholds a row of Table 1 or 2 fails, judged from the paper's own numbers."""
    reasons = []
    if row["position_error_m"] > PAPER_THRESHOLDS["position_error_m"]:
        reasons.append("position")
    if row["rotation_error_rad"] > PAPER_THRESHOLDS["rotation_error_rad"]:
        reasons.append("rotation")
    if not row["max_time_s"] < row["dt_s"]:
        reasons.append("real_time")
    if row["total_time_s"] >= PAPER_TIME_LIMIT_S:
        reasons.append("not_reached")
    return reasons


def paper_cells(number: int) -> pd.DataFrame:
    """Table 1 or 2 with a `verdict` (PASS/FAIL) and `fail_reasons` column per cell."""
    if number not in (1, 2):
        raise ValueError("cell verdicts exist for the paper's dt x N tables (1 and 2) only")
    table = paper_table(number)
    reasons = table.apply(paper_fail_reasons, axis=1)
    table["fail_reasons"] = reasons.map(";".join)
    table["verdict"] = reasons.map(lambda r: "FAIL" if r else "PASS")
    return table
