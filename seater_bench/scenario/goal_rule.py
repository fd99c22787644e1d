"""The goal rule of a suite in words: what `thresholds` and `stop` make a run's goal, as every
table states it (report.tables, analysis.compare).

A goal region is a radius with or without a heading (`thresholds.rotation_error_rad: null`: any
heading). When it counts follows from the stop rule: with `require_goal_reached` the run must
reach the stop region (`stop.goal_*_tol_*`) before `stop.max_time_s`, and the run ends there.
A stop region equal to the goal region is BARN's rule: its run.py ends a run at the first 0.1 s
poll within 1 m of the goal and counts that as success unless it collided or timed out
(Daffan/the-barn-challenge, run.py at bf5a226; docs/metrics.md#the-goal-rule), so reaching the
region at any time counts. A smaller stop region inside it (the paper's 0.05 m in 0.4 m) asks
for more than reaching the goal region: reaching the stop region, and ending in the goal region.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

from pydantic import ValidationError

from .schema import Stop, Thresholds


def _heading_free(tolerance: float | None) -> bool:
    return tolerance is None or tolerance >= math.pi  # a wrapped heading error is at most pi


def _region(radius: float, heading: float | None) -> str:
    if _heading_free(heading):
        return f"within {radius:g} m, any heading"
    return f"within {radius:g} m and {heading:g} rad"


def _inside(stop: Stop, thresholds: Thresholds) -> bool:
    """Whether the stop region lies inside the goal region (reaching it ends the run in the goal)."""
    heading = thresholds.rotation_error_rad
    heading_ok = heading is None or _heading_free(heading) or stop.goal_rotation_tol_rad <= heading
    return stop.goal_position_tol_m <= thresholds.position_error_m and heading_ok


def goal_rule(thresholds: Thresholds, stop: Stop) -> str:
    """One sentence: the goal region, and whether reaching it or ending in it counts."""
    goal = _region(thresholds.position_error_m, thresholds.rotation_error_rad)
    limit = f"before {stop.max_time_s:g} s"
    if not thresholds.require_goal_reached:
        return f"goal rule: end {goal} (at {stop.max_time_s:g} s or when the run stops)"
    reach = _region(stop.goal_position_tol_m, stop.goal_rotation_tol_rad)
    if reach == goal:
        return f"goal rule: reach the region ({goal}) {limit}, counted on reaching (the run ends there)"
    if _inside(stop, thresholds):
        return f"goal rule: reach {reach} {limit} (the run ends there), ending {goal}"
    return f"goal rule: reach {reach} {limit} (the run ends there) and end {goal}"


def goal_rule_of_config(config: Mapping[str, Any] | None) -> str:
    """goal_rule of a manifest's scenario config (its `thresholds` and `stop`, defaults where
    absent); 'goal rule: unknown' for a config that does not say them validly."""
    config = config if isinstance(config, Mapping) else {}
    try:
        thresholds = Thresholds.model_validate(config.get("thresholds") or {})
        stop = Stop.model_validate(config.get("stop") or {})
    except (ValidationError, TypeError):
        return "goal rule: unknown (the manifest's thresholds or stop do not validate)"
    return goal_rule(thresholds, stop)
