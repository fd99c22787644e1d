"""How long building one world takes: generating it, its paths (the exact shortest path to each
goal, which also decides whether the draw is solvable, and the guide path) and scoring it
(rasterising the inflated map, resampling the path, BARN's five metrics), for 20 x 20 m worlds
at 0.05 m cells (the target: at most 50 ms per world).

Per generator, `--worlds` worlds (default 20) are built uncached, one after another, in this
process; the table gives the median and the slowest of the per-world wall times, split into the
three phases for the median world, and the redraws (each redraw repeats generation and search).
A map world is a 20 x 20 m map written to a temporary folder (the shipped room is 10 x 8 m).
Prints Markdown with the CPU model and the load; the numbers mean something only on a quiet
machine, so say how quiet it was.

    .venv/bin/python benchmarks/worlds_bench.py [--worlds 20]
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from seater_bench.scenario import generators, worlds  # noqa: E402
from seater_bench.scenario.world_config import Cellular, Corridor, MapWorld, NarrowPassage, RandomDiscs  # noqa: E402

INFLATION_M = 0.15 + 0.05  # the paper's robot radius + the worlds configs' safety margin
START, GOAL = (2.0, 2.0, 0.0), (18.0, 18.0, 0.0)


def _map_file(folder: Path) -> str:
    """A 20 x 20 m map at 0.05 m: walls around, 60 random 0.5 m blocks (the same every run)."""
    rng = np.random.default_rng(0)
    pixels = np.full((400, 400), 254, dtype=np.uint8)
    pixels[:2, :], pixels[-2:, :], pixels[:, :2], pixels[:, -2:] = 0, 0, 0, 0
    for row, col in rng.integers(40, 360, size=(60, 2)):
        pixels[row : row + 10, col : col + 10] = 0
    pixels[360:, :40] = pixels[:40, 360:] = 254  # keep the corners of START and GOAL free
    (folder / "bench.pgm").write_bytes(b"P5\n400 400\n255\n" + pixels.tobytes())
    (folder / "bench.yaml").write_text(
        "image: bench.pgm\nresolution: 0.05\norigin: [0, 0, 0]\nnegate: 0\n"
        "occupied_thresh: 0.65\nfree_thresh: 0.196\n"
    )
    return str(folder / "bench.yaml")


def _configs(folder: Path) -> dict[str, tuple[object, tuple | None]]:
    fixed = (START, (GOAL,))
    return {
        "random_discs (0.25/m²)": (RandomDiscs(generator="random_discs", density_per_m2=0.25), fixed),
        "random_discs (0.5/m²)": (RandomDiscs(generator="random_discs", density_per_m2=0.5), fixed),
        "corridor (40 m, 4 bends)": (Corridor(generator="corridor", length_m=40.0, bends=4), None),
        "narrow_passage": (NarrowPassage(generator="narrow_passage", size_m=(20.0, 20.0)), None),
        "cellular (0.3 m cells, fill 0.25)": (
            Cellular(generator="cellular", size_m=(20.0, 20.0), fill_ratio=0.25),
            fixed,
        ),
        "map (400 x 400 px)": (MapWorld(generator="map", map_file=_map_file(folder)), fixed),
    }


class _PhaseClock:
    """Wraps the functions build_world calls to add up the time of each phase."""

    PHASES = {
        "generate": [(generators, f"_{name}") for name in generators.GENERATORS],
        "paths": [(worlds, "path_obstacles"), (worlds, "shortest_path")],
        "difficulty": [(worlds, "rasterise"), (worlds, "resample"), (worlds, "difficulty")],
    }

    def __init__(self) -> None:
        self.totals = dict.fromkeys(self.PHASES, 0.0)
        self.originals: list[tuple[object, str, object]] = []

    def __enter__(self) -> _PhaseClock:
        for phase, targets in self.PHASES.items():
            for module, name in targets:
                original = getattr(module, name)
                self.originals.append((module, name, original))
                setattr(module, name, self._timed(phase, original))
        generators.GENERATORS.update({k: getattr(generators, f"_{k}") for k in generators.GENERATORS})
        return self

    def __exit__(self, *exc: object) -> None:
        for module, name, original in self.originals:
            setattr(module, name, original)
        generators.GENERATORS.update({k: getattr(generators, f"_{k}") for k in generators.GENERATORS})

    def _timed(self, phase: str, function):  # noqa: ANN001, ANN202 - a benchmark's wrapper
        def timed(*args, **kwargs):  # noqa: ANN002, ANN003, ANN202
            started = time.perf_counter()
            try:
                return function(*args, **kwargs)
            finally:
                self.totals[phase] += time.perf_counter() - started

        return timed


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--worlds", type=int, default=20, help="worlds per generator")
    args = parser.parse_args()
    cpu = next(
        (
            line.split(":", 1)[1].strip()
            for line in Path("/proc/cpuinfo").read_text().splitlines()
            if line.startswith("model name")
        ),
        platform.processor(),
    )
    load_before = os.getloadavg()
    rows = []
    with tempfile.TemporaryDirectory() as folder:
        for label, (config, endpoints) in _configs(Path(folder)).items():
            start, goals = endpoints if endpoints is not None else (START, None)
            build = worlds.build_world.__wrapped__  # uncached: every world is built here
            build(config, 0, INFLATION_M, start, goals)  # warm-up: imports, per-shape CSR layout, map read
            per_world, phases, redraws = [], [], []
            for index in range(1, args.worlds + 1):
                with _PhaseClock() as clock:
                    started = time.perf_counter()
                    built = build(config, index, INFLATION_M, start, goals)
                    per_world.append(time.perf_counter() - started)
                phases.append(clock.totals)
                redraws.append(built.infos[0].redraws)
            median_world = per_world.index(sorted(per_world)[len(per_world) // 2])
            split = phases[median_world]
            rows.append(
                f"| {label} | {1e3 * statistics.median(per_world):.1f} | {1e3 * max(per_world):.1f} | "
                f"{1e3 * split['generate']:.1f} / {1e3 * split['paths']:.1f} / "
                f"{1e3 * split['difficulty']:.1f} | "
                f"{sum(redraws)} | {len(built.obstacles)} |"
            )
    load_after = os.getloadavg()
    print(f"CPU: {cpu}; {os.cpu_count()} cores; Python {platform.python_version()}")
    print(f"load average (1, 5, 15 min) before: {load_before}, after: {load_after}")
    print(
        f"{args.worlds} worlds per generator, 20 x 20 m at 0.05 m cells, robot inflated by {INFLATION_M} m\n"
    )
    print(
        "| generator | median ms/world | max ms/world | median world: generate / paths / "
        "difficulty ms | redraws | discs (last) |"
    )
    print("|---|---|---|---|---|---|")
    print("\n".join(rows))


if __name__ == "__main__":
    main()
