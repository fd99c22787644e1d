"""A goal rule per suite (scenario/goal_rule.py): a region with or without heading, counted on
reaching it or at the end, in the verdict and stated in every table."""

import math
from functools import partial

import pandas as pd

from seater_bench import expand, parse_scenario
from seater_bench.analysis.compare import compare, study_sides, to_csv, to_markdown
from seater_bench.report.tables import sweep_table
from seater_bench.scenario.goal_rule import goal_rule, goal_rule_of_config
from seater_bench.scenario.loading import load_scenario
from seater_bench.scenario.schema import Stop, Thresholds
from seater_bench.sim.closed_loop import simulate
from seater_bench.sim.metrics import verdict
from tests.helpers import CONFIGS, MINIMAL_YAML, write

PAPER_RULE = (
    "goal rule: reach within 0.05 m and 0.05 rad before 10 s (the run ends there), "
    "ending within 0.4 m and 0.4 rad"
)


# BARN's rule in keys, as docs/metrics.md#the-goal-rule gives it.
BARN_RULE = """\
stop: {goal_position_tol_m: 1.0, goal_rotation_tol_rad: 3.1416}
thresholds: {position_error_m: 1.0, rotation_error_rad: null, require_goal_reached: true}
"""


def barn_scenario(tmp_path, extra: str = ""):
    text = BARN_RULE + MINIMAL_YAML.replace("[1.5, 0.0, 0.0]", "[1.5, 0.0, 1.5708]")
    return load_scenario(write(tmp_path, "barn.yaml", text + "controller: {kind: pure_pursuit}\n" + extra))


def test_the_paper_configs_keep_the_papers_rule():
    assert goal_rule(Thresholds(), Stop()) == PAPER_RULE
    table1 = load_scenario(CONFIGS / "table1.yaml")
    assert table1.thresholds.rotation_error_rad == 0.4 and table1.thresholds.position_error_m == 0.4
    assert goal_rule(table1.thresholds, table1.stop).startswith("goal rule: reach within 0.05 m and 0.05 rad")


def test_a_region_without_heading_and_its_modes():
    barn = Thresholds(position_error_m=1.0, rotation_error_rad=None)
    on_reaching = goal_rule(barn, Stop(goal_position_tol_m=1.0, goal_rotation_tol_rad=3.1416))
    assert on_reaching == (
        "goal rule: reach the region (within 1 m, any heading) before 10 s, "
        "counted on reaching (the run ends there)"
    )
    at_end = goal_rule(barn.model_copy(update={"require_goal_reached": False}), Stop())
    assert at_end == "goal rule: end within 1 m, any heading (at 10 s or when the run stops)"
    # A stop region wider than the goal region: reaching it is not enough, the end must be inside.
    wide = goal_rule(Thresholds(), Stop(goal_position_tol_m=1.0))
    assert wide.endswith("(the run ends there) and end within 0.4 m and 0.4 rad")


def test_verdict_without_heading_ignores_the_rotation_error_even_when_nan():
    spec = expand(parse_scenario(MINIMAL_YAML + "thresholds: {rotation_error_rad: null}\n", "x.yaml"))[0]
    metrics = {
        "position_error_m": 0.1,
        "rotation_error_rad": 3.0,
        "solve_cpu_time_max_s": 0.01,
        "reached": True,
        "min_clearance_m": 0.2,
    }
    assert verdict(metrics, spec).passed
    assert verdict({**metrics, "rotation_error_rad": math.nan}, spec).passed  # not an input of the rule
    assert verdict({**metrics, "position_error_m": 0.5}, spec).reasons == ("position",)
    with_heading = expand(parse_scenario(MINIMAL_YAML, "x.yaml"))[0]
    assert verdict(metrics, with_heading).reasons == ("rotation",)


def test_a_barn_rule_run_ends_on_reaching_the_region_and_passes_at_any_heading(tmp_path):
    scenario = barn_scenario(tmp_path)
    assert goal_rule(scenario.thresholds, scenario.stop).endswith("counted on reaching (the run ends there)")
    result = simulate(expand(scenario)[0])
    m = result.metrics
    # It ends at the first step within 1 m (the target is 1.5 m ahead, facing 90 degrees away):
    # a step of dt 0.5 s covers at most 0.3 m.
    assert m["reached"] and 0.7 < m["position_error_m"] <= 1.0 and m["rotation_error_rad"] > 1.0
    assert m["passed"], m["fail_reasons"]
    # The paper's rule on the same task does not pass it that early.
    pure_pursuit = "controller: {kind: pure_pursuit}\nstop: {max_time_s: 2.0}\n"
    paper = parse_scenario(MINIMAL_YAML + pure_pursuit, "p.yaml")
    assert not simulate(expand(paper)[0]).metrics["passed"]


def test_unreadable_manifest_thresholds_say_unknown():
    assert goal_rule_of_config(None) == PAPER_RULE  # no thresholds or stop: the defaults
    assert goal_rule_of_config({"thresholds": {"position_error_m": -1}}).startswith("goal rule: unknown")
    assert goal_rule_of_config({"thresholds": "x"}).startswith("goal rule: unknown")


def test_every_table_format_and_compare_state_the_goal_rule():
    results = CONFIGS.parent / "results" / "baselines-table1"  # committed, so on a clean clone
    table = partial(sweep_table, results, controller="pure-pursuit")
    assert f"\n{PAPER_RULE[0].upper()}{PAPER_RULE[1:]}.\n" in table(fmt="md")
    assert f"% {PAPER_RULE}\n" in table(fmt="tex")
    csv = pd.read_csv(pd.io.common.StringIO(table(fmt="csv")))
    assert set(csv["goal_rule"]) == {PAPER_RULE}
    sides = {side[1].split(":")[1]: side for side in study_sides(results)}
    comparison = compare(sides["pure-pursuit"], sides["dwa"], resamples=10)
    assert comparison.goal_rule == PAPER_RULE and PAPER_RULE[1:] in to_markdown(comparison)
    assert set(pd.read_csv(pd.io.common.StringIO(to_csv(comparison)))["goal_rule"]) == {PAPER_RULE}


def test_the_docs_give_barns_rule_as_tested():
    page = (CONFIGS.parent / "docs" / "metrics.md").read_text()
    assert all(line in page for line in BARN_RULE.splitlines())
