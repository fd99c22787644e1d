"""Controllers and vehicles as sweep axes (`controllers:`, `vehicles:`, `grid.controller`,
`grid.vehicle`): the expansion, its count, the runs.csv labels, and every bad input as one line."""

from __future__ import annotations

import io
import textwrap

import numpy as np
import pandas as pd
import pytest
from hypothesis import example, given
from hypothesis import strategies as st
from typer.testing import CliRunner

from seater_bench import parse_scenario
from seater_bench.cli import app
from seater_bench.errors import SeaterBenchError
from seater_bench.scenario.named_axes import AxisLabels
from seater_bench.scenario.spec import count_runs, expand, run_labels
from tests.helpers import fuzz_settings, one_error_line, write

runner = CliRunner()

TASK = """\
name: axes
grid:
  dt_s: [0.1, 0.5]
  horizon: [10]
targets: [[1.5, 0.0, 0.0], [1.5, 1.5, 0.0]]
noise: {seeds: 2}
"""
CONTROLLERS = """\
controllers:
  mppi: {kind: mppi}
  dwa: {kind: dwa, params: {v_samples: 9}}
  paper: {}
"""
VEHICLES = """\
vehicles:
  small: {diameter_m: 0.3}
  wide: {diameter_m: 0.5}
"""


def test_the_axes_expand_vehicle_then_controller_and_keep_each_blocks_run_ids():
    scenario = parse_scenario(TASK + CONTROLLERS + VEHICLES)
    specs = expand(scenario)
    assert count_runs(scenario) == len(specs) == 2 * 3 * 8
    assert [(s.vehicle.diameter_m, s.controller.kind) for s in specs[::8]] == [
        (0.3, "mppi"), (0.3, "dwa"), (0.3, "nmpc"), (0.5, "mppi"), (0.5, "dwa"), (0.5, "nmpc"),
    ]  # fmt: skip
    # A block's runs are those of a scenario with that block as its one controller and vehicle.
    single = parse_scenario(
        TASK + "controller: {kind: dwa, params: {v_samples: 9}}\nvehicle: {diameter_m: 0.5}\n"
    )
    assert [s.run_id for s in expand(single)] == [s.run_id for s in specs[32:40]]
    # The controller is not in case_id: the runs of the three controllers pair up.
    for start in (0, 24):
        cases = [[s.case_id for s in specs[start + 8 * c : start + 8 * (c + 1)]] for c in range(3)]
        assert cases[0] == cases[1] == cases[2]
    assert specs[0].case_id != specs[24].case_id  # the vehicle is part of the task


def test_grid_lists_pick_and_order_the_names():
    text = TASK.replace("horizon: [10]", "horizon: [10]\n  controller: [paper, mppi]") + CONTROLLERS
    scenario = parse_scenario(text)
    assert [s.controller.kind for s in expand(scenario)[::8]] == ["nmpc", "mppi"]
    labels = run_labels(scenario)
    assert labels is not None and labels.columns == ["controller_name"]
    assert labels.values("controller_name", np.array([0, 7, 8, 15])) == ["paper", "paper", "mppi", "mppi"]
    assert run_labels(parse_scenario(TASK)) is None


def test_labels_cover_both_axes_in_expansion_order():
    labels = run_labels(parse_scenario(TASK + CONTROLLERS + VEHICLES))
    assert isinstance(labels, AxisLabels) and labels.columns == ["vehicle_name", "controller_name"]
    order = np.array([0, 8, 16, 24, 47])
    assert labels.values("vehicle_name", order) == ["small", "small", "small", "wide", "wide"]
    assert labels.values("controller_name", order) == ["mppi", "dwa", "paper", "mppi", "paper"]


BAD = {
    "unknown name": (
        TASK.replace("horizon: [10]", "horizon: [10]\n  controller: [mppi, nmpc]") + CONTROLLERS,
        ["axes.yaml:5:", "grid.controller[1]", "unknown controller name 'nmpc'", "mppi, dwa, paper"],
    ),
    "name twice in the grid": (
        TASK.replace("horizon: [10]", "horizon: [10]\n  controller: [dwa, dwa]") + CONTROLLERS,
        ["axes.yaml:5:", "grid.controller", "given more than once"],
    ),
    "name twice in the mapping": (
        TASK + CONTROLLERS + "  mppi: {kind: dwa}\n",
        ["axes.yaml:11:", "controllers.mppi", "key given twice"],
    ),
    "one block under two names": (
        TASK + CONTROLLERS + "  dwa9: {kind: dwa, params: {v_samples: 9}}\n",
        ["axes.yaml:11:", "controllers.dwa9", "the same controller as controllers.dwa"],
    ),
    "controller beside controllers": (
        TASK + CONTROLLERS + "controller: {kind: mppi}\n",
        ["axes.yaml:11:", "controller: given beside `controllers:`"],
    ),
    "grid names without a section": (
        TASK.replace("horizon: [10]", "horizon: [10]\n  vehicle: [wide]"),
        ["axes.yaml:5:", "grid.vehicle", "no `vehicles:` section"],
    ),
    "a bad key inside a block": (
        TASK + CONTROLLERS + "  fast: {kind: nmpc, solver: sqp_gn}\n",
        ["axes.yaml:11:", "controllers.fast", "solver sqp_gn needs a qp_solver"],
    ),
    "a bad name": (
        TASK + "controllers:\n  'a b': {kind: mppi}\n",
        ["axes.yaml:", "controllers", "should match pattern"],
    ),
}


@pytest.mark.parametrize("case", list(BAD))
def test_bad_axes_are_one_line_naming_file_and_line(tmp_path, case):
    text, fragments = BAD[case]
    path = write(tmp_path, "axes.yaml", text)
    result = runner.invoke(app, ["validate", str(path)])
    one_error_line(result, *fragments)


def test_a_geometry_problem_of_one_vehicle_names_it(tmp_path):
    text = TASK.replace("targets: [[1.5, 0.0, 0.0], [1.5, 1.5, 0.0]]", "targets: [[0.3, 0.0, 0.0]]")
    text += "obstacles: [{x: 0.6, y: 0.0, diameter_m: 0.2}]\n" + VEHICLES
    result = runner.invoke(app, ["validate", str(write(tmp_path, "axes.yaml", text))])
    one_error_line(result, "axes.yaml:7:", "obstacles[0]", "overlaps the vehicle", "(with vehicle wide)")


def test_a_solver_check_names_the_block_it_failed_in(tmp_path):
    """The control layer's checks (this CasADi's solvers) run on every named controller."""
    text = TASK + "controllers:\n  good: {}\n  bad: {solver_options: {no_such_option: 1}}\n"
    result = runner.invoke(app, ["validate", str(write(tmp_path, "axes.yaml", text))])
    one_error_line(result, "axes.yaml:9:", "controllers.bad.solver_options")


NAMES = st.sampled_from(["a", "b", "mppi", "x.y", "", "a b", "1", "dwa"])
BLOCKS = st.sampled_from(
    ["{}", "{kind: mppi}", "{kind: dwa}", "{kind: pure_pursuit}", "{kind: nope}", "[]", "1"]
)


@given(
    controllers=st.none() | st.lists(st.tuples(NAMES, BLOCKS), max_size=4),
    grid=st.none() | st.lists(NAMES, max_size=4),
    vehicle_grid=st.none() | st.lists(NAMES, max_size=3),
    vehicles=st.none()
    | st.lists(
        st.tuples(NAMES, st.sampled_from(["{}", "{diameter_m: 0.5}", "{diameter_m: -1}"])), max_size=3
    ),
    single=st.booleans(),
)
@fuzz_settings(60)
@example(controllers=[("a", "{}"), ("b", "{}")], grid=None, vehicle_grid=None, vehicles=None, single=False)
@example(
    controllers=[("a", "{kind: mppi}")], grid=["b"], vehicle_grid=["a"], vehicles=[("a", "{}")], single=True
)
@example(
    controllers=[("a", "{kind: dwa}"), ("b", "{}")],
    grid=["b", "a"],
    vehicle_grid=["w"],
    vehicles=[("n", "{}"), ("w", "{diameter_m: 0.5}")],
    single=False,
)
def test_axis_sections_load_with_a_true_count_or_fail_in_one_line(
    controllers, grid, vehicle_grid, vehicles, single
):
    """Any `controllers:`/`vehicles:`/`grid.controller`/`grid.vehicle` either loads, and then
    count_runs is the expansion's length, every run id is distinct and each run's label names its
    own block, or is refused in one line naming the file."""
    text = TASK
    for key, names in (("controller", grid), ("vehicle", vehicle_grid)):
        if names is not None:
            text = text.replace("horizon: [10]", f"horizon: [10]\n  {key}: [{', '.join(map(repr, names))}]")
    for section, entries in (("controllers", controllers), ("vehicles", vehicles)):
        if entries is not None:
            text += f"{section}:\n" + "".join(f"  {name!r}: {block}\n" for name, block in entries)
    if single:
        text += "controller: {kind: dwa}\n"
    try:
        scenario = parse_scenario(textwrap.dedent(text), "fuzz.yaml")
    except SeaterBenchError as exc:
        message = str(exc)
        assert message.startswith("fuzz.yaml") and "\n" not in message, message
        return
    specs = expand(scenario)
    assert count_runs(scenario) == len(specs)
    assert len({s.run_id for s in specs}) == len(specs)
    labels = run_labels(scenario)
    for column, section, field in (
        ("controller_name", "controllers", "controller"),
        ("vehicle_name", "vehicles", "vehicle"),
    ):
        if labels is None or column not in labels.columns:
            continue
        blocks = getattr(scenario, section)
        for spec, name in zip(specs, labels.values(column, np.arange(len(specs))), strict=True):
            assert getattr(spec, field) == blocks[name]  # each run's label names its own block


def test_a_sweep_labels_each_run_with_its_names_in_runs_csv(tmp_path):
    import pandas as pd

    text = (
        "name: axes\ngrid: {dt_s: [0.5], horizon: [5], controller: [pp, dwa]}\n"
        "targets: [[1.0, 0.0, 0.0]]\nnoise: {seeds: 2}\nstop: {max_time_s: 2.0}\n"
        "controllers:\n  dwa: {kind: dwa}\n  pp: {kind: pure_pursuit}\n  unused: {kind: mppi}\n"
        "vehicles:\n  one: {}\n"
    )
    config = write(tmp_path, "axes.yaml", text)
    out = tmp_path / "out"
    result = runner.invoke(app, ["sweep", str(config), "--out", str(out), "--workers", "1"])
    assert result.exit_code == 0, result.output
    runs = pd.read_csv(out / "runs.csv")
    assert list(runs["controller_name"]) == ["pp", "pp", "dwa", "dwa"]
    assert list(runs["vehicle_name"]) == ["one"] * 4
    assert list(runs["controller_impl"]) == ["baseline/pure_pursuit"] * 2 + ["baseline/dwa"] * 2
    assert runs["case_id"].tolist()[:2] == runs["case_id"].tolist()[2:]


# The studies with a controller axis whose committed results were merged from one folder per
# controller (benchmarks/merge_studies.py): the runs of the configs they replace.
STUDIES = (
    "baselines-table1",
    "baselines-table2",
    "baselines-table3",
    "baselines-table4",
    "baselines-worlds-random",
    "mppi-sweep",
    "leaderboard-worlds-random",
)


@pytest.mark.parametrize("name", STUDIES)
def test_a_committed_study_holds_its_configs_runs_labelled_in_expansion_order(name):
    import pandas as pd

    from seater_bench import load_scenario
    from seater_bench.scenario.spec import iter_planned
    from tests.helpers import CONFIGS, config_named

    scenario = load_scenario(config_named(name))
    committed = pd.read_csv(CONFIGS.parent / "results" / name / "runs.csv")
    planned = list(iter_planned(scenario))
    labels = run_labels(scenario)
    assert labels is not None and list(committed["controller_name"]) == labels.values(
        "controller_name", np.arange(len(planned))
    )
    assert list(committed["case_id"]) == [p.case_id() for p in planned]
    # Run ids too, but of the compiled RTI's runs: theirs hash its C sources, which change apart.
    compiled = [scenario.controllers[n].jit for n in committed["controller_name"]]
    ids = [(p.run_id, c) for p, c in zip(planned, compiled, strict=True) if not c]
    assert [r for r, c in zip(committed["run_id"], compiled, strict=True) if not c] == [r for r, _ in ids]
    assert set(committed["scenario"]) == {name}


def test_table_and_plot_refuse_a_study_of_several_controllers_in_one_line():
    from tests.helpers import ROOT

    for command in ("table", "plot"):
        result = runner.invoke(app, [command, str(ROOT / "results" / "baselines-table2")])
        one_error_line(
            result, "baselines-table2", "a study of 3 controllers (mppi, dwa, pure-pursuit)", "--controller"
        )


def test_table_of_one_controller_of_a_study_is_that_controllers_table():
    from seater_bench.report.tables import cell_table
    from seater_bench.runs.runs_csv import load_results
    from tests.helpers import ROOT

    study = ROOT / "results" / "baselines-table2"
    result = runner.invoke(app, ["table", str(study), "--controller", "dwa", "-f", "csv"])
    assert result.exit_code == 0, result.output
    runs = load_results(study)
    expected = cell_table(runs[runs["controller_name"] == "dwa"].reset_index(drop=True), 2)
    table = pd.read_csv(io.StringIO(result.output))
    assert len(table) == len(expected) == 3
    assert list(table["pass_rate"]) == pytest.approx(list(expected["pass_rate"]))


@given(name=st.text(max_size=12) | st.sampled_from(["mppi", "dwa", "pure-pursuit", "../x", "dwa/"]))
@fuzz_settings(25)
@example(name="pure-pursuit")
@example(name="")
def test_table_controller_option_tabulates_or_refuses_in_one_line(name):
    from tests.helpers import ROOT

    result = runner.invoke(app, ["table", str(ROOT / "results" / "baselines-table2"), "--controller", name])
    if name in ("mppi", "dwa", "pure-pursuit"):
        assert result.exit_code == 0, result.output
    else:
        one_error_line(result, "--controller", "its controllers: mppi, dwa, pure-pursuit")


def test_margin_and_recommend_refuse_a_study_of_several_named_pairs():
    """Both are of one controller: they would pool the axes' runs or lay a setting over none."""
    from seater_bench.analysis.margin import cells_of
    from seater_bench.analysis.search_space import applied

    study = parse_scenario(TASK + CONTROLLERS, "axes.yaml")
    with pytest.raises(SeaterBenchError, match="3 \\(vehicle, controller\\) pairs"):
        cells_of(study)
    single = parse_scenario(TASK.replace("horizon: [10]", "horizon: [10]\n  controller: [dwa]") + CONTROLLERS)
    assert {len(specs) for specs in cells_of(single).values()} == {4}  # one name kept: its cells
    searched = parse_scenario(TASK + CONTROLLERS + "search: {dt_s: [0.1, 0.5]}\n", "axes.yaml")
    with pytest.raises(SeaterBenchError, match="recommend searches one controller"):
        applied(searched, {"dt_s": 0.1})
