"""Nav2's latency benchmark (docs/nav2-latency.md): its paths against their closed form, `path:`
compiled into a scenario's waypoints and delay model, the refusals, and Nav2's two assertions as
`check --rule`."""

import math

import pandas as pd
import pytest
from hypothesis import example, given
from hypothesis import strategies as st
from typer.testing import CliRunner

from seater_bench import expand, parse_scenario
from seater_bench.analysis.nav2_rules import completes, halves_cte
from seater_bench.cli import app
from seater_bench.errors import SeaterBenchError
from seater_bench.scenario.reference_paths import NAV2_SEGMENTS, nav2_path
from tests.helpers import fuzz_settings, one_error_line, write

runner = CliRunner()
BASE = "name: nav2\ngrid: {cases: [{dt_s: 0.05, horizon: 5}]}\n"


def closed_form(segments, spacing=0.05):
    """Nav2's makePath, computed another way: a straight of L is int(L / spacing) steps of
    spacing; an arc's n chords all end on the circle, so together they move the chord of the
    whole arc, 2 r sin(|a| / 2), in the direction of its middle. (end pose, number of poses)."""
    x = y = yaw = 0.0
    poses = 1
    for length_or_radius, angle in segments:
        if angle == 0.0:
            steps = int(length_or_radius / spacing)
            x, y = x + steps * spacing * math.cos(yaw), y + steps * spacing * math.sin(yaw)
            poses += steps
        else:
            chord = 2.0 * length_or_radius * math.sin(abs(angle) / 2.0)
            x, y = x + chord * math.cos(yaw + angle / 2.0), y + chord * math.sin(yaw + angle / 2.0)
            yaw += angle
            poses += max(1, int(abs(angle) * length_or_radius / spacing))
    return (x, y, math.atan2(math.sin(yaw), math.cos(yaw))), poses


@pytest.mark.parametrize("kind", sorted(NAV2_SEGMENTS))
def test_each_nav2_path_ends_where_its_segments_say(kind):
    (x, y, yaw), count = closed_form(NAV2_SEGMENTS[kind])
    poses = nav2_path(kind)
    assert len(poses) == count
    end = poses[-1]
    assert math.hypot(end[0] - x, end[1] - y) < 1e-9
    goal_yaw = yaw + math.pi / 2 if kind == "nav2_swath" else yaw  # the swath's final rotation
    assert abs(math.remainder(end[2] - goal_yaw, 2 * math.pi)) < 1e-9
    spacing = [math.dist(a[:2], b[:2]) for a, b in zip(poses, poses[1:])]
    assert max(spacing) < 0.053 and min(spacing) > 0.049  # an arc's n is rounded down: chords a bit longer


def test_the_swath_by_hand():
    # Nav2's swath: 6 m, a left U-turn of radius 1, 6 m back, a right U-turn, 6 m, a left U-turn of
    # radius 0.6, 6 m back; then turned a quarter on the spot. It ends at (0, 5.2) facing -y.
    x, y, yaw = nav2_path("nav2_swath")[-1]
    assert (round(x, 9), round(y, 9), round(yaw, 9)) == (0.0, 5.2, round(-math.pi / 2, 9))
    assert len(nav2_path("nav2_straight")) == 201 and nav2_path("nav2_straight")[-1][:2] == pytest.approx(
        (10.0, 0.0), abs=1e-9
    )


def test_path_compiles_into_start_waypoints_and_a_delay_model():
    scenario = parse_scenario(
        BASE + "path: {kind: nav2_straight, model_delay_fraction: 0.7, every: 20}\n"
        "plant: {actuator: {delay_s: [0.0, 0.25], tau_s: 0.2}}\n"
    )
    assert scenario.start == (0.0, 0.0, 0.35)  # Nav2's heading error
    assert len(scenario.waypoints) == 10 and scenario.waypoints[-1][:2] == pytest.approx((10.0, 0.0))
    no_delay, delayed = expand(scenario)
    assert no_delay.controller.model_actuator is None  # 70 % of nothing: no model
    v, omega = delayed.controller.model_actuator.axes()
    assert (v.delay_s, omega.delay_s, v.tau_s) == (0.7 * 0.25, 0.7 * 0.25, 0.0)
    assert delayed.waypoints == tuple(tuple(w) for w in scenario.waypoints)
    swath = parse_scenario(BASE + "path: {kind: nav2_swath, start_yaw_rad: 0.1}\n")
    assert swath.start == (0.0, 0.0, 0.1) and len(swath.waypoints) == 641


@pytest.mark.parametrize(
    "extra, fragments",
    [
        ("path: {kind: nav2_swath}\nwaypoints: [[1, 2, 0]]\n", ["path: gives the waypoints"]),
        ("path: {kind: nav2_swath}\nstart: [1, 0, 0]\n", ["path: gives the start"]),
        ("path: {kind: swath}\n", ["path.kind", "nav2_swath"]),
        ("path: {kind: nav2_swath, every: 0}\n", ["path.every"]),
        ("path: {kind: nav2_swath, model_delay_fraction: -1}\n", ["path.model_delay_fraction"]),
        (
            "path: {kind: nav2_swath, model_delay_fraction: 1}\n"
            "controller: {model_actuator: {delay_s: 0.1}}\n",
            ["give one of them"],
        ),
    ],
)
def test_a_bad_path_is_one_line(tmp_path, extra, fragments):
    config = write(tmp_path, "bad.yaml", BASE + extra)
    one_error_line(runner.invoke(app, ["validate", str(config)]), "bad.yaml", *fragments)


PATH_VALUES = st.one_of(
    st.none(),
    st.booleans(),
    st.integers(-3, 200),
    st.floats(allow_nan=True, allow_infinity=True),
    st.text(max_size=12),
    st.sampled_from(["nav2_swath", "nav2_s_curve", "nav2_straight", "swath"]),
    st.lists(st.integers(), max_size=3),
)


@given(
    entries=st.dictionaries(
        st.sampled_from(["kind", "every", "model_delay_fraction", "start_yaw_rad", "other"]),
        PATH_VALUES,
        max_size=5,
    ),
    waypoints=st.booleans(),
)
@fuzz_settings(40)
@example(entries={"kind": "nav2_swath", "every": 1}, waypoints=True)
@example(entries={"kind": "nav2_straight", "start_yaw_rad": 4.0}, waypoints=False)
def test_property_a_path_section_loads_or_fails_in_one_line(entries, waypoints):
    import json

    text = BASE + f"path: {json.dumps(entries)}\n" + ("waypoints: [[1, 0, 0]]\n" if waypoints else "")
    try:
        scenario = parse_scenario(text, "fuzz.yaml")
    except SeaterBenchError as exc:
        assert str(exc).startswith("fuzz.yaml") and "\n" not in str(exc), str(exc)
    else:
        assert scenario.path is not None and scenario.waypoints


def runs(plant, reached, cte, delay=0.4, tau=0.2):
    return pd.DataFrame(
        {
            "actuator": [plant] * len(reached),
            "actuator_v_delay_s": delay,
            "actuator_v_tau_s": tau,
            "reached": reached,
            "cross_track_error_rms_m": cte,
        }
    )


def test_nav2_completes_needs_every_run_of_every_plant_to_reach():
    good = pd.concat([runs("a", [True, True], [0.1, 0.1]), runs("b", [True], [0.2])])
    assert completes(good).passed and completes(good).groups == 2
    bad = pd.concat([good, runs("c", [True, False], [0.1, 0.1])])
    outcome = completes(bad)
    assert not outcome.passed and outcome.failures == ["c: 1 of 2 runs reached the goal"]


def test_nav2_delay_model_halves_cte_on_the_hard_plants_only():
    model = pd.concat([runs("hard", [True] * 3, [0.1, 0.1, 0.1]), runs("easy", [False], [9.0], delay=0.1)])
    against = pd.concat([runs("hard", [True] * 3, [0.3, 0.2, 0.25]), runs("easy", [True], [0.1], delay=0.1)])
    outcome = halves_cte(model, against)
    assert outcome.passed and outcome.groups == 1  # 0.1 < 0.5 x 0.25; the easy plant is not judged
    against_close = pd.concat([runs("hard", [True] * 3, [0.2, 0.2, 0.19])])  # 0.1 is not < 0.0983
    assert not halves_cte(model, against_close).passed
    missing_one = runs("hard", [True, True, False], [0.01, 0.01, 0.01])
    assert halves_cte(missing_one, against).failures == ["hard: 2 of 3 runs reached the goal"]
    with pytest.raises(SeaterBenchError, match="no column actuator"):
        completes(pd.DataFrame({"reached": [True]}))


SMALL_GRID = (
    BASE.replace("name: nav2", "name: nav2-small")
    + "controller: {kind: pure_pursuit}\n"
    + "vehicle: {v_min_mps: -0.35, v_max_mps: 0.5, omega_max_radps: 1.9}\n"
    + "path: {kind: nav2_straight, every: 10, model_delay_fraction: FRACTION}\n"
    + "waypoint_switch: {acceptance_radius_m: 0.5, heading_tol_rad: 3.14}\n"
    + "plant: {actuator: [{delay_s: 0.0}, {delay_s: 0.4, tau_s: 0.2}]}\n"
    + "stop: {goal_position_tol_m: 0.25, goal_rotation_tol_rad: 0.25, max_time_s: 40.0}\n"
)


def test_the_two_assertions_through_check_on_a_small_grid(tmp_path):
    folders = {}
    for name, fraction in (("model", "1.0"), ("none", "0.0")):
        config = write(tmp_path, f"{name}.yaml", SMALL_GRID.replace("FRACTION", fraction))
        folders[name] = tmp_path / name
        result = runner.invoke(app, ["sweep", str(config), "--out", str(folders[name]), "--workers", "1"])
        assert result.exit_code == 0, result.output
    frames = {name: pd.read_csv(folder / "runs.csv") for name, folder in folders.items()}
    assert set(frames["model"]["actuator"]) == {"ideal", "delay_s=0.4 tau_s=0.2"}
    hard = {name: frame[frame["actuator_v_delay_s"] >= 0.3] for name, frame in frames.items()}
    expected = frames["model"]["reached"].all() and (
        hard["model"]["reached"].all()
        and hard["model"]["cross_track_error_rms_m"].mean()
        < 0.5 * hard["none"]["cross_track_error_rms_m"].mean()
    )
    arguments = ["check", str(folders["model"]), "--rule", "nav2-completes"]
    arguments += ["--rule", "nav2-delay-model-halves-cte", "--against", str(folders["none"])]
    result = runner.invoke(app, arguments)
    assert result.exit_code == (0 if expected else 1), result.output
    assert "nav2-completes: " in result.output and "nav2-delay-model-halves-cte: " in result.output
    one_error_line(runner.invoke(app, ["check", str(folders["model"]), "--rule", "nav2-x"]), "nav2-x")
    lonely = runner.invoke(app, ["check", str(folders["model"]), "--rule", "nav2-delay-model-halves-cte"])
    one_error_line(lonely, "needs --against")


def test_the_committed_page_is_what_the_committed_runs_give():
    # results/nav2-latency.md is written from the runs: rendering the committed folders again
    # must give the committed page, tables and rule verdicts alike.
    import importlib.util
    from pathlib import Path

    root = Path(__file__).resolve().parent.parent
    spec = importlib.util.spec_from_file_location("nav2_latency", root / "benchmarks" / "nav2_latency.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    chosen = [(p, n) for p in module.PATHS for n in module.CONFIGURATIONS]
    present = [(p, n) for p, n in chosen if module.swept(module.folder(module.OUT, p, n))]
    assert present == chosen  # the whole study is committed
    page = (root / "results" / "nav2-latency.md").read_text()
    assert module.render(present, module.OUT) == page


COMMITTED = "results/nav2-latency-straight-pure-pursuit"


@given(
    rules=st.lists(
        st.one_of(st.sampled_from(["nav2-completes", "nav2-delay-model-halves-cte"]), st.text(max_size=8)),
        min_size=1,
        max_size=3,
    ),
    against=st.sampled_from([None, COMMITTED, "results/nav2-latency-straight-mppi", "nope", "README.md"]),
    identical=st.booleans(),
)
@fuzz_settings(25)
@example(rules=["nav2-delay-model-halves-cte"], against="README.md", identical=False)
@example(rules=["nav2-completes"], against=None, identical=True)
def test_property_check_rules_end_with_a_verdict_or_one_line(rules, against, identical):
    from pathlib import Path

    root = Path(__file__).resolve().parent.parent
    arguments = ["check", str(root / COMMITTED)]
    for rule in rules:
        arguments += ["--rule", rule]
    if against is not None:
        arguments += ["--against", str(root / against)]
    if identical:
        arguments.append("--identical")
    result = runner.invoke(app, arguments)
    assert result.exception is None or isinstance(result.exception, SystemExit), repr(result.exception)
    assert result.exit_code in (0, 1, 2) and "Traceback" not in result.output
    if result.exit_code == 2:
        assert len([line for line in result.stderr.splitlines() if line.strip()]) == 1, result.stderr
