"""Pictures of worlds: a generated world with its shortest paths (`seater-bench worlds --render`),
and for a worlds sweep's report the difficulty-versus-outcome plot and world thumbnails with the
driven paths over the world's discs and its shortest path. Matplotlib's Agg backend."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402
from matplotlib.patches import Circle  # noqa: E402

from ..analysis.stats import wilson_interval  # noqa: E402
from ..errors import SeaterBenchError  # noqa: E402
from ..scenario.occupancy import Grid, rasterise  # noqa: E402
from ..scenario.worlds import BuiltWorld, inflated_map  # noqa: E402
from . import plots, run_figure  # noqa: E402
from .world_tables import WORLD_KEY, finite, passed_mask, series_cells  # noqa: E402

if TYPE_CHECKING:
    from matplotlib.axes import Axes

    from ..runs.store import ResultStore
    from ..scenario.schema import Obstacle

Point = tuple[float, float]


def draw_world(
    ax: Axes,
    obstacles: Sequence[Obstacle],
    occupied: tuple[Grid, np.ndarray],
    rectangle: tuple[float, float, float, float],
    paths: Sequence[tuple[np.ndarray, str, str]],
    start: Point,
    goals: Sequence[tuple[Point, str]],
) -> None:
    """A world on `ax`: the inflated cells light grey, the discs dark, each (points, colour,
    label) shortest path, the start (circle) and each (goal, colour) as a star."""
    grid, cells = occupied
    extent = (grid.x0, grid.x0 + grid.cols * grid.cell_m, grid.y0, grid.y0 + grid.rows * grid.cell_m)
    ax.imshow(cells, origin="lower", extent=extent, cmap="Greys", vmin=0, vmax=4, interpolation="nearest")
    for obstacle in obstacles:
        ax.add_patch(Circle((obstacle.x, obstacle.y), obstacle.diameter_m / 2, color="0.3", lw=0))
    for points, color, label in paths:
        ax.plot(points[:, 0], points[:, 1], color=color, lw=1.5, label=label)
    for goal, color in goals:
        ax.plot(goal[0], goal[1], marker="*", color=color, ms=12, ls="none")
    ax.plot(start[0], start[1], marker="o", color="C2", ms=8, ls="none", label="start")
    x0, y0, width, height = rectangle
    ax.set_xlim(x0, x0 + width)
    ax.set_ylim(y0, y0 + height)
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")


def render_world(built: BuiltWorld, cell_m: float, path: str | Path, title: str = "") -> Path:
    """One world as a PNG at `path`: inflated cells light grey, discs dark, the shortest path of
    each goal in colour, start (circle) and goals (stars)."""
    grid, occupied = inflated_map(built, cell_m)
    fig, ax = plt.subplots(figsize=(6, 6 * min(2.0, max(0.5, grid.rows / grid.cols))))
    paths = [
        (np.array(info.path), f"C{number}", f"shortest path {info.shortest_path_m:.1f} m")
        for number, info in enumerate(built.infos)
    ]
    goals = [((goal[0], goal[1]), f"C{number}") for number, goal in enumerate(built.goals)]
    draw_world(ax, built.obstacles, (grid, occupied), built.rectangle, paths, built.start[:2], goals)
    info = built.infos[0]
    ax.set_title(title or f"{info.generator} world {info.index}: {info.obstacles} discs", fontsize=10)
    ax.legend(loc="upper right", fontsize=7, framealpha=0.8)
    path = Path(path)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fig.savefig(path, dpi=100, bbox_inches="tight")
    except OSError as exc:
        raise SeaterBenchError(f"{path}: cannot write world picture: {exc.strerror}") from None
    finally:
        plt.close(fig)
    return path


# --- a worlds sweep in the report ---------------------------------------------------------------

# The cells' colours in the world plots (C2, green, is the start's).
CELL_COLOURS = ("C0", "C1", "C3", "C4", "C5", "C6")
RUNS_PER_CELL = 3  # driven paths drawn per cell on one world thumbnail
MAX_PICTURE_CELLS = 400  # a thumbnail's inflated map has at most this many cells a side


def _cell_name(dt: float, horizon: int) -> str:
    return f"ΔT {dt:g} s, N {horizon}"


def plot_difficulty(runs: pd.DataFrame, scores: pd.DataFrame, path: str | Path, title: str = "") -> Path:
    """Difficulty against outcome, one marker series per cell of series_cells: left, each world's
    BARN score (mean over its finished runs in the cell) at its difficulty score; right, the pass
    rate of each quintile (Wilson 95 % bars) at the mean score of its worlds."""
    # Only the columns it reads: a wide runs table is slow to copy and to add a column to.
    tagged = runs[["dt_s", "horizon", "status", "passed", "barn_score", *WORLD_KEY]].dropna(
        subset=["world_index"]
    )
    tagged = tagged.astype({"world_index": int}).assign(_passed=lambda t: passed_mask(t))
    tagged = tagged.merge(scores[[*WORLD_KEY, "difficulty", "quintile"]], on=WORLD_KEY, how="inner")
    cells = series_cells(list(tagged.groupby(["dt_s", "horizon"]).groups))
    middles = scores.groupby("quintile")["difficulty"].mean()
    fig, (ax_world, ax_rate) = plt.subplots(1, 2, figsize=(11, 4.2), constrained_layout=True)
    for number, (dt, horizon) in enumerate(cells):
        colour = CELL_COLOURS[number % len(CELL_COLOURS)]
        cell = tagged[(tagged["dt_s"] == dt) & (tagged["horizon"] == horizon)]
        ok = cell[cell["status"] == "ok"]
        per_world = ok.groupby(WORLD_KEY).agg(
            difficulty=("difficulty", "first"), barn=("barn_score", lambda v: finite(v).mean())
        )
        per_world = per_world.dropna()  # a world none of whose runs finished has no BARN score
        ax_world.plot(
            per_world["difficulty"],
            per_world["barn"],
            "o",
            color=colour,
            ms=4,
            alpha=0.7,
            label=_cell_name(dt, horizon),
        )
        rates = cell.groupby("quintile")["_passed"].agg(["sum", "count"])
        x = middles.loc[rates.index].to_numpy()
        rate = (rates["sum"] / rates["count"]).to_numpy()
        bounds = np.array([wilson_interval(int(k), int(n)) for k, n in zip(rates["sum"], rates["count"])])
        bounds = bounds.reshape(-1, 2)
        # Offset the series a little so their error bars do not hide each other.
        shift = (number - (len(cells) - 1) / 2) * 0.008
        ax_rate.errorbar(
            x + shift,
            rate,
            yerr=[rate - bounds[:, 0], bounds[:, 1] - rate],
            fmt="o-",
            color=colour,
            ms=4,
            capsize=3,
            lw=1,
            label=_cell_name(dt, horizon),
        )
    ax_world.set_xlabel("world difficulty score (0 easiest, 1 hardest)")
    ax_world.set_ylabel("BARN score (mean of the world's finished runs)")
    ax_world.set_ylim(-0.02, 0.52)  # BARN's score is at most 0.5 (t clipped at 2 t*)
    ax_rate.set_xlabel("difficulty quintile: mean score of its worlds")
    ax_rate.set_ylabel("pass rate (95 % Wilson interval)")
    ax_rate.set_ylim(-0.03, 1.03)
    for ax in (ax_world, ax_rate):
        ax.set_xlim(-0.03, 1.03)
        ax.grid(True, lw=0.3)
        ax.legend(loc="best", fontsize=7)
    fig.suptitle(title or "world difficulty against outcome", fontsize=10)
    return run_figure.save_figure(fig, path)


def _bounds(points: np.ndarray, margin_m: float = 0.5) -> tuple[float, float, float, float]:
    low, high = points.min(axis=0) - margin_m, points.max(axis=0) + margin_m
    return float(low[0]), float(low[1]), float(high[0] - low[0]), float(high[1] - low[1])


def plot_world_runs(store: ResultStore, world_runs: pd.DataFrame, path: str | Path, title: str = "") -> bool:
    """One world and goal (the runs of world_runs are all on it): its inflated map, discs and
    shortest path, and the driven paths of up to RUNS_PER_CELL finished runs of each cell of
    series_cells, one colour per cell. False (nothing drawn) when none of its runs can be read.
    The picture's extent is the box around the discs, the paths and the start and goal, 0.5 m
    out; its map is drawn on 0.05 m cells (coarser for a box over 20 m)."""
    cells = series_cells(list(world_runs.groupby(["dt_s", "horizon"]).groups))
    drawn = []
    for dt, horizon in cells:
        cell = world_runs[(world_runs["dt_s"] == dt) & (world_runs["horizon"] == horizon)]
        ok = cell[cell["status"] == "ok"].sort_values(["seed", "run_id"]).head(RUNS_PER_CELL)
        loaded = plots.load_runs(store, ok["run_id"])
        drawn.append(((dt, horizon), cell, loaded))
    specs = [spec for _, _, loaded in drawn for spec, _ in loaded]
    spec = specs[0] if specs else None
    if spec is None or spec.world is None:
        return False
    world = spec.world
    shortest = np.array(world.path, dtype=float).reshape(-1, 2)
    discs = np.array([(o.x, o.y, o.diameter_m / 2) for o in spec.obstacles]).reshape(-1, 3)
    driven = [trajectory.true_states[:, :2] for _, _, loaded in drawn for _, trajectory in loaded]
    corners = [discs[:, :2] - discs[:, 2:], discs[:, :2] + discs[:, 2:], shortest, *driven]
    corners.append(np.array([spec.start[:2], spec.target[:2]]))
    rectangle = _bounds(np.vstack(corners))
    cell_m = max(0.05, max(rectangle[2], rectangle[3]) / MAX_PICTURE_CELLS)
    rows, cols = int(np.ceil(rectangle[3] / cell_m)), int(np.ceil(rectangle[2] / cell_m))
    grid = Grid(rectangle[0], rectangle[1], cell_m, rows, cols)
    occupied = rasterise(grid, discs, spec.vehicle.radius_m + spec.safety_margin_m)
    fig, ax = plt.subplots(figsize=(5.5, 5.5 * min(2.0, max(0.5, grid.rows / grid.cols))))
    draw_world(
        ax,
        spec.obstacles,
        (grid, occupied),
        rectangle,
        [(shortest, "k", f"shortest path {world.shortest_path_m:.1f} m")],
        (spec.start[0], spec.start[1]),
        [((spec.target[0], spec.target[1]), "C3")],
    )
    for number, ((dt, horizon), cell, loaded) in enumerate(drawn):
        colour = CELL_COLOURS[number % len(CELL_COLOURS)]
        passed = int(passed_mask(cell).sum())
        for at, (run_spec, trajectory) in enumerate(loaded):
            label = f"{_cell_name(dt, horizon)}: {passed}/{len(cell)} pass" if at == 0 else None
            states = trajectory.true_states
            run_figure.draw_path(ax, run_spec, states, color=colour, label=label, footprints=False)
    ax.legend(loc="best", fontsize=6, framealpha=0.8)
    ax.set_title(title or f"{world.generator} world {world.index}", fontsize=9)
    run_figure.save_figure(fig, path)
    return True
