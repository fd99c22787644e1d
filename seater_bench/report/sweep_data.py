"""A results folder as the HTML report reads it: runs, manifest, table, and its figures as PNG bytes."""

from __future__ import annotations

import functools
import io
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import pandas as pd

from ..files import read_png
from ..runs.status import RunStatus
from . import plots
from . import worlds as world_pictures
from .figure_cache import frame_digest
from .tables import cell_table, is_waypoint_results, trial_table
from .world_tables import WORLD_KEY, has_worlds, quintile_table, reference_cell, world_scores


@dataclass
class Figure:
    caption: str
    png: bytes
    thumbnail: bool = False  # path plots: a grid of small images that open full size


@dataclass
class Sweep:
    """One results folder, loaded: its runs, manifest, table and plots."""

    folder: Path
    runs: pd.DataFrame
    manifest: dict
    name: str
    paper: int | None
    waypoints: bool
    table: pd.DataFrame
    figures: list[Figure] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)
    # A worlds sweep: its pass rate by difficulty quintile (world_tables.quintile_table), the
    # difficulty-versus-outcome plot and the world thumbnails, and what could not be drawn.
    world_table: pd.DataFrame | None = None
    world_figures: list[Figure] = field(default_factory=list)
    world_notes: list[str] = field(default_factory=list)


def _png(draw: Callable[..., object]) -> bytes:
    # draw(buffer) gets an io.BytesIO: the plot functions write to any binary file, though they
    # are annotated for their public use, a file path (typing both takes overloads on each).
    buffer = io.BytesIO()
    draw(buffer)
    return buffer.getvalue()


@dataclass
class _ToDraw:
    """The figures of a sweep to be drawn from their inputs: each is drawn (or taken from the
    figure cache) once all are known, together (figure_cache.cached_pngs: in parallel)."""

    pending: list[tuple[Figure, str, Callable[..., object]]] = field(default_factory=list)

    def __call__(
        self, caption: str, kind: str, inputs: list[str], draw: Callable[..., object], thumbnail: bool = False
    ) -> Figure:
        """A figure of `caption`, its PNG drawn by draw(file) from `inputs` (its cache key)."""
        from .figure_cache import figure_key

        figure = Figure(caption, b"", thumbnail)
        self.pending.append((figure, figure_key(kind, inputs), draw))
        return figure

    def draw(self) -> None:
        from .figure_cache import cached_pngs

        pngs = cached_pngs([(key, functools.partial(_png, draw)) for _, key, draw in self.pending])
        for (figure, _, _), png in zip(self.pending, pngs):
            figure.png = png


def _has_trajectories(folder: Path, runs: pd.DataFrame) -> bool:
    """Whether the folder has the batches its finished runs were saved in (a folder committed
    without them has only runs.csv, the manifest and the plots of `seater-bench plot`)."""
    from ..runs.store import ResultStore

    ok = runs.loc[runs["status"] == RunStatus.OK, "run_id"]
    return len(ok) > 0 and bool(ResultStore(folder, create=False).batch_files())


def load_sweep(folder: str | Path) -> Sweep:
    """One results folder as the report shows it (of one controller: load_sweeps splits a study)."""
    from ..runs.runs_csv import load_results
    from ..runs.store import ResultStore

    folder = Path(folder)
    runs = load_results(folder)
    name = str(runs["scenario"].iloc[0]) if len(runs) else folder.name
    return _sweep(folder, runs, ResultStore(folder, create=False).manifest(), name)


def load_sweeps(folder: str | Path) -> list[Sweep]:
    """A results folder as the report shows it: one Sweep, or one per controller of a study
    with a controller axis (named `study:controller`), so that no table pools controllers."""
    from ..runs.runs_csv import load_results
    from ..runs.store import ResultStore

    folder = Path(folder)
    runs = load_results(folder)
    if "controller_name" not in runs or runs["controller_name"].nunique() < 2:
        return [load_sweep(folder)]
    manifest = ResultStore(folder, create=False).manifest()
    return [
        _sweep(folder, part.reset_index(drop=True), manifest, f"{part['scenario'].iloc[0]}:{controller}")
        for controller, part in runs.groupby("controller_name", sort=False)
    ]


def _sweep(folder: Path, runs: pd.DataFrame, manifest: dict, name: str) -> Sweep:
    waypoints = is_waypoint_results(runs)
    paper = manifest.get("config", {}).get("paper_table")
    if paper not in ((3, 4) if waypoints else (1, 2)):
        paper = None
    table = (trial_table if waypoints else cell_table)(runs, paper)
    sweep = Sweep(folder, runs, manifest, name, paper, waypoints, table)
    _add_figures(sweep)
    if has_worlds(runs):
        _add_worlds(sweep)
    return sweep


def _add_figures(sweep: Sweep) -> None:
    to_draw = _ToDraw()
    _list_figures(sweep, to_draw)
    to_draw.draw()


def _list_figures(sweep: Sweep, to_draw: _ToDraw) -> None:
    runs, folder = sweep.runs, sweep.folder
    if not sweep.waypoints and len(sweep.table):
        sweep.figures.append(
            to_draw(
                "pass rate and mean position error over ΔT × N",
                "heatmaps",  # drawn from the table alone
                [sweep.name, frame_digest(sweep.table)],
                lambda f: plots.plot_heatmaps(sweep.table, f, title=sweep.name),
            )
        )
    margin = folder / "margin.png"  # a `seater-bench margin` folder (docs/delay.md)
    if margin.exists():
        sweep.figures.append(Figure("slowdown margin over ΔT × N (measured)", read_png(margin)))
    cells = list(runs.groupby(["dt_s", "horizon"], sort=True))
    if _has_trajectories(folder, runs):
        from ..runs.store import ResultStore

        store = ResultStore(folder, create=False)
        runs = plots.with_stored(store, runs)  # the plots draw the runs with a trajectory
        cells = list(runs.groupby(["dt_s", "horizon"], sort=True))
        note = plots.missing_trajectories_note(runs, sweep.manifest)
        if note:
            sweep.notes.append(note)
        ok = runs.loc[runs["status"] == RunStatus.OK, "run_id"]
        index = store.index()
        ok_ids = [str(r) for r in ok]
        unreadable = [r for r, finished in zip(ok_ids, index.are_finished(ok_ids)) if not finished]
        if unreadable:
            why = index.damaged[0] if index.damaged else "no finished record in the batches"
            sweep.notes.append(
                f"{len(unreadable)} of {len(ok)} finished runs left out of the plots, their batch "
                f"damaged or missing (run {unreadable[0]}: {why}); rerun the sweep to recompute them"
            )
        # The batches' names carry their CRC-32: with the rows drawn, a figure's whole input.
        batch_names = " ".join(path.name for path in store.batch_files().values())
        title = f"{sweep.name}: per-step solve time"
        sweep.figures.append(
            to_draw(
                "per-step solve time per cell, with each cell's deadline ΔT (red)",
                "solve-times",
                [title, batch_names, frame_digest(runs)],
                lambda f: plots.plot_solve_times(store, runs, f, title=title),
            )
        )
        draw = plots.plot_waypoint_paths if sweep.waypoints else plots.plot_cell_paths
        # A cell of a worlds sweep drives on many worlds: one picture of its paths would draw
        # them all over the first world's discs. The world thumbnails (_add_worlds) show them.
        for (dt, horizon), cell in [] if has_worlds(runs) else cells:
            sweep.figures.append(
                to_draw(
                    f"paths, ΔT = {dt:g} s, N = {horizon}",
                    f"paths-{draw.__name__}",
                    [batch_names, frame_digest(cell)],
                    lambda f, c=cell: draw(store, c, f),
                    thumbnail=True,
                )
            )
        return
    # No trajectories: the PNGs a `seater-bench plot` left in <folder>/plots, if any.
    committed = folder / "plots"
    solve_times = committed / "solve-times.png"
    if solve_times.exists():
        sweep.figures.append(
            Figure("per-step solve time per cell (from plots/solve-times.png)", read_png(solve_times))
        )
    else:
        sweep.notes.append("no solve-time plot: batches/ is missing and plots/solve-times.png too")
    missing = []
    for (dt, horizon), _ in [] if has_worlds(runs) else cells:
        png = committed / f"paths-{plots.cell_label(dt, horizon)}.png"
        if png.exists():
            sweep.figures.append(
                Figure(f"paths, ΔT = {dt:g} s, N = {horizon} (from plots/)", read_png(png), True)
            )
        else:
            missing.append(f"{dt:g}/{horizon}")
    if missing:
        sweep.notes.append(
            f"batches/ is missing (results committed without them): no path plot for "
            f"{len(missing)} of {len(cells)} cells (ΔT/N {', '.join(missing)}); rerun the sweep to draw them"
        )


def world_sample(scores: pd.DataFrame, cell_runs: pd.DataFrame) -> list[tuple[str, pd.Series]]:
    """The worlds a report pictures: of the worlds the cell ran on, the easiest, the median and
    the hardest by difficulty score (fewer when the cell has fewer worlds), with their names."""
    ran = cell_runs[WORLD_KEY].dropna().drop_duplicates().astype(int)
    worlds = scores.merge(ran, on=WORLD_KEY, how="inner")  # keeps the scores' easiest-first order
    picks = dict.fromkeys([0, len(worlds) // 2, len(worlds) - 1]) if len(worlds) else {}
    names = ["easiest", "median", "hardest"] if len(picks) == 3 else ["easiest", "hardest"][: len(picks)]
    return [(name, worlds.iloc[at]) for name, at in zip(names, picks)]


def _add_worlds(sweep: Sweep) -> None:
    runs = sweep.runs
    scores = world_scores(runs)
    sweep.world_table = quintile_table(runs)
    title = "difficulty against outcome"
    sweep.world_figures.append(
        Figure(
            "world difficulty against outcome: each world's BARN score, and the pass rate per "
            "difficulty quintile (95 % Wilson interval)",
            _png(lambda f: world_pictures.plot_difficulty(runs, scores, f, title=f"{sweep.name}: {title}")),
        )
    )
    cells = list(runs.groupby(["dt_s", "horizon"]).groups)
    reference = reference_cell(cells)
    if not _has_trajectories(sweep.folder, runs) or reference is None:
        sweep.world_notes.append(
            "no world thumbnails: batches/ is missing (results committed without them) or no run "
            "finished; rerun the sweep to draw them"
        )
        return
    from ..runs.store import ResultStore

    store = ResultStore(sweep.folder, create=False)
    cell_runs = runs[(runs["dt_s"] == reference[0]) & (runs["horizon"] == reference[1])]
    tagged = runs.dropna(subset=["world_index"]).astype({"world_index": int})
    for name, world in world_sample(scores, cell_runs):
        same = (tagged["world_index"] == world["world_index"]) & (
            tagged["target_index"] == world["target_index"]
        )
        on_world = tagged[same]
        label = f"world {int(world['world_index'])}" + (
            f", target {int(world['target_index'])}" if runs["target_index"].nunique() > 1 else ""
        )
        caption = (
            f"the {name} world of the ΔT {reference[0]:g} s, N {reference[1]} cell: {label}, "
            f"difficulty {world['difficulty']:.2f} (quintile {int(world['quintile'])})"
        )
        drawn: list[bool] = []
        png = _png(
            lambda f, w=on_world, c=caption, d=drawn: d.append(
                world_pictures.plot_world_runs(store, w, f, title=c)
            )
        )
        if drawn and drawn[0]:
            sweep.world_figures.append(Figure(caption, png, True))
        else:
            sweep.world_notes.append(f"no thumbnail of the {name} world ({label}): none of its runs finished")
