"""The cell rule: a (dt, N) cell passes when at least CELL_PASS_RATE of its runs pass.

One rule for every verdict on a cell: the tables' (report.tables), compare's, and each probe of
the slowdown margin (analysis.margin). The margin can instead ask for a pass rate P on the lower
95 % Wilson bound (`CellRule(wilson_min=P)`, `margin --pass-rate P`): a cell of few runs then
needs more of them to pass, since its bound is wide.
"""

from __future__ import annotations

from dataclasses import dataclass

from .stats import wilson_interval

CELL_PASS_RATE = 0.5


def cell_verdict(passed: int, runs: int, pass_rate: float = CELL_PASS_RATE) -> str:
    """'PASS' when at least `pass_rate` of a cell's `runs` passed, else 'FAIL' (a cell of no runs fails)."""
    return "PASS" if runs > 0 and passed / runs >= pass_rate else "FAIL"


@dataclass(frozen=True)
class CellRule:
    """When a cell passes: wilson_min None is the cell rule above (passed / runs >=
    CELL_PASS_RATE); a number P needs the pass rate's lower 95 % Wilson bound >= P."""

    wilson_min: float | None = None

    def passes(self, passed: int, runs: int) -> bool:
        if self.wilson_min is None:
            return cell_verdict(passed, runs) == "PASS"
        low, _ = wilson_interval(passed, runs)
        return runs > 0 and low >= self.wilson_min

    @property
    def label(self) -> str:
        """The rule in words, as the tables state it."""
        if self.wilson_min is None:
            return f"cell passes when >= {CELL_PASS_RATE:.0%} of its runs pass"
        return f"cell passes when its pass rate's lower 95 % Wilson bound is >= {self.wilson_min:g}"
