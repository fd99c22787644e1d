"""The cell rule: a (dt, N) cell passes when at least CELL_PASS_RATE of its runs pass.

One rule for every verdict on a cell: the tables' (report.tables), compare's, and each probe of
the slowdown margin (analysis.margin).
"""

from __future__ import annotations

CELL_PASS_RATE = 0.5


def cell_verdict(passed: int, runs: int, pass_rate: float = CELL_PASS_RATE) -> str:
    """'PASS' when at least `pass_rate` of a cell's `runs` passed, else 'FAIL' (a cell of no runs fails)."""
    return "PASS" if runs > 0 and passed / runs >= pass_rate else "FAIL"
