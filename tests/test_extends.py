"""`extends:`: scenario files deep-merged over the pieces they name, with errors that name the
file and line of the chain where a bad key was written (docs/scenarios.md#extends)."""

import functools
import os
import textwrap
from pathlib import Path

import pytest
from hypothesis import example, given
from hypothesis import strategies as st
from typer.testing import CliRunner

from seater_bench import SeaterBenchError, load_scenario, parse_scenario
from seater_bench.cli import app
from seater_bench.scenario.compose import MAX_EXTENDS_FILES, deep_merge, split_variant
from seater_bench.scenario.loading import compose_file
from tests.helpers import CONFIGS, MINIMAL_YAML, ROOT, fuzz_settings, scenario_id, shipped_scenarios

runner = CliRunner()


def files(root, **texts):
    """Write each `name=text` under root (`__` in a name is a folder separator); the first path."""
    paths = []
    for name, text in texts.items():
        path = root / name.replace("__", "/").replace("_yaml", ".yaml")
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(textwrap.dedent(text))
        paths.append(path)
    return paths[0]


def error_of(path) -> str:
    with pytest.raises(SeaterBenchError) as caught:
        load_scenario(path)
    message = str(caught.value)
    assert "\n" not in message
    return message


def validate_line(path) -> str:
    result = runner.invoke(app, ["validate", str(path)])
    assert result.exit_code == 2, result.output
    assert result.exception is None or isinstance(result.exception, SystemExit)
    (line,) = [line for line in result.stderr.splitlines() if line.strip()]
    return line


# --- merging ------------------------------------------------------------------------------------


def test_mappings_merge_and_everything_else_is_replaced():
    low = {"a": {"x": 1, "y": [1, 2, 3], "z": {"deep": 1}}, "b": [1], "c": {"k": 1}}
    high = {"a": {"y": [9], "z": {"more": 2}}, "b": [2, 3], "c": None, "d": 4}
    assert deep_merge(low, high) == {
        "a": {"x": 1, "y": [9], "z": {"deep": 1, "more": 2}},
        "b": [2, 3],
        "c": None,
        "d": 4,
    }
    assert low["a"]["z"] == {"deep": 1}  # neither side is changed


def test_a_file_is_merged_over_its_pieces_in_order(tmp_path):
    top = files(
        tmp_path,
        s_yaml=MINIMAL_YAML
        + "extends: [base/vehicle.yaml, base/noise.yaml]\nnoise: {seeds: 3}\nvehicle: {v_max_mps: 0.5}\n",
        base__vehicle_yaml="vehicle: {diameter_m: 0.4, v_max_mps: 0.7}\nnoise: {seeds: 9}\n",
        base__noise_yaml="noise: {control_rel: 0.1, localisation_sigma_m: 0.02, seeds: 2}\n",
    )
    scenario = load_scenario(top)
    assert scenario.vehicle.diameter_m == 0.4 and scenario.vehicle.v_max_mps == 0.5
    assert scenario.noise.control_rel == 0.1 and scenario.noise.seed_list() == [0, 1, 2]


def test_lists_are_replaced_not_merged(tmp_path):
    top = files(
        tmp_path,
        s_yaml=MINIMAL_YAML + "extends: base.yaml\n",
        base_yaml="targets: [[1.0, 1.0, 0.0], [2.0, 0.0, 0.0]]\ngrid: {dt_s: [0.1, 0.2], horizon: [5]}\n",
    )
    scenario = load_scenario(top)
    assert scenario.targets == [(1.5, 0.0, 0.0)]  # the file's one target, not three
    assert scenario.grid.dt_s == [0.5] and scenario.grid.horizon == [10]


def test_pieces_are_relative_to_the_file_that_names_them_and_chain(tmp_path):
    top = files(
        tmp_path,
        study__s_yaml=MINIMAL_YAML + "extends: pieces/car.yaml\n",
        study__pieces__car_yaml="extends: common/vehicle.yaml\nvehicle: {model: bicycle}\n",
        study__pieces__common__vehicle_yaml="vehicle: {diameter_m: 0.3, wheelbase_m: 0.4}\n",
    )
    scenario = load_scenario(top)
    assert scenario.vehicle.model == "bicycle" and scenario.vehicle.wheelbase_m == 0.4


def test_a_piece_reached_twice_is_applied_once_at_its_first_place(tmp_path):
    # a and b both extend common; b's own keys must not be undone by common coming back.
    top = files(
        tmp_path,
        s_yaml=MINIMAL_YAML + "extends: [a.yaml, b.yaml]\n",
        a_yaml="extends: common.yaml\nnoise: {seeds: 4}\n",
        b_yaml="extends: common.yaml\nsafety_margin_m: 0.1\n",
        common_yaml="noise: {seeds: 1}\nsafety_margin_m: 0.0\n",
    )
    scenario = load_scenario(top)
    assert scenario.noise.seed_list() == [0, 1, 2, 3] and scenario.safety_margin_m == 0.1
    assert [layer.source for layer in compose_file(top).layers] == [
        str(tmp_path / name) for name in ("common.yaml", "a.yaml", "b.yaml", "s.yaml")
    ]


def test_parse_scenario_reads_pieces_from_base_dir_or_the_current_folder(tmp_path, monkeypatch):
    files(tmp_path, piece_yaml="safety_margin_m: 0.2\n")
    text = MINIMAL_YAML + "extends: piece.yaml\n"
    assert parse_scenario(text, "x.yaml", base_dir=tmp_path).safety_margin_m == 0.2
    monkeypatch.chdir(tmp_path)
    assert parse_scenario(text).safety_margin_m == 0.2


def test_the_id_depends_on_the_merged_content_only(tmp_path):
    from seater_bench import expand

    inline = files(tmp_path, inline_yaml=MINIMAL_YAML + "safety_margin_m: 0.1\nnoise: {seeds: 2}\n")
    split = files(
        tmp_path,
        split_yaml=MINIMAL_YAML + "extends: p.yaml\nnoise: {seeds: 2}\n",
        p_yaml="safety_margin_m: 0.1\nnoise: {seeds: 7}\n",
    )
    assert load_scenario(inline) == load_scenario(split)
    assert [s.run_id for s in expand(load_scenario(inline))] == [
        s.run_id for s in expand(load_scenario(split))
    ]


# --- errors name the file and line of the chain ----------------------------------------------------


def test_a_bad_key_in_a_piece_names_the_piece_and_its_line(tmp_path):
    top = files(
        tmp_path,
        s_yaml=MINIMAL_YAML + "extends: base/vehicle.yaml\n",
        base__vehicle_yaml="# the vehicle\nvehicle:\n  diameter_m: 0.3\n  v_max_mps: -0.6\n",
    )
    message = error_of(top)
    assert message.startswith(f"{tmp_path}/base/vehicle.yaml:4 (via {top}): vehicle.v_max_mps: ")
    assert validate_line(top).startswith(f"error: {tmp_path}/base/vehicle.yaml:4 (via {top}): ")


def test_a_key_the_file_overrides_is_named_in_the_file(tmp_path):
    top = files(
        tmp_path,
        s_yaml=MINIMAL_YAML + "extends: p.yaml\nvehicle:\n  v_max_mps: -1.0\n",
        p_yaml="vehicle:\n  diameter_m: 0.3\n  v_max_mps: 0.6\n",
    )
    assert error_of(top).startswith(f"{top}:10: vehicle.v_max_mps: ")


def test_an_unknown_key_of_a_piece_and_a_list_it_replaced(tmp_path):
    top = files(
        tmp_path,
        s_yaml="name: s\nextends: p.yaml\ntargets:\n  - [1.5, 0.0]\n",
        p_yaml="grid: {dt_s: [0.5], horizon: [10]}\ncontroler: {}\ntargets:\n  - [1.0, 0.0, 0.0]\n",
    )
    message = error_of(top)
    # The first problem pydantic reports; either names its own file and line.
    assert message.startswith(
        (f"{tmp_path}/p.yaml:2 (via {top}): controler: unknown key", f"{top}:4: targets[0]")
    )
    top.write_text("name: s\nextends: p.yaml\ntargets:\n  - [1.5, 0.0, 0.0]\n")
    assert error_of(top).startswith(
        f"{tmp_path}/p.yaml:2 (via {top}): controler: unknown key (allowed here: "
    )


def test_a_missing_key_is_placed_at_its_parent_in_the_piece(tmp_path):
    top = files(
        tmp_path,
        s_yaml=MINIMAL_YAML + "extends: p.yaml\n",
        p_yaml="\nobstacles:\n  - y: 1.0\n    diameter_m: 0.2\n",
    )
    assert error_of(top) == f"{tmp_path}/p.yaml:3 (via {top}): obstacles[0].x: required key is missing"


def test_a_problem_found_after_validation_names_the_piece(tmp_path):
    top = files(
        tmp_path,
        s_yaml=MINIMAL_YAML + "extends: p.yaml\n",
        p_yaml="obstacles:\n  - {x: 1.5, y: 0.0, diameter_m: 0.2}\n",
    )
    assert error_of(top).startswith(
        f"{tmp_path}/p.yaml:2 (via {top}): obstacles[0]: obstacle at (1.5, 0.0) overlaps"
    )


def test_bad_yaml_in_a_piece_names_the_piece(tmp_path):
    top = files(
        tmp_path, s_yaml=MINIMAL_YAML + "extends: p.yaml\n", p_yaml="noise: {seeds: 2}\nnoise: {seeds: 3}\n"
    )
    assert error_of(top) == f"{tmp_path}/p.yaml:2: noise: key given twice"
    (tmp_path / "p.yaml").write_text("noise: [1\n")
    assert error_of(top).startswith(f"{tmp_path}/p.yaml:2: not valid YAML: ")
    (tmp_path / "p.yaml").write_text("- 1\n")
    assert error_of(top) == f"{tmp_path}/p.yaml: expected a mapping of scenario fields at the top level"
    (tmp_path / "p.yaml").write_bytes(b"noise: {seeds: 2}\n\xff\n")
    assert error_of(top).startswith(f"{tmp_path}/p.yaml:2: not UTF-8 text")


@pytest.mark.parametrize(
    "extends, expected",
    [
        ("3", "s.yaml:8: extends: expected a file name or a list of them, got 3"),
        (
            "{a: b.yaml}",
            "s.yaml:8: extends: expected a file name or a list of them, got {'a': 'b.yaml'}",
        ),
        ("[p.yaml, 2]", "s.yaml:8: extends[1]: expected a file name, got 2"),
        ("[p.yaml, [q.yaml]]", "s.yaml:8: extends[1]: expected a file name, got ['q.yaml']"),
        ("''", "s.yaml:8: extends: expected a file name, got ''"),
        ("~", "s.yaml:8: extends: expected a file name or a list of them, got None"),
        ("nope.yaml", "s.yaml:8: extends: nope.yaml: no such file (looked for {root}/nope.yaml)"),
        ("sub", "s.yaml:8: extends: sub: is a folder; expected a scenario file"),
        (
            '"a\\0b.yaml"',
            "s.yaml:8: extends: 'a\\x00b.yaml': not a file name this system can open (embedded null byte)",
        ),
        ('"a\\nb.yaml"', "s.yaml:8: extends: 'a\\nb.yaml': no such file (looked for '{root}/a\\nb.yaml')"),
        (
            "x" * 300,
            "s.yaml:8: extends: '"
            + "x" * 99
            + "...: not a file name this system can open (File name too long)",
        ),
    ],
)
def test_a_bad_extends_is_one_line_naming_its_line(tmp_path, extends, expected):
    (tmp_path / "sub").mkdir()
    files(tmp_path, p_yaml="safety_margin_m: 0.1\n")
    top = files(tmp_path, s_yaml=MINIMAL_YAML + f"extends: {extends}\n")
    expected = f"{tmp_path}/" + expected.replace("{root}", str(tmp_path))
    assert error_of(top) == expected
    assert validate_line(top) == f"error: {expected}"


@pytest.mark.parametrize(
    "pieces, expected",
    [
        ({"s_yaml": "extends: s.yaml\n"}, "s.yaml:1: extends: s.yaml: a cycle: {r}/s.yaml -> {r}/s.yaml"),
        (
            {"s_yaml": "extends: [p.yaml]\n", "p_yaml": "extends: s.yaml\n"},
            "p.yaml:1: extends: s.yaml: a cycle: {r}/s.yaml -> {r}/p.yaml -> {r}/s.yaml",
        ),
        (
            {
                "s_yaml": "extends: a/p.yaml\n",
                "a__p_yaml": "extends: ../b/q.yaml\n",
                "b__q_yaml": "x: 1\nextends: ../a/p.yaml\n",
            },
            "b/q.yaml:2: extends: ../a/p.yaml: a cycle: "
            "{r}/s.yaml -> {r}/a/p.yaml -> {r}/b/q.yaml -> {r}/a/p.yaml",
        ),
    ],
)
def test_a_cycle_is_one_line(tmp_path, pieces, expected):
    top = files(tmp_path, **pieces)
    expected = f"{tmp_path}/" + expected.replace("{r}", str(tmp_path))
    assert error_of(top) == expected
    assert validate_line(top) == f"error: {expected}"


def test_a_path_outside_the_files_folder_needs_extends_root(tmp_path):
    files(tmp_path, shared__vehicle_yaml="vehicle: {diameter_m: 0.4}\n")
    top = files(tmp_path, study__s_yaml=MINIMAL_YAML + "extends: ../shared/vehicle.yaml\n")
    message = error_of(top)
    assert message.startswith(
        f"{top}:8: extends: ../shared/vehicle.yaml: outside {tmp_path}/study, the folder of "
    )
    assert "extends_root:" in message
    assert validate_line(top) == f"error: {message}"
    top.write_text(MINIMAL_YAML + "extends_root: ..\nextends: ../shared/vehicle.yaml\n")
    assert load_scenario(top).vehicle.diameter_m == 0.4
    # extends_root names the one folder allowed, not anywhere.
    files(tmp_path.parent, elsewhere_yaml="safety_margin_m: 0.1\n")
    top.write_text(MINIMAL_YAML + f"extends_root: ..\nextends: ../../{tmp_path.parent.name}/elsewhere.yaml\n")
    assert "outside" in error_of(top)


def test_absolute_paths_and_links_that_leave_the_tree_are_refused(tmp_path):
    outside = files(tmp_path, out__p_yaml="safety_margin_m: 0.1\n")
    top = files(tmp_path, study__s_yaml=MINIMAL_YAML + f"extends: {outside}\n")
    assert f"extends: {outside}: outside" in error_of(top)
    os.symlink(outside, tmp_path / "study" / "link.yaml")
    top.write_text(MINIMAL_YAML + "extends: link.yaml\n")
    assert "extends: link.yaml: outside" in error_of(top)
    os.symlink(tmp_path / "study" / "p.yaml", tmp_path / "study" / "inside.yaml")  # inside: fine
    files(tmp_path, study__p_yaml="safety_margin_m: 0.2\n")
    top.write_text(MINIMAL_YAML + "extends: inside.yaml\n")
    assert load_scenario(top).safety_margin_m == 0.2


def test_only_the_scenario_file_sets_extends_root(tmp_path):
    top = files(
        tmp_path, s_yaml=MINIMAL_YAML + "extends: p.yaml\n", p_yaml="extends_root: /\nsafety_margin_m: 0.1\n"
    )
    assert error_of(top).startswith(f"{tmp_path}/p.yaml:1: extends_root: only the scenario file may set it")
    top.write_text(MINIMAL_YAML + "extends_root: [a]\n")
    assert error_of(top) == f"{top}:8: extends_root: expected a folder (relative to this file), got ['a']"
    top.write_text(MINIMAL_YAML + 'extends_root: "a\\0"\n')
    assert error_of(top) == (
        f"{top}:8: extends_root: 'a\\x00': not a folder name this system can open (embedded null byte)"
    )


def test_a_chain_of_too_many_files_is_refused(tmp_path):
    pieces = {f"p{i}_yaml": f"extends: p{i + 1}.yaml\n" for i in range(MAX_EXTENDS_FILES + 2)}
    top = files(tmp_path, s_yaml=MINIMAL_YAML + "extends: p0.yaml\n", **pieces)
    assert f"extends: more than {MAX_EXTENDS_FILES} files in the chain" in error_of(top)
    # One file fewer than the bound loads.
    (tmp_path / f"p{MAX_EXTENDS_FILES - 2}.yaml").write_text("safety_margin_m: 0.1\n")
    assert load_scenario(top).safety_margin_m == 0.1


def test_a_chain_is_bounded_in_values_as_one_file_is(tmp_path, monkeypatch):
    from seater_bench.scenario import loading

    monkeypatch.setattr(loading, "MAX_YAML_VALUES", 1000)  # the bound, small: a quick test
    half = "description: [" + ", ".join(["1"] * 600) + "]\n"
    top = files(tmp_path, s_yaml=MINIMAL_YAML + "extends: [a.yaml, b.yaml]\n", a_yaml=half, b_yaml=half)
    assert error_of(top) == (
        f"{top}: its extends chain expands to more than 1000 values; expected a scenario of plain values"
    )
    (tmp_path / "b.yaml").write_text("safety_margin_m: 0.1\n")
    assert "description" in error_of(top)  # within the bound: on to validation


def test_extends_inside_a_section_is_an_unknown_key(tmp_path):
    top = files(tmp_path, s_yaml=MINIMAL_YAML + "noise:\n  extends: p.yaml\n")
    assert error_of(top).startswith(f"{top}:9: noise.extends: unknown key")


def test_a_misspelt_extends_lists_it_among_the_allowed_keys(tmp_path):
    top = files(tmp_path, s_yaml=MINIMAL_YAML + "extend: p.yaml\n")
    message = error_of(top)
    assert (
        message.startswith(f"{top}:8: extend: unknown key (allowed here: ")
        and "extends, extends_root" in message
    )


# --- validate --show ---------------------------------------------------------------------------------


def test_validate_show_prints_the_merged_file_which_loads_the_same(tmp_path):
    top = files(
        tmp_path,
        s_yaml=MINIMAL_YAML + "description: |\n  two\n  lines\nextends: base/p.yaml\nnoise: {seeds: 2}\n",
        base__p_yaml="extends: q.yaml\nnoise: {control_rel: 0.1}\nvehicle: {v_max_mps: 0.5}\n",
        base__q_yaml="vehicle: {diameter_m: 0.4, v_max_mps: 0.7}\ncontroller: {Q: [1.0, 2.0, 3.0]}\n",
    )
    result = runner.invoke(app, ["validate", "--show", str(top)])
    assert result.exit_code == 0, result.output
    header, _, body = result.stdout.partition("\n")
    assert header == f"# ok: {top} (2 runs), extends {tmp_path}/base/q.yaml, {tmp_path}/base/p.yaml"
    assert body.startswith("name: tiny\ndescription: |\n  two\n  lines\n")
    assert "extends" not in body
    assert parse_scenario(result.stdout, "shown.yaml", base_dir=tmp_path) == load_scenario(top)
    # Without --show, the one line it always was.
    assert runner.invoke(app, ["validate", str(top)]).stdout == f"ok: {top} (2 runs)\n"


def test_validate_show_of_several_files_is_a_yaml_stream(tmp_path):
    import yaml

    one = files(tmp_path, one_yaml=MINIMAL_YAML)
    two = files(tmp_path, two_yaml=MINIMAL_YAML.replace("tiny", "other") + "extends: one.yaml\n")
    result = runner.invoke(app, ["validate", "--show", str(one), str(two)])
    assert result.exit_code == 0, result.output
    assert [doc["name"] for doc in yaml.safe_load_all(result.stdout)] == ["tiny", "other"]
    assert result.stdout.count("\n---\n") == 1


def test_validate_show_of_a_bad_file_is_one_line(tmp_path):
    top = files(tmp_path, s_yaml=MINIMAL_YAML + "extends: [nope.yaml]\n")
    result = runner.invoke(app, ["validate", "--show", str(top)])
    assert result.exit_code == 2 and result.stdout == ""
    assert (
        result.stderr
        == f"error: {top}:8: extends: nope.yaml: no such file (looked for {tmp_path}/nope.yaml)\n"
    )


# --- random chains: a scenario or one line naming a file of the chain ------------------------------

# Pieces of scenario files, good and bad: values, types, unknown and repeated keys, bad YAML.
BODIES = [
    "name: tiny\n",
    "grid: {dt_s: [0.5], horizon: [10]}\n",
    "grid: {dt_s: [0.1]}\n",
    "targets: [[1.5, 0.0, 0.0]]\n",
    "vehicle: {diameter_m: 0.3}\n",
    "vehicle: {v_max_mps: -1}\n",
    "noise: {seeds: 2}\n",
    "noise: [1, 2]\n",
    "obstacles: [{x: 1.5, y: 0.0, diameter_m: 0.2}]\n",
    "safety_margin_m: 0.05\n",
    "controler: {}\n",
    "noise: {seeds: 2}\nnoise: {seeds: 3}\n",
    "vehicle: [\n",
    "- 1\n",
    "extends_root: ..\n",
    "",
]
# Where the files lie (f4 and f5 in a subfolder) and what an extends may name.
PLACES = ["f0.yaml", "f1.yaml", "f2.yaml", "f3.yaml", "sub/f4.yaml", "sub/f5.yaml"]
NAMES = [
    *PLACES,
    "f4.yaml",
    "../f1.yaml",
    "../../f1.yaml",
    "missing.yaml",
    "sub",
    "/etc/hostname",
    "a\x00b.yaml",
    "new\nline.yaml",
    "x" * 300,
]


# The extends of each place in a chain that reaches every file once, relative to the file.
FORWARD = [["f1.yaml", "f2.yaml"], "f3.yaml", "sub/f4.yaml", None, "f5.yaml", None]


def _extends_values(forward):
    name = st.sampled_from(NAMES)
    bad = st.sampled_from([3, None, "", {"a": "f1.yaml"}, [1], [["f1.yaml"]], True])
    return st.one_of(st.just(forward), st.none(), name, st.lists(name, min_size=1, max_size=3), bad)


# What each place holds when it holds its share of a valid scenario (then the chain may load).
SHARES = [
    "name: tiny\n",
    "grid: {dt_s: [0.5], horizon: [10]}\n",
    "targets: [[1.5, 0.0, 0.0]]\n",
    "noise: {seeds: 2}\n",
    "vehicle: {diameter_m: 0.3}\n",
    "safety_margin_m: 0.05\n",
]


def _random_chain():
    random = st.lists(st.sampled_from(BODIES), max_size=3).map("".join)
    bodies = [
        st.one_of(st.just(share), random, st.just(share + "\n") | random.map(share.__add__))
        for share in SHARES
    ]
    return st.tuples(*(st.tuples(_extends_values(f), body) for f, body in zip(FORWARD, bodies))).map(list)


def _write_chain(root, chain) -> list:
    import json

    paths = []
    for place, (extends, body) in zip(PLACES, chain):
        path = root / place
        path.parent.mkdir(exist_ok=True)
        text = body if extends is None else f"extends: {json.dumps(extends)}\n{body}"
        path.write_text(text)
        paths.append(path)
    return paths


def _assert_names_a_file_of(message: str, paths) -> None:
    assert message and "\n" not in message, message
    assert any(message.startswith((f"{path}:", f"{path} (")) for path in paths), message


CYCLE = [("f1.yaml", "name: tiny\n"), ("f0.yaml", "")] + [(None, "")] * 4
MISSING = [(["sub/f4.yaml"], "name: tiny\n"), *[(None, "")] * 3, ("../missing.yaml", ""), (None, "")]
GOOD = [
    (["f1.yaml", "sub/f4.yaml"], "name: tiny\n"),
    (None, "grid: {dt_s: [0.5], horizon: [10]}\n"),
    (None, ""),
    (None, ""),
    ("f5.yaml", "targets: [[1.5, 0.0, 0.0]]\n"),
    (None, "safety_margin_m: 0.05\n"),
]


@given(chain=_random_chain())
@fuzz_settings(60)
@example(chain=CYCLE)
@example(chain=MISSING)
@example(chain=GOOD)
def test_random_chains_load_or_fail_in_one_line_naming_a_file(tmp_path, chain):
    import tempfile
    from pathlib import Path

    from seater_bench.scenario.schema import Scenario

    root = Path(tempfile.mkdtemp(dir=tmp_path))
    paths = _write_chain(root, chain)
    try:
        assert isinstance(load_scenario(paths[0]), Scenario)
        loaded = True
    except SeaterBenchError as exc:
        _assert_names_a_file_of(str(exc), paths)
        loaded = False
    result = runner.invoke(app, ["validate", str(paths[0])])
    assert result.exception is None or isinstance(result.exception, SystemExit), repr(result.exception)
    assert result.exit_code == (0 if loaded else 2), result.output
    assert "Traceback" not in result.output
    if not loaded:
        (line,) = [line for line in result.stderr.splitlines() if line.strip()]
        _assert_names_a_file_of(line.removeprefix("error: "), paths)


# --- the shipped configs: their merged content, whichever pieces it comes from ----------------------

# sha256 (16 hex digits) of each shipped config's merged scenario: the merged mapping validated,
# as JSON with the keys sorted and every value at its default left out, so that a value written
# out that equals its default, a new schema field or another way of computing run ids leaves it
# alone, and any value that decides a run moves it. Recorded from the configs as they were before
# configs/base/ existed: splitting a config into pieces must keep it, and so every run id. The
# same values again once the 44 configs became 11 files with variants (`FILE:NAME`): each variant
# is the file it replaced. A config changed on purpose gets its new value from
# merged_fingerprint(path).
MERGED_CONTENT = {
    "ci.yaml": "b9f0cd2f1d7d5c7a",
    "moving.yaml": "dbcb030c8aea0355",
    "moving.yaml:dynabarn": "f4fdffe7a60d3b3b",
    "moving.yaml:head-on": "87640c57241f2fbc",
    "moving.yaml:overtaking": "77a88aec039d8583",
    "nav2-latency.yaml": "4f43ece86c39a9e8",
    "obstacles.yaml": "5d1ccfbf10752a43",
    "obstacles.yaml:baselines": "22740eaa52b926cd",
    "obstacles.yaml:bicycle-fast": "5637d3bfcdb638e6",
    "obstacles.yaml:escape": "732f2244e33bb5b4",
    "obstacles.yaml:fast": "4e5145db878efa4d",
    "obstacles.yaml:fig1": "d4561827dbad4501",
    "sensing.yaml": "8008148e611e85aa",
    "sensing.yaml:barn": "cee2e25662e21756",
    "table1.yaml": "86b9305ae9520375",
    "table1.yaml:baselines": "69ef72217208cdc1",
    "table1.yaml:bicycle-fast": "6fa08c9e5993cbee",
    "table1.yaml:fast": "a1ffa3c5a311da82",
    "table1.yaml:mppi": "08c03219ebd20d76",
    "table1.yaml:recommend-fast": "675da8ebd18c090b",
    "waypoints-obstacle.yaml": "134d1ff6838448b9",
    "waypoints-obstacle.yaml:baselines": "efc637a88a1ef68e",
    "waypoints-obstacle.yaml:bicycle": "27d4399094253fa0",
    "waypoints-obstacle.yaml:mujoco": "b9b2c357c16b1aa7",
    "waypoints-obstacle.yaml:ros": "9adca9f236f6b17f",
    "waypoints-obstacle.yaml:ros2": "38556ad0906bd7bf",
    "waypoints.yaml": "a1fbe88309493b27",
    "waypoints.yaml:baselines": "68d93a15702d3e7d",
    "waypoints.yaml:bicycle": "27f680a91e83d3db",
    "waypoints.yaml:mujoco": "eb486f15be5ec1b3",
    "waypoints.yaml:ros": "74c1a8d69c8172de",
    "waypoints.yaml:ros2": "61cddff2d5cd94a6",
    "worlds-barn.yaml": "b467c3a8760cab23",  # its description: the variant, not the old file
    "worlds-barn.yaml:dataset": "c3678f6a30886cd2",
    "worlds-barn.yaml:fast": "0bf62bdbff67352f",
    "worlds-barn.yaml:fast-none": "7560270c640f7bf6",
    "worlds-corridor.yaml": "92ff416fae110780",  # its description: the variant, not the old file
    "worlds-corridor.yaml:fast": "26d1d960ffaed79d",
    "worlds-corridor.yaml:fast-none": "1757ddd3747b7d41",
    "worlds-map.yaml": "3386edba62ca927d",
    "worlds-map.yaml:fast": "51716dab481142bd",
    "worlds-random.yaml": "ef69c6d65cb2a5c6",
    "worlds-random.yaml:baselines": "61fd252e8c8412b5",
    "worlds-random.yaml:leaderboard": "a046a5062864e460",  # five controllers ranked: new
    "worlds-random.yaml:fast": "f73feec37d6d607d",
    "worlds-random.yaml:fast-none": "634f34618822efe6",
    "worlds-random.yaml:recommend-fast": "b009d008d633ffb0",
}


def merged_fingerprint(path) -> str:
    import hashlib
    import json

    from seater_bench.scenario.schema import Scenario

    scenario = Scenario.model_validate(compose_file(path).data)  # map files as written: no folder
    content = json.dumps(scenario.model_dump(mode="json", exclude_defaults=True), sort_keys=True)
    return hashlib.sha256(content.encode()).hexdigest()[:16]


@pytest.mark.parametrize("config", shipped_scenarios(), ids=scenario_id)
def test_a_shipped_config_keeps_its_merged_content(config):
    name = config.removeprefix(f"{CONFIGS}/")
    assert merged_fingerprint(config) == MERGED_CONTENT.get(name), name


def test_every_shipped_config_has_a_recorded_content():
    assert {config.removeprefix(f"{CONFIGS}/") for config in shipped_scenarios()} == set(MERGED_CONTENT)


@pytest.mark.parametrize("config", shipped_scenarios(), ids=scenario_id)
def test_a_shipped_config_loads_as_its_inlined_form(config):
    import yaml

    from seater_bench.scenario.loading import composed_yaml

    inlined = composed_yaml(compose_file(config))
    assert not {"extends", "variants"} & set(yaml.safe_load(inlined))
    folder = split_variant(config)[0].parent
    assert loaded_or_error(lambda: parse_scenario(inlined, config, base_dir=folder)) == (
        loaded_or_error(lambda: load_scenario(config))
    )


def loaded_or_error(load):
    """A scenario, or the problem loading it gave without its `file:line:` (the inlined form has
    lines of its own): a config whose data is the user's own (BARN's dataset, not shipped) fails
    the same way in both forms where the data is missing."""
    import re

    from seater_bench.errors import SeaterBenchError

    try:
        return load()
    except SeaterBenchError as exc:
        return re.sub(r"^\S+?\.yaml(:[\w.-]+)?:\d+: ", "", str(exc))


PIECES = sorted(path.name for path in (ROOT / "configs" / "base").glob("*.yaml"))


@functools.cache
def piece_users() -> dict[str, list[Path]]:
    """The shipped configs that extend each piece of configs/base/, directly or not."""
    users: dict[str, list[Path]] = {name: [] for name in PIECES}
    for config in shipped_scenarios():
        composed = compose_file(config)
        for layer in composed.layers:
            if layer.source != composed.top.source:  # a piece, not the file or its variant
                users[Path(layer.source).name].append(config)
    return users


@pytest.mark.slow
def test_every_piece_of_configs_base_is_extended_by_a_shipped_config():
    assert PIECES and [name for name, users in piece_users().items() if not users] == []
    assert not {str(ROOT / "configs" / "base" / name) for name in PIECES} & set(
        shipped_scenarios()
    )  # no scenarios


EDITS = st.tuples(
    st.integers(0, 10_000),
    st.integers(0, 40),
    st.sampled_from(["", "x", ":", "- ", "{", "\n  ", "[1, 2]", "extends: vehicle.yaml\n"]),
)


@given(piece=st.sampled_from(PIECES), edits=st.lists(EDITS, min_size=1, max_size=3))
@fuzz_settings(30)
@example(piece="fast-controller.yaml", edits=[(0, 0, "extends: fast-controller.yaml\n")])
@example(piece="vehicle.yaml", edits=[(0, 10_000, "extends: ../../x.yaml\n")])
def test_a_mutated_piece_under_the_shipped_configs_loads_or_fails_in_one_line(tmp_path, piece, edits):
    import shutil
    import tempfile

    from tests.helpers import copy_pieces

    root = Path(tempfile.mkdtemp(dir=tmp_path))
    copy_pieces(root)
    target = root / "base" / piece
    text = target.read_text()
    for at, cut, insert in edits:  # cut `cut` characters at `at` (within the text) and insert
        at %= len(text) + 1
        text = text[:at] + insert + text[at + cut :]
    target.write_text(text)
    for config in piece_users()[piece][:2]:  # the first two by name: no world configs (slow to load)
        file, variant = split_variant(config)
        shutil.copy(file, root / file.name)
        chain = [root / file.name, *(root / "base" / name for name in PIECES)]
        try:
            load_scenario(f"{root / file.name}:{variant}" if variant else root / file.name)
        except SeaterBenchError as exc:
            _assert_names_a_file_of(str(exc), chain)


@pytest.mark.slow
def test_the_load_benchmark_runs_and_prints_its_machine():
    import subprocess
    import sys

    from tests.helpers import ROOT

    script = ROOT / "benchmarks" / "extends_load.py"
    done = subprocess.run(
        [sys.executable, str(script), "--rounds", "2"], capture_output=True, text=True, timeout=300
    )
    assert done.returncode == 0, done.stderr
    assert "the chain adds:" in done.stdout and "CPU: " in done.stdout and "load average" in done.stdout


def test_a_file_without_extends_touches_no_other_file(tmp_path, monkeypatch):
    # Text without directives composes without the current folder (which may be gone).
    gone = tmp_path / "gone"
    gone.mkdir()
    monkeypatch.chdir(gone)
    gone.rmdir()
    assert parse_scenario(MINIMAL_YAML).name == "tiny"
