"""results/baselines.md's tables: controllers side by side per cell, from their results folders.

    python benchmarks/baselines_table.py results/table1 results/baselines-table1 > part.md

Per (folder, dt, N): runs, pass rate, goal reached, collisions, median time to goal, median
final position error, and the per-step CPU solve time (median of the runs' medians, max of
their maxima) against dt, the real-time rule (docs/timing.md). A study folder with a controller
axis gives a row per controller, `folder:name`. Folders are matched to the first one's cells by
case id, so only cells all of them ran are shown."""

from __future__ import annotations

import argparse

import pandas as pd

from seater_bench.analysis.compare import split_by_controller
from seater_bench.runs.runs_csv import load_results


def summary(folders: list[str]) -> str:
    frames = {}
    for folder in folders:
        name = folder.rstrip("/").split("/")[-1]
        for controller, runs in split_by_controller(load_results(folder)):
            frames[name if controller is None else f"{name}:{controller}"] = runs
    shared = set.intersection(*(set(f["case_id"]) for f in frames.values()))
    rows = []
    for folder, frame in frames.items():
        frame = frame[frame["case_id"].isin(shared)]
        for (dt, n), cell in frame.groupby(["dt_s", "horizon"]):
            rows.append(
                {
                    "controller": folder,
                    "ΔT (s)": dt,
                    "N": n,
                    "runs": len(cell),
                    "pass": f"{cell['passed'].mean():.0%}",
                    "reached": f"{cell['reached'].mean():.0%}",
                    "collisions": int(_collided(cell).sum()),
                    "time to goal (s)": f"{cell['time_to_goal_s'].median():.1f}",
                    "pos. error (m)": f"{cell['position_error_m'].median():.3f}",
                    "CPU/step median (ms)": f"{1e3 * cell['solve_cpu_time_median_s'].median():.3f}",
                    "CPU/step max (ms)": f"{1e3 * cell['solve_cpu_time_max_s'].max():.2f}",
                }
            )
    table = pd.DataFrame(rows).sort_values(["ΔT (s)", "N"], kind="stable")
    lines = ["| " + " | ".join(table.columns) + " |", "|" + "---|" * len(table.columns)]
    lines += ["| " + " | ".join(str(v) for v in row) + " |" for row in table.itertuples(index=False)]
    return "\n".join(lines)


def _collided(cell: pd.DataFrame) -> pd.Series:
    # Older folders have no collision_count: a negative clearance is a collision there.
    if "collision_count" in cell:
        return cell["collision_count"].fillna(0) > 0
    return cell["min_clearance_m"] < 0


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("folders", nargs="+")
    print(summary(parser.parse_args().folders))


if __name__ == "__main__":
    main()
