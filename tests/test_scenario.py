import pytest

from seater_bench import SeaterBenchError, expand, load_scenario, parse_scenario
from tests.helpers import CONFIGS, MINIMAL_YAML, config_named, loadable_configs, scenario_id


def error_of(text: str) -> str:
    with pytest.raises(SeaterBenchError) as info:
        parse_scenario(text, "bad.yaml")
    return str(info.value)


def test_minimal_scenario_defaults(minimal_scenario):
    specs = expand(minimal_scenario)
    assert len(specs) == 1
    spec = specs[0]
    assert spec.vehicle.diameter_m == 0.3 and spec.controller.Q == (1.0, 5.0, 0.1)
    assert spec.max_steps == 20


def test_unknown_key_names_file_line_and_path():
    message = error_of(MINIMAL_YAML + "controller:\n  horizn: 3\n")
    assert message.startswith("bad.yaml:9: controller.horizn: unknown key")
    assert "transcription" in message  # lists what is allowed


def test_negative_dt():
    message = error_of(MINIMAL_YAML.replace("[0.5]", "[0.5, -0.1]"))
    assert message.startswith("bad.yaml:3: grid.dt_s[1]:") and "greater than 0" in message


def test_zero_horizon():
    message = error_of(MINIMAL_YAML.replace("[10]", "[0]"))
    assert message.startswith("bad.yaml:4: grid.horizon[0]:") and "greater than or equal to 1" in message


def test_obstacle_covering_start():
    message = error_of(MINIMAL_YAML + "obstacles:\n  - {x: 0.1, y: 0.0, diameter_m: 0.2}\n")
    assert message.startswith("bad.yaml:9: obstacles[0]:") and "overlaps the vehicle at start" in message


def test_missing_field_is_reported_at_its_parent():
    message = error_of("name: x\ngrid: {dt_s: [0.1], horizon: [5]}\n")
    assert message == "bad.yaml:1: targets: required key is missing"


def test_yaml_syntax_error_and_duplicate_key():
    assert error_of("name: [unclosed\n").startswith("bad.yaml:2: not valid YAML")
    assert error_of(MINIMAL_YAML + "name: again\n") == "bad.yaml:8: name: key given twice"


def test_grid_cases_union_and_order():
    text = MINIMAL_YAML.replace(
        "grid:\n  dt_s: [0.5]\n  horizon: [10]\n",
        "grid:\n  cases:\n    - {dt_s: 0.1, horizon: 15}\n    - {dt_s: 0.5, horizon: 5}\n",
    )
    cases = [(s.dt_s, s.horizon) for s in expand(parse_scenario(text))]
    assert cases == [(0.1, 15), (0.5, 5)]


def test_run_id_is_a_content_hash(minimal_scenario):
    spec = expand(minimal_scenario)[0]
    assert spec.run_id == expand(minimal_scenario)[0].run_id
    assert spec.run_id == spec.model_copy(update={"scenario": "renamed"}).run_id  # label only
    assert spec.run_id != spec.model_copy(update={"seed": 1}).run_id
    assert spec.run_id != spec.model_copy(update={"horizon": 11}).run_id
    options_a = parse_scenario(MINIMAL_YAML + "controller:\n  solver_options: {tol: 1.0e-6, max_iter: 50}\n")
    options_b = parse_scenario(MINIMAL_YAML + "controller:\n  solver_options: {max_iter: 50, tol: 1.0e-6}\n")
    assert expand(options_a)[0].run_id == expand(options_b)[0].run_id


@pytest.mark.slow  # plans all ~3500 runs (building each world); test-fast builds 40 runs each below
def test_shipped_configs_are_valid():
    from seater_bench.scenario.spec import count_runs, iter_planned

    paths = loadable_configs()
    assert len(paths) >= 10  # found from this file, whatever the working directory
    for path in paths:
        scenario = load_scenario(path)
        planned = list(iter_planned(scenario))  # every world is built here; specs are not
        assert len(planned) == count_runs(scenario) > 0, path
        assert planned[-1].build().run_id == planned[-1].run_id, path  # the last of the grid builds


def test_missing_file():
    with pytest.raises(SeaterBenchError, match="nope.yaml: cannot read scenario file"):
        load_scenario("nope.yaml")


@pytest.mark.parametrize("config", loadable_configs(), ids=scenario_id)
def test_planned_runs_and_their_specs_are_those_of_run_spec(config):
    # iter_planned copies one validated spec per case with each run's target and seed: each id
    # and spec must be exactly what building the spec whole gives (the first 40 runs of every config).
    from itertools import islice

    from seater_bench.scenario.spec import RunSpec, iter_planned

    scenario = load_scenario(config)
    for planned in islice(iter_planned(scenario), 40):
        spec = planned.build()
        whole = RunSpec.model_validate(spec.model_dump())
        assert (planned.run_id, spec.run_id) == (whole.run_id, whole.run_id)
        assert planned.case_id() == spec.case_id == whole.case_id
        assert spec == whole
        assert spec.model_copy(update={"seed": spec.seed + 1}).run_id != spec.run_id  # a copy rehashes


# What `make reproduce-tables` and `make regress-baseline` write: sweep config -> committed table.
REPRODUCED = {
    "table1": "results/table1/runs.csv",
    "obstacles": "results/obstacles/runs.csv",
    "obstacles-escape": "results/obstacles-escape/runs.csv",
    "obstacles-fig1": "results/obstacles-fig1/runs.csv",
    "waypoints": "results/waypoints/runs.csv",
    "waypoints-obstacle": "results/waypoints-obstacle/runs.csv",
    "ci": "results/baseline/ci.csv",
}


@pytest.mark.parametrize("name", sorted(REPRODUCED))
def test_the_committed_paper_results_carry_the_run_ids_of_this_code(name):
    # A change to the spec or the ids (MODEL_VERSION) must come with the results computed again.
    import csv

    from seater_bench.scenario.spec import iter_planned

    root = CONFIGS.parent
    with open(root / REPRODUCED[name], newline="") as file:
        committed = {row["run_id"] for row in csv.DictReader(file)}
    assert {planned.run_id for planned in iter_planned(load_scenario(config_named(name)))} == committed
