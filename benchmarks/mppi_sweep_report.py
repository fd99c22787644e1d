"""results/mppi-sweep's tables and heatmap: MPPI's samples x horizon x model dt.

    python benchmarks/mppi_sweep_report.py results/mppi-sweep --output results/mppi-sweep.md

From the sweep of configs/table1.yaml:mppi, whose controller axis is the sample count (one panel
per controller_name); writes results/mppi-sweep.png and
results/mppi-sweep-tables.md (results/mppi-sweep.md is those tables with the text around them).

One panel per sample count: per (dt, N) cell the pass rate (colour), and the share of runs within
the real-time rule (every step's CPU time within dt) with the median per-step CPU time."""

from __future__ import annotations

import argparse
import json
import os
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from seater_bench.runs.runs_csv import load_results  # noqa: E402


def cells(frame):
    real_time = ~frame["fail_reasons"].fillna("").str.contains("real_time")
    frame = frame.assign(real_time=real_time, cpu_ms=1e3 * frame["solve_cpu_time_median_s"])
    return frame.groupby(["dt_s", "horizon"]).agg(
        runs=("passed", "size"),
        passed=("passed", "mean"),
        reached=("reached", "mean"),
        real_time=("real_time", "mean"),
        cpu_ms=("cpu_ms", "median"),
        cpu_max_ms=("solve_cpu_time_max_s", lambda s: 1e3 * s.max()),
        error=("position_error_m", "median"),
    )


def panels_of(folder: str) -> list[tuple[int, str, object]]:
    """(samples, controller name, cells) per controller of the study, the sample count as the
    manifest's scenario gives that controller."""
    controllers = json.loads((Path(folder) / "manifest.json").read_text())["config"]["controllers"]
    frame = load_results(folder)
    return [
        (int(controllers[name]["params"]["samples"]), name, cells(runs))
        for name, runs in frame.groupby("controller_name", sort=False)
    ]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("folder", nargs="?", default="results/mppi-sweep")
    parser.add_argument("--output", default="results/mppi-sweep.md")
    args = parser.parse_args()
    panels = sorted(panels_of(args.folder), key=lambda p: p[0])
    figure, axes = plt.subplots(1, len(panels), figsize=(4.2 * len(panels), 3.8), squeeze=False)
    lines = []
    for ax, (samples, name, table) in zip(axes[0], panels):
        dts = sorted(table.index.get_level_values(0).unique())
        ns = sorted(table.index.get_level_values(1).unique())
        grid = np.array([[table.loc[(dt, n), "passed"] for n in ns] for dt in dts])
        ax.imshow(grid, vmin=0, vmax=1, cmap="RdYlGn", aspect="auto")
        for i, dt in enumerate(dts):
            for j, n in enumerate(ns):
                row = table.loc[(dt, n)]
                ax.text(
                    j,
                    i,
                    f"{row.passed:.0%} pass\n{row.cpu_ms:.1f} ms\nRT {row.real_time:.0%}",
                    ha="center",
                    va="center",
                    fontsize=8,
                )
        ax.set_xticks(range(len(ns)), [str(n) for n in ns])
        ax.set_yticks(range(len(dts)), [f"{dt:g}" for dt in dts])
        ax.set_xlabel("horizon steps N")
        ax.set_ylabel("model dt = control dt (s)")
        ax.set_title(f"MPPI, {samples} samples")
        lines += [
            f"### {samples} samples ({args.folder}, controller {name})",
            "",
            "| ΔT (s) | N | horizon (s) | runs | pass | reached | within real time "
            "| CPU/step median (ms) | CPU/step max (ms) | pos. error median (m) |",
            "|---|---|---|---|---|---|---|---|---|---|",
        ]
        for (dt, n), row in table.iterrows():
            lines.append(
                f"| {dt:g} | {n} | {dt * n:g} | {int(row.runs)} | {row.passed:.0%} | {row.reached:.0%} | "
                f"{row.real_time:.0%} | {row.cpu_ms:.2f} | {row.cpu_max_ms:.1f} | {row.error:.3f} |"
            )
        lines.append("")
    figure.suptitle("MPPI on paper Table 1: pass rate (colour), median CPU per step, share within real time")
    figure.tight_layout()
    png = Path(args.output).with_suffix(".png")
    figure.savefig(png, dpi=110)
    Path(args.output).with_name(Path(args.output).stem + "-tables.md").write_text("\n".join(lines))
    print(f"wrote {png} and the tables; load now {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
