"""Plots of a sweep's results folder (paths per cell, heatmaps, solve times), rendered with
matplotlib's Agg backend; one run's figure and the drawing pieces are in run_figure."""

from __future__ import annotations

from collections.abc import Iterable
from pathlib import Path
from typing import TYPE_CHECKING

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.patches import Circle  # noqa: E402

from ..errors import SeaterBenchError  # noqa: E402
from ..scenario.spec import RunSpec  # noqa: E402
from ..sim.metrics import planned_path, trajectory_errors  # noqa: E402
from .run_figure import (  # noqa: E402
    draw_obstacles,
    draw_path,
    draw_planned_path,
    save_figure,
    style_control_axes,
    style_path_axes,
    waypoint_positions,
)

if TYPE_CHECKING:
    import pandas as pd
    from matplotlib.axes import Axes

    from ..runs.store import ResultStore
    from ..sim.trajectory import Trajectory


# --- sweeps: plots made from a results folder, never from live objects ------------------------


def load_run(store: ResultStore, run_id: str) -> tuple[RunSpec, Trajectory] | None:
    """The spec and trajectory of a finished run in a ResultStore."""
    loaded = load_runs(store, [run_id])
    return loaded[0] if loaded else None


def load_runs(store: ResultStore, run_ids: Iterable[str]) -> list[tuple[RunSpec, Trajectory]]:
    """The specs and trajectories of those of `run_ids` that finished ok and can be read, in
    the order given (each batch of the store is read once)."""
    from ..sim.trajectory import Trajectory

    run_ids = list(run_ids)
    found = store.load_runs(run_ids)
    loaded = []
    for run_id in run_ids:
        if run_id not in found:
            continue
        record, arrays = found[run_id]
        # The arrays of Trajectory.as_arrays(); its scalar fields (dt_s, reached) come back 0-d.
        try:
            trajectory = Trajectory(**{k: (v.item() if v.ndim == 0 else v) for k, v in arrays.items()})  # type: ignore[arg-type]
        except (TypeError, ValueError) as exc:
            path = store.trajectory_path(run_id)
            raise SeaterBenchError(f"{path}: damaged trajectory of run {run_id} ({exc})") from None
        loaded.append((RunSpec.model_validate(record.spec), trajectory))
    return loaded


# The runs of a cell that its plots draw: all of a cell of at most PATH_SAMPLE (paths) or
# SOLVE_TIME_SAMPLE (solve times) finished runs; of a larger cell that many, spread evenly over
# its finished runs ranked by position error, so the worst, the median and the best are always
# among them (cell_sample). A page of 10^5 runs stays the size of one of 300.
PATH_SAMPLE = 20
SOLVE_TIME_SAMPLE = 200


# A column of the runs table the plots add (with_stored): whether the store holds the run's
# trajectory (a scenario's store.trajectories may keep only some, docs/results-store.md).
STORED = "trajectory_stored"


def with_stored(store: ResultStore, runs: pd.DataFrame) -> pd.DataFrame:
    """`runs` with the STORED column, from the store's index (no batch is read for it)."""
    flags = store.index().has_trajectory([str(r) for r in runs["run_id"]])
    return runs.assign(**{STORED: flags})


def without_trajectory(runs: pd.DataFrame) -> pd.DataFrame:
    """The finished runs of `runs` (marked by with_stored) whose trajectory is not stored."""
    if STORED not in runs:
        return runs.iloc[:0]
    return runs[(runs["status"] == "ok") & ~runs[STORED].astype(bool)]


def missing_trajectories_note(runs: pd.DataFrame, manifest: dict) -> str:
    """'' or one sentence: how many finished runs have no stored trajectory, in which cells, and
    the store policy that left them out (from the manifest's scenario)."""
    missing = without_trajectory(runs)
    if missing.empty:
        return ""
    finished = int((runs["status"] == "ok").sum())
    policy = manifest.get("config", {}).get("store", {}).get("trajectories")
    why = f"store.trajectories: {policy}" if isinstance(policy, str) else "not stored"
    counts = missing.groupby(["dt_s", "horizon"], sort=True).size()
    totals = runs[runs["status"] == "ok"].groupby(["dt_s", "horizon"], sort=True).size()
    cells = [f"{dt:g}/{n} ({count} of {totals[(dt, n)]})" for (dt, n), count in counts.items()]
    shown = ", ".join(cells[:8]) + (f" and {len(cells) - 8} more cells" if len(cells) > 8 else "")
    return (
        f"{len(missing)} of {finished} finished runs have no trajectory ({why}): the path and "
        f"solve-time plots draw only the others; their metrics are in every table. ΔT/N: {shown}"
    )


def cell_sample(cell_runs: pd.DataFrame, most: int) -> pd.DataFrame:
    """The finished runs of a cell that its plots draw (see PATH_SAMPLE), worst first when
    sampled, else in the cell's own order: only runs whose trajectory is stored, where the
    table says (with_stored)."""
    finished = cell_runs[cell_runs["status"] == "ok"]
    if STORED in finished:
        finished = finished[finished[STORED].astype(bool)]
    if len(finished) <= most:
        return finished
    error = finished["position_error_m"].astype(float).fillna(np.inf)
    ranked = finished.assign(_error=error).sort_values(["_error", "run_id"], ascending=[False, True])
    picks = set(np.round(np.linspace(0, len(ranked) - 1, most)).astype(int).tolist())
    picks.add(len(ranked) // 2)  # the median, whatever the rounding
    return ranked.iloc[sorted(picks)[: most + 1]].drop(columns="_error")


def _sample_note(cell_runs: pd.DataFrame, drawn: int, most: int) -> str:
    finished = int((cell_runs["status"] == "ok").sum())
    missing = len(without_trajectory(cell_runs))
    if missing:
        return f"; {drawn} of {finished} finished runs drawn, {missing} have no stored trajectory"
    return f"; {drawn} of {finished} finished runs drawn (worst to best)" if finished > most else ""


def cell_label(dt_s: float, horizon: int) -> str:
    return f"dt{dt_s:g}-N{horizon}"


def plot_cell_paths(store: ResultStore, cell_runs: pd.DataFrame, path: str | Path) -> Path:
    """The runs of one (dt, N) cell (cell_sample): paths over the obstacles (colour = target), v, ω."""
    loaded = load_runs(store, cell_sample(cell_runs, PATH_SAMPLE)["run_id"])
    # A fixed layout: constrained_layout draws the whole figure once more to place it (a report
    # draws one of these per cell).
    fig = plt.figure(figsize=(10, 4.6))
    grid = fig.add_gridspec(
        2, 2, width_ratios=[1.25, 1], left=0.07, right=0.985, bottom=0.1, top=0.9, wspace=0.2, hspace=0.12
    )
    ax_path = fig.add_subplot(grid[:, 0])
    ax_v = fig.add_subplot(grid[0, 1])
    ax_w = fig.add_subplot(grid[1, 1], sharex=ax_v)
    if loaded:
        _draw_cell_runs(ax_path, ax_v, ax_w, loaded)
    style_path_axes(ax_path)
    dt, horizon = cell_runs["dt_s"].iloc[0], cell_runs["horizon"].iloc[0]
    passed = int(cell_runs["passed"].fillna(False).astype(bool).sum())
    fig.suptitle(
        f"{cell_runs['scenario'].iloc[0]}: ΔT={dt:g} s, N={horizon} — {passed}/{len(cell_runs)} runs pass "
        f"(circles: final footprint{_sample_note(cell_runs, len(loaded), PATH_SAMPLE)})",
        fontsize=10,
    )
    return save_figure(fig, path)


def _draw_cell_runs(ax_path: Axes, ax_v: Axes, ax_w: Axes, loaded: list[tuple[RunSpec, Trajectory]]) -> None:
    """A cell's runs as a few collections (paths, final footprints, v, ω: one each, coloured by
    target) instead of some ten artists a run (a line, a footprint, two step lines, four bounds)."""
    from matplotlib.collections import LineCollection, PatchCollection
    from matplotlib.lines import Line2D

    first = loaded[0][0]
    draw_obstacles(ax_path, first)
    ax_path.plot(*first.start[:2], "ks", ms=6, label="start", zorder=4)
    colors = [f"C{spec.target_index % 10}" for spec, _ in loaded]
    paths = [trajectory.true_states[:, :2] for _, trajectory in loaded]
    ax_path.add_collection(LineCollection(paths, colors=colors, linewidths=1.4, zorder=3))
    ax_path.update_datalim(np.concatenate(paths))
    ax_path.autoscale_view()
    # Circle takes any (x, y) sequence, though its stub asks for a tuple.
    ends = [Circle(t.true_states[-1, :2], spec.vehicle.radius_m) for spec, t in loaded]  # type: ignore[arg-type]
    ax_path.add_collection(PatchCollection(ends, facecolors="none", edgecolors=colors, linewidths=0.6))
    handles = [Line2D([], [], color="k", marker="s", ls="", ms=6, label="start")]
    for index in sorted({spec.target_index for spec, _ in loaded}):
        spec = next(s for s, _ in loaded if s.target_index == index)
        color = f"C{index % 10}"
        ax_path.plot(*spec.target[:2], "*", color=color, ms=12, mec="k", zorder=5)
        handles.append(Line2D([], [], color=color, lw=1.4, label=f"target {index}"))
    ax_path.legend(handles=handles, loc="best", fontsize=8)
    for ax, column in ((ax_v, 0), (ax_w, 1)):
        steps = []
        for spec, trajectory in loaded:
            values = trajectory.applied[:, column]
            t = np.arange(len(values) + 1) * spec.dt_s  # each value held for its step ("post")
            steps.append(np.column_stack([np.repeat(t, 2)[1:-1], np.repeat(values, 2)]))
        ax.add_collection(LineCollection(steps, colors=colors, linewidths=1.0, alpha=0.6))
        ax.autoscale_view()
    style_control_axes(ax_v, ax_w, first)  # once a cell, not once a run


ZOOM_HALF_WIDTH_M = 0.4
MAX_ZOOMS = 6


def plot_waypoint_paths(store: ResultStore, cell_runs: pd.DataFrame, path: str | Path) -> Path:
    """Every trial of one (dt, N) cell of a waypoint sweep, as the paper's Fig. 3: the planned path
    against the driven (true) paths, with the odometry where it is not the truth; each trial's
    trajectory error (distance to the planned path) over time; and below, zooms of 0.8 m x 0.8 m
    around each waypoint position, where the deviations (centimetres) can be seen."""
    loaded = load_runs(store, cell_sample(cell_runs, PATH_SAMPLE)["run_id"])
    loaded.sort(key=lambda run: run[0].seed)
    any_odometry = False
    positions = list(waypoint_positions(loaded[0][0]).items())[:MAX_ZOOMS] if loaded else []
    fig = plt.figure(figsize=(13, 8.2), constrained_layout=True)
    grid = fig.add_gridspec(2, 1, height_ratios=[1.6, 1])
    top = grid[0].subgridspec(1, 2, width_ratios=[1.7, 1])
    ax_path, ax_error = fig.add_subplot(top[0, 0]), fig.add_subplot(top[0, 1])
    # A grid spec iterates through __getitem__, which matplotlib's stubs do not declare.
    zooms = [fig.add_subplot(cell) for cell in grid[1].subgridspec(1, max(1, len(positions)))]  # type: ignore[attr-defined]
    for number, (spec, trajectory) in enumerate(loaded, start=1):
        color = f"C{(number - 1) % 10}"
        label = f"trial {number} (seed {spec.seed})"
        odometry = trajectory.odometry_states
        show_odometry = len(odometry) and not np.array_equal(odometry, trajectory.true_states)
        any_odometry |= bool(show_odometry)
        for ax in [ax_path, *zooms]:
            draw_path(
                ax,
                spec,
                trajectory.true_states,
                color=color,
                footprints=False,
                label=label if ax is ax_path else None,
            )
            if show_odometry:
                ax.plot(
                    *odometry[:, :2].T,
                    ":",
                    color=color,
                    lw=1.0,
                    label=f"trial {number} odometry" if ax is ax_path else None,
                )
        errors = trajectory_errors(trajectory.true_states, planned_path(spec))
        ax_error.plot(trajectory.times, errors * 100, color=color, lw=1.0, label=label)
    if loaded:
        first = loaded[0][0]
        for ax in [ax_path, *zooms]:
            draw_obstacles(ax, first)
            draw_planned_path(ax, first, arrow_length=None if ax is ax_path else 0.15)
            ax.plot(*first.start[:2], "ks", ms=6, label="start" if ax is ax_path else None, zorder=4)
            ax.plot(*first.target[:2], "r*", ms=12, label="goal" if ax is ax_path else None, zorder=5)
        ax_path.legend(loc="best", fontsize=7)
        ax_error.legend(loc="upper right", fontsize=7)
    style_path_axes(ax_path)
    for ax, ((x, y), numbers) in zip(zooms, positions):
        ax.set_xlim(x - ZOOM_HALF_WIDTH_M, x + ZOOM_HALF_WIDTH_M)
        ax.set_ylim(y - ZOOM_HALF_WIDTH_M, y + ZOOM_HALF_WIDTH_M)
        ax.set_aspect("equal", adjustable="box")
        ax.set_xlabel("x [m]")
        ax.set_ylabel("y [m]")
        ax.grid(True, lw=0.3)
        ax.set_title(f"waypoint {','.join(map(str, numbers))} at ({x:g}, {y:g})", fontsize=8)
        ax.tick_params(labelsize=7)
    ax_error.set_xlabel("time [s]")
    ax_error.set_ylabel("distance to the planned path [cm]")
    ax_error.grid(True, lw=0.3)
    ax_error.set_ylim(bottom=0)
    dt, horizon = cell_runs["dt_s"].iloc[0], cell_runs["horizon"].iloc[0]
    passed = int(cell_runs["passed"].fillna(False).astype(bool).sum())
    fig.suptitle(
        f"{cell_runs['scenario'].iloc[0]}: planned vs driven path, ΔT={dt:g} s, N={horizon} — "
        f"{passed}/{len(cell_runs)} trials pass"
        + (" (dotted: wheel odometry)" if any_odometry else "")
        + _sample_note(cell_runs, len(loaded), PATH_SAMPLE),
        fontsize=10,
    )
    return save_figure(fig, path)


def plot_heatmaps(cells: pd.DataFrame, path: str | Path, title: str = "") -> Path:
    """Pass rate and mean position error over dt x N (a blank square: no such cell)."""
    dts = sorted(cells["dt_s"].unique())
    horizons = sorted(cells["horizon"].unique())
    fig, axes = plt.subplots(1, 2, figsize=(10, 0.9 + 0.75 * len(dts)), constrained_layout=True)
    panels = (
        ("pass_rate", "pass rate", "RdYlGn", (0.0, 1.0), "{:.0%}"),
        ("position_error_m", "mean position error [m]", "viridis_r", (0.0, None), "{:.3f}"),
    )
    for ax, (column, label, cmap, (vmin, vmax), fmt) in zip(axes, panels):
        grid = np.full((len(dts), len(horizons)), np.nan)
        for _, row in cells.iterrows():
            grid[dts.index(row["dt_s"]), horizons.index(row["horizon"])] = row[column]
        image = ax.imshow(grid, cmap=cmap, vmin=vmin, vmax=vmax, aspect="auto")
        for i in range(len(dts)):
            for j in range(len(horizons)):
                if not np.isnan(grid[i, j]):
                    ax.text(
                        j,
                        i,
                        fmt.format(grid[i, j]),
                        ha="center",
                        va="center",
                        fontsize=9,
                        color="k",
                        bbox={"boxstyle": "round", "fc": "white", "alpha": 0.6, "lw": 0},
                    )
        ax.set_xticks(range(len(horizons)), [str(h) for h in horizons])
        ax.set_yticks(range(len(dts)), [f"{d:g}" for d in dts])
        ax.set_xlabel("horizon N [steps]")
        ax.set_ylabel("ΔT [s]")
        fig.colorbar(image, ax=ax, label=label)
        ax.set_title(label)
    if title:
        fig.suptitle(title, fontsize=11)
    return save_figure(fig, path)


def plot_solve_times(store: ResultStore, runs: pd.DataFrame, path: str | Path, title: str = "") -> Path:
    """Distribution of per-step solve times per cell (log scale), with each cell's dt deadline;
    of a cell of more than SOLVE_TIME_SAMPLE finished runs, that many (cell_sample)."""
    cells = [
        (dt, horizon, list(cell_sample(cell, SOLVE_TIME_SAMPLE)["run_id"]))
        for (dt, horizon), cell in runs.groupby(["dt_s", "horizon"], sort=True)
    ]
    # This one array alone, every cell's in one read (each batch opened once, not once a cell).
    found = store.load_arrays([run_id for *_, run_ids in cells for run_id in run_ids], ["solve_times"])
    samples, labels, deadlines = [], [], []
    for dt, horizon, run_ids in cells:
        times = [found[run_id]["solve_times"] for run_id in run_ids if run_id in found]
        samples.append(np.concatenate(times) * 1e3 if times else np.array([np.nan]))
        labels.append(f"{dt:g}/{horizon}")
        deadlines.append(dt * 1e3)
    fig, ax = plt.subplots(figsize=(max(6.0, 0.45 * len(labels) + 2), 4.2), constrained_layout=True)
    ax.boxplot(samples, whis=(0, 100), showfliers=False)
    positions = np.arange(1, len(labels) + 1)
    ax.scatter(positions, deadlines, marker="_", s=400, color="r", zorder=3, label="deadline ΔT")
    ax.set_yscale("log")
    ax.set_xticks(positions, labels, rotation=60, fontsize=8)
    ax.set_xlabel("cell ΔT [s] / N")
    ax.set_ylabel("solve time per step [ms]")
    ax.grid(True, axis="y", which="both", lw=0.3)
    ax.legend(loc="upper left", fontsize=8)
    ax.set_title(title or "per-step solve time (box: quartiles, whiskers: min-max)", fontsize=10)
    return save_figure(fig, path)


def plot_sweep(
    results: str | Path,
    out: str | Path | None = None,
    notes: list[str] | None = None,
    controller: str | None = None,
) -> list[Path]:
    """Every plot of a sweep's results folder, into `out` (default RESULTS/plots, or with
    `controller`, one of a study's controller axis, RESULTS/plots/<controller>): per (dt, N)
    cell its paths (Fig. 1 style; for waypoint runs planned vs driven, Fig. 3), the pass-rate and
    error heatmaps over dt x N (not for waypoint runs), and the per-step solve-time distributions.
    Runs without a stored trajectory are not drawn: `notes` gets the sentence that says which.
    Returns the files written; raises SeaterBenchError if the folder cannot be written."""
    from ..errors import SeaterBenchError
    from ..runs.runs_csv import load_results
    from ..runs.store import ResultStore
    from .tables import cell_table, is_waypoint_results, one_controller

    results = Path(results)
    runs = load_results(results)
    runs = one_controller(runs, results, "a plot", controller)
    store = ResultStore(results, create=False)
    runs = with_stored(store, runs)
    note = missing_trajectories_note(runs, store.manifest())
    if note and notes is not None:
        notes.append(note)
    folder = Path(out) if out is not None else results / "plots" / (controller or "")
    name = str(runs["scenario"].iloc[0]) if len(runs) else results.name
    name += f":{controller}" if controller else ""
    waypoint_runs = is_waypoint_results(runs)
    draw_cell = plot_waypoint_paths if waypoint_runs else plot_cell_paths
    try:
        written = (
            [] if waypoint_runs else [plot_heatmaps(cell_table(runs), folder / "heatmaps.png", title=name)]
        )
        written.append(
            plot_solve_times(store, runs, folder / "solve-times.png", title=f"{name}: per-step solve time")
        )
        for (dt, horizon), cell in runs.groupby(["dt_s", "horizon"], sort=True):
            written.append(draw_cell(store, cell, folder / f"paths-{cell_label(dt, horizon)}.png"))
    except OSError as exc:
        raise SeaterBenchError(f"{folder}: cannot write plots: {exc.strerror}") from None
    return written
