"""The pass rate with perfect knowledge, a range sensor and a lidar: results/sensing.md.

    .venv/bin/python benchmarks/sensing_table.py [--workers 2] [--render-only]

Two studies: configs/sensing.yaml (random discs as worlds-random.yaml:fast, its `world.sensing`
axis over perfect, range and lidar) into results/sensing/, and its variant
configs/sensing.yaml:barn (the same on BARN-like cellular worlds, as worlds-barn.yaml:fast) into
results/sensing-barn/. Both sweeps are cached (a rerun runs only what is missing). The tables
are the report layer's (seater_bench/report/sensing_tables.py, as `seater-bench table` prints
under a sweep with a sensing axis), with the CPU model, the load and the wall time of each
sweep from its manifest. `make sensing-table` runs this.
"""

from __future__ import annotations

import argparse
import json
import sys
from datetime import datetime
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from seater_bench.report.sensing_tables import render_sensing, sensing_table  # noqa: E402
from seater_bench.runs.executors import local_pool  # noqa: E402
from seater_bench.runs.manifest import sweep_manifest  # noqa: E402
from seater_bench.runs.runs_csv import load_results  # noqa: E402
from seater_bench.runs.sweep import run_sweep  # noqa: E402
from seater_bench.scenario.loading import load_scenario  # noqa: E402
from seater_bench.scenario.schema import Scenario  # noqa: E402
from seater_bench.scenario.spec import count_runs, iter_planned  # noqa: E402

CONFIG = ROOT / "configs" / "sensing.yaml"
OUT = ROOT / "results"
# The two studies: the file (random discs) and its variant on BARN-like worlds, with what
# their worlds are.
STUDIES = {
    "": "random discs, 0.1-0.5 discs/m² on 20 x 20 m (worlds-random.yaml:fast's)",
    ":barn": "BARN-like cellular worlds on 9 x 9 m (worlds-barn.yaml:fast's)",
}


def studies() -> dict[str, tuple[Scenario, str, str]]:
    """name -> (the study, its config as FILE[:NAME], what its worlds are)."""
    chosen = {}
    for variant, worlds in STUDIES.items():
        config = f"{CONFIG.relative_to(ROOT)}{variant}"
        study = load_scenario(ROOT / config)
        chosen[study.name] = (study, config, worlds)
    return chosen


def machine_line(folder: Path) -> str:
    """Where and how long the folder was swept, from its manifest."""
    manifest = json.loads((folder / "manifest.json").read_text())
    start, end = manifest["machine"]["start"], manifest["machine"]["end"]
    span = datetime.fromisoformat(manifest["finished"]) - datetime.fromisoformat(manifest["started"])
    return (
        f"{start['cpu_model']}, {start['cpu_count']} cores shared with other jobs (load average "
        f"{start['load_average'][0]:.2f} at the start, {end['load_average'][0]:.2f} at the end); "
        f"swept {manifest['started'][:16]} UTC in {span.total_seconds() / 60:.1f} min"
    )


def render(chosen: dict[str, tuple[Scenario, str, str]], out: Path) -> str:
    lines = [
        "# Pass rate by sensing (benchmarks/sensing_table.py)",
        "",
        "What limited sensing does to the fast controller (compiled RTI on DAQP, 8 obstacle slots, "
        "guide waypoints): the same worlds, goals and seeds with perfect knowledge of every disc, "
        "with a range sensor (discs in line of sight within 5 m, remembered once seen, or within "
        "1 m and forgotten out of sight) and with a Jackal-like lidar (720 rays over 270°, "
        "0.1-30 m, σ 0.001 m) into a 10 m rolling occupancy grid of 0.05 m (costmap_2d's "
        "resolution) or 0.02 m cells, a disc per occupied cell (docs/sensing.md). Collisions and "
        "the verdict are judged on the whole world. `make sensing-table` reruns it.",
        "",
    ]
    for name, (study, config, worlds) in chosen.items():
        folder = out / name
        runs = load_results(folder)
        lines += [
            f"## {worlds}",
            "",
            f"{count_runs(study)} runs of `{config}` in results/{name}/; {machine_line(folder)}.",
            "",
            render_sensing(sensing_table(runs), "md"),
        ]
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--output", type=Path, default=OUT / "sensing.md")
    parser.add_argument("--out", type=Path, default=OUT, help="the results folders' parent")
    parser.add_argument("--render-only", action="store_true", help="write the page from the folders")
    args = parser.parse_args()
    chosen = studies()
    for name, (study, config, _) in [] if args.render_only else chosen.items():
        total = count_runs(study)
        report = run_sweep(
            iter_planned(study),
            args.out / name,
            local_pool(args.workers),
            total=total,
            manifest=sweep_manifest(study, config),
        )
        print(f"{name}: {total} runs, {report.failed} failed", flush=True)
    args.output.write_text(render(chosen, args.out))
    print(f"wrote {args.output}")


if __name__ == "__main__":
    main()
