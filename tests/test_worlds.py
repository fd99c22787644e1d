"""Worlds (docs/worlds.md): determinism across processes, every world solvable, each difficulty
metric on a hand-computed world, map import, the expansion of a world axis into runs, and the
run ids of world-free scenarios kept."""

import hashlib
import json
import math
import subprocess
import sys
import textwrap

import numpy as np
import pytest

from seater_bench import expand, parse_scenario
from seater_bench.errors import SeaterBenchError
from seater_bench.scenario import occupancy
from seater_bench.scenario.difficulty import difficulty
from seater_bench.scenario.loading import load_scenario
from seater_bench.scenario.metric_registry import METRICS
from seater_bench.scenario.occupancy import Grid, rasterise, read_map
from seater_bench.scenario.shortest_path import disc_obstacles, shortest_path
from seater_bench.scenario.spec import RunSpec, iter_specs
from seater_bench.scenario.world_config import DEFAULT_GUIDANCE
from seater_bench.scenario.worlds import GUIDE_ROOM_M, build_world, scenario_world
from tests.helpers import CONFIGS, ROOT, map_yaml

RANDOM_DISCS = textwrap.dedent(
    """\
    name: discs
    grid: {dt_s: [0.5, 0.2], horizon: [20], world: 4}
    world:
      generator: random_discs
      seed: 3
      size_m: [8.0, 8.0]
      density_per_m2: [0.5, 1.0]
      endpoints: {mode: random, min_distance_m: 5.0}
    safety_margin_m: 0.05
    noise: {seeds: 2}
    """
)

# One small world per generator, fast enough to build 30 of each in a test.
GENERATORS = {
    "random_discs": "{generator: random_discs, size_m: [8, 8], density_per_m2: 1.0, "
    "endpoints: {mode: random, min_distance_m: 5}}",
    "corridor": "{generator: corridor, length_m: 8, bends: 2, width_m: 0.8}",
    "narrow_passage": "{generator: narrow_passage, size_m: [6, 6], gap_m: 0.5}",
    "cellular": "{generator: cellular, size_m: [6, 6], fill_ratio: 0.3, "
    "endpoints: {mode: random, min_distance_m: 4, edge_margin_m: 0.5}}",
}


def scenario_of(world: str, extra: str = "", worlds: int = 30):
    text = f"name: w\ngrid: {{dt_s: [0.5], horizon: [20], world: {worlds}}}\nworld: {world}\n{extra}"
    return parse_scenario(text, "w.yaml")


def discs_of(built):
    return np.array([(o.x, o.y, o.diameter_m / 2) for o in built.obstacles]).reshape(-1, 3)


# --- determinism ---------------------------------------------------------------------------------


def _world_digest(scenario, index: int) -> str:
    built = scenario_world(scenario, index)
    content = [o.model_dump() for o in built.obstacles], built.start, built.goals, built.infos[0].model_dump()
    return hashlib.sha256(json.dumps(content).encode()).hexdigest()


@pytest.mark.slow  # a fresh interpreter imports scipy and pydantic: about 3 s
def test_the_same_seed_gives_the_same_world_in_another_process():
    scenario = parse_scenario(RANDOM_DISCS, "discs.yaml")
    code = (
        "import sys; from seater_bench import parse_scenario; from tests.test_worlds import _world_digest, "
        "RANDOM_DISCS; print(_world_digest(parse_scenario(RANDOM_DISCS, 'discs.yaml'), 3))"
    )
    other = subprocess.run(
        [sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, check=True, timeout=120
    )
    assert other.stdout.strip() == _world_digest(scenario, 3)
    assert _world_digest(scenario, 2) != _world_digest(scenario, 3)  # another index, another world


def test_another_family_seed_gives_other_worlds():
    first = parse_scenario(RANDOM_DISCS, "a.yaml")
    second = parse_scenario(RANDOM_DISCS.replace("seed: 3", "seed: 4"), "b.yaml")
    assert scenario_world(first, 0).obstacles != scenario_world(second, 0).obstacles


# --- feasibility ---------------------------------------------------------------------------------


def _assert_path_is_collision_free(built, info, goal):
    """Independently of the search: the recorded path runs start -> goal, and its segments,
    sampled every 2 cm, keep clear of every disc grown by the robot (less the chords' sagitta:
    the recorded path draws arcs as chords), inside the world."""
    path = np.array(info.path)
    assert np.allclose(path[0], built.start[:2]) and np.allclose(path[-1], goal[:2])
    discs = discs_of(built)
    samples = np.concatenate(
        [
            a + np.linspace(0, 1, max(2, int(np.hypot(*(b - a)) / 0.02)))[:, None] * (b - a)
            for a, b in zip(path, path[1:])
        ]
    )
    if len(discs) and built.infos[0].generator != "map":
        gaps = np.hypot(samples[:, None, 0] - discs[None, :, 0], samples[:, None, 1] - discs[None, :, 1])
        clearance = (gaps - discs[None, :, 2]).min(axis=1)
        # A 0.25 m chord of a grown disc of radius >= the inflation cuts in at most 0.25^2 / 8r.
        sagitta = 0.25**2 / (8 * built.inflation_m)
        assert clearance.min() >= built.inflation_m - sagitta - 1e-6, clearance.min()
    x0, y0, width, height = built.rectangle
    assert (samples[:, 0] >= x0 - 1e-6).all() and (samples[:, 0] <= x0 + width + 1e-6).all()
    assert (samples[:, 1] >= y0 - 1e-6).all() and (samples[:, 1] <= y0 + height + 1e-6).all()
    # The path is L*'s given room (GUIDE_ROOM_M more where the world has it): as long as L* but
    # for the chords' cuts, at most the room times its turning (+ pi) longer.
    steps = np.diff(path, axis=0)
    length = np.hypot(*steps.T).sum()
    turning = np.abs(np.angle(np.exp(1j * np.diff(np.arctan2(steps[:, 1], steps[:, 0]))))).sum()
    assert 0.99 * info.shortest_path_m <= length <= info.shortest_path_m + GUIDE_ROOM_M * (turning + math.pi)
    assert info.shortest_path_m >= math.dist(built.start[:2], goal[:2]) - 1e-6


@pytest.mark.parametrize("generator", sorted(GENERATORS))
def test_every_generated_world_is_solvable(generator):
    scenario = scenario_of(GENERATORS[generator], "safety_margin_m: 0.05\n")
    for index in range(30):
        built = scenario_world(scenario, index)
        assert built.obstacles, f"{generator} world {index} has no obstacles"
        for info, goal in zip(built.infos, built.goals):
            assert info.generator == generator and info.index == index
            _assert_path_is_collision_free(built, info, goal)


def test_the_map_world_is_solvable_to_both_targets():
    scenario = load_scenario(CONFIGS / "worlds-map.yaml")
    built = scenario_world(scenario, 0)
    assert len(built.infos) == 2
    for info, goal in zip(built.infos, built.goals):
        _assert_path_is_collision_free(built, info, goal)
    # The second target is behind the inner wall: the path goes through the door (y 3.5 - 4.5).
    crossing = [y for x, y in built.infos[1].path if abs(x - 5.0) < 0.2]
    assert crossing and all(3.5 < y < 4.5 for y in crossing)


def test_an_unsolvable_draw_is_redrawn_and_counted():
    # Dense small discs: some draws wall the goal off, and are redrawn.
    scenario = scenario_of(
        "{generator: random_discs, size_m: [6, 6], density_per_m2: 2.6, radius_m: [0.1, 0.2], "
        "endpoints: {mode: random, min_distance_m: 4}, max_redraws: 50}",
        worlds=12,
    )
    redraws = [scenario_world(scenario, i).infos[0].redraws for i in range(12)]
    assert any(r > 0 for r in redraws), redraws
    # The redraw kept is the first solvable sub-seed: building again gives the same count.
    build_world.cache_clear()
    assert [scenario_world(scenario, i).infos[0].redraws for i in range(12)] == redraws


def test_the_worlds_shortest_path_is_the_exact_one_of_its_discs_in_its_rectangle():
    scenario = scenario_of(GENERATORS["random_discs"], "safety_margin_m: 0.05\n", worlds=3)
    for index in range(3):
        built = scenario_world(scenario, index)
        x0, y0, width, height = built.rectangle
        obstacles = disc_obstacles(discs_of(built), built.inflation_m, (x0, y0, x0 + width, y0 + height))
        found = shortest_path(obstacles, np.array(built.start[:2]), np.array(built.goals[0][:2]))
        assert built.infos[0].shortest_path_m == pytest.approx(found.length_m, abs=1e-6)
        assert built.infos[0].tortuosity == pytest.approx(
            found.length_m / math.dist(built.start[:2], built.goals[0][:2]), abs=1e-6
        )


def _passage(gap_m: float, seed: int):
    return parse_scenario(
        "name: g\ngrid: {dt_s: [0.5], horizon: [20]}\n"
        f"world: {{generator: narrow_passage, seed: {seed}, size_m: [6, 6], gap_m: {gap_m}, "
        "max_redraws: 0}\n"
        "vehicle: {diameter_m: 0.2}\nsafety_margin_m: 0.05\n",
        "g.yaml",
    )


def test_a_gap_narrower_than_a_cell_to_spare_is_open_and_narrowing_it_lengthens_the_path():
    # A wall across the world with a 0.31 m gap for a robot grown by 0.15 m: 1 cm to spare, a fifth
    # of a cell. The search on 2 x 2 blocks of 0.05 m cells found no path in 4 of these 5 worlds.
    for seed in range(5):
        info = scenario_world(_passage(0.31, seed), 0).infos[0]
        assert info.redraws == 0 and math.isfinite(info.shortest_path_m)
    # The same seed with a wider gap: never a longer path.
    lengths = [scenario_world(_passage(gap, 0), 0).infos[0].shortest_path_m for gap in (0.31, 0.32, 0.35)]
    assert lengths == sorted(lengths, reverse=True) and lengths[0] > lengths[-1]


def test_an_empty_world_has_the_straight_line_as_shortest_path():
    scenario = parse_scenario(
        "name: e\ngrid: {dt_s: [0.5], horizon: [20]}\n"
        "world: {generator: random_discs, count: 0, size_m: [10, 6]}\n"
        "start: [1.0, 1.0, 0.0]\ntargets: [[9.0, 5.0, 0.0]]\n",
        "e.yaml",
    )
    info = scenario_world(scenario, 0).infos[0]
    assert info.shortest_path_m == pytest.approx(math.hypot(8, 4), abs=1e-6)
    assert info.tortuosity == pytest.approx(1.0)
    assert info.closest_obstacle_m == 5.0  # no obstacle: the visibility range
    assert max(math.dist(a, b) for a, b in zip(info.path, info.path[1:])) == pytest.approx(0.25, abs=0.01)


def test_rasterise_matches_a_disc_by_disc_reference():
    rng = np.random.default_rng(1)
    grid = Grid(0.3, -1.2, 0.05, 211, 187)
    discs = np.column_stack((rng.uniform(-1, 11, 200), rng.uniform(-2, 10, 200), rng.uniform(0.01, 1.5, 200)))
    ys = grid.y0 + (np.arange(grid.rows) + 0.5) * grid.cell_m
    xs = grid.x0 + (np.arange(grid.cols) + 0.5) * grid.cell_m
    reference = np.zeros((grid.rows, grid.cols), dtype=bool)
    for x, y, r in discs:
        reference |= (ys[:, None] - y) ** 2 + (xs[None, :] - x) ** 2 <= (r + 0.2) ** 2
    assert reference.any() and (rasterise(grid, discs, 0.2) == reference).all()


# --- difficulty on a hand-computed world ---------------------------------------------------------

# A strip 20 cells long and 3 high, 1 m cells, all free; outside is occupied. From (10.5, 1.5) a ray
# at 0 or 180 degrees runs the whole 5 m range; at 22.5, 45, 67.5 and 90 degrees from the strip's
# axis its samples (one per metre) leave the strip after 3, 2, 1 and 1 free samples (1.5 + s sin a
# passes 3 at s = 4, 3, 2, 2). The 16 ray lengths: 5, 3, 2, 1, 1, 1, 2, 3 twice over.
STRIP = Grid(0.0, 0.0, 1.0, 3, 20)
STRIP_PATH = np.array([[10.5, 1.5], [9.5, 1.5]])


def test_average_visibility_by_hand():
    scores = difficulty(np.ones((3, 20), dtype=bool), STRIP, np.zeros((0, 3)), STRIP_PATH, 5.0)
    assert scores.average_visibility_m == pytest.approx(2 * (5 + 3 + 2 + 1 + 1 + 1 + 2 + 3) / 16)


def test_dispersion_by_hand():
    # BARN's dispersion within 2 m (2 samples): the rays that leave the strip within 2 samples
    # (67.5, 90, 112.5 degrees and their mirror images) are wall rays, the rest open: round the
    # circle open x3, wall x3, open x5, wall x3, open x2: 4 changes.
    scores = difficulty(np.ones((3, 20), dtype=bool), STRIP, np.zeros((0, 3)), STRIP_PATH, 5.0, None, 2.0)
    assert scores.dispersion == 4
    # A one-cell obstacle 1.5 m ahead on the axis makes the 0-degree ray a wall ray too (its
    # 22.5-degree neighbours pass above and below it): 6 changes.
    free = np.ones((3, 20), dtype=bool)
    free[1, 12] = False
    point = np.array([[10.5, 1.5], [10.5, 1.5]])
    assert difficulty(free, STRIP, np.zeros((0, 3)), point, 5.0, None, 2.0).dispersion == 6
    # Within 1 m (one sample) every ray is still in the strip, the obstacle out of reach: 0.
    assert difficulty(free, STRIP, np.zeros((0, 3)), point, 5.0, None, 1.0).dispersion == 0


def test_characteristic_dimension_by_hand():
    # The 8 axes: 10, 6, 4, 2, 2, 2, 4, 6 m; the narrowest, across the strip, is 2 m.
    scores = difficulty(np.ones((3, 20), dtype=bool), STRIP, np.zeros((0, 3)), STRIP_PATH, 5.0)
    assert scores.characteristic_dimension_m == pytest.approx(2.0)


def test_closest_obstacle_by_hand():
    disc = np.array([[10.5, 4.5, 1.0]])  # 3 m above the first point, sqrt(10) m from the second
    scores = difficulty(np.ones((3, 20), dtype=bool), STRIP, disc, STRIP_PATH, 5.0)
    assert scores.closest_obstacle_m == pytest.approx(((3 - 1) + (math.sqrt(10) - 1)) / 2)
    far = difficulty(np.ones((3, 20), dtype=bool), STRIP, np.array([[100.0, 1.5, 1.0]]), STRIP_PATH, 5.0)
    assert far.closest_obstacle_m == 5.0  # capped at the range


def test_tortuosity_by_hand():
    grid = Grid(0.0, 0.0, 1.0, 10, 10)
    path = np.array([[1.0, 1.0], [4.0, 5.0], [7.0, 1.0]])  # 5 + 5 m over a 6 m chord
    scores = difficulty(np.ones((10, 10), dtype=bool), grid, np.zeros((0, 3)), path, 5.0)
    assert scores.tortuosity == pytest.approx(10 / 6)


# --- map import ----------------------------------------------------------------------------------


def _write_map(folder, pixels: np.ndarray, negate: int, image: str = "m.pgm", **keys):
    if image.endswith(".pgm"):
        rows, cols = pixels.shape
        (folder / image).write_bytes(f"P5\n{cols} {rows}\n255\n".encode() + pixels.astype(np.uint8).tobytes())
    else:
        from PIL import Image

        Image.fromarray(pixels.astype(np.uint8), mode="L").save(folder / image)
    text = map_yaml(image, resolution=0.1, origin=[-1.0, 2.0, 0.0], negate=negate, **keys)
    (folder / "m.yaml").write_text(text)
    return folder / "m.yaml"


@pytest.mark.parametrize("negate", [0, 1])
@pytest.mark.parametrize("image", ["m.pgm", "m.png"])
def test_map_import_round_trip(tmp_path, negate, image):
    rng = np.random.default_rng(0)
    occupied = rng.random((7, 11)) < 0.3  # row 0 = the map's lower edge
    unknown = ~occupied & (rng.random((7, 11)) < 0.3)
    # map_server's pixels: occupied 0, free 254, unknown 205 (p = 0.196 .. 0.65: counts as free)
    pixels = np.where(occupied, 0, np.where(unknown, 205, 254))
    if negate:
        pixels = 255 - pixels
    read = read_map(_write_map(tmp_path, np.flipud(pixels), negate, image))
    assert (read.occupied == occupied).all()
    assert read.resolution_m == 0.1 and read.origin == (-1.0, 2.0)


def test_a_colour_map_pixel_is_the_mean_of_its_channels(tmp_path):
    from PIL import Image

    # Pure green: mean 85 (p = 0.67, occupied), where its luma (150, p = 0.41) would be free.
    rgb = np.array([[[0, 255, 0], [255, 255, 0], [250, 250, 250]]], dtype=np.uint8)
    Image.fromarray(rgb, mode="RGB").save(tmp_path / "c.png")
    (tmp_path / "m.yaml").write_text(map_yaml("c.png", resolution=0.1))
    assert read_map(tmp_path / "m.yaml").occupied.tolist() == [[True, False, False]]


def test_map_becomes_discs_that_cover_every_occupied_cell_on_an_edge(tmp_path):
    occupied = np.zeros((40, 60), dtype=bool)
    occupied[10:30, 20:45] = True  # a 2.5 x 2 m block: its interior blocks are left out
    occupied[5, 5] = True
    read = read_map(_write_map(tmp_path, np.flipud(np.where(occupied, 0, 254)), 0))
    discs = occupancy.discs_from_cells(read.occupied, *read.origin, read.resolution_m, 0.2)
    grid = Grid(read.origin[0], read.origin[1], 0.1, 40, 60)
    around = np.pad(occupied, 1)
    enclosed = around[:-2, 1:-1] & around[2:, 1:-1] & around[1:-1, :-2] & around[1:-1, 2:]
    covered = rasterise(grid, discs)
    assert covered[occupied & ~enclosed].all()  # what a robot outside could touch
    assert not covered[15:25, 27:38].any()  # the rectangle's inside: no disc needed there
    assert len(discs) < 0.5 * (20 * 25 / 4)  # far fewer than one per block of the filled rectangle


# --- the world axis in runs ----------------------------------------------------------------------


def test_a_world_axis_expands_into_runs_that_carry_their_world():
    scenario = parse_scenario(RANDOM_DISCS, "discs.yaml")
    specs = expand(scenario)
    assert len(specs) == 2 * 4 * 1 * 2  # cells x worlds x goals x seeds
    by_world = {}
    for spec in specs:
        by_world.setdefault(spec.world.index, set()).add((spec.obstacles, spec.start, spec.target))
    assert sorted(by_world) == [0, 1, 2, 3] and all(len(v) == 1 for v in by_world.values())
    counts = [len(next(iter(by_world[i]))[0]) for i in range(4)]
    assert counts[0] < counts[1] and counts[2] < counts[3]  # densities 0.5 and 1.0 alternate
    spec = specs[0]
    assert RunSpec.model_validate_json(spec.model_dump_json()) == spec  # the record's round trip
    assert math.dist(spec.start[:2], spec.target[:2]) >= 5.0


def test_a_world_list_and_the_cache():
    scenario = parse_scenario(RANDOM_DISCS.replace("world: 4", "world: [7, 2]"), "discs.yaml")
    build_world.cache_clear()
    specs = list(iter_specs(scenario))
    assert [s.world.index for s in specs] == [7] * 4 + [2] * 4  # worlds outermost
    assert build_world.cache_info().misses == 2  # each world built once for its 8 runs


def test_the_world_numbers_are_the_registry_world_metrics():
    info = expand(parse_scenario(RANDOM_DISCS, "discs.yaml"))[0].world
    registered = [m.name for m in METRICS if m.name.startswith("world_")]
    assert sorted(info.as_metrics()) == sorted(registered)
    words = ("world_guidance", "world_sensing")
    numbers = {name: v for name, v in info.as_metrics().items() if name not in words}
    assert all(isinstance(v, float) and math.isfinite(v) for v in numbers.values())
    assert info.as_metrics()["world_guidance"] == DEFAULT_GUIDANCE
    assert info.as_metrics()["world_sensing"] == "perfect"


def test_fixed_endpoints_use_every_target():
    scenario = parse_scenario(
        "name: f\ngrid: {dt_s: [0.5], horizon: [20], world: 2}\n"
        "world: {generator: random_discs, size_m: [10, 10], density_per_m2: 0.5}\n"
        "start: [1.0, 1.0, 0.0]\ntargets: [[9.0, 9.0, 0.0], [9.0, 1.0, 1.5]]\n",
        "f.yaml",
    )
    specs = expand(scenario)
    assert [(s.world.index, s.target) for s in specs] == [
        (0, (9.0, 9.0, 0.0)),
        (0, (9.0, 1.0, 1.5)),
        (1, (9.0, 9.0, 0.0)),
        (1, (9.0, 1.0, 1.5)),
    ]
    assert all(s.start == (1.0, 1.0, 0.0) for s in specs)
    assert specs[0].world.shortest_path_m != specs[1].world.shortest_path_m


@pytest.mark.parametrize(
    "text, expected",
    [
        ("obstacles: [{x: 5, y: 5, diameter_m: 0.2}]\n", "give either obstacles or world, not both"),
        ("targets: [[1.0, 0.0, 0.0]]\n", "leave out targets and waypoints"),
    ],
)
def test_world_section_conflicts_are_one_line(text, expected):
    base = "name: c\ngrid: {dt_s: [0.5], horizon: [20]}\nworld: {generator: corridor}\n"
    with pytest.raises(SeaterBenchError, match=expected):
        parse_scenario(base + text, "c.yaml")


@pytest.mark.parametrize(
    "world, expected",
    [
        ("{generator: cellular, endpoints: {mode: generator}}", "cellular has no start and goal of its own"),
        ("{generator: corridor, endpoints: {mode: random}}", "endpoints.mode must be generator"),
    ],
)
def test_endpoint_modes_each_generator_has(world, expected):
    text = f"name: c\ngrid: {{dt_s: [0.5], horizon: [20]}}\nworld: {world}\n"
    with pytest.raises(SeaterBenchError, match=expected):
        parse_scenario(text, "c.yaml")


def test_a_later_world_that_cannot_be_built_names_the_scenario_and_key():
    # Loading builds worlds 0..4 only; world 5 of a family this crowded fails at expansion.
    scenario = scenario_of(
        "{generator: random_discs, size_m: [6, 6], density_per_m2: [0.1, 0.1, 0.1, 0.1, 0.1, 9.0], "
        "radius_m: [0.2, 0.3], max_redraws: 1, endpoints: {mode: random, min_distance_m: 4}}",
        worlds=6,
    )
    with pytest.raises(SeaterBenchError) as error:
        expand(scenario)
    assert str(error.value).startswith(
        "scenario w: world.density_per_m2[5]: world 5 (random_discs, seed 0): "
    )


def test_grid_world_needs_a_world_section():
    with pytest.raises(SeaterBenchError, match="grid.world needs a world section"):
        parse_scenario(
            "name: c\ngrid: {dt_s: [0.5], horizon: [20], world: 3}\ntargets: [[1, 0, 0]]\n", "c.yaml"
        )


# --- world-free scenarios keep their run ids -----------------------------------------------------


# sha256 (16 hex digits) over the space-joined content ids of every run of each shipped world-free
# config, as main computed them before worlds existed (commit 467bcbb). A content id is the run
# id's hash without the C sources' hash, which a change to control/rti/*.c moves on purpose.
def test_random_endpoints_on_the_map_are_in_free_space_and_apart():
    text = (CONFIGS / "worlds-map.yaml").read_text()
    text = text.replace(
        "  disc_cell_m: 0.2\n", "  disc_cell_m: 0.2\n  endpoints: {mode: random, min_distance_m: 6.0}\n"
    )
    text = text.replace("targets:\n  - [3.5, 5.0, 0.0]\n  - [8.5, 6.5, 0.0]\n", "")
    text = text.replace("  horizon: [10, 20]\n", "  horizon: [10, 20]\n  world: 6\n")
    path = CONFIGS / "worlds-map.yaml"
    scenario = parse_scenario(text, str(path), base_dir=path.parent)
    starts = set()
    for index in range(6):
        built = scenario_world(scenario, index)
        assert math.dist(built.start[:2], built.goals[0][:2]) >= 6.0
        _assert_path_is_collision_free(built, built.infos[0], built.goals[0])
        starts.add(built.start)
    assert len(starts) == 6  # drawn per world
