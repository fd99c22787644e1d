"""Our L* and difficulty metrics against BARN's own, on worlds of BARN's dataset (docs/worlds.md#barn).

For each world: BARN's reference path length (the-barn-challenge run.py: start, the path file's
cells, goal), our exact L* on the imported world (world.generator barn) for a robot grown by
0.3 m (BARN's C-space keeps the Jackal's centre 2 cells off a filled cell: 0.375 m from a cell's
centre across, our cylinders' 0.075 m + 0.3 m) and by 0.2 m (the shipped config's 0.15 m robot
+ 0.05 m margin); then each of BARN's five metrics as BARN's generator computes it
(scenario/barn_metrics.py: its C-space and its path cells, cells in metres at 0.15 m) beside ours
(scenario/difficulty.py at 0.3 m, along our path from BARN's start to its goal).

The dataset is the user's: pass its folder (the-barn-challenge's jackal_helper/worlds/BARN).

    .venv/bin/python benchmarks/barn_comparison.py DATASET [--worlds 0 50 100 150 299] [--output FILE]
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from seater_bench.errors import SeaterBenchError  # noqa: E402
from seater_bench.scenario import barn_metrics as barn_way  # noqa: E402
from seater_bench.scenario.barn_dataset import path_file, read_barn_world, read_path_cells  # noqa: E402
from seater_bench.scenario.difficulty import difficulty  # noqa: E402
from seater_bench.scenario.world_config import BarnDataset  # noqa: E402
from seater_bench.scenario.worlds import build_world, inflated_map  # noqa: E402

BARN_LIKE_INFLATION_M = 0.3
CONFIG_INFLATION_M = 0.15 + 0.05
HEADER = (
    "| world | BARN path (run.py) m | our L\\* at 0.3 m | our L\\* at 0.2 m "
    "| closest obstacle m | visibility m | dispersion | characteristic dimension m | tortuosity |\n"
    "|---|---|---|---|---|---|---|---|---|\n"
)
FOOT = (
    "\nEach metric: BARN's (its code, its C-space, its path cells; cells x 0.15 m) / ours along "
    "BARN's path cells (the lattice points its path was planned on) / ours along our own path "
    "(BARN's start to its goal), ours on the map inflated by 0.3 m.\n"
)


def row(folder: Path, index: int) -> str:
    world = BarnDataset(generator="barn", dataset_dir=str(folder))
    barn = read_barn_world(folder, index)
    built = build_world(world, index, BARN_LIKE_INFLATION_M, (0.0, 0.0, 0.0), None)
    ours = built.infos[0]
    smaller = build_world(world, index, CONFIG_INFLATION_M, (0.0, 0.0, 0.0), None).infos[0]
    cells_path = read_path_cells(path_file(folder, index))
    theirs = barn_way.barn_metrics(barn_way.c_space(barn_way.barn_grid(barn.discs)), cells_path)
    grid, occupied = inflated_map(built, world.cell_m)
    step = barn_way.CELL_M  # BARN's cells in metres; its path cells at their cylinders' lattice points
    lattice = np.column_stack(
        (barn_way.FIELD_X0_M + step * cells_path[:, 0], barn_way.FIELD_Y0_M + step * cells_path[:, 1])
    )
    on_theirs = difficulty(~occupied, grid, barn.discs, lattice, world.visibility_range_m)
    triples = (
        (theirs.closest_wall_cells * step, on_theirs.closest_obstacle_m, ours.closest_obstacle_m),
        (theirs.average_visibility_cells * step, on_theirs.average_visibility_m, ours.average_visibility_m),
        (theirs.dispersion, on_theirs.dispersion, ours.dispersion),
        (
            theirs.characteristic_dimension_cells * step,
            on_theirs.characteristic_dimension_m,
            ours.characteristic_dimension_m,
        ),
        (theirs.tortuosity, on_theirs.tortuosity, ours.tortuosity),
    )
    cells = " | ".join(f"{a:.2f} / {b:.2f} / {c:.2f}" for a, b, c in triples)
    return (
        f"| {index} | {barn.reference_length_m:.3f} | {ours.shortest_path_m:.3f} | "
        f"{smaller.shortest_path_m:.3f} | {cells} |\n"
    )


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("dataset", type=Path, help="BARN's worlds folder (jackal_helper/worlds/BARN)")
    parser.add_argument("--worlds", type=int, nargs="+", default=[0, 50, 100, 150, 299])
    parser.add_argument("--output", type=Path, help="write the table here too")
    args = parser.parse_args()
    try:
        table = HEADER + "".join(row(args.dataset, index) for index in args.worlds) + FOOT
    except SeaterBenchError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    print(table, end="")
    if args.output is not None:
        args.output.write_text(table)
    return 0


if __name__ == "__main__":
    sys.exit(main())
