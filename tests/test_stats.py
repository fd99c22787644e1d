"""Confidence intervals against hand-computed and tabulated values."""

import math

import numpy as np
import pandas as pd
import pytest

from seater_bench.analysis.stats import bootstrap_mean_ci, mean_ci, t_cdf, t_quantile, wilson_interval
from seater_bench.report.tables import cell_table, render
from tests.helpers import run_row

# Two-sided 95 % critical values t_{0.975, df} from a printed t table.
T_TABLE = {1: 12.7062, 2: 4.3027, 4: 2.7764, 9: 2.2622, 14: 2.1448, 30: 2.0423, 120: 1.9799}


@pytest.mark.parametrize("df", sorted(T_TABLE))
def test_t_quantile_matches_the_printed_table(df):
    assert t_quantile(0.975, df) == pytest.approx(T_TABLE[df], abs=1e-4)
    assert t_quantile(0.025, df) == pytest.approx(-T_TABLE[df], abs=1e-4)


def test_t_cdf_closed_forms():
    # df 1 is the Cauchy distribution: F(t) = 1/2 + atan(t)/pi; df 2: F(t) = 1/2 + t / (2 sqrt(2 + t^2)).
    for t in (-3.0, -0.5, 0.0, 0.7, 4.0):
        assert t_cdf(t, 1) == pytest.approx(0.5 + math.atan(t) / math.pi, abs=1e-12)
        assert t_cdf(t, 2) == pytest.approx(0.5 + t / (2 * math.sqrt(2 + t * t)), abs=1e-12)


def test_mean_ci_by_hand():
    # 1, 2, 3, 4: mean 2.5, s = sqrt(5/3), half width t_{0.975,3} s / 2 with t_{0.975,3} = 3.18245.
    low, high = mean_ci([1.0, 2.0, 3.0, 4.0, math.nan])
    half = 3.182446305 * math.sqrt(5 / 3) / 2
    assert low == pytest.approx(2.5 - half, abs=1e-8) and high == pytest.approx(2.5 + half, abs=1e-8)
    assert all(math.isnan(v) for v in mean_ci([1.0]))  # one run: no interval


def test_wilson_by_hand():
    # 2 of 4, z = 1.959964: centre (0.5 + z^2/8) / (1 + z^2/4) = 0.5,
    # half z sqrt(1/16 + z^2/64) / (1 + z^2/4) = 0.349961.
    low, high = wilson_interval(2, 4)
    assert low == pytest.approx(0.150039, abs=1e-6) and high == pytest.approx(0.849961, abs=1e-6)
    # 0 of 5: [0, z^2/(n + z^2)] = [0, 3.841459 / 8.841459].
    assert wilson_interval(0, 5) == (0.0, pytest.approx(3.841459 / 8.841459, abs=1e-6))
    assert wilson_interval(5, 5) == (pytest.approx(5 / 8.841459, abs=1e-6), 1.0)
    assert all(math.isnan(v) for v in wilson_interval(0, 0))


def test_bootstrap_is_seeded_and_covers_the_mean():
    d = np.array([0.1, -0.2, 0.3, 0.05, 0.0, 0.25])
    first, again = bootstrap_mean_ci(d, seed=7), bootstrap_mean_ci(d, seed=7)
    assert first == again  # same seed, same interval
    assert first[0] < d.mean() < first[1] and d.min() <= first[0] and first[1] <= d.max()
    assert bootstrap_mean_ci([0.4], seed=0) == (pytest.approx(0.4), pytest.approx(0.4))
    assert all(math.isnan(v) for v in bootstrap_mean_ci([math.nan], seed=0))


def test_cell_table_has_t_and_wilson_columns():
    runs = pd.DataFrame(
        [
            run_row(0.5, 20, 0, True, 0.02),
            run_row(0.5, 20, 1, True, 0.04),
            run_row(0.5, 20, 2, False, 0.60, reasons="position;not_reached"),
            run_row(0.5, 20, 3, None, math.nan, status="crashed"),
        ]
    )
    cell = cell_table(runs, paper_table=2).iloc[0]
    # ok runs 0.02, 0.04, 0.60: mean 0.22, s = sqrt(0.1084), t_{0.975,2} = 4.302653.
    half = 4.302652730 * math.sqrt(0.1084) / math.sqrt(3)
    assert cell["position_error_m_ci_low"] == pytest.approx(0.22 - half, abs=1e-8)
    assert cell["position_error_m_ci_high"] == pytest.approx(0.22 + half, abs=1e-8)
    # 2 of 4 runs pass (the crashed one counts as a failure).
    assert cell["pass_rate_ci_low"] == pytest.approx(0.150039, abs=1e-6)
    assert cell["pass_rate_ci_high"] == pytest.approx(0.849961, abs=1e-6)
    text = render(cell_table(runs, paper_table=2), "md")
    assert "95 % CI (t)" in text and "pass rate 95 % CI (Wilson)" in text
    assert f"[{0.22 - half:.3f}, {0.22 + half:.3f}]" in text and "15%–85%" in text
