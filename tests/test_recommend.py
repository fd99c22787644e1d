"""seater-bench recommend: the search finds a known optimum, adaptive seeds stop when the
decision is clear, a study resumes after an interrupt, the Pareto front, the search: section's
validation and the command's one-line errors (docs/recommend.md)."""

import json
import math
import random

import optuna
import pytest
import yaml
from hypothesis import given
from hypothesis import strategies as st
from typer.testing import CliRunner

from seater_bench.analysis.pareto import Decision, crowding_distances, decide, pareto_front
from seater_bench.analysis.recommend import run_passed, run_study
from seater_bench.analysis.search_space import axis_values, space_size, suggest
from seater_bench.analysis.stats import wilson_interval
from seater_bench.cli import app
from seater_bench.errors import SeaterBenchError
from seater_bench.report.recommend_output import write_outputs
from seater_bench.report.recommend_section import recommend_section
from seater_bench.scenario.loading import parse_scenario
from seater_bench.scenario.spec import iter_specs
from tests.helpers import MINIMAL_YAML, fuzz_settings, write

runner = CliRunner()

SYNTHETIC = """\
name: synthetic
grid: {dt_s: [0.1], horizon: [10]}
targets: [[1.5, 0.0, 0.0]]
noise: {seeds: 5}
search:
"""
GRID = {"dt_s": [0.05, 0.1, 0.2, 0.5], "horizon": {"low": 5, "high": 30, "step": 5}}


def scenario_with(**search):
    return parse_scenario(SYNTHETIC + yaml.safe_dump({"search": search})[len("search:\n") :])


def pass_probability(dt_s, horizon):
    """The fake controller: it passes always when dt x N (its horizon in seconds) is >= 2 s."""
    return 1.0 if dt_s * horizon >= 2.0 else 0.3


def error_of(dt_s, horizon):
    """Its position error: least at a horizon of 2.5 s, plus a cost per step of N."""
    return abs(dt_s * horizon - 2.5) + 0.01 * horizon


class Fake:
    """An evaluator whose runs are draws of the fake controller, seeded by the run; it counts
    every run it computes and caches them as a store would."""

    def __init__(self, probability=pass_probability, stop_after=None):
        self.probability, self.stop_after = probability, stop_after
        self.cache, self.computed, self.calls = {}, 0, 0

    def __call__(self, specs):
        self.calls += 1
        if self.stop_after is not None and self.calls > self.stop_after:
            raise KeyboardInterrupt
        for spec in specs:
            if spec.run_id not in self.cache:
                self.computed += 1
                draw = random.Random(f"{spec.dt_s}/{spec.horizon}/{spec.seed}/{spec.target_index}").random()
                passed = draw < self.probability(spec.dt_s, spec.horizon)
                self.cache[spec.run_id] = {
                    "passed": passed,
                    "fail_reasons": "" if passed else "position",
                    "position_error_m": error_of(spec.dt_s, spec.horizon),
                    "time_to_goal_s": 2.0 + spec.dt_s * spec.horizon,
                }
        return [self.cache[spec.run_id] for spec in specs]


def test_the_search_finds_the_known_optimum():
    scenario = scenario_with(
        **GRID, min_pass_rate=0.9, max_seeds=40, minimise=["position_error_m"], trials=80
    )
    result = run_study(scenario, Fake())
    cells = [(dt, n) for dt in GRID["dt_s"] for n in range(5, 31, 5)]
    best = min((c for c in cells if pass_probability(*c) == 1.0), key=lambda c: error_of(*c))
    chosen = result.chosen
    assert chosen is not None and (chosen.setting["dt_s"], chosen.setting["horizon"]) == best
    assert chosen.guaranteed and chosen.bounds[0] >= 0.9
    # Every setting that cannot pass was rejected by its Wilson bound, none accepted.
    for candidate in result.candidates:
        if pass_probability(candidate.setting["dt_s"], candidate.setting["horizon"]) < 1.0:
            assert not candidate.feasible


def test_adaptive_seeds_stop_on_a_clear_candidate_and_go_on_on_a_borderline_one():
    target, cap = 0.8, 60
    clear = run_study(scenario_with(dt_s=[0.5], horizon=[10], min_pass_rate=target, max_seeds=cap), Fake())
    [candidate] = clear.candidates
    assert candidate.decision == Decision.ACCEPT
    # It stopped at the first run count whose lower bound reaches the target, far below the cap.
    first = next(n for n in range(1, cap + 1) if wilson_interval(n, n)[0] >= target)
    assert candidate.runs == first < cap

    def borderline(dt_s, horizon):  # every fifth run fails: a pass rate of exactly the target
        return 1.0

    fake = Fake(borderline)
    fake_call = fake.__call__

    def four_in_five(specs):
        return [{**m, "passed": s.seed % 5 != 4} for s, m in zip(specs, fake_call(specs))]

    edge = run_study(
        scenario_with(dt_s=[0.5], horizon=[10], min_pass_rate=target, max_seeds=cap), four_in_five
    )
    [candidate] = edge.candidates
    assert candidate.decision == Decision.UNDECIDED and candidate.stopped == "cap" and candidate.runs == cap


def test_the_sequential_test():
    assert decide(0, 0, 0.9) == Decision.UNDECIDED
    assert decide(3, 3, 0.5) == Decision.UNDECIDED  # 3/3: lower bound 0.44
    assert decide(40, 40, 0.9) == Decision.ACCEPT
    assert decide(0, 2, 0.9) == Decision.REJECT


def test_resume_after_an_interrupt_computes_no_run_twice(tmp_path):
    scenario = scenario_with(**GRID, min_pass_rate=0.9, max_seeds=40, trials=30)
    whole = Fake()
    uninterrupted = run_study(scenario, whole)

    journal = tmp_path / "study.journal"

    def storage():
        return optuna.storages.JournalStorage(optuna.storages.journal.JournalFileBackend(str(journal)))

    fake = Fake(stop_after=25)
    with pytest.raises(KeyboardInterrupt):
        run_study(scenario, fake, storage())
    kept = len(optuna.load_study(study_name=None, storage=storage()).trials)
    assert kept > 0
    fake.stop_after = None
    before = fake.computed
    resumed = run_study(scenario, fake, storage())
    # The trials of before the interrupt were replayed from the store's cache, not recomputed.
    assert fake.computed - before == len(fake.cache) - before
    assert resumed.trials >= kept
    assert resumed.chosen is not None and uninterrupted.chosen is not None
    assert resumed.chosen.setting == uninterrupted.chosen.setting
    again = fake.computed
    rerun = run_study(scenario, fake, storage())
    assert fake.computed == again  # the same study again: every run cached
    assert rerun.chosen.setting == resumed.chosen.setting


def test_pareto_front_of_hand_made_points():
    points = [(1, 5), (2, 3), (3, 4), (4, 1), (2, 3), (5, 5), (math.nan, 0.5)]
    # (3, 4) is dominated by (2, 3), (5, 5) by all; equal points both stay; NaN is worst, not a pass.
    assert pareto_front(points) == [0, 1, 3, 4, 6]
    assert pareto_front([]) == []
    distances = crowding_distances([(1, 5), (2, 3), (4, 1)])
    assert distances[0] == distances[2] == math.inf and distances[1] == pytest.approx(3 / 3 + 4 / 4)


def test_real_time_off_counts_a_late_run_as_passed():
    late = {"passed": False, "fail_reasons": "real_time"}
    assert not run_passed(late, real_time=True) and run_passed(late, real_time=False)
    assert not run_passed({"passed": False, "fail_reasons": "real_time;position"}, real_time=False)
    assert not run_passed(None, real_time=False)


def test_outputs_and_the_rerun_config_reuse_the_study_s_runs(tmp_path):
    scenario = scenario_with(**GRID, min_pass_rate=0.9, max_seeds=40, trials=20)
    fake = Fake()
    result = run_study(scenario, fake)
    paths = write_outputs(result, scenario, "synthetic.yaml", tmp_path, fake.computed)
    data = json.loads(paths["recommendation"].read_text())
    assert data["chosen"]["setting"] == result.chosen.setting and data["runs_used"] == result.runs_used
    assert paths["plot"].stat().st_size > 0 and "Recommended" in paths["summary"].read_text()
    rerun = parse_scenario(paths["rerun"].read_text())
    assert rerun.search is None
    assert {spec.run_id for spec in iter_specs(rerun)} == set(result.chosen.run_ids)
    # The HTML report's section shows the recommendation and one row per front point.
    section = recommend_section(tmp_path)
    assert data["chosen"]["label"] in section and section.count("<tr>") == 1 + len(result.front)
    assert recommend_section(tmp_path / "elsewhere") == ""


def test_an_impossible_constraint_has_no_recommendation_but_a_best_found():
    result = run_study(scenario_with(**GRID, min_pass_rate=0.9, trials=10), Fake(lambda dt, n: 0.5))
    assert result.chosen is None and result.front == []
    assert result.best_infeasible is not None


# --- the search: section ------------------------------------------------------------------------

axis = st.one_of(
    st.none(),
    st.lists(st.floats(min_value=-1, max_value=2, allow_nan=False), max_size=4),
    st.fixed_dictionaries(
        {"low": st.floats(-1, 2, allow_nan=False), "high": st.floats(-1, 2, allow_nan=False)},
        optional={"step": st.sampled_from([0.1, 0.5, -0.1]), "log": st.booleans()},
    ),
)
horizon = st.one_of(
    st.none(),
    st.lists(st.integers(-2, 40), max_size=4),
    st.fixed_dictionaries(
        {"low": st.integers(-2, 40), "high": st.integers(-2, 40)}, optional={"step": st.integers(-1, 5)}
    ),
)
extra = st.dictionaries(
    st.sampled_from(["min_pass_rate", "trials", "sampler", "minimise", "colour", "max_seeds", "min_seeds"]),
    st.one_of(
        st.integers(-1, 50),
        st.floats(-1, 2, allow_nan=False),
        st.sampled_from(["tpe", "x", ["position_error_m"]]),
    ),
    max_size=2,
)


@fuzz_settings(150)
@given(dt=axis, n=horizon, margin=axis, more=extra)
def test_the_search_section_is_valid_or_one_named_error(dt, n, margin, more):
    search = {k: v for k, v in {"dt_s": dt, "horizon": n, "safety_margin_m": margin}.items() if v is not None}
    text = MINIMAL_YAML + yaml.safe_dump({"search": {**search, **more}})
    try:
        scenario = parse_scenario(text, "s.yaml")
    except SeaterBenchError as exc:
        message = str(exc)
        assert "\n" not in message and message.startswith("s.yaml") and "search" in message
        return
    # Valid: every setting a trial can propose lies in the space.
    found = scenario.search
    study = optuna.create_study(sampler=optuna.samplers.RandomSampler(seed=0))
    for _ in range(3):
        setting = suggest(study.ask(), found)
        for name, value in setting.items():
            values = axis_values(found, name)
            spec = getattr(found, name)
            assert value > 0 if name == "dt_s" else value >= 0
            if values is not None:
                assert any(math.isclose(value, v, abs_tol=1e-9) for v in values)
            else:
                assert spec.low - 1e-9 <= value <= spec.high + 1e-9
    size = space_size(found)
    assert size is None or size >= 1


# --- the command ---------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "search, expected",
    [
        ("{dt_s: {low: 0.5, high: 0.1}}", "s.yaml:8: search.dt_s: low 0.5 is above high 0.1"),
        ("{horizon: {low: 20, high: 5}}", "s.yaml:8: search.horizon: low 20 is above high 5"),
        (
            "{dt_s: [0.5], min_seeds: 2}",
            "s.yaml:8: search.min_seeds: 2 seeds per new setting, but a setting gets at most the "
            "scenario's 1 (noise.seeds); expected at most 1, or max_seeds >= 2",
        ),
        (
            "{dt_s: [0.5], min_seeds: 1000000000}",
            "s.yaml:8: search.min_seeds: Input should be less than or equal to 10000, got 1000000000",
        ),
        (
            "{dt_s: [0.5], max_seeds: 1000000000}",
            "s.yaml:8: search.max_seeds: Input should be less than or equal to 10000, got 1000000000",
        ),
        ("{dt_s: {low: 1.0e-300, high: 0.5}}", "s.yaml:8: search.dt_s: expected a range within [1e-05, 10]"),
        ("{dt_s: {low: 0.1, high: 1.0e300}}", "s.yaml:8: search.dt_s: expected a range within [1e-05, 10]"),
    ],
)
def test_each_bad_search_value_has_its_own_exact_message(search, expected):
    with pytest.raises(SeaterBenchError) as error:
        parse_scenario(MINIMAL_YAML + f"search: {search}\n", "s.yaml")
    assert str(error.value) == expected


def test_a_search_with_min_seeds_within_max_seeds_is_valid():
    text = MINIMAL_YAML + "search: {dt_s: [0.5], min_seeds: 3, max_seeds: 4}\n"
    assert parse_scenario(text).search.min_seeds == 3


@pytest.mark.parametrize(
    "search, key",
    [
        ("search: {min_pass_rate: 0.9}\n", "search"),  # empty space
        ("search: {dt_s: [0.5], colour: red}\n", "search.colour"),
        ("search: {dt_s: []}\n", "search.dt_s"),
        ("search: {horizon: {low: 20, high: 10}}\n", "search.horizon"),
        ("search: {controller: [{solver: nope}]}\n", "search.controller[0].solver"),
        ("search: {controller: [{colour: red}]}\n", "search.controller[0].colour"),
        ("", "no search: section"),
    ],
)
def test_bad_input_is_one_line_and_exit_2(tmp_path, search, key):
    config = write(tmp_path, "c.yaml", MINIMAL_YAML + search)
    result = runner.invoke(app, ["recommend", str(config), "--out", str(tmp_path / "out")])
    lines = [line for line in result.stderr.splitlines() if line.strip()]
    assert result.exit_code == 2 and len(lines) == 1 and key in lines[0], result.stderr
    assert "Traceback" not in result.output


@pytest.mark.parametrize(
    "option, value",
    [("--min-pass-rate", "1.5"), ("--minimise", "colour"), ("--trials", "0"), ("--timeout", "-1")],
)
def test_a_bad_override_is_one_line_and_exit_2(tmp_path, option, value):
    config = write(tmp_path, "c.yaml", MINIMAL_YAML + "search: {horizon: [5, 10]}\n")
    result = runner.invoke(app, ["recommend", str(config), option, value, "--out", str(tmp_path / "out")])
    assert result.exit_code == 2 and result.stderr.count("\n") == 1 and option in result.stderr, result.stderr


@pytest.mark.slow
def test_an_impossible_constraint_exits_2_with_the_best_found(tmp_path):
    # 0.5 s of simulated time: no run can reach a goal 1.5 m away, so no setting passes.
    text = MINIMAL_YAML + "stop: {max_time_s: 0.5}\nsearch: {horizon: [5, 10], trials: 4}\n"
    config = write(tmp_path, "c.yaml", text)
    out = tmp_path / "out"
    result = runner.invoke(app, ["recommend", str(config), "--out", str(out), "--workers", "1"])
    lines = [line for line in result.stderr.splitlines() if line.strip()]
    assert result.exit_code == 2 and len(lines) == 1 and "no setting meets" in lines[0], result.stderr
    assert "best found" in lines[0] and (out / "recommend.md").exists() and (out / "runs.csv").exists()
    assert "A run passes by the goal rule: reach within 0.05 m" in (out / "recommend.md").read_text()
    again = runner.invoke(app, ["recommend", str(config), "--out", str(out), "--workers", "1"])
    assert again.exit_code == 2 and "(0 computed" in again.output  # the rerun: every run cached


def test_ahead_specs_are_one_run_of_each_setting_that_compiles():
    from seater_bench.analysis.search_space import ahead_specs
    from seater_bench.scenario.loading import load_scenario
    from tests.helpers import CONFIGS

    fast = load_scenario(CONFIGS / "table1.yaml:recommend-fast")
    specs = ahead_specs(fast)
    assert fast.controller.jit and fast.search is not None
    assert sorted((s.dt_s, s.horizon) for s in specs) == sorted(
        (dt, n) for dt in fast.search.dt_s for n in fast.search.horizon
    )
    assert all(spec.controller.jit for spec in specs)
    plain = parse_scenario(MINIMAL_YAML + "search: {dt_s: [0.1, 0.5], horizon: [5, 10]}\n")
    assert not plain.controller.jit and ahead_specs(plain) == []  # nothing compiled to C
    ranged = parse_scenario(
        MINIMAL_YAML + "controller: {solver: sqp_gn, qp_solver: daqp, jit: true}\n"
        "search: {dt_s: {low: 0.05, high: 0.5}}\n"
    )
    assert ahead_specs(ranged) == []  # a continuous axis: trials see only some of its values


@pytest.mark.slow  # compiles one controller (seconds)
def test_compile_ahead_leaves_the_controller_in_the_code_cache(tmp_path, monkeypatch):
    from seater_bench.analysis.search_space import ahead_specs
    from seater_bench.runs.run_batch import compile_ahead
    from seater_bench.scenario.loading import load_scenario
    from tests.helpers import CONFIGS

    monkeypatch.setenv("SEATER_BENCH_CACHE_DIR", str(tmp_path / "cache"))
    spec = min(ahead_specs(load_scenario(CONFIGS / "table1.yaml:recommend-fast")), key=lambda s: s.horizon)
    assert compile_ahead(spec) is True  # compiled now, into the empty cache
    assert compile_ahead(spec) is False  # found there: what a trial's run then does
