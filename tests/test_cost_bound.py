"""The cost bound (scenario/cost_bound.py): every scenario's estimated cost from the config
alone, refused at `validate` with one line naming the key and the bound (docs/validation.md)."""

import math
import re
import time

import pytest
import yaml
from hypothesis import given
from hypothesis import strategies as st
from typer.testing import CliRunner

from seater_bench import parse_scenario
from seater_bench.cli import app
from seater_bench.errors import SeaterBenchError
from seater_bench.scenario import cost_bound
from seater_bench.scenario.cost_bound import RUN_MEMORY_BYTES, costs, world_cells
from seater_bench.scenario.schema import Scenario
from tests.helpers import MINIMAL_YAML, fuzz_settings, one_error_line, write

runner = CliRunner()

WORLD = "world: {{generator: random_discs, count: {count}, size_m: [{side}, {side}], cell_m: {cell}}}\n"


def refusal(text: str) -> str:
    with pytest.raises(SeaterBenchError) as caught:
        parse_scenario(text, "big.yaml")
    return str(caught.value)


@pytest.mark.parametrize(
    "extra, key, fragment",
    [
        # 50 bytes x 100,000 samples x 500 steps = 2.3 GiB of float32 rollouts
        (
            "controller: {kind: mppi, params: {samples: 100000, horizon_steps: 500}}\n",
            "controller.params.samples",
            "MPPI's rollouts",
        ),
        (
            "controller: {kind: dwa, params: {v_samples: 1000, omega_samples: 1000, sim_steps: 200}}\n",
            "controller.params.v_samples",
            "DWA's rollouts",
        ),
        (
            "plant: {type: mujoco, mujoco: {timestep_s: 0.00001}}\nstop: {max_time_s: 2000.0}\n",
            "plant.mujoco.timestep_s",
            "plant samples per run",
        ),
        (
            "loop: {odometry_rate_hz: [50.0, 100000.0]}\nstop: {max_time_s: 200.0}\n",
            "loop.odometry_rate_hz",
            "plant samples per run",
        ),
        (WORLD.format(count=10, side=200.0, cell=0.05), "world.cell_m", "occupancy grid"),
        (
            WORLD.format(count=2000, side=60.0, cell=0.1) + "stop: {max_time_s: 10000.0}\n",
            "stop.max_time_s",
            "collision tracks",
        ),
        (
            WORLD.format(count=2000, side=60.0, cell=0.1),
            "controller.max_obstacles",
            "the NLP",
        ),
    ],
)
def test_each_estimate_is_refused_naming_its_key_and_bound(extra, key, fragment):
    text = MINIMAL_YAML.replace("horizon: [10]", "horizon: [10, 100]") + extra
    message = refusal(text)
    assert f": {key}: " in message and fragment in message and "expected at most" in message, message
    assert message.startswith("big.yaml") and "\n" not in message


def test_a_single_shooting_nlp_grows_with_n_squared_and_max_obstacles_bounds_it():
    def nlp(extra: str, horizon: int) -> float:
        text = MINIMAL_YAML.replace("horizon: [10]", f"horizon: [{horizon}]") + extra
        # the schema alone: loading would refuse the largest (that is the next test)
        scenario = Scenario.model_validate(
            yaml.safe_load(text + WORLD.format(count=2000, side=60.0, cell=0.1))
        )
        return next(c.value for c in costs(scenario) if c.what.startswith("the NLP"))

    assert nlp("", 100) / nlp("", 50) == pytest.approx(
        (100 * 101 * 2000 + 200**2) / (50 * 51 * 2000 + 100**2)
    )
    assert nlp("", 100) > RUN_MEMORY_BYTES > nlp("controller: {max_obstacles: 8}\n", 100)
    multiple = "controller: {transcription: multiple_shooting}\n"
    assert nlp(multiple, 50) < RUN_MEMORY_BYTES < nlp("", 50)  # stage-wise: linear in N


def test_world_bounds_come_from_the_fields_without_building():
    def cells(world: str) -> tuple[float, float]:
        own_goal = "corridor" in world or "random," in world  # these draw their own endpoints
        base = MINIMAL_YAML.replace("targets:\n  - [1.5, 0.0, 0.0]\n", "") if own_goal else MINIMAL_YAML
        return world_cells(parse_scenario(base + world, "w.yaml"))

    assert cells("world: {generator: random_discs, count: 5, size_m: [10.0, 4.0], cell_m: 0.5}\n") == (
        21 * 9,
        5,
    )
    # A corridor of centre line 12 m fits a box whose sides sum to 12 m, plus its margins.
    corridor, discs = cells("world: {generator: corridor, length_m: 12.0, width_m: 1.0, cell_m: 0.1}\n")
    side = 12 / 2 + 2 + 1.0 + 0.4
    assert corridor == (math.ceil(side / 0.1) + 1) ** 2 and discs > 2 * 12 / 0.2
    cellular = "world: {generator: cellular, size_m: [9.0, 9.0], automaton_cell_m: 0.3}\n"
    assert cells(cellular.replace("}", ", endpoints: {mode: random, min_distance_m: 1.0}}"))[1] == 900


def test_the_bound_is_computed_before_any_world_is_built(monkeypatch):
    from seater_bench.scenario import worlds

    def refuse(*args, **kwargs):
        raise AssertionError("a world was built")

    monkeypatch.setattr(worlds, "scenario_world", refuse)
    message = refusal(MINIMAL_YAML + WORLD.format(count=10, side=500.0, cell=0.01))
    assert "world.cell_m" in message and "occupancy grid" in message


def test_run_options_are_bounded_too(tmp_path):
    config = write(
        tmp_path, "mppi.yaml", MINIMAL_YAML + "controller: {kind: mppi, params: {samples: 100000}}\n"
    )
    result = runner.invoke(app, ["run", str(config), "--horizon", "500"])
    assert "controller.params.samples" in one_error_line(result, "--horizon", "MPPI's rollouts")


def test_sweep_refuses_before_starting_and_writes_nothing(tmp_path):
    mppi = "controller: {kind: mppi, params: {samples: 100000, horizon_steps: 500}}\n"
    config = write(tmp_path, "mppi.yaml", MINIMAL_YAML + mppi)
    out = tmp_path / "out"
    result = runner.invoke(app, ["sweep", str(config), "--out", str(out)])
    one_error_line(result, "controller.params.samples", "expected at most 1024 MiB")
    assert not out.exists()


def test_a_file_of_too_many_plain_values_is_refused_before_its_tree_is_composed(monkeypatch):
    from seater_bench.scenario import loading

    monkeypatch.setattr(loading, "MAX_YAML_VALUES", 1000)  # the bound, small: a quick test
    monkeypatch.setattr(loading.yaml, "compose", lambda *a, **k: pytest.fail("composed"))
    values = "description: [" + ", ".join(["1"] * 1500) + "]\n"  # 3 kB, no alias
    message = refusal(MINIMAL_YAML + values)
    expected = "more than 1000 values (scalars, lists and mappings); expected a scenario (a few hundred)"
    assert message == f"big.yaml:8: {expected}"


def test_budget_table_in_the_docs_names_every_bound():
    from tests.helpers import ROOT

    page = (ROOT / "docs" / "validation.md").read_text()
    for value in (f"{cost_bound.RUN_MEMORY_BYTES >> 20} MiB", f"{cost_bound.MAX_PLANT_STEPS:,}"):
        assert value in page, value
    for constant in (
        "MPPI_BYTES_PER_POINT",
        "DWA_BYTES_PER_POINT",
        "TRACK_BYTES_PER_POINT",
        "NLP_BYTES_PER_NONZERO",
    ):
        assert f"{getattr(cost_bound, constant)} bytes" in page, constant


SIZES = st.one_of(st.integers(1, 10**7), st.floats(1e-7, 1e7, allow_nan=False), st.sampled_from([0, -1, "x"]))


@given(
    samples=SIZES,
    horizon=st.integers(1, 600),
    max_time=SIZES,
    rate=SIZES,
    count=SIZES,
    side=SIZES,
    cell=SIZES,
    kind=st.sampled_from(["mppi", "dwa", "nmpc"]),
)
@fuzz_settings(40)
def test_validate_of_sized_configs_exits_0_or_2_in_one_line_fast(
    tmp_path, samples, horizon, max_time, rate, count, side, cell, kind
):
    params = {"mppi": f", params: {{samples: {samples}}}", "dwa": f", params: {{v_samples: {samples}}}"}
    text = (
        MINIMAL_YAML.replace("horizon: [10]", f"horizon: [{horizon}]")
        + f"controller: {{kind: {kind}{params.get(kind, '')}}}\n"
        + f"stop: {{max_time_s: {max_time}}}\nloop: {{odometry_rate_hz: {rate}}}\n"
        + WORLD.format(count=count, side=side, cell=cell)
    )
    path = write(tmp_path, "sized.yaml", text)
    started = time.perf_counter()
    result = runner.invoke(app, ["validate", str(path)])
    assert time.perf_counter() - started < 5.0
    assert result.exception is None or isinstance(result.exception, SystemExit), repr(result.exception)
    assert result.exit_code in (0, 2) and "Traceback" not in result.output
    assert len([line for line in result.stderr.splitlines() if line.strip()]) <= 3, result.stderr


# --- physical bounds on the floats that size work ------------------------------------------------

UNIT = re.compile(r"_(m|s|hz|mps|radps|per_s2|mps2|radps2)$")
# Floats with a unit that size no work, and why they have no upper bound.
UNBOUNDED = {
    "origin_m": "a position, not a size",
    "com_offset_m": "a position of the centre of mass, not a size",
    "v_min_mps": "bounded below by -50 m/s and above by v_max_mps (a validator)",
}


def _numbers(schema: dict, defs: dict) -> list[dict]:
    if "$ref" in schema:
        return _numbers(defs[schema["$ref"].split("/")[-1]], defs)
    found = [schema] if schema.get("type") == "number" else []
    for key in ("anyOf", "oneOf", "allOf", "prefixItems"):
        for part in schema.get(key, []):
            found += _numbers(part, defs)
    if isinstance(schema.get("items"), dict):
        found += _numbers(schema["items"], defs)
    return found


def test_every_float_that_sizes_work_has_an_upper_bound():
    from seater_bench.scenario.loading import all_models

    unbounded = []
    for name, model in sorted(all_models().items()):
        schema = model.model_json_schema()
        for field, prop in schema.get("properties", {}).items():
            if not UNIT.search(field) or field in UNBOUNDED:
                continue
            for number in _numbers(prop, schema.get("$defs", {})):
                if not {"le", "lt", "maximum", "exclusiveMaximum"} & set(number):
                    unbounded.append(f"{name}.{field}")
    assert unbounded == []


@pytest.mark.parametrize(
    "extra, key",
    [
        ("vehicle: {v_max_mps: 60.0}\n", "vehicle.v_max_mps"),
        ("world: {generator: random_discs, count: 3, cell_m: 0.0001}\n", "world.cell_m"),
        ("plant: {type: mujoco, mujoco: {timestep_s: 0.000001}}\n", "plant.mujoco.timestep_s"),
        ("loop: {odometry_rate_hz: [50.0, 1000000.0]}\n", "loop.odometry_rate_hz[1]"),
        ("stop: {max_time_s: 100000.0}\n", "stop.max_time_s"),
        ("search: {dt_s: {low: 0.1, high: 20.0}}\n", "search.dt_s"),
    ],
)
def test_a_float_beyond_its_physical_bound_is_one_line(extra, key):
    message = refusal(MINIMAL_YAML + extra)
    assert f": {key}: " in message and "\n" not in message, message
