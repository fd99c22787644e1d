"""Property-based fuzzing of the scenario inputs: YAML trees, byte-mutated shipped configs, and
`run`/`sweep` option values. The property, for every input: a Scenario or one SeaterBenchError
line (through the CLI: exit 0 or 2, at most 3 lines on stderr, no traceback), within 5 s and
500 MB. Budgets are small and seeds fixed so that these run in `make test`; set
FUZZ_EXAMPLES (make fuzz) for a longer run. Every failure found is kept as an @example."""

import resource
import time

import pytest
from hypothesis import example, given
from hypothesis import strategies as st
from typer.testing import CliRunner

from seater_bench import parse_scenario
from seater_bench.cli import app
from seater_bench.errors import SeaterBenchError
from seater_bench.scenario.loading import load_scenario
from seater_bench.scenario.schema import MAX_HORIZON, MAX_STEPS, Scenario
from tests.helpers import CONFIGS, MINIMAL_YAML, copy_pieces, fuzz_settings

runner = CliRunner()
SECONDS, MEGABYTES = 5.0, 500
SHIPPED = {path.name: path.read_bytes() for path in sorted(CONFIGS.glob("*.yaml"))}


def _peak_mb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


class Bounded:
    """Time and peak-memory bounds of one example (ru_maxrss only grows: its growth is the bound)."""

    def __enter__(self):
        self.started, self.peak = time.perf_counter(), _peak_mb()
        return self

    def __exit__(self, *exc):
        assert time.perf_counter() - self.started < SECONDS
        assert _peak_mb() - self.peak < MEGABYTES


def parses_or_one_line(text: str) -> None:
    with Bounded():
        try:
            assert isinstance(parse_scenario(text, "fuzz.yaml"), Scenario)
        except SeaterBenchError as exc:
            message = str(exc)
            assert message and "\n" not in message, message
            assert message.startswith("fuzz.yaml"), message


def cli_ends_cleanly(arguments: list[str]):
    with Bounded():
        result = runner.invoke(app, arguments)
    # CliRunner catches what escapes the command: any exception but SystemExit is a traceback.
    assert result.exception is None or isinstance(result.exception, SystemExit), repr(result.exception)
    assert result.exit_code in (0, 2), (result.exit_code, result.output)
    assert "Traceback" not in result.output
    assert len([line for line in result.stderr.splitlines() if line.strip()]) <= 3, result.stderr
    return result


# --- scenario YAML as structure-aware trees -------------------------------------------------------

PLAIN_SCALARS = st.sampled_from(
    [
        "~",
        "null",
        "true",
        "no",
        "On",
        "0",
        "-0",
        "1",
        "0x1F",
        "0o17",
        "017",
        "1_000",
        "+12",
        "0.5",
        ".5",
        "1e-3",
        "1.0e-9",
        "1e999",
        "-1e999",
        ".nan",
        ".inf",
        "-.inf",
        "9" * 5000,
        "1" + "0" * 400,
        "2020-01-01",
        "2020-13-45",
        "2001-12-14t21:59:43.10-05:00",
        "12:30:00",
        "'quoted'",
        '"a\\x00b"',
        '"\\uD800"',
        "é",
        "a b",
        "=",
        "<<",
        "!!str 1",
        "!!int abc",
        "!!float x",
        "!!bool maybe",
        "!!binary aGk=",
        "!!timestamp 2020",
        "!!null x",
        "!foo x",
        "!!python/object:os.system x",
        "!!set {a, b}",
        "!!omap [a: 1]",
        "!!pairs [a: 1]",
        "tiny",
        "[]",
        "{}",
        "*undefined",
        "&anchor 1",
        "? a",
    ]
)
NUMBERS = st.one_of(
    st.integers(min_value=-(10**30), max_value=10**30).map(str),
    st.floats(allow_nan=True, allow_infinity=True).map(repr),
)
DEEP = st.tuples(st.integers(0, 6000), st.sampled_from(["[", "{a: "])).map(
    lambda depth_open: (
        depth_open[1] * depth_open[0] + "1" + ("]" if depth_open[1] == "[" else "}") * depth_open[0]
    )
)


def _flow(children):
    keys = st.one_of(PLAIN_SCALARS, children.map(lambda c: f"? {c}"))
    return st.one_of(
        st.lists(children, max_size=4).map(lambda items: "[" + ", ".join(items) + "]"),
        st.lists(st.tuples(keys, children), max_size=4).map(
            lambda pairs: "{" + ", ".join(f"{k}: {v}" for k, v in pairs) + "}"
        ),
        st.tuples(st.sampled_from(["&a ", "&b ", "!!seq ", "!!map ", "!t "]), children).map("".join),
        st.just("*a"),
    )


VALUES = st.recursive(st.one_of(PLAIN_SCALARS, NUMBERS, DEEP), _flow, max_leaves=12)
KEYS = st.sampled_from(
    [
        "name",
        "grid",
        "start",
        "targets",
        "waypoints",
        "obstacles",
        "noise",
        "stop",
        "plant",
        "vehicle",
        "controller",
        "thresholds",
        "description",
        "? [a, b]",
        "? {a: 1}",
        "1",
        "~",
        "<<",
    ]
)


@given(entries=st.lists(st.tuples(KEYS, VALUES), max_size=4), keep=st.booleans())
@fuzz_settings(60)
@example(entries=[("? [a, b]", "2")], keep=True)
@example(entries=[("description", "[" * 5000 + "]" * 5000)], keep=True)
@example(entries=[("description", "9" * 5000)], keep=True)
@example(entries=[("description", "&a [*a]")], keep=True)
@example(entries=[("description", "2020-13-45")], keep=True)
@example(entries=[("grid", "{? [1]: 2}")], keep=False)
@example(entries=[("name", "!!bool maybe")], keep=False)
@example(entries=[("name", "!!timestamp 2020")], keep=True)
@example(entries=[("description", "'" + "x" * 100_000 + "'"), ("grid", "1")], keep=True)
def test_scenario_yaml_trees_parse_or_fail_in_one_line(entries, keep):
    """Generated top-level entries, added to a valid scenario or making up the whole file."""
    lines = [f"{key}: {value}" if not key.startswith("?") else f"{key}\n: {value}" for key, value in entries]
    parses_or_one_line((MINIMAL_YAML if keep else "") + "\n".join(lines) + "\n")


@given(document=VALUES)
@fuzz_settings(40)
@example(document="&a [*a, *a]")
def test_a_whole_document_of_any_shape_parses_or_fails_in_one_line(document):
    parses_or_one_line(document)


@given(entries=st.lists(st.tuples(KEYS, VALUES), max_size=3))
@fuzz_settings(20)
@example(entries=[("? [a, b]", "2")])
@example(entries=[("description", "{a: " * 5000 + "1" + "}" * 5000)])
def test_validate_of_yaml_trees_exits_0_or_2_in_one_line(tmp_path, entries):
    lines = [f"{key}: {value}" if not key.startswith("?") else f"{key}\n: {value}" for key, value in entries]
    path = tmp_path / "tree.yaml"
    path.write_text(MINIMAL_YAML + "\n".join(lines) + "\n")
    result = cli_ends_cleanly(["validate", str(path)])
    assert result.exit_code == 0 or str(path) in result.stderr


# --- byte-level mutations of the shipped configs --------------------------------------------------

MUTATION = st.tuples(
    st.sampled_from(["flip", "insert", "delete", "duplicate", "truncate"]),
    st.integers(0, 10**6),
    st.integers(1, 64),
    st.binary(min_size=1, max_size=8),
)


def _mutate(data: bytes, mutation) -> bytes:
    kind, at, length, payload = mutation
    at %= max(len(data), 1)
    if kind == "flip":
        return data[:at] + bytes([data[at] ^ payload[0]]) + data[at + 1 :] if data else payload
    if kind == "insert":
        return data[:at] + payload + data[at:]
    if kind == "delete":
        return data[:at] + data[at + length :]
    if kind == "duplicate":
        return data[:at] + data[at : at + length] * 3 + data[at:]
    return data[:at]


@given(name=st.sampled_from(sorted(SHIPPED)), mutations=st.lists(MUTATION, min_size=1, max_size=4))
@fuzz_settings(60)
@example(name="ci.yaml", mutations=[("insert", 0, 1, b"? [a, b]\n: 2\n")])
@example(name="ci.yaml", mutations=[("insert", 0, 1, b"\xff\xfe")])
@example(name="ci.yaml", mutations=[("insert", 0, 1, b"\x00")])
def test_mutated_shipped_configs_load_or_fail_in_one_line(tmp_path, name, mutations):
    data = SHIPPED[name]
    for mutation in mutations:
        data = _mutate(data, mutation)
    path = tmp_path / name
    path.write_bytes(data)
    copy_pieces(tmp_path)  # what its extends: names
    with Bounded():
        try:
            load_scenario(path)
        except SeaterBenchError as exc:
            assert "\n" not in str(exc) and str(path) in str(exc), str(exc)


@given(name=st.sampled_from(sorted(SHIPPED)), mutations=st.lists(MUTATION, min_size=1, max_size=3))
@fuzz_settings(25)
@example(name="ci.yaml", mutations=[("insert", 0, 1, b"description: " + b"[" * 5000 + b"\n")])
def test_validate_of_mutated_configs_exits_0_or_2_in_one_line(tmp_path, name, mutations):
    data = SHIPPED[name]
    for mutation in mutations:
        data = _mutate(data, mutation)
    path = tmp_path / name
    path.write_bytes(data)
    copy_pieces(tmp_path)
    result = cli_ends_cleanly(["validate", str(path)])
    assert result.exit_code == 0 or str(path) in result.stderr


# --- option values through the CLI ----------------------------------------------------------------

OPTION_TEXT = st.one_of(
    NUMBERS,
    st.sampled_from(
        ["nan", "inf", "-inf", "1e-300", "1e309", "100000", "0", "-1", "", " ", "0x10", "1_0", "--dt", "ä"]
    ),
    st.text(max_size=8),
)


class _Accepted(Exception):
    """Raised by the stand-in simulate(): the options passed every check."""


@pytest.fixture
def accepted(monkeypatch):
    """simulate() replaced: the property is about the options, not minutes of closed loop."""
    seen = []

    def simulate(spec, timeout_s=None):
        seen.append(spec)
        raise _Accepted

    monkeypatch.setattr("seater_bench.sim.closed_loop.simulate", simulate)
    return seen


@pytest.fixture(scope="module")
def run_config(tmp_path_factory):
    path = tmp_path_factory.mktemp("fuzz") / "run.yaml"
    path.write_text(MINIMAL_YAML)
    return path


@given(
    options=st.dictionaries(
        st.sampled_from(["--dt", "--horizon", "--target", "--seed"]), OPTION_TEXT, max_size=4
    )
)
@fuzz_settings(60)
@example(options={"--horizon": "100000"})
@example(options={"--dt": "1e-300"})
@example(options={"--seed": "-1"})
def test_run_options_are_checked_or_refused_in_one_line(accepted, run_config, options):
    arguments = ["run", str(run_config)] + [part for pair in options.items() for part in pair]
    with Bounded():
        result = runner.invoke(app, arguments)
    if isinstance(result.exception, _Accepted):
        spec = accepted[-1]
        assert 1 <= spec.horizon <= MAX_HORIZON and spec.max_steps <= MAX_STEPS + 1, spec
        return
    assert result.exception is None or isinstance(result.exception, SystemExit), repr(result.exception)
    assert result.exit_code == 2, (result.exit_code, result.output)
    assert "Traceback" not in result.output
    assert 1 <= len([line for line in result.stderr.splitlines() if line.strip()]) <= 3, result.stderr


@given(timeout=OPTION_TEXT)
@fuzz_settings(30)
@example(timeout="nan")
def test_sweep_timeout_values_are_checked_or_refused_in_one_line(tmp_path, run_config, timeout):
    cli_ends_cleanly(
        ["sweep", str(run_config), "--dry-run", "--out", str(tmp_path / "o"), "--timeout", timeout]
    )
