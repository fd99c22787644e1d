"""Moving-obstacle results: the table of which (dt, N) pass at which obstacle speed
under which prediction, a space-time picture of a run (its path and the obstacles' tracks,
time as colour), an animated GIF of it, and the report's section that embeds the GIF."""

from __future__ import annotations

import base64
import io
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import pandas as pd

from ..scenario.motion import is_moving
from ..scenario.tracks import positions

if TYPE_CHECKING:
    from matplotlib.figure import Figure
    from matplotlib.patches import Circle

    from ..scenario.spec import RunSpec

GIF_NAME = "moving.gif"  # in a results folder: the report embeds it (moving_html)
MODES = ("static", "constant_velocity", "oracle")


def moving_table(runs: pd.DataFrame) -> pd.DataFrame:
    """Per (dt, N, obstacle speed): the pass rate and the collision count of each prediction mode
    (`passed` / runs, total `spacetime_collisions`), as "passed/runs (collisions)" strings."""
    ok = runs[runs["status"] == "ok"].copy()
    ok["speed"] = ok["obstacle_speed_max_mps"].round(3)
    cells = []
    for (dt, n, speed), group in ok.groupby(["dt_s", "horizon", "speed"], sort=True):
        row: dict[str, object] = {"dt_s": dt, "N": n, "speed_mps": speed}
        for mode in MODES:
            runs_of = group[group["obstacle_prediction"] == mode]
            passed = int(runs_of["passed"].astype(bool).sum())
            hits = int(runs_of["spacetime_collisions"].sum())
            row[mode] = f"{passed}/{len(runs_of)} ({hits})" if len(runs_of) else "-"
        cells.append(row)
    return pd.DataFrame(cells)


def markdown(table: pd.DataFrame) -> str:
    """A table as GitHub markdown (no tabulate needed)."""
    rows = [list(map(str, table.columns)), ["---"] * len(table.columns)]
    rows += [
        [f"{v:g}" if isinstance(v, float) else str(v) for v in row] for row in table.itertuples(index=False)
    ]
    return "\n".join("| " + " | ".join(row) + " |" for row in rows)


def _obstacle_tracks(spec: RunSpec, steps: int) -> tuple[np.ndarray, np.ndarray]:
    t = np.arange(steps) * spec.dt_s
    return t, positions(spec.obstacles, t)


def spacetime_figure(spec: RunSpec, true_states: np.ndarray, title: str) -> Figure:
    """The robot's path and every moving obstacle's track, coloured by time; static obstacles grey."""
    from matplotlib.figure import Figure

    figure = Figure(figsize=(7, 4.5), layout="constrained")
    axes = figure.add_subplot()
    t, tracks = _obstacle_tracks(spec, len(true_states))
    norm = (0.0, max(float(t[-1]), spec.dt_s))
    for obstacle, track in zip(spec.obstacles, tracks):
        radius = obstacle.diameter_m / 2
        if not is_moving(obstacle):
            axes.add_patch(_circle((obstacle.x, obstacle.y), radius, "0.75"))
            continue
        axes.scatter(
            track[:, 0], track[:, 1], c=t, cmap="plasma", vmin=norm[0], vmax=norm[1], s=8, marker="s"
        )
        for k in range(0, len(track), max(len(track) // 6, 1)):
            axes.add_patch(_circle(track[k], radius, _colour(t[k], norm), alpha=0.25))
    points = axes.scatter(
        true_states[:, 0], true_states[:, 1], c=t, cmap="plasma", vmin=norm[0], vmax=norm[1], s=14
    )
    axes.plot(true_states[:, 0], true_states[:, 1], color="0.3", lw=0.6)
    axes.plot(*spec.target[:2], marker="*", color="k", ms=12, ls="")
    figure.colorbar(points, ax=axes, label="time [s] (circles: robot; squares: obstacle centres)")
    axes.set(aspect="equal", xlabel="x [m]", ylabel="y [m]", title=title)
    axes.autoscale_view()
    return figure


def _colour(t: float, norm: tuple[float, float]) -> tuple:
    from matplotlib import colormaps

    return colormaps["plasma"]((t - norm[0]) / (norm[1] - norm[0]))


def _circle(centre: object, radius: float, colour: object, alpha: float = 1.0) -> Circle:
    from matplotlib.patches import Circle

    return Circle(tuple(centre), radius, color=colour, alpha=alpha, lw=0)  # type: ignore[arg-type]


def write_gif(spec: RunSpec, true_states: np.ndarray, path: Path, title: str, fps: int = 8) -> None:
    """An animation of the run: robot and obstacle discs at each sample (matplotlib + Pillow)."""
    from matplotlib.animation import FuncAnimation, PillowWriter
    from matplotlib.figure import Figure

    figure = Figure(figsize=(5, 3.2), dpi=80, layout="constrained")
    axes = figure.add_subplot()
    t, tracks = _obstacle_tracks(spec, len(true_states))
    everything = np.vstack([true_states[:, :2], *tracks])
    margin = 0.6
    axes.set(
        aspect="equal",
        xlim=(everything[:, 0].min() - margin, everything[:, 0].max() + margin),
        ylim=(everything[:, 1].min() - margin, everything[:, 1].max() + margin),
        xlabel="x [m]",
        ylabel="y [m]",
    )
    axes.plot(*spec.target[:2], marker="*", color="k", ms=10, ls="")
    discs = [
        _circle(track[0], o.diameter_m / 2, "tab:red" if is_moving(o) else "0.7")
        for o, track in zip(spec.obstacles, tracks)
    ]
    robot = _circle(true_states[0, :2], spec.vehicle.radius_m, "tab:blue")
    for patch in [*discs, robot]:
        axes.add_patch(patch)
    (trail,) = axes.plot([], [], color="tab:blue", lw=1)
    label = axes.set_title(title)

    def frame(k: int) -> list:
        for disc, track in zip(discs, tracks):
            disc.center = tuple(track[k])
        robot.center = tuple(true_states[k, :2])
        trail.set_data(true_states[: k + 1, 0], true_states[: k + 1, 1])
        label.set_text(f"{title}, t = {t[k]:.1f} s")
        return [*discs, robot, trail, label]

    animation = FuncAnimation(figure, frame, frames=len(true_states), blit=False)
    animation.save(str(path), writer=PillowWriter(fps=fps))


def moving_html(folder: Path) -> str:
    """The report's animation of a moving-obstacle sweep (its folder's moving.gif), inline."""
    gif = Path(folder) / GIF_NAME
    if not gif.is_file():
        return ""
    data = base64.b64encode(gif.read_bytes()).decode()
    return (
        "<h3>One run, animated</h3>"
        f'<img alt="an animated run among moving obstacles" src="data:image/gif;base64,{data}">'
    )


def figure_png(figure: Figure) -> bytes:
    buffer = io.BytesIO()
    figure.savefig(buffer, format="png", dpi=110)
    return buffer.getvalue()
