"""One run drawn with matplotlib's Agg backend (no screen needed): its path over the obstacles
and its commands over time (the paper's Fig. 1), and the pieces the sweep plots reuse."""

from __future__ import annotations

from pathlib import Path
from typing import IO, TYPE_CHECKING, cast, overload

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.patches import Circle  # noqa: E402

from ..scenario.spec import RunSpec  # noqa: E402
from ..sim.metrics import planned_path  # noqa: E402

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

    from ..sim.trajectory import RunResult, Trajectory


def draw_obstacles(ax: Axes, spec: RunSpec) -> None:
    """Obstacle bodies (filled) and the controller's keep-out circles (dashed)."""
    for obstacle, keep_out in zip(spec.obstacles, spec.keep_out_radii_m):
        centre = (obstacle.x, obstacle.y)
        ax.add_patch(Circle(centre, obstacle.diameter_m / 2, color="0.35", zorder=2))
        ax.add_patch(Circle(centre, keep_out, fill=False, ls="--", color="0.35", lw=0.8, zorder=2))


def draw_path(
    ax: Axes,
    spec: RunSpec,
    states: np.ndarray,
    color: str = "C0",
    label: str | None = None,
    footprints: bool = True,
) -> None:
    """Driven path, with the robot's footprint at a few poses and its heading."""
    ax.plot(states[:, 0], states[:, 1], color=color, lw=1.4, label=label, zorder=3)
    if footprints:
        radius = spec.vehicle.radius_m
        for x, y, theta in states[:: max(1, len(states) // 6)].tolist() + [states[-1].tolist()]:
            ax.add_patch(Circle((x, y), radius, fill=False, color=color, lw=0.6, alpha=0.6, zorder=3))
            ax.plot([x, x + radius * np.cos(theta)], [y, y + radius * np.sin(theta)], color=color, lw=0.6)


def draw_planned_path(ax: Axes, spec: RunSpec, arrow_length: float | None = None) -> None:
    """The planned path of a waypoint run (start -> waypoints), the waypoints numbered, with
    their headings as arrows."""
    planned = planned_path(spec)
    ax.plot(planned[:, 0], planned[:, 1], "k--", lw=1.0, label="planned path", zorder=2)
    span = arrow_length or 0.04 * (float(np.ptp(planned, axis=0).max()) or 1.0)
    for position, numbers in waypoint_positions(spec).items():
        x, y = position
        ax.plot(x, y, "o", color="k", ms=4, mfc="white", zorder=4)
        for number in numbers:
            theta = spec.waypoints[number - 1][2]
            ax.annotate(
                "",
                (x + span * np.cos(theta), y + span * np.sin(theta)),
                (x, y),
                arrowprops={"arrowstyle": "->", "color": "k", "lw": 0.8},
                zorder=4,
            )
        label = ",".join(str(n) for n in numbers)
        ax.annotate(label, (x, y), textcoords="offset points", xytext=(4, -10), fontsize=7, clip_on=True)


def waypoint_positions(spec: RunSpec) -> dict[tuple[float, float], list[int]]:
    """Distinct waypoint positions and the numbers (from 1) of the waypoints at each."""
    positions: dict[tuple[float, float], list[int]] = {}
    for number, (x, y, _) in enumerate(spec.waypoints, start=1):
        positions.setdefault((x, y), []).append(number)
    return positions


def draw_start_and_target(ax: Axes, spec: RunSpec) -> None:
    ax.plot(*spec.start[:2], "ks", ms=6, label="start", zorder=4)
    ax.plot(*spec.target[:2], "r*", ms=12, label="target", zorder=4)


def style_path_axes(ax: Axes) -> None:
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.grid(True, lw=0.3)


def draw_controls(
    ax_v: Axes, ax_w: Axes, spec: RunSpec, trajectory: Trajectory, color: str = "C0", alpha: float = 1.0
) -> None:
    """v and omega applied against time (steps), with the input bounds."""
    t = np.arange(len(trajectory.applied)) * spec.dt_s
    ax_v.step(t, trajectory.applied[:, 0], where="post", color=color, lw=1.0, alpha=alpha)
    ax_w.step(t, trajectory.applied[:, 1], where="post", color=color, lw=1.0, alpha=alpha)
    style_control_axes(ax_v, ax_w, spec)


def style_control_axes(ax_v: Axes, ax_w: Axes, spec: RunSpec) -> None:
    """The input bounds (dotted red), grids and labels of the v and ω axes."""
    vehicle = spec.vehicle
    for ax, low, high in (
        (ax_v, vehicle.v_min_mps, vehicle.v_max_mps),
        (ax_w, -vehicle.omega_max_radps, vehicle.omega_max_radps),
    ):
        for bound in (low, high):
            ax.axhline(bound, color="r", ls=":", lw=0.8)
        ax.grid(True, lw=0.3)
    ax_v.set_ylabel("v [m/s]")
    ax_w.set_ylabel("ω [rad/s]")
    ax_w.set_xlabel("time [s]")


def draw_overruns(ax_path: Axes, ax_v: Axes, spec: RunSpec, trajectory: Trajectory) -> str:
    """With a compute delay (docs/delay.md): a small red x where a solve overran dt, on the path
    and on v; the delay as title text ("" without one; `scaled` is flagged as measured)."""
    loop = spec.loop
    if loop.compute_delay == "none":
        return ""
    from ..sim.hold import overrun_steps

    late = overrun_steps(spec, trajectory)
    if len(late):
        ax_path.plot(
            *trajectory.true_states[late, :2].T, "x", color="r", ms=4, label=f"overrun ({len(late)})"
        )
        ax_path.legend(loc="best", fontsize=8)
        ax_v.plot(late * spec.dt_s, trajectory.applied[late, 0], "x", color="r", ms=4)
    if loop.compute_delay == "fixed":
        return f", delay {loop.delay_s:g} s"
    return f", delay {loop.slowdown:g}x solve (measured, not deterministic)"


def plot_run(result: RunResult, path: str | Path) -> Path:
    """One run in the style of the paper's Fig. 1: path over obstacles; v and omega over time."""
    spec, trajectory = result.spec, result.trajectory
    fig = plt.figure(figsize=(10, 4.6), constrained_layout=True)
    grid = fig.add_gridspec(2, 2, width_ratios=[1.25, 1])
    ax_path = fig.add_subplot(grid[:, 0])
    ax_v = fig.add_subplot(grid[0, 1])
    ax_w = fig.add_subplot(grid[1, 1], sharex=ax_v)
    draw_obstacles(ax_path, spec)
    if spec.waypoints:
        draw_planned_path(ax_path, spec)
    draw_path(ax_path, spec, trajectory.true_states, label="true path")
    ax_path.plot(*trajectory.measured_states[:, :2].T, ".", color="C1", ms=2, label="measured")
    draw_start_and_target(ax_path, spec)
    style_path_axes(ax_path)
    ax_path.legend(loc="best", fontsize=8)
    draw_controls(ax_v, ax_w, spec, trajectory)
    m = result.metrics
    fig.suptitle(
        f"{spec.scenario}: ΔT={spec.dt_s:g} s, N={spec.horizon}, target {spec.target_index}, "
        f"seed {spec.seed}{draw_overruns(ax_path, ax_v, spec, trajectory)} — "
        f"{'PASS' if m['passed'] else 'FAIL ' + m['fail_reasons']}",
        fontsize=10,
    )
    return save_figure(fig, path)


@overload
def save_figure(fig: Figure, path: str | Path) -> Path: ...
@overload
def save_figure(fig: Figure, path: IO[bytes]) -> IO[bytes]: ...
def save_figure(fig: Figure, path: str | Path | IO[bytes]) -> Path | IO[bytes]:
    """Write the figure as PNG to a path, or to a binary file object (the HTML report renders
    plots to memory: io.BytesIO)."""
    if hasattr(path, "write"):
        fig.savefig(path, dpi=100, format="png")
        plt.close(fig)
        return cast("IO[bytes]", path)  # hasattr() does not narrow the union for mypy
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path
