"""Sweep axes are counted, never built, to validate a study, and streamed to run it: the
loop's, the actuator's, the named controllers' and vehicles'; and a scenario file is bounded by
its number of values as well as its bytes, refused fast (docs/hardening.md)."""

import pytest

from seater_bench import parse_scenario
from seater_bench.errors import SeaterBenchError
from seater_bench.scenario.spec import count_runs, iter_planned
from tests.helpers import MINIMAL_YAML, measured_command

# The bounds of a whole command in a child (docs/hardening.md).
SECONDS, MEGABYTES = 5.0, 500


def axis(count: int, start: float = 1.0, step: float = 0.01) -> str:
    return "[" + ", ".join(f"{start + i * step:.6g}" for i in range(count)) + "]"


def loop_axes(*names: str, count: int = 100) -> str:
    text = "loop:\n" + "".join(f"  {name}: {axis(count)}\n" for name in names[:3])
    return text + "".join(f"  {name}: {axis(count, 0.0)}\n" for name in names[3:])


LOOP4 = loop_axes("wheel_radius_scale", "track_width_scale", "velocity_limit_scale", "actuation_delay_s")
LOOP3 = loop_axes("wheel_radius_scale", "track_width_scale", "velocity_limit_scale")


@pytest.mark.slow
def test_four_100_value_loop_axes_are_counted_and_refused_fast(tmp_path):
    (tmp_path / "s.yaml").write_text(MINIMAL_YAML + LOOP4)
    result = measured_command(tmp_path, "validate", "s.yaml")
    assert result.returncode == 2, result.stderr
    (line,) = result.stderr_lines()
    assert line.startswith("error: s.yaml:") and line.endswith(
        "grid: expands to 100000000 runs; expected at most 10000000 per scenario (split it)"
    ), line
    assert result.elapsed_s < SECONDS and result.peak_mb < MEGABYTES, result


@pytest.mark.slow
def test_a_million_loop_combinations_validate_and_stream_in_bounded_memory(tmp_path):
    (tmp_path / "s.yaml").write_text(MINIMAL_YAML + LOOP3)
    result = measured_command(tmp_path, "validate", "s.yaml")
    assert result.returncode == 0 and "(1000000 runs)" in result.stdout, result.stderr
    assert result.elapsed_s < SECONDS and result.peak_mb < MEGABYTES, result
    dry = measured_command(tmp_path, "sweep", "s.yaml", "--dry-run", "--out", str(tmp_path / "out"))
    assert dry.returncode == 0 and "1000000 runs to run" in dry.stdout, dry.stderr
    assert dry.elapsed_s < 2 * SECONDS and dry.peak_mb < MEGABYTES, dry


def test_loop_axes_stream_in_the_order_of_the_fields():
    scenario = parse_scenario(MINIMAL_YAML + LOOP3)
    assert scenario.loop.count() == count_runs(scenario) == 10**6
    runs = iter_planned(scenario)
    first = [next(runs).build().loop for _ in range(3)]
    assert [o.velocity_limit_scale for o in first] == [1.0, 1.01, 1.02]  # the last fastest
    assert {o.wheel_radius_scale for o in first} == {1.0}


def test_a_loop_value_that_its_delay_mode_does_not_use_is_named():
    text = MINIMAL_YAML + "loop:\n  slowdown: [1.0, 2.0]\n  delay_s: [0.0, 0.1]\n"
    with pytest.raises(SeaterBenchError, match="loop: delay_s is used by compute_delay: fixed only"):
        parse_scenario(text)


ACTUATOR_AXES = "plant:\n  actuator:\n" + "".join(
    f"    {name}: {axis(100, 0.0, 0.001)}\n" for name in ("deadband", "delay_s", "tau_s", "noise_sigma")
)


def test_an_actuator_of_four_100_value_axes_is_counted_not_built():
    with pytest.raises(SeaterBenchError, match="expands to 100000000 runs; expected at most 10000000"):
        parse_scenario(MINIMAL_YAML + ACTUATOR_AXES)


def test_an_actuator_stream_keeps_each_combination_once():
    text = MINIMAL_YAML + "plant:\n  actuator:\n    - {delay_s: [0.1, 0.2]}\n    - {delay_s: [0.2, 0.3]}\n"
    scenario = parse_scenario(text)
    delays = [planned.build().plant.actuator.delay_s for planned in iter_planned(scenario)]
    assert delays == [0.1, 0.2, 0.3] and count_runs(scenario) == 3


def test_a_list_of_actuator_sections_is_bounded_in_one_line():
    one = "    - {{delay_s: {}, tau_s: {}}}\n"
    sections = "".join(one.format(axis(100, i, 0.001), axis(20, 0.0)) for i in range(60))
    with pytest.raises(SeaterBenchError) as error:
        parse_scenario(MINIMAL_YAML + "plant:\n  actuator:\n" + sections)
    message = str(error.value)
    assert "\n" not in message and ": plant: actuator: a list of sections with" in message
    assert "120000 combinations in all; expected at most 100000" in message


def test_a_decel_without_accel_is_named_on_its_axis():
    text = MINIMAL_YAML + "plant:\n  actuator:\n    v: {decel_max_per_s2: [1.0, 2.0]}\n"
    with pytest.raises(SeaterBenchError, match="v: decel_max_per_s2 needs accel_max_per_s2"):
        parse_scenario(text)


@pytest.mark.slow
def test_a_300000_key_scenario_is_refused_fast(tmp_path):
    (tmp_path / "s.yaml").write_text("name: x\n" + "".join(f"k{i}: {i}\n" for i in range(300_000)))
    result = measured_command(tmp_path, "validate", "s.yaml")
    assert result.returncode == 2 and len(result.stderr_lines()) == 1, result.stderr
    assert "more than 100000 values" in result.stderr
    assert result.elapsed_s < SECONDS and result.peak_mb < MEGABYTES, result


def test_yaml_that_libyaml_refuses_keeps_pyyaml_s_message():
    with pytest.raises(SeaterBenchError, match=r"<string>:2: not valid YAML"):
        parse_scenario("name: x\n  bad: [\n")
