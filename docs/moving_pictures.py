"""Writes the moving-obstacle results (docs/moving-obstacles.md) from the three template sweeps
(configs/moving-*.yaml, swept into results/moving-<template>/): results/moving.md (the table),
results/moving-<template>.png (a space-time picture) and results/moving-<template>/moving.gif
(the same run animated; `seater-bench report` embeds it). The pictured run: dt 0.5, N 20,
0.4 m/s, seed 0, the constant-velocity prediction.

    seater-bench sweep configs/moving.yaml configs/moving.yaml:head-on configs/moving.yaml:overtaking
    .venv/bin/python docs/moving_pictures.py
"""

import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

from seater_bench import expand, load_results, load_scenario  # noqa: E402
from seater_bench.report.moving import (
    GIF_NAME,
    figure_png,
    markdown,
    moving_table,
    spacetime_figure,
    write_gif,
)  # noqa: E402
from seater_bench.runs.store import ResultStore  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
TEMPLATES = {
    "crossing": "a crossing pedestrian",
    "head-on": "a head-on approach",
    "overtaking": "overtaking in a corridor",
}
PICTURED = (0.5, 20, 0.4, 0, "constant_velocity")


def config_of(template: str) -> str:
    """The template's scenario: the file configs/moving.yaml is the crossing, the others its variants."""
    return "configs/moving.yaml" if template == "crossing" else f"configs/moving.yaml:{template}"


def pictured_spec(specs: list):
    dt, n, speed, seed, mode = PICTURED
    return next(
        s
        for s in specs
        if (s.dt_s, s.horizon, s.seed, s.controller.obstacle_prediction) == (dt, n, seed, mode)
        and math.isclose(math.hypot(*s.obstacles[0].velocity), speed)
    )


def main() -> None:
    parts = [
        "# Moving obstacles: which (ΔT, N) pass at which speed, with and without prediction",
        "",
        "Written by `docs/moving_pictures.py` from `results/moving-<template>/` (configs/moving-*.yaml: the",
        "fast controller, Gauss-Newton RTI on DAQP with jit; 2 seeds, 5 % control and 0.01 m localisation",
        "noise, safety margin 0.1 m). Each cell: runs passed / runs (continuous-time contacts summed over",
        "them, `spacetime_collisions`), per prediction mode. How it is measured: docs/moving-obstacles.md.",
        "",
    ]
    for template, title in TEMPLATES.items():
        folder = ROOT / "results" / f"moving-{template}"
        runs = load_results(folder)
        table = moving_table(runs)
        parts += [
            f"## {title.capitalize()} (`{config_of(template)}`)",
            "",
            markdown(table),
            "",
        ]
        parts += [f"![space-time picture of {title}](moving-{template}.png)", ""]
        specs = expand(load_scenario(ROOT / config_of(template)))
        spec = pictured_spec(specs)
        states = ResultStore(folder).load_trajectory(spec.run_id)["true_states"]
        label = f"{title}: dt {spec.dt_s}, N {spec.horizon}, 0.4 m/s, constant velocity"
        (ROOT / "results" / f"moving-{template}.png").write_bytes(
            figure_png(spacetime_figure(spec, states, label))
        )
        write_gif(spec, states, folder / GIF_NAME, title)
    runs = load_results(ROOT / "results" / "moving-dynabarn")
    ok = runs[runs["status"] == "ok"].sort_values(["world_index", "obstacle_prediction"])
    parts += [
        "## Crossing discs in generated worlds (`configs/moving.yaml:dynabarn`)",
        "",
        "Four random-disc worlds with three DynaBARN-style crossing discs each, (dt 0.5, N 20), one seed:",
        "",
        markdown(
            ok[
                ["world_index", "obstacle_prediction", "passed", "fail_reasons", "spacetime_collisions"]
            ].fillna("")
        ),
        "",
    ]
    (ROOT / "results" / "moving.md").write_text("\n".join(parts))


if __name__ == "__main__":
    main()
