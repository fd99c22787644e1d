"""Plugin controllers: loaded by `module:Factory` and by entry point, run through a sweep, their
version in the run id, and every bad plugin path one line and exit 2."""

import os
import re
import subprocess
import sys
import textwrap

import pandas as pd
import pytest
from hypothesis import given
from hypothesis import strategies as st
from typer.testing import CliRunner

from seater_bench import expand, parse_scenario
from seater_bench.cli import app
from seater_bench.errors import SeaterBenchError
from seater_bench.scenario import plugin_loader
from seater_bench.scenario.controller_kinds import KINDS
from tests.helpers import MINIMAL_YAML, ROOT, fuzz_settings, write

runner = CliRunner()

PLUGIN = textwrap.dedent(
    """\
    import numpy as np
    from seater_bench.control.interface import timed

    class Straight:
        def __init__(self, speed):
            self.speed = speed

        def start(self, spec):
            return 0  # the state: steps taken

        def compute(self, observation, state):
            def law(obs, steps):
                dx = obs.target[0] - obs.measured[0]
                return np.array([min(self.speed, dx), 0.0]), steps + 1, None, abs(dx)
            return timed(law, observation, state)

    def Factory(options):
        return Straight(float(options.get("speed", 0.5)))

    def NotAController(options):
        return 42
    """
)


def make_package(root, version="0.1"):
    """A package `toyplug` and a dist-info that registers its Factory as entry point `toy`."""
    (root / "toyplug").mkdir(exist_ok=True)
    (root / "toyplug" / "__init__.py").write_text(PLUGIN)
    dist = root / "toyplug-0.dist-info"
    dist.mkdir(exist_ok=True)
    (dist / "METADATA").write_text(f"Metadata-Version: 2.1\nName: toyplug\nVersion: {version}\n")
    (dist / "top_level.txt").write_text("toyplug\n")
    (dist / "entry_points.txt").write_text("[seater_bench.controllers]\ntoy = toyplug:Factory\n")
    plugin_loader._resolved.cache_clear()


def plugin_yaml(factory: str, options: str = "{speed: 0.5}") -> str:
    return (
        MINIMAL_YAML
        + f"controller:\n  kind: plugin\n  params: {{factory: '{factory}', options: {options}}}\n"
    )


@pytest.fixture
def package(tmp_path, monkeypatch):
    make_package(tmp_path)
    monkeypatch.syspath_prepend(str(tmp_path))
    yield tmp_path
    sys.modules.pop("toyplug", None)
    plugin_loader._resolved.cache_clear()


@pytest.mark.slow
@pytest.mark.parametrize("factory", ["toyplug:Factory", "toy"])
def test_a_plugin_runs_a_sweep(package, tmp_path, factory):
    config = write(tmp_path, "plugin.yaml", plugin_yaml(factory))
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(package), str(ROOT)])}
    done = subprocess.run(
        [
            sys.executable,
            "-m",
            "seater_bench",
            "sweep",
            str(config),
            "--out",
            str(tmp_path / "out"),
            "--workers",
            "2",
        ],
        capture_output=True,
        text=True,
        env=env,
        timeout=300,
    )
    assert done.returncode == 0, done.stderr
    runs = pd.read_csv(tmp_path / "out" / "runs.csv")
    assert list(runs["status"]) == ["ok"] and runs["reached"].all()
    # Straight drives at 0.5 m/s, then the remaining distance per second: 1.5 m in a few steps.
    assert runs["steps"].iloc[0] <= 10 and runs["solver_iterations_total"].iloc[0] == runs["steps"].iloc[0]


def test_the_run_id_hashes_the_plugin_version(package):
    first = expand(parse_scenario(plugin_yaml("toy")))[0]
    assert first.controller.params.version.startswith("toyplug 0.1 sha256 ")
    make_package(package, version="0.2")
    second = expand(parse_scenario(plugin_yaml("toy")))[0]
    assert second.controller.params.version.startswith("toyplug 0.2 sha256 ")
    assert first.run_id != second.run_id and first.case_id == second.case_id
    other_options = expand(parse_scenario(plugin_yaml("toy", "{speed: 0.4}")))[0]
    assert other_options.run_id != second.run_id


def test_a_module_without_a_distribution_hashes_its_version_or_source(tmp_path, monkeypatch):
    (tmp_path / "loose.py").write_text(PLUGIN + "__version__ = '7'\n")
    (tmp_path / "bare.py").write_text(PLUGIN)
    monkeypatch.syspath_prepend(str(tmp_path))
    loose = parse_scenario(plugin_yaml("loose:Factory")).controller.params
    bare = parse_scenario(plugin_yaml("bare:Factory")).controller.params
    assert loose.version.startswith("loose 7 sha256 ") and bare.version.startswith("bare sha256 ")


def test_a_plugin_edited_in_place_under_the_same_version_is_a_new_run(tmp_path, monkeypatch):
    from seater_bench.scenario import plugin_loader

    (tmp_path / "edited.py").write_text(PLUGIN + "__version__ = '1'\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    before = expand(parse_scenario(plugin_yaml("edited:Factory")))[0]
    (tmp_path / "edited.py").write_text(PLUGIN + "__version__ = '1'\nSPEED = 2.0  # an edit\n")
    plugin_loader._resolved.cache_clear()  # a new process would resolve it afresh
    after = expand(parse_scenario(plugin_yaml("edited:Factory")))[0]
    assert before.controller.params.version.split(" sha256 ")[0] == "edited 1"
    assert after.controller.params.version != before.controller.params.version
    assert after.run_id != before.run_id and after.case_id == before.case_id


@pytest.mark.parametrize(
    "factory, expected",
    [
        ("no_such_module_xyz:Factory", "does not import"),
        ("toyplug:Missing", "has no attribute 'Missing'"),
        ("toyplug:NotAController", "expected a controller with start(spec) and compute"),
        ("no-such-entry-point", "no entry point of that name"),
        ("toyplug:PLUGIN_NOT_THERE.x", "has no attribute"),
    ],
)
def test_a_bad_plugin_path_is_one_line_and_exit_2(package, tmp_path, factory, expected):
    config = write(tmp_path, "bad.yaml", plugin_yaml(factory))
    for command in (["validate", str(config)], ["run", str(config)]):
        result = runner.invoke(app, command)
        assert result.exit_code == 2, result.output
        lines = [line for line in result.stderr.splitlines() if line.strip()]
        assert len(lines) == 1 and "controller.params" in lines[0] and expected in lines[0], result.stderr


def test_a_plugin_that_returns_no_decision_is_one_error(package, tmp_path):
    (package / "toyplug" / "__init__.py").write_text(
        PLUGIN.replace("return timed(law, observation, state)", "return (1.0, 0.0)")
    )
    sys.modules.pop("toyplug", None)
    plugin_loader._resolved.cache_clear()
    result = runner.invoke(app, ["run", str(write(tmp_path, "p.yaml", plugin_yaml("toyplug:Factory")))])
    assert result.exit_code == 2 and "expected a seater_bench.control.interface.Decision" in result.stderr


_KEYS = st.sampled_from(["samples", "lookahead_m", "factory", "v_samples", "temperature", "kind", "bogus"])
_VALUES = st.one_of(st.integers(-5, 2000), st.floats(allow_nan=True), st.text(max_size=8), st.booleans())


@fuzz_settings(60)
@given(
    kind=st.one_of(st.sampled_from(KINDS), st.text(max_size=10)),
    params=st.one_of(st.none(), st.dictionaries(_KEYS, _VALUES, max_size=3), st.integers()),
)
def test_any_controller_kind_input_is_valid_or_one_line(kind, params):
    section = {"kind": kind} if params is None else {"kind": kind, "params": params}
    import yaml

    text = MINIMAL_YAML + yaml.safe_dump({"controller": section})
    try:
        scenario = parse_scenario(text, "k.yaml")
    except SeaterBenchError as error:
        message = str(error)
        assert "\n" not in message and message.startswith("k.yaml")
        return
    assert scenario.controller.kind == kind
    assert (scenario.controller.params is None) == (kind == "nmpc")
    if kind != "nmpc":
        assert scenario.controller.params.kind == kind


def test_run_with_a_plugin_whose_compute_raises_is_one_line_and_exit_2(tmp_path, monkeypatch):
    (tmp_path / "raising.py").write_text(
        PLUGIN.replace("return timed(law, observation, state)", "raise KeyError('no map')")
    )
    monkeypatch.syspath_prepend(str(tmp_path))
    config = write(tmp_path, "raising.yaml", plugin_yaml("raising:Factory"))
    result = runner.invoke(app, ["run", str(config)])
    assert result.exit_code == 2, result.output
    (line,) = result.output.strip().splitlines()
    # run in a child process (never in the command's): the line names the run
    assert re.fullmatch(
        r"error: run [0-9a-f]{16}: controller plugin Straight: compute failed at step 0: KeyError: 'no map'",
        line,
    ), line


def test_one_plugin_named_in_two_places_of_a_controller_axis_is_one_line(package, tmp_path):
    """By its entry point in one block and by module:Factory in another: one plugin, twice."""
    from typer.testing import CliRunner

    from seater_bench.cli import app
    from tests.helpers import one_error_line

    blocks = (
        "controllers:\n"
        "  by-entry: {kind: plugin, params: {factory: toy, options: {speed: 0.5}}}\n"
        "  by-path: {kind: plugin, params: {factory: 'toyplug:Factory', options: {speed: 0.5}}}\n"
    )
    config = write(tmp_path, "two.yaml", MINIMAL_YAML + blocks)
    result = CliRunner().invoke(app, ["validate", str(config)])
    one_error_line(result, "two.yaml:", "controllers.by-path", "the same controller as controllers.by-entry")
    other = write(
        tmp_path,
        "other.yaml",
        MINIMAL_YAML + blocks.replace("speed: 0.5}}}\n  by-path", "speed: 0.4}}}\n  by-path"),
    )
    assert CliRunner().invoke(app, ["validate", str(other)]).exit_code == 0  # other options: two controllers
