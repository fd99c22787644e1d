"""The slowdown margin over dt x N as a heatmap (analysis/margin.py; docs/delay.md)."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

from ..analysis.margin import CellMargin
from ..scenario.loop_schema import MAX_SLOWDOWN
from .run_figure import plt, save_figure


def plot_margins(margins: Sequence[CellMargin], path: str | Path, title: str = "") -> Path:
    """Each cell's margin on a log colour scale from 1 to 64, labelled as `margin` prints it
    ("3.2x": works on a computer up to 3.2 x slower than this one)."""
    dts = sorted({m.dt_s for m in margins})
    horizons = sorted({m.horizon for m in margins})
    grid = np.full((len(dts), len(horizons)), np.nan)
    labels: dict[tuple[int, int], str] = {}
    for m in margins:
        i, j = dts.index(m.dt_s), horizons.index(m.horizon)
        grid[i, j] = max(m.margin, 1.0)  # "<1x" is drawn at the bottom of the scale
        labels[i, j] = m.label
    fig, ax = plt.subplots(figsize=(1.6 + 1.0 * len(horizons), 1.2 + 0.7 * len(dts)), constrained_layout=True)
    image = ax.imshow(np.log2(grid), cmap="RdYlGn", vmin=0.0, vmax=np.log2(MAX_SLOWDOWN), aspect="auto")
    for (i, j), text in labels.items():
        ax.text(
            j,
            i,
            text,
            ha="center",
            va="center",
            fontsize=9,
            bbox={"boxstyle": "round", "fc": "white", "alpha": 0.6, "lw": 0},
        )
    ax.set_xticks(range(len(horizons)), [str(h) for h in horizons])
    ax.set_yticks(range(len(dts)), [f"{d:g}" for d in dts])
    ax.set_xlabel("horizon N [steps]")
    ax.set_ylabel("ΔT [s]")
    bar = fig.colorbar(image, ax=ax, label="margin s (measured)")
    ticks = [float(t) for t in range(int(np.log2(MAX_SLOWDOWN)) + 1)]
    bar.set_ticks(ticks, labels=[f"{2**t:g}x" for t in ticks])
    ax.set_title(title or "slowdown margin: passes on a computer up to s x slower", fontsize=10)
    return save_figure(fig, path)
