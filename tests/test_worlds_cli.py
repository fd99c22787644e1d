"""`seater-bench worlds` and the bad inputs of a world section: each is exit 2 and one line naming
the file, the line and the key (docs/worlds.md#bad-input); Hypothesis properties over the world
section and over map files (the method of docs/hardening.md)."""

import json
import resource
import textwrap
import time

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from typer.testing import CliRunner

from seater_bench.cli import app
from seater_bench.errors import SeaterBenchError
from seater_bench.scenario.loading import load_scenario
from seater_bench.scenario.occupancy import read_map
from tests.helpers import CONFIGS, fuzz_settings, map_images, map_metas, map_yaml, write_barn_world

runner = CliRunner()
ROOM = CONFIGS / "maps"
# The bounds of one property example, as for every input surface (docs/hardening.md).
SECONDS, MEGABYTES = 5.0, 500


def within_bounds(check):
    """Run check(); assert it took under SECONDS and grew the peak memory by under MEGABYTES."""
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    started = time.perf_counter()
    outcome = check()
    assert time.perf_counter() - started < SECONDS
    assert resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024 - peak < MEGABYTES
    return outcome


def scenario_file(tmp_path, world: str, extra: str = "") -> str:
    text = f"name: w\ngrid:\n  dt_s: [0.5]\n  horizon: [20]\nworld:\n{textwrap.indent(world, '  ')}{extra}"
    path = tmp_path / "w.yaml"
    path.write_text(text)
    return str(path)


def map_world(tmp_path, **changes) -> str:
    """A copy of the shipped room map beside a scenario using it, its YAML changed by `changes`."""
    (tmp_path / "room.pgm").write_bytes((ROOM / "room.pgm").read_bytes())
    (tmp_path / "room.yaml").write_text(map_yaml("room.pgm", **changes))
    return scenario_file(
        tmp_path, "generator: map\nmap_file: room.yaml\n", "start: [1, 1, 0]\ntargets: [[3, 5, 0]]\n"
    )


def one_line_error(arguments: list[str]) -> str:
    result = runner.invoke(app, arguments)
    assert result.exit_code == 2, result.output
    lines = [line for line in result.stderr.splitlines() if line.strip()]
    assert len(lines) == 1 and "Traceback" not in result.output, result.stderr
    return lines[0]


def test_worlds_prints_a_line_per_world(tmp_path):
    result = runner.invoke(app, ["worlds", f"{CONFIGS}/worlds-corridor.yaml:fast"])  # 20 worlds
    assert result.exit_code == 0, result.output
    lines = [line for line in result.stdout.splitlines() if line.startswith("world ")]
    assert len(lines) == 20 and all("corridor" in line and "tortuosity" in line for line in lines)
    assert [line.split(":")[0] for line in lines] == [f"world {i}" for i in range(20)]


@pytest.mark.slow  # matplotlib: about 1 s a picture
def test_worlds_render_draws_a_png_per_world(tmp_path):
    path = scenario_file(tmp_path, "generator: corridor\n", "  seed: 5\n")
    text = open(path).read().replace("horizon: [20]", "horizon: [20]\n  world: [3, 8]")
    open(path, "w").write(text)
    result = runner.invoke(app, ["worlds", path, "--render", str(tmp_path / "pictures")])
    assert result.exit_code == 0, result.output
    pictures = sorted((tmp_path / "pictures").glob("*.png"))
    assert [p.name for p in pictures] == ["w-world-3.png", "w-world-8.png"]
    assert all(p.read_bytes().startswith(b"\x89PNG") and p.stat().st_size > 10_000 for p in pictures)


def test_worlds_help_says_what_it_does():
    result = runner.invoke(app, ["worlds", "--help"])
    assert result.exit_code == 0 and "--render" in result.stdout and "difficulty" in result.stdout


def test_worlds_of_a_scenario_without_a_world_section():
    line = one_line_error(["worlds", str(CONFIGS / "table1.yaml")])
    assert "has no world section" in line


def test_missing_map_file(tmp_path):
    path = scenario_file(tmp_path, "generator: map\nmap_file: nope.yaml\n", "targets: [[1, 0, 0]]\n")
    line = one_line_error(["validate", path])
    assert line.startswith(f"error: {path}:7: world.map_file: ") and "nope.yaml: cannot read map" in line


def test_corrupt_map_image(tmp_path):
    path = map_world(tmp_path)
    (tmp_path / "room.pgm").write_bytes(b"P5\n200 160\n255\n" + b"\x00" * 100)  # cut short
    line = one_line_error(["validate", path])
    assert f"{path}:7: world.map_file: " in line and "not a readable PGM or PNG image" in line


def test_map_yaml_that_is_not_a_map(tmp_path):
    path = map_world(tmp_path)
    (tmp_path / "room.yaml").write_text("image: [room.pgm\n")
    assert "not valid YAML" in one_line_error(["validate", path])


def test_too_large_map_file(tmp_path):
    path = map_world(tmp_path)
    with open(tmp_path / "room.pgm", "wb") as handle:  # sparse: no disk is used
        handle.truncate(60_000_000)
    line = one_line_error(["validate", path])
    assert "world.map_file" in line and "larger than 50 MB; expected a map" in line


@pytest.mark.parametrize(
    "changes, expected",
    [
        ({"free_thresh": 0.7}, "free_thresh: expected below occupied_thresh (0.65), got 0.7"),
        ({"occupied_thresh": 1.5}, "occupied_thresh: expected a probability in [0, 1], got 1.5"),
        ({"free_thresh": -0.1}, "free_thresh: expected a probability in [0, 1], got -0.1"),
        ({"negate": 2}, "negate: expected 0 or 1, got 2"),
        ({"resolution": 0}, "resolution: expected a cell size > 0"),
        ({"origin": [0, 0, 0.5]}, "a rotated map"),
        ({"mode": "raw"}, "mode: expected trinary or scale (map_server's modes; raw is not read), got 'raw'"),
        ({"mode": 3}, "mode: expected trinary or scale (map_server's modes; raw is not read), got 3"),
    ],
)
def test_wrong_map_values(tmp_path, changes, expected):
    line = one_line_error(["validate", map_world(tmp_path, **changes)])
    assert "world.map_file" in line and expected in line, line


def test_inverted_radius_range(tmp_path):
    path = scenario_file(
        tmp_path, "generator: random_discs\ncount: 10\nradius_m: [0.5, 0.1]\n", "targets: [[1, 0, 0]]\n"
    )
    line = one_line_error(["validate", path])
    assert line == f"error: {path}:8: world.radius_m: expected [smallest, largest], got [0.5, 0.1]"


def test_a_density_that_leaves_no_solvable_world(tmp_path):
    path = scenario_file(
        tmp_path,
        "generator: random_discs\nsize_m: [10, 10]\ndensity_per_m2: 8.0\nradius_m: [0.2, 0.3]\n"
        "max_redraws: 3\nendpoints: {mode: random, min_distance_m: 6}\n",
    )
    line = one_line_error(["validate", path])
    assert line.startswith(f"error: {path}:8: world.density_per_m2: world 0 (random_discs, seed 0): ")
    assert "no solvable draw in 4 tries" in line


def test_a_start_inside_an_obstacle(tmp_path):
    path = map_world(tmp_path)
    text = open(path).read().replace("start: [1, 1, 0]", "start: [5.0, 1.0, 0.0]")  # in the inner wall
    open(path, "w").write(text)
    line = one_line_error(["validate", path])
    assert (
        line.startswith(f"error: {path}:") and ": start: " in line and "start is inside an obstacle" in line
    )


def test_both_obstacles_and_world(tmp_path):
    path = scenario_file(tmp_path, "generator: corridor\n", "obstacles: [{x: 5, y: 5, diameter_m: 0.2}]\n")
    assert "give either obstacles or world, not both" in one_line_error(["validate", path])


def test_relative_map_paths_are_the_scenario_files(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # not the folder of the file
    assert load_scenario(CONFIGS / "worlds-map.yaml").world.map_file == str(CONFIGS / "maps/room.yaml")


# --- properties ----------------------------------------------------------------------------------

NUMBER = st.one_of(
    st.sampled_from([0, 1, -1, 0.0, 0.05, 0.3, 2.5, 1e-9, 1e9, 20, "x", None, True, [1, 2], [0.5, 0.1]]),
    st.floats(min_value=-5, max_value=30, allow_nan=False),
)
KEYS = st.sampled_from(
    [
        "seed",
        "cell_m",
        "max_redraws",
        "size_m",
        "origin_m",
        "count",
        "density_per_m2",
        "radius_m",
        "min_gap_m",
        "clear_radius_m",
        "width_m",
        "length_m",
        "bends",
        "gap_m",
        "fill_ratio",
        "smoothing_passes",
        "automaton_cell_m",
        "visibility_range_m",
        "wall_disc_diameter_m",
        "dispersion_radius_m",
        "discs",
        "discs_file",
        "dataset_dir",
        "bogus",
    ]
)
SECTION = st.fixed_dictionaries(
    {
        "generator": st.sampled_from(
            ["random_discs", "corridor", "narrow_passage", "cellular", "map", "disc_list", "barn", "maze"]
        )
    },
    optional={
        "endpoints": st.fixed_dictionaries({"mode": st.sampled_from(["fixed", "random", "generator", 3])})
    },
).flatmap(lambda base: st.dictionaries(KEYS, NUMBER, max_size=5).map(lambda extra: {**base, **extra}))


@given(section=SECTION, worlds=st.sampled_from([None, 1, 3, [0, 5], 0]))
@fuzz_settings(25)
def test_any_world_section_loads_or_fails_in_one_line(tmp_path, section, worlds):
    if section["generator"] == "map":
        section = {**section, "map_file": "room.yaml"}
        map_world(tmp_path)
    if section["generator"] == "disc_list" and "discs_file" not in section:
        section = {"discs": [{"x": 1.5, "y": 1.5, "diameter_m": 0.4}], **section}
    if section["generator"] == "barn":
        write_barn_world(
            tmp_path / "BARN", 0, np.pad(np.ones((2, 30), dtype=bool), ((0, 28), (0, 0))), [(15, 0)]
        )
        section = {"dataset_dir": "BARN", **section}
    grid = {"dt_s": [0.5], "horizon": [20], **({} if worlds is None else {"world": worlds})}
    data = {"name": "fuzz", "grid": grid, "world": section, "targets": [[3.0, 3.0, 0.0]]}
    path = tmp_path / "fuzz.yaml"
    path.write_text(json.dumps(data))
    result = within_bounds(lambda: runner.invoke(app, ["validate", str(path)]))
    assert result.exception is None or isinstance(result.exception, SystemExit), repr(result.exception)
    assert result.exit_code in (0, 2) and "Traceback" not in result.output, result.output
    lines = [line for line in result.stderr.splitlines() if line.strip()]
    assert result.exit_code == 0 or (len(lines) == 1 and str(path) in lines[0]), result.stderr


MAP_META = map_metas(NUMBER)
IMAGE = map_images()


@given(meta=MAP_META, image=IMAGE, as_json=st.booleans())
@fuzz_settings(60)
def test_any_map_file_reads_or_fails_in_one_line(tmp_path, meta, image, as_json):
    (tmp_path / "m.pgm").write_bytes(image)
    (tmp_path / "m.png").write_bytes(image)
    (tmp_path / "m.yaml").write_text(json.dumps(meta) if as_json else str(meta))  # a repr: YAML-ish

    def read() -> None:
        try:
            occupancy = read_map(tmp_path / "m.yaml")
            assert occupancy.occupied.ndim == 2 and occupancy.resolution_m > 0
        except SeaterBenchError as exc:
            assert str(exc) and "\n" not in str(exc), str(exc)

    within_bounds(read)


def test_scale_mode_reads_a_pixel_that_is_not_opaque_as_unknown(tmp_path):
    from PIL import Image

    # Black, black half transparent, grey between the thresholds, white (map_server's scale mode).
    pixels = np.array([[[0, 0, 0, 255], [0, 0, 0, 128], [128, 128, 128, 255], [255, 255, 255, 255]]])
    Image.fromarray(pixels.astype(np.uint8), "RGBA").save(tmp_path / "m.png")
    occupied = {}
    for mode in ("trinary", "scale"):
        (tmp_path / "m.yaml").write_text(map_yaml("m.png", mode=mode))
        occupied[mode] = read_map(tmp_path / "m.yaml").occupied[0].tolist()
    assert occupied == {"trinary": [True, True, False, False], "scale": [True, False, False, False]}


def test_run_world_picks_the_world_of_the_run():
    from seater_bench.scenario.loading import checked_run_spec
    from seater_bench.scenario.worlds import scenario_world

    scenario = load_scenario(CONFIGS / "worlds-corridor.yaml")
    spec = checked_run_spec(scenario, 0.5, 20, world=3)
    built = scenario_world(scenario, 3)
    assert spec.world.index == 3 and spec.obstacles == built.obstacles and spec.start == built.start
    assert checked_run_spec(scenario, 0.5, 20).world.index == 0


@pytest.mark.parametrize(
    "config, world, expected",
    [
        ("table1.yaml", "2", "--world: the scenario has no world section"),
        ("worlds-corridor.yaml", "-1", "--world: expected a world index >= 0, got -1"),
    ],
)
def test_run_world_errors(config, world, expected):
    assert expected in one_line_error(["run", str(CONFIGS / config), "--world", world])


@pytest.mark.slow
def test_worlds_prints_each_line_as_its_world_is_built(tmp_path):
    import subprocess
    import sys

    path = scenario_file(
        tmp_path,
        "generator: random_discs\nsize_m: [12, 12]\ndensity_per_m2: 0.6\nradius_m: [0.1, 0.3]\n"
        "endpoints: {mode: random, min_distance_m: 6}\n",
    )
    text = open(path).read().replace("  horizon: [20]\n", "  horizon: [20]\n  world: 60\n")
    open(path, "w").write(text)
    process = subprocess.Popen(
        [sys.executable, "-m", "seater_bench", "worlds", path], stdout=subprocess.PIPE, text=True
    )
    arrived = []
    for line in process.stdout:
        arrived.append((time.monotonic(), line))
    assert process.wait() == 0 and len(arrived) == 60
    assert [line.split(":")[0] for _, line in arrived] == [f"world {i}" for i in range(60)]
    # Built one after another, the lines come one after another (not all at the end).
    assert arrived[-1][0] - arrived[0][0] > 0.3, arrived[-1][0] - arrived[0][0]


CROWDED = (
    "generator: random_discs\nsize_m: [10, 10]\ndensity_per_m2: 8.0\nradius_m: [0.2, 0.3]\n"
    "endpoints: {mode: random, min_distance_m: 6}\n"
)


@pytest.mark.slow
def test_a_crowded_unsolvable_world_is_told_without_the_exact_search(tmp_path, monkeypatch):
    from seater_bench.scenario import worlds as built_worlds

    searches = []
    exact = built_worlds.shortest_path
    monkeypatch.setattr(built_worlds, "shortest_path", lambda *a: searches.append(a) or exact(*a))
    path = scenario_file(tmp_path, CROWDED)
    started = time.perf_counter()
    line = one_line_error(["validate", path])
    assert line.startswith(f"error: {path}:8: world.density_per_m2: world 0 (random_discs, seed 0): ")
    assert "no solvable draw in 21 tries (no path from the start to target 0" in line
    assert searches == [] and time.perf_counter() - started < 5.0  # 8 s before, on a loaded machine


@given(
    density=st.floats(0.5, 8.0),
    gap=st.sampled_from([0.0, 0.05, 0.2]),
    radius=st.sampled_from([(0.1, 0.3), (0.2, 0.5), (0.05, 0.15)]),
    seed=st.integers(0, 10**6),
)
@fuzz_settings(30)
def test_a_world_the_grid_calls_cut_has_no_exact_path(density, gap, radius, seed):
    from seater_bench.scenario.generators import draw_endpoints
    from seater_bench.scenario.shortest_path import shortest_path
    from seater_bench.scenario.world_config import RandomDiscs
    from seater_bench.scenario.worlds import _grid_of, _surely_cut, path_obstacles

    world = RandomDiscs(
        generator="random_discs", size_m=(6.0, 6.0), density_per_m2=density, radius_m=radius, min_gap_m=gap
    )
    rng = np.random.default_rng(seed)
    layout = random_layout(world, rng)
    endpoints = layout.endpoints or draw_endpoints(world, rng, layout.rectangle)
    if endpoints is None:
        return
    start, goals = endpoints
    avoid = path_obstacles(layout, 0.15)
    cut = _surely_cut(_grid_of(layout.rectangle, world.cell_m), layout, 0.15, start, goals)
    if cut is not None:
        assert shortest_path(avoid, np.array(start[:2]), np.array(goals[cut][:2])).reason


def random_layout(world, rng):
    from seater_bench.scenario.generators import GENERATORS

    return GENERATORS["random_discs"](world, rng, None, 0)
