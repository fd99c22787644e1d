"""How long the exact shortest path takes (scenario/shortest_path.py): on 20 x 20 m worlds of 200
random discs (the random_discs generator, radius 0.1-0.4 m, start (2, 2), goal (18, 18)), and on
400 x 400-cell maps at 0.05 m (walls round a 20 x 20 m room with 60 blocks of 0.5 m, as
benchmarks/worlds_bench.py's; and a cave: a cellular automaton at the cells' own resolution, whose
ragged boundary has about a thousand convex corners). Robot grown by 0.2 m. Target: 50 ms per world.

Per kind, `--worlds` worlds (default 20) are timed one after another in this process (each searched
once untimed first, so numpy's and scipy's imports and caches are warm); the table gives the
median and the slowest per world, in wall time and in this thread's CPU time (which other
programs' load does not inflate), the wall time split into building the obstacles from the
discs or the cells (the grown circles; the map's corners and runs) and the search (its bucket
grid included).
Prints Markdown with the CPU model and the load; the numbers mean something only on a quiet
machine, so say how quiet it was.

    .venv/bin/python benchmarks/shortest_path.py [--worlds 20]
"""

from __future__ import annotations

import argparse
import platform
import statistics
import sys
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from seater_bench.runs.machine import machine_state  # noqa: E402
from seater_bench.scenario.generators import GENERATORS  # noqa: E402
from seater_bench.scenario.shortest_path import (  # noqa: E402
    Obstacles,
    disc_obstacles,
    map_obstacles,
    shortest_path,
)
from seater_bench.scenario.world_config import RandomDiscs  # noqa: E402

INFLATION_M = 0.15 + 0.05  # the paper's robot radius + the worlds configs' safety margin
START, GOAL = (2.0, 2.0, 0.0), (18.0, 18.0, 0.0)


def _discs(index: int) -> np.ndarray:
    world = RandomDiscs(generator="random_discs", count=200)
    rng = np.random.default_rng(np.random.SeedSequence([0, index, 0]))
    return GENERATORS["random_discs"](world, rng, (START, (GOAL,)), index).discs  # type: ignore[operator]


def _blocks(index: int) -> np.ndarray:
    """Walls round 400 x 400 cells and 60 blocks of 10 x 10 cells, the start's and goal's corners free."""
    rng = np.random.default_rng(index)
    occupied = np.zeros((400, 400), dtype=bool)
    occupied[:2, :] = occupied[-2:, :] = occupied[:, :2] = occupied[:, -2:] = True
    for row, col in rng.integers(40, 360, size=(60, 2)):
        occupied[row : row + 10, col : col + 10] = True
    occupied[:60, :60] = occupied[340:, 340:] = False
    occupied[:2, :60] = occupied[:60, :2] = occupied[-2:, 340:] = occupied[340:, -2:] = True
    return occupied


def _cave(index: int) -> np.ndarray:
    """A cellular automaton on the cells themselves: 45 % filled, five passes of BARN's 5/1 rule
    (4-4 rule variant to keep it open), then the start's and goal's corners cleared."""
    rng = np.random.default_rng(1000 + index)
    filled = rng.random((400, 400)) < 0.42
    for _ in range(5):
        around = np.pad(filled, 1).astype(np.int8)
        neighbours = sum(
            around[1 + dr : 401 + dr, 1 + dc : 401 + dc] for dr in (-1, 0, 1) for dc in (-1, 0, 1) if dr or dc
        )
        filled = neighbours >= 5
    filled[:60, :60] = filled[340:, 340:] = False
    return filled


def _time(build: Callable[[], Obstacles], s: np.ndarray, g: np.ndarray) -> tuple[float, float, float]:
    """Wall seconds to build the obstacles and to search them (its first search: the bucket grid
    included), and the thread's CPU seconds for both (what other programs' load does not add)."""
    cpu = time.thread_time()
    started = time.perf_counter()
    obstacles = build()
    built = time.perf_counter()
    shortest_path(obstacles, s, g)
    return built - started, time.perf_counter() - built, time.thread_time() - cpu


def _of_discs(box: tuple[float, float, float, float]) -> Callable[[int], Callable[[], Obstacles]]:
    def make(index: int) -> Callable[[], Obstacles]:
        drawn = _discs(index)  # drawing the discs is not timed, growing them is
        return lambda: disc_obstacles(drawn, INFLATION_M, box)

    return make


def _of_cells(grid: Callable[[int], np.ndarray]) -> Callable[[int], Callable[[], Obstacles]]:
    def make(index: int) -> Callable[[], Obstacles]:
        occupied = grid(index)  # drawing the map is not timed, finding its corners and runs is
        return lambda: map_obstacles(occupied, 0.05, (0.0, 0.0), INFLATION_M)

    return make


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--worlds", type=int, default=20, help="worlds per kind")
    args = parser.parse_args()
    s, g = np.array(START[:2]), np.array(GOAL[:2])
    box = (0.0, 0.0, 20.0, 20.0)
    kinds = {
        "200 discs, 20 x 20 m": _of_discs(box),
        "map 400 x 400, blocks": _of_cells(_blocks),
        "map 400 x 400, cave": _of_cells(_cave),
    }
    shortest_path(disc_obstacles(_discs(0), INFLATION_M, box), s, g)  # warm-up: imports (scipy)
    before = machine_state()
    rows = []
    for label, make in kinds.items():
        totals, cpus, builds, searches, sizes, lengths = [], [], [], [], [], []
        for index in range(args.worlds):
            build = make(index)
            obstacles = build()
            sizes.append(len(obstacles.centres))
            lengths.append(shortest_path(obstacles, s, g).length_m)
            build_s, search_s, cpu_s = _time(build, s, g)
            builds.append(build_s)
            searches.append(search_s)
            totals.append(build_s + search_s)
            cpus.append(cpu_s)
        middle = sorted(range(len(totals)), key=totals.__getitem__)[len(totals) // 2]
        rows.append(
            f"| {label} | {1e3 * statistics.median(totals):.1f} | {1e3 * max(totals):.1f} | "
            f"{1e3 * statistics.median(cpus):.1f} | {1e3 * max(cpus):.1f} | "
            f"{1e3 * builds[middle]:.1f} / {1e3 * searches[middle]:.1f} | {statistics.median(sizes):.0f} | "
            f"{np.nanmedian(lengths):.2f} | {int(np.isnan(lengths).sum())} |"
        )
    after = machine_state()
    print(f"CPU: {before['cpu_model']}; {before['cpu_count']} cores; Python {platform.python_version()}")
    print(f"load average (1, 5, 15 min) before: {before['load_average']}, after: {after['load_average']}")
    print(
        f"{args.worlds} worlds per kind, start {START[:2]}, goal {GOAL[:2]}, robot grown by {INFLATION_M} m\n"
    )
    print(
        "| world | median ms | max ms | median CPU ms | max CPU ms | median world: build / search ms | "
        "circles (median) | L* median m | no path |"
    )
    print("|---|---|---|---|---|---|---|---|---|")
    print("\n".join(rows))


if __name__ == "__main__":
    main()
