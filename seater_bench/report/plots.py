"""Plots of finished runs, rendered to files with matplotlib's Agg backend (no screen needed)."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.patches import Circle  # noqa: E402

from ..scenario import RunSpec  # noqa: E402


def draw_obstacles(ax, spec: RunSpec) -> None:
    """Obstacle bodies (filled) and the controller's keep-out circles (dashed)."""
    for obstacle, keep_out in zip(spec.obstacles, spec.keep_out_radii_m):
        centre = (obstacle.x, obstacle.y)
        ax.add_patch(Circle(centre, obstacle.diameter_m / 2, color="0.35", zorder=2))
        ax.add_patch(Circle(centre, keep_out, fill=False, ls="--", color="0.35", lw=0.8, zorder=2))


def draw_path(ax, spec: RunSpec, states: np.ndarray, color="C0", label=None, footprints=True):
    """Driven path, with the robot's footprint at a few poses and its heading."""
    ax.plot(states[:, 0], states[:, 1], color=color, lw=1.4, label=label, zorder=3)
    if footprints:
        radius = spec.vehicle.radius_m
        for x, y, theta in states[:: max(1, len(states) // 6)].tolist() + [states[-1].tolist()]:
            ax.add_patch(Circle((x, y), radius, fill=False, color=color, lw=0.6, alpha=0.6, zorder=3))
            ax.plot([x, x + radius * np.cos(theta)], [y, y + radius * np.sin(theta)], color=color, lw=0.6)


def draw_start_and_target(ax, spec: RunSpec) -> None:
    ax.plot(*spec.start[:2], "ks", ms=6, label="start", zorder=4)
    ax.plot(*spec.target[:2], "r*", ms=12, label="target", zorder=4)


def style_path_axes(ax) -> None:
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.grid(True, lw=0.3)


def draw_controls(ax_v, ax_w, spec: RunSpec, trajectory, color="C0", alpha=1.0) -> None:
    """v and omega applied against time (steps), with the input bounds."""
    t = np.arange(len(trajectory.applied)) * spec.dt_s
    ax_v.step(t, trajectory.applied[:, 0], where="post", color=color, lw=1.0, alpha=alpha)
    ax_w.step(t, trajectory.applied[:, 1], where="post", color=color, lw=1.0, alpha=alpha)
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


def plot_run(result, path: str | Path) -> Path:
    """One run in the style of the paper's Fig. 1: path over obstacles; v and omega over time."""
    spec, trajectory = result.spec, result.trajectory
    fig = plt.figure(figsize=(10, 4.6), constrained_layout=True)
    grid = fig.add_gridspec(2, 2, width_ratios=[1.25, 1])
    ax_path = fig.add_subplot(grid[:, 0])
    ax_v = fig.add_subplot(grid[0, 1])
    ax_w = fig.add_subplot(grid[1, 1], sharex=ax_v)
    draw_obstacles(ax_path, spec)
    draw_path(ax_path, spec, trajectory.true_states, label="true path")
    ax_path.plot(*trajectory.measured_states[:, :2].T, ".", color="C1", ms=2, label="measured")
    draw_start_and_target(ax_path, spec)
    style_path_axes(ax_path)
    ax_path.legend(loc="best", fontsize=8)
    draw_controls(ax_v, ax_w, spec, trajectory)
    m = result.metrics
    fig.suptitle(
        f"{spec.scenario}: ΔT={spec.dt_s:g} s, N={spec.horizon}, target {spec.target_index}, "
        f"seed {spec.seed} — {'PASS' if m['passed'] else 'FAIL ' + m['fail_reasons']}",
        fontsize=10,
    )
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
