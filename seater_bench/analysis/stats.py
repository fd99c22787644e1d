"""Confidence intervals for the tables, the report and `compare` (formulas also in docs/report.md).

- Mean of n values: Student's t interval, mean ± t_{0.975, n-1} · s / sqrt(n), s the sample standard
  deviation (ddof 1). Undefined (NaN) for n < 2.
- Pass rate k of n: Wilson score interval,
  (p + z²/2n ± z · sqrt(p(1-p)/n + z²/4n²)) / (1 + z²/n), p = k/n, z = 1.95996 (95 %).
- Difference of two means over matched runs: percentile bootstrap of the mean of the paired
  differences d_i = b_i - a_i (resampling pairs with replacement), from a seeded generator, so the
  same inputs give the same interval.

No scipy: the t quantile is found by bisection on the t distribution's CDF, written with the
regularised incomplete beta function (continued fraction, Numerical Recipes' betacf).
"""

from __future__ import annotations

import functools
import math
from collections.abc import Sequence
from statistics import NormalDist

import numpy as np
from numpy.typing import ArrayLike

LEVEL = 0.95
Z_95 = NormalDist().inv_cdf(0.5 + LEVEL / 2)  # 1.959964...
BOOTSTRAP_RESAMPLES = 2000


def _beta_continued_fraction(a: float, b: float, x: float) -> float:
    tiny, qab, qap, qam = 1e-300, a + b, a + 1.0, a - 1.0
    c, d = 1.0, 1.0 - qab * x / qap
    d = 1.0 / (d if abs(d) > tiny else tiny)
    h = d
    for m in range(1, 300):
        m2 = 2 * m
        for numerator in (
            m * (b - m) * x / ((qam + m2) * (a + m2)),
            -(a + m) * (qab + m) * x / ((a + m2) * (qap + m2)),
        ):
            d = 1.0 + numerator * d
            d = 1.0 / (d if abs(d) > tiny else tiny)
            c = 1.0 + numerator / c
            c = c if abs(c) > tiny else tiny
            h *= d * c
        if abs(d * c - 1.0) < 1e-15:
            break
    return h


def regularized_beta(a: float, b: float, x: float) -> float:
    """I_x(a, b), the regularised incomplete beta function, for 0 <= x <= 1."""
    if x <= 0.0:
        return 0.0
    if x >= 1.0:
        return 1.0
    log_front = math.lgamma(a + b) - math.lgamma(a) - math.lgamma(b) + a * math.log(x) + b * math.log1p(-x)
    if x < (a + 1.0) / (a + b + 2.0):
        return math.exp(log_front) * _beta_continued_fraction(a, b, x) / a
    return 1.0 - math.exp(log_front) * _beta_continued_fraction(b, a, 1.0 - x) / b


def t_cdf(t: float, df: float) -> float:
    """P(T <= t) for Student's t with df degrees of freedom."""
    tail = 0.5 * regularized_beta(df / 2.0, 0.5, df / (df + t * t))
    return 1.0 - tail if t >= 0 else tail


# Cached: a report's cell table asks for the same few (p, df) 80 times a table, and each answer is
# some 90 evaluations of t_cdf (0.22 s of a 1,020-run report's 0.44 s cell table).
@functools.lru_cache(maxsize=1024)
def t_quantile(p: float, df: float) -> float:
    """The p-quantile of Student's t (bisection on t_cdf to 1e-12)."""
    if not 0.0 < p < 1.0 or df <= 0:
        raise ValueError(f"t_quantile needs 0 < p < 1 and df > 0, got p={p}, df={df}")
    if p < 0.5:
        return -t_quantile(1.0 - p, df)
    low, high = 0.0, 1.0
    while t_cdf(high, df) < p:
        high *= 2.0
    for _ in range(200):
        middle = 0.5 * (low + high)
        if t_cdf(middle, df) < p:
            low = middle
        else:
            high = middle
        if high - low < 1e-12:
            break
    return 0.5 * (low + high)


def mean_ci(values: ArrayLike, level: float = LEVEL) -> tuple[float, float]:
    """Student's t interval of the mean of `values` (NaNs dropped); (nan, nan) for fewer than 2."""
    x = np.asarray(values, dtype=float)
    x = x[np.isfinite(x)]
    if len(x) < 2:
        return math.nan, math.nan
    half = t_quantile(0.5 + level / 2, len(x) - 1) * float(np.std(x, ddof=1)) / math.sqrt(len(x))
    mean = float(np.mean(x))
    return mean - half, mean + half


def wilson_interval(successes: int, n: int, z: float = Z_95) -> tuple[float, float]:
    """Wilson score interval of a proportion successes/n; (nan, nan) when n is 0."""
    if n <= 0:
        return math.nan, math.nan
    p = successes / n
    denominator = 1.0 + z * z / n
    centre = (p + z * z / (2 * n)) / denominator
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / denominator
    # At k = 0 and k = n the bound is exactly 0 or 1; say so rather than leave rounding dust.
    low = 0.0 if successes == 0 else max(0.0, centre - half)
    high = 1.0 if successes == n else min(1.0, centre + half)
    return low, high


# Beyond this many values the bootstrap's mean is normal to within its own resampling noise
# (central limit theorem), and resampling it costs resamples x values (10^7 draws a cell at 5,000
# runs): bootstrap_mean_ci gives Student's t interval instead.
BOOTSTRAP_MAX_VALUES = 2000


def bootstrap_mean_ci(
    differences: ArrayLike,
    seed: int | Sequence[int],
    resamples: int = BOOTSTRAP_RESAMPLES,
    level: float = LEVEL,
) -> tuple[float, float]:
    """Percentile bootstrap interval of the mean of `differences` (NaNs dropped): `resamples`
    resamples with replacement from numpy's default_rng(seed); (nan, nan) when empty. One value
    gives a zero-width interval (there is nothing to resample). Of more than
    BOOTSTRAP_MAX_VALUES values: the t interval (mean_ci)."""
    d = np.asarray(differences, dtype=float)
    d = d[np.isfinite(d)]
    if len(d) == 0:
        return math.nan, math.nan
    if len(d) > BOOTSTRAP_MAX_VALUES:
        return mean_ci(d, level)
    rng = np.random.default_rng(seed)
    means = d[rng.integers(0, len(d), size=(resamples, len(d)))].mean(axis=1)
    alpha = (1.0 - level) / 2
    low, high = np.quantile(means, [alpha, 1.0 - alpha])
    return float(low), float(high)
