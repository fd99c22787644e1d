"""A disc list as a world kind (`world.generator: disc_list`, docs/worlds.md#disc_list): inline or from a
CSV file, with guidance, difficulty and world metrics like a generated world; its bad input one
line; and an unsolvable fixed world (a disc list, a map) saying so in its own words."""

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from typer.testing import CliRunner

from seater_bench import expand
from seater_bench.cli import app
from seater_bench.errors import SeaterBenchError
from seater_bench.scenario.disc_file import read_disc_file
from seater_bench.scenario.loading import load_scenario
from tests.helpers import fuzz_settings, map_yaml, one_error_line

runner = CliRunner()
ONE_DISC = "discs: [{x: 2.0, y: 0.0, diameter_m: 1.0}]\n"
RING = "".join(
    f"  - {{x: {4 + 0.8 * math.cos(a):.4f}, y: {0.8 * math.sin(a):.4f}, diameter_m: 0.3}}\n"
    for a in np.linspace(0, 2 * math.pi, 24, endpoint=False)
)  # touching discs all round the goal (4, 0)


def disc_scenario(tmp_path, world: str, targets="[[4.0, 0.0, 0.0]]") -> str:
    path = tmp_path / "discs.yaml"
    path.write_text(
        "name: discs\ngrid:\n  dt_s: [0.5]\n  horizon: [20]\nsafety_margin_m: 0.05\n"
        f"start: [0.0, 0.0, 0.0]\ntargets: {targets}\nworld:\n  generator: disc_list\n"
        + "".join(f"  {line}\n" for line in world.splitlines())
    )
    return str(path)


def test_an_inline_disc_list_is_a_world_with_metrics_and_guidance(tmp_path):
    (spec,) = expand(load_scenario(disc_scenario(tmp_path, ONE_DISC)))
    assert [(o.x, o.y, o.diameter_m) for o in spec.obstacles] == [(2.0, 0.0, 1.0)]
    world = spec.world
    assert world.generator == "disc_list" and world.obstacles == 1 and world.redraws == 0
    # L*: two tangents and an arc round the disc grown by 0.15 + 0.05 m (the closed form)
    grown, half = 0.5 + 0.2, 2.0
    tangent = math.sqrt(half**2 - grown**2)  # from start (and goal) to the grown disc
    closed_form = 2 * tangent + 2 * grown * math.asin(grown / half)  # and the arc between the tangents
    assert world.shortest_path_m == pytest.approx(closed_form, abs=1e-5)
    assert world.tortuosity == pytest.approx(closed_form / 4.0, abs=1e-5)
    assert 0 < world.closest_obstacle_m < 5 and world.dispersion >= 0 and world.characteristic_dimension_m > 0
    assert spec.waypoints and spec.waypoints[-1][:2] == (4.0, 0.0)  # guided by the path by default


def test_a_disc_file_gives_the_same_world_as_the_inline_list(tmp_path):
    (tmp_path / "discs.csv").write_text("# one disc\nx,y,diameter_m\n2.0, 0.0, 1.0\n")
    (inline,) = expand(load_scenario(disc_scenario(tmp_path, ONE_DISC)))
    (from_file,) = expand(load_scenario(disc_scenario(tmp_path, "discs_file: discs.csv\n")))
    assert from_file.obstacles == inline.obstacles and from_file.world == inline.world


@pytest.mark.parametrize(
    "text, fragment",
    [
        ("x,y\n1,2\n", "discs.csv:1: header 'x,y'; expected x,y,diameter_m"),
        ("x,y,diameter_m\n1,2\n", "discs.csv:2: 2 fields"),
        ("x,y,diameter_m\n1,zwei,0.3\n", "discs.csv:2: y: expected a finite number"),
        ("x,y,diameter_m\n1,2,-0.3\n", "discs.csv:2: diameter_m: expected > 0"),
        ("", "discs.csv:1: no header"),
    ],
)
def test_a_bad_disc_file_is_one_line(tmp_path, text, fragment):
    (tmp_path / "discs.csv").write_text(text)
    result = runner.invoke(app, ["validate", disc_scenario(tmp_path, "discs_file: discs.csv\n")])
    one_error_line(result, "world.discs_file", fragment)


def test_a_missing_disc_file_and_both_sources_are_one_line(tmp_path):
    one_error_line(
        runner.invoke(app, ["validate", disc_scenario(tmp_path, "discs_file: none.csv\n")]), "none.csv"
    )
    both = ONE_DISC + "discs_file: discs.csv\n"
    one_error_line(
        runner.invoke(app, ["validate", disc_scenario(tmp_path, both)]), "give either discs or discs_file"
    )


def test_an_unsolvable_disc_list_says_so_in_its_own_words(tmp_path):
    result = runner.invoke(app, ["validate", disc_scenario(tmp_path, "discs:\n" + RING)])
    line = one_error_line(result, "world.discs", "the disc list is unsolvable for a robot inflated by 0.2 m")
    assert "no path from the start to target 0" in line and "no solvable draw" not in line
    blocked = disc_scenario(tmp_path, ONE_DISC, targets="[[2.0, 0.0, 0.0]]")
    line = one_error_line(runner.invoke(app, ["validate", blocked]), ": targets[0]: ", "target 0 is inside")


def test_an_unsolvable_map_says_so_in_its_own_words(tmp_path):
    from PIL import Image

    pixels = np.full((40, 40), 254, dtype=np.uint8)
    pixels[:, 20] = 0  # a wall across the whole map: no door
    Image.fromarray(pixels).save(tmp_path / "walled.pgm")
    (tmp_path / "walled.yaml").write_text(map_yaml("walled.pgm"))
    path = tmp_path / "map.yaml"
    path.write_text(
        "name: m\ngrid:\n  dt_s: [0.5]\n  horizon: [20]\nstart: [0.4, 1.0, 0.0]\ntargets: [[1.6, 1.0, 0.0]]\n"
        "world:\n  generator: map\n  map_file: walled.yaml\n"
    )
    line = one_error_line(
        runner.invoke(app, ["validate", str(path)]), "world.map_file", "walled.yaml is unsolvable"
    )
    assert "no path from the start to target 0" in line and "no solvable draw" not in line


@pytest.mark.hypothesis
@fuzz_settings(40)
@given(
    lines=st.lists(st.text(alphabet="0123456789.,-+eE nax#yd_m\t", max_size=30), max_size=8),
    header=st.booleans(),
)
def test_any_disc_file_reads_or_fails_in_one_line(tmp_path_factory, lines, header):
    path = tmp_path_factory.mktemp("discs") / "discs.csv"
    path.write_text("\n".join((["x,y,diameter_m"] if header else []) + lines))
    try:
        discs = read_disc_file(path)
    except SeaterBenchError as exc:
        assert str(exc).startswith(str(path)) and "\n" not in str(exc), str(exc)
    else:
        assert discs.shape[1] == 3 and np.isfinite(discs).all() and (discs[:, 2] > 0).all()
