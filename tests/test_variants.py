"""Variants: `FILE:NAME` is a scenario file with one of its `variants:` over it (compose.py)."""

from __future__ import annotations

import textwrap

import pytest
from hypothesis import example, given
from hypothesis import strategies as st
from typer.testing import CliRunner

from seater_bench import SeaterBenchError, load_scenario
from seater_bench.cli import app
from seater_bench.scenario.compose import split_variant
from seater_bench.scenario.loading import compose_file, scenario_variants
from tests.helpers import MINIMAL_YAML, fuzz_settings

runner = CliRunner()

PIECE = "controller:\n  solver: sqp_gn\n  qp_solver: daqp\n  Q: [2.0, 2.0, 0.1]\n"

VARIANTS = textwrap.dedent(
    """\
    variants:
      fast:
        extends: fast.yaml
        name: study-fast
      long:
        stop: {max_time_s: 20.0}
        grid: {horizon: [5]}
      bare:
        remove: [controller, stop.max_time_s]
        name: study-bare
    """
)


def _study(tmp_path, variants: str = VARIANTS, base: str = "controller:\n  Q: [1.0, 5.0, 0.1]\n"):
    (tmp_path / "fast.yaml").write_text(PIECE)
    path = tmp_path / "study.yaml"
    path.write_text(
        MINIMAL_YAML.replace("name: tiny", "name: study") + "stop: {max_time_s: 5.0}\n" + base + variants
    )
    return path


def test_a_file_alone_is_its_own_scenario_without_its_variants(tmp_path):
    path = _study(tmp_path)
    scenario = load_scenario(path)
    assert (scenario.name, scenario.controller.solver, scenario.stop.max_time_s) == ("study", "ipopt", 5.0)
    assert "variants" not in compose_file(path).data
    assert scenario_variants(path) == ["fast", "long", "bare"]


def test_a_variant_merges_its_pieces_and_keys_over_the_file(tmp_path):
    path = _study(tmp_path)
    fast = load_scenario(f"{path}:fast")
    # The piece lies over the file's own keys (its Q wins), then the variant's name.
    assert (fast.name, fast.controller.solver, fast.controller.Q) == ("study-fast", "sqp_gn", (2.0, 2.0, 0.1))
    long = load_scenario(f"{path}:long")
    # Mappings merge key by key; a list replaces the file's whole.
    assert (long.stop.max_time_s, long.grid.horizon, long.grid.dt_s) == (
        20.0,
        [5],
        load_scenario(path).grid.dt_s,
    )


def test_remove_takes_keys_out_of_the_files_scenario_before_the_variant(tmp_path):
    path = _study(tmp_path)
    bare = load_scenario(f"{path}:bare")
    plain = load_scenario(_minimal(tmp_path))
    assert bare.controller == plain.controller and bare.stop.max_time_s == plain.stop.max_time_s
    # A key removed and given again by the variant is the variant's.
    again = _study(tmp_path, "variants:\n  q:\n    remove: controller\n    controller: {R: [1.0, 1.0]}\n")
    scenario = load_scenario(f"{again}:q")
    assert scenario.controller.R == (1.0, 1.0) and scenario.controller.Q == plain.controller.Q


def _minimal(tmp_path):
    path = tmp_path / "minimal.yaml"
    path.write_text(MINIMAL_YAML)
    return path


@pytest.mark.parametrize(
    "variants, reference, expected",
    [
        (VARIANTS, ":nope", "study.yaml: no variant 'nope' (its variants: fast, long, bare)"),
        ("", ":fast", "study.yaml: no variant 'fast' (it has no `variants:`)"),
        ("variants: [a, b]\n", "", "study.yaml:11: variants: expected a mapping of variant names"),
        ("variants:\n  a: 3\n", "", "study.yaml:12: variants.a: expected a mapping of scenario keys, got 3"),
        ("variants:\n  a b: {}\n", "", "study.yaml:12: variants: 'a b': expected a name of letters"),
        ("variants:\n  a:\n    remove: grid.nope\n", ":a", "study.yaml:13: remove: grid.nope: no such key"),
        (
            "variants:\n  a:\n    remove: [name, 3]\n",
            ":a",
            "study.yaml:13: remove[1]: expected a dotted key path, got 3",
        ),
        ("variants:\n  a:\n    extends_root: ..\n", ":a", "study.yaml:13: variants.a.extends_root: only the"),
        (
            "variants:\n  a:\n    extends: nope.yaml\n",
            ":a",
            "study.yaml:13: extends: nope.yaml: no such file",
        ),
        ("variants:\n  a:\n    stop: {max_time_s: -1}\n", ":a", "study.yaml:13: stop.max_time_s:"),
    ],
)
def test_a_bad_variant_is_one_line_naming_the_file_and_line(tmp_path, variants, reference, expected):
    path = _study(tmp_path, variants)
    with pytest.raises(SeaterBenchError) as caught:
        load_scenario(f"{path}{reference}")
    message = str(caught.value).replace(f"{tmp_path}/", "")
    assert message.startswith(expected) and "\n" not in message, message


def test_a_piece_may_not_have_variants(tmp_path):
    (tmp_path / "piece.yaml").write_text("variants:\n  a: {}\n")
    path = tmp_path / "study.yaml"
    path.write_text("extends: piece.yaml\n" + MINIMAL_YAML)
    with pytest.raises(
        SeaterBenchError, match=r"piece.yaml:1: variants: only the scenario file may have them"
    ):
        load_scenario(path)


@pytest.mark.parametrize("name", ["a\x00b.yaml:fast", "x" * 5000 + ".yaml:fast"])
def test_an_unopenable_name_with_a_variant_is_one_line(name):
    with pytest.raises(SeaterBenchError) as caught:
        load_scenario(name)
    assert "\n" not in str(caught.value) and "cannot read scenario file" in str(caught.value)


def test_a_file_whose_name_has_a_colon_is_that_file(tmp_path):
    path = tmp_path / "odd.yaml:fast"
    path.write_text(MINIMAL_YAML)
    assert split_variant(path) == (path, None) and load_scenario(path).name
    assert split_variant("configs/table1.yaml:fast") == (split_variant("configs/table1.yaml")[0], "fast")


def test_validate_checks_a_file_with_each_of_its_variants_and_shows_what_was_named(tmp_path):
    path = _study(tmp_path)
    result = runner.invoke(app, ["validate", str(path)])
    assert result.exit_code == 0, result.output
    assert [line.split(" (")[0] for line in result.stdout.splitlines()] == [
        f"ok: {path}",
        f"ok: {path}:fast",
        f"ok: {path}:long",
        f"ok: {path}:bare",
    ]
    shown = runner.invoke(app, ["validate", "--show", f"{path}:fast"])
    assert shown.exit_code == 0 and f"extends {tmp_path}/fast.yaml" in shown.stdout.splitlines()[0]
    assert "name: study-fast" in shown.stdout and "variants" not in shown.stdout
    bad = runner.invoke(app, ["validate", f"{path}:nope"])
    assert bad.exit_code == 2 and bad.stderr.count("\n") == 1 and "no variant 'nope'" in bad.stderr


KEYS = st.sampled_from(["name", "stop", "grid", "controller", "noise", "extends", "remove", "x", "variants"])
VALUES = st.recursive(
    st.none() | st.booleans() | st.integers(-3, 3) | st.sampled_from(["fast.yaml", "grid.dt_s", "a", ""]),
    lambda inner: st.lists(inner, max_size=3) | st.dictionaries(KEYS, inner, max_size=3),
    max_leaves=8,
)


@given(
    variants=st.dictionaries(st.sampled_from(["a", "b-1", "c.d", "-x", "ü"]), VALUES, max_size=3),
    chosen=st.sampled_from(["", ":a", ":b-1", ":z"]),
)
@fuzz_settings(60)
@example(variants={"a": {"remove": ["grid.dt_s", "grid.horizon"]}}, chosen=":a")
@example(variants={"a": {"extends": ["fast.yaml", "fast.yaml"]}}, chosen=":a")
def test_any_variants_section_loads_or_fails_in_one_line(tmp_path_factory, variants, chosen):
    import yaml

    folder = tmp_path_factory.mktemp("v")
    path = _study(folder, yaml.safe_dump({"variants": variants}) if variants else "")
    result = runner.invoke(app, ["validate", f"{path}{chosen}"])
    assert result.exit_code in (0, 2), result.output
    assert (
        "Traceback" not in result.output
        and result.exception is None
        or isinstance(result.exception, SystemExit)
    )
    if result.exit_code == 2:
        assert result.stderr.count("\n") == 1 and result.stderr.startswith("error: "), result.stderr
