"""BARN's worlds imported as BARN ships them (docs/worlds.md#barn): a small world written in the
the-barn-challenge's formats read back (round trip), BARN's start, goal and reference path, the
reference path in barn_score, and the importer's bad input: one line, exit 2, and a Hypothesis
property over damaged files."""

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from typer.testing import CliRunner

from seater_bench import expand
from seater_bench.cli import app
from seater_bench.errors import SeaterBenchError
from seater_bench.scenario.barn_dataset import read_barn_world
from seater_bench.scenario.barn_metrics import barn_grid, barn_metrics, c_space, dispersion
from seater_bench.scenario.loading import load_scenario
from seater_bench.sim.navigation import barn_reference, barn_score
from tests.helpers import fuzz_settings, one_error_line, write_barn_world

runner = CliRunner()
STRAIGHT = [(15, c) for c in range(30)]  # row 15 (x = -2.325 by run.py) across the field


def walled_grid() -> np.ndarray:
    grid = np.zeros((30, 30), dtype=bool)
    grid[0], grid[29] = True, True  # BARN's field: its first and last rows are walls
    grid[5:9, 10:14] = True  # a 4 x 4 block (its 4 inner cells are not written)
    return grid


def barn_scenario(tmp_path, worlds="[3]", folder="BARN") -> str:
    path = tmp_path / "barn.yaml"
    path.write_text(
        "name: barn\ngrid:\n  dt_s: [0.5]\n  horizon: [20]\n"
        f"  world: {worlds}\nworld:\n  generator: barn\n  dataset_dir: {folder}\n"
    )
    return str(path)


def test_a_world_written_in_barns_formats_reads_back(tmp_path):
    centres = write_barn_world(tmp_path / "BARN", 3, walled_grid(), STRAIGHT)
    world = read_barn_world(tmp_path / "BARN", 3)
    assert sorted(map(tuple, world.discs[:, :2].round(6))) == sorted(
        (round(x, 6), round(y, 6)) for x, y in centres
    )
    assert np.all(world.discs[:, 2] == 0.075)
    assert len(centres) == 30 + 66 + 60 + 12  # back wall, side walls, field walls, the block's ring
    # run.py's reference: start (-2.25, 3), cells at (0.15 r - 4.575, 0.15 c + 5.075), goal (-2.25, 13)
    expected = math.hypot(0.075, 2.075) + 29 * 0.15 + math.hypot(0.075, 13 - 9.425)
    assert world.reference_length_m == pytest.approx(expected, abs=1e-12)


def test_a_barn_world_has_barns_start_goal_and_reference_path_in_barn_score(tmp_path):
    write_barn_world(tmp_path / "BARN", 3, walled_grid(), STRAIGHT)
    specs = list(expand(load_scenario(barn_scenario(tmp_path))))
    assert len(specs) == 1
    spec = specs[0]
    assert spec.start == (-2.25, 3.0, 1.57) and spec.target[:2] == (-2.25, 13.0)
    assert spec.world.generator == "barn" and spec.world.obstacles == len(spec.obstacles) == 168
    reference = math.hypot(0.075, 2.075) + 29 * 0.15 + math.hypot(0.075, 3.575)
    assert barn_reference(spec, spec.world.shortest_path_m) == (
        pytest.approx(reference, abs=1e-6),
        "barn_path_file",
    )
    # BARN's clip on its own t* = reference / 2: a run of 3 t* scores 1/3
    assert barn_score(True, 3 * reference / 2, spec.world.reference_path_m) == pytest.approx(1 / 3, abs=1e-6)
    # L* is our own, shorter than BARN's grid path here (a straight field): at least the chord
    assert 10.0 <= spec.world.shortest_path_m < reference


def test_the_reference_path_is_part_of_a_world_runs_identity():
    from seater_bench.scenario.world_config import WorldInfo

    info = WorldInfo(
        generator="cellular", index=0, redraws=0, obstacles=1, shortest_path_m=2.0,
        closest_obstacle_m=1.0, average_visibility_m=1.0, dispersion=1.0,
        characteristic_dimension_m=1.0, tortuosity=1.0,
    )  # fmt: skip
    assert '"reference_path_m":null' in info.model_dump_json()  # a generated world: L* is t*'s path
    assert '"reference_path_m":12.5' in info.model_copy(update={"reference_path_m": 12.5}).model_dump_json()


def test_without_the_dataset_folder_validate_says_so_in_one_line(tmp_path):
    result = runner.invoke(app, ["validate", barn_scenario(tmp_path, folder="nowhere")])
    one_error_line(
        result, "barn.yaml:", "world.dataset_dir", "nowhere: no such folder", "jackal_helper/worlds/BARN"
    )


def test_a_world_index_the_folder_lacks_is_one_line(tmp_path):
    write_barn_world(tmp_path / "BARN", 3, walled_grid(), STRAIGHT)
    result = runner.invoke(app, ["validate", barn_scenario(tmp_path, worlds="[3, 7]")])
    one_error_line(result, "world.dataset_dir", "world_7.world: no such file")
    result = runner.invoke(app, ["validate", barn_scenario(tmp_path, worlds="[300]")])
    one_error_line(result, "world 300: expected a BARN world index 0-299")


@pytest.mark.parametrize(
    "damage, fragment",
    [
        (lambda w, p: w.write_text("<sdf><world><model"), "world_3.world:1: not well-formed XML"),
        (lambda w, p: w.write_text("<x/>"), "no <sdf><world>"),
        (lambda w, p: w.write_text(w.read_text().replace("0.075000</radius>", "wide</radius>", 1)), "radius"),
        (lambda w, p: w.write_text(w.read_text().replace("cylinder>", "box>", 2)), "expected a cylinder"),
        (lambda w, p: p.write_bytes(b"not numpy"), "path_3.npy: not a NumPy .npy array"),
        (lambda w, p: np.save(p, np.zeros((4, 3), dtype=np.int64)), "expected (n, 2) path cells"),
        (lambda w, p: np.save(p, np.zeros((4, 2))), "float64 values; expected integer"),
    ],
)  # fmt: skip
def test_a_malformed_world_or_path_file_is_one_line(tmp_path, damage, fragment):
    write_barn_world(tmp_path / "BARN", 3, walled_grid(), STRAIGHT)
    damage(tmp_path / "BARN" / "world_3.world", tmp_path / "BARN" / "path_files" / "path_3.npy")
    one_error_line(runner.invoke(app, ["validate", barn_scenario(tmp_path)]), "world.dataset_dir", fragment)


@pytest.mark.hypothesis
@fuzz_settings(25)
@given(
    which=st.sampled_from(["world", "path"]),
    cut=st.floats(0.0, 1.0),
    flips=st.lists(st.tuples(st.floats(0.0, 1.0), st.integers(0, 255)), max_size=6),
)
def test_damaged_barn_files_read_or_fail_in_one_line(tmp_path_factory, which, cut, flips):
    folder = tmp_path_factory.mktemp("barn") / "BARN"
    write_barn_world(folder, 3, walled_grid(), STRAIGHT)
    target = folder / "world_3.world" if which == "world" else folder / "path_files" / "path_3.npy"
    data = bytearray(target.read_bytes())
    for where, byte in flips:
        data[int(where * (len(data) - 1))] = byte
    target.write_bytes(bytes(data[: max(1, int(len(data) * (0.5 + cut / 2)))]) if cut < 1 else bytes(data))
    try:
        world = read_barn_world(folder, 3)
    except SeaterBenchError as exc:
        assert str(exc) and "\n" not in str(exc), str(exc)
    else:
        assert np.isfinite(world.discs).all() and math.isfinite(world.reference_length_m)


# --- BARN's five metrics the way BARN's generator computes them ----------------------------------


def test_barn_grid_puts_back_the_grid_a_world_was_written_from(tmp_path):
    write_barn_world(tmp_path / "BARN", 3, walled_grid(), STRAIGHT)
    assert (barn_grid(read_barn_world(tmp_path / "BARN", 3).discs) == walled_grid()).all()


def test_barns_metrics_on_a_hand_computed_c_space():
    grid = np.zeros((7, 7), dtype=bool)
    grid[3, 3] = True
    space = c_space(grid)  # the Jackal's 2 cells each side: rows and columns 1-5 occupied
    assert space.sum() == 25 and space[1:6, 1:6].all()
    # From corner (0, 0): the nearest occupied cell (1, 1) is sqrt 2 away; its 8 rays see the cell
    # itself (1 or sqrt 2), and 7 cells along row 0 and along column 0; the diagonal axis is blocked
    # (characteristic dimension 0); of the 16 dispersion rays, the 3 between the axes meet the
    # square at their first step: 2 changes. The path (0, 0) -> (0, 6) is straight: tortuosity 1.
    metrics = barn_metrics(space, np.array([[0, 0], [0, 6]]))
    assert metrics.closest_wall_cells == pytest.approx(math.sqrt(2))
    assert metrics.average_visibility_cells == pytest.approx((4 * math.sqrt(2) + 1 + 1 + 7 + 7) / 8)
    assert metrics.characteristic_dimension_cells == 0 and metrics.dispersion == 2 and metrics.tortuosity == 1


def test_barns_dispersion_counts_a_minus_two_step_as_one():
    # BARN's test is `move == 2`: the ray (-2, 1) counts its steps as 1 and reaches a third step,
    # (r - 6, c + 3); the ray (2, 1) counts 2 and stops after its second, (r + 4, c + 2).
    space = np.zeros((13, 13), dtype=bool)
    space[0, 9] = True  # 3 steps of (-2, 1) from (6, 6)
    assert dispersion(space, 6, 6) == 2
    mirrored = np.zeros((13, 13), dtype=bool)
    mirrored[12, 9] = True  # 3 steps of (2, 1) from (6, 6): beyond its reach
    assert dispersion(mirrored, 6, 6) == 0


def test_the_comparison_script_sets_barns_metrics_beside_ours(tmp_path):
    import subprocess
    import sys

    from tests.helpers import ROOT

    bent = (
        [(15, c) for c in range(8)] + [(15 + k, 7 + k) for k in (1, 2, 3)] + [(18, c) for c in range(11, 30)]
    )
    write_barn_world(tmp_path / "BARN", 3, walled_grid(), bent)
    script = ROOT / "benchmarks" / "barn_comparison.py"
    done = subprocess.run(
        [sys.executable, str(script), str(tmp_path / "BARN"), "--worlds", "3"],
        capture_output=True, text=True, timeout=300, check=True,
    )  # fmt: skip
    (line,) = [line for line in done.stdout.splitlines() if line.startswith("| 3 |")]
    cells = [cell.strip() for cell in line.strip("|").split("|")]
    assert float(cells[1]) == pytest.approx(
        read_barn_world(tmp_path / "BARN", 3).reference_length_m, abs=1e-3
    )
    barn, on_barns_path, _ = (float(v) for v in cells[8].split("/"))
    assert barn == on_barns_path == pytest.approx((7 + 3 * math.sqrt(2) + 19) / math.hypot(3, 29), abs=0.005)
    missing = subprocess.run(
        [sys.executable, str(script), str(tmp_path / "none")], capture_output=True, text=True
    )
    assert missing.returncode == 2 and missing.stderr.count("\n") == 1 and "no such folder" in missing.stderr


def test_the_shipped_config_names_its_folder_when_the_dataset_is_not_cloned():
    from tests.helpers import CONFIGS

    config = f"{CONFIGS}/worlds-barn.yaml:dataset"
    folder = CONFIGS / "../../the-barn-challenge/jackal_helper/worlds/BARN"
    result = runner.invoke(app, ["validate", str(config)])
    if folder.is_dir():  # cloned as the config's comment says: it loads
        assert result.exit_code == 0, result.output
    else:
        one_error_line(result, "worlds-barn.yaml:", "world.dataset_dir", "no such folder")
