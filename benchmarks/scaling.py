"""How the per-step solve time grows with the horizon N and the number of obstacles.

Condensed single shooting (the compiled real-time iteration: sqp_gn + daqp + jit, dense QP in the
controls only) against structured multiple shooting: the real-time iteration on HPIPM (sqp_gn +
hpipm, jit) and FATROP (the NLP solved to convergence at every step). Per point, each variant
runs its own closed loop (configs/obstacles.yaml: dt 0.1, the paper's obstacles, seed 0; for the
obstacle sweep N 20 and 0..10 obstacles from a fixed list beside the path) and the median of its
per-step solve times is plotted.

Writes a PNG and a markdown section (default results/scaling.png, results/scaling.md).
`--smoke`: two points per sweep, short runs (CI guard; its numbers mean nothing).
Timings are only comparable within one run of this script; on a shared machine, say so.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from seater_bench import load_scenario, run_spec  # noqa: E402
from seater_bench.scenario.schema import Controller, Obstacle  # noqa: E402
from seater_bench.sim.closed_loop import simulate  # noqa: E402

VARIANTS = {
    "single shooting, condensed (RTI, DAQP, compiled)": {
        "solver": "sqp_gn",
        "qp_solver": "daqp",
        "jit": True,
    },
    "multiple shooting, structured (RTI, HPIPM)": {
        "transcription": "multiple_shooting",
        "solver": "sqp_gn",
        "qp_solver": "hpipm",
        "jit": True,
    },
    "multiple shooting, structured (FATROP, converged NLP)": {
        "transcription": "multiple_shooting",
        "solver": "fatrop",
    },
}
# Ten obstacles beside the straight path to (1.5, 0), none on it (the first three are the paper's).
OBSTACLES = [(0.8, 0.3), (0.8, -0.3), (1.0, 0.0), (0.4, 0.5), (0.4, -0.5), (1.2, 0.5), (1.2, -0.5)]
OBSTACLES += [(0.6, 0.8), (0.6, -0.8), (1.5, 0.7)]


def point(n: int, n_obstacles: int, fields: dict, max_time_s: float) -> float:
    scenario = load_scenario(ROOT / "configs" / "obstacles.yaml")
    obstacles = [Obstacle(x=x, y=y, diameter_m=0.2) for x, y in OBSTACLES[:n_obstacles]]
    stop = scenario.stop.model_copy(update={"max_time_s": max_time_s})
    scenario = scenario.model_copy(update={"obstacles": obstacles, "stop": stop})
    spec = run_spec(scenario, 0.1, n, 0, 0)
    controller = Controller.model_validate({**spec.controller.model_dump(), **fields})
    trajectory = simulate(spec.model_copy(update={"controller": controller})).trajectory
    return float(np.median(trajectory.solve_times))


def scaling_section(png: Path, smoke: bool = False) -> list[str]:
    """Measure both sweeps, write the plot to `png`; the markdown lines that show it."""
    horizons = [5, 10] if smoke else [5, 10, 20, 30, 40, 60, 80, 100]
    counts = [0, 2] if smoke else list(range(11))
    max_time = 0.5 if smoke else 5.0

    by_n = {name: [point(n, 3, f, max_time) for n in horizons] for name, f in VARIANTS.items()}
    by_obs = {name: [point(20, k, f, max_time) for k in counts] for name, f in VARIANTS.items()}

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    figure, (left, right) = plt.subplots(1, 2, figsize=(11, 4))
    for name in VARIANTS:
        left.plot(horizons, np.array(by_n[name]) * 1e3, marker="o", label=name)
        right.plot(counts, np.array(by_obs[name]) * 1e3, marker="o", label=name)
    left.set(xlabel="horizon N (3 obstacles)", ylabel="median solve time per step [ms]", yscale="log")
    right.set(xlabel="obstacles (N 20)", ylabel="median solve time per step [ms]", yscale="log")
    left.legend(fontsize=7)
    for axes in (left, right):
        axes.grid(True, which="both", alpha=0.3)
    figure.tight_layout()
    figure.savefig(png, dpi=120)

    load = subprocess.run(["uptime"], capture_output=True, text=True).stdout.strip()
    lines = [
        "## How the solve time grows with N and the number of obstacles",
        "",
        f"![solve time against N and obstacles]({png.name})",
        "",
        "Median per-step solve time [ms] of each variant's own closed loop (dt 0.1 s, seed 0). "
        f"Load: `{load}`.",
        "",
        "| N (3 obstacles) | " + " | ".join(VARIANTS) + " |",
        "|---" * (len(VARIANTS) + 1) + "|",
    ]
    lines += [
        f"| {n} | " + " | ".join(f"{by_n[v][i] * 1e3:.3f}" for v in VARIANTS) + " |"
        for i, n in enumerate(horizons)
    ]
    lines += ["", "| obstacles (N 20) | " + " | ".join(VARIANTS) + " |", "|---" * (len(VARIANTS) + 1) + "|"]
    lines += [
        f"| {k} | " + " | ".join(f"{by_obs[v][i] * 1e3:.3f}" for v in VARIANTS) + " |"
        for i, k in enumerate(counts)
    ]
    return lines + [""]


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--output", default=str(ROOT / "results" / "scaling.md"))
    parser.add_argument("--smoke", action="store_true", help="two points per sweep, short runs")
    args = parser.parse_args()
    output = Path(args.output)
    lines = scaling_section(output.with_suffix(".png"), args.smoke)
    output.write_text("\n".join(lines))
    print(f"wrote {output} and {output.with_suffix('.png')}")


if __name__ == "__main__":
    main()
