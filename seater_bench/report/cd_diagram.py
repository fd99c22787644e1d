"""The critical-difference diagram of a leaderboard (Demšar 2006, JMLR 7, Fig. 1 and 2).

An axis of average rank, 1 (best) on the left; each controller a tick at its average rank with its
name to the left (the better half) or right; the Nemenyi critical difference drawn as a bar above
the axis; a thick bar under the axis joins each group of controllers whose average ranks differ by
less than it (not significantly different at alpha = 0.05).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import IO

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from ..analysis.leaderboard import ALPHA, Board  # noqa: E402


def plot_cd_diagram(board: Board, out: str | Path | IO[bytes], title: str = "") -> None:
    """Draw `board`'s diagram as PNG to a path or a binary file object."""
    ranks = board.average_ranks.sort_values()
    names, values = [str(n) for n in ranks.index], [float(v) for v in ranks.to_numpy()]
    k = len(names)
    low, high = 1, max(k, 2)
    half = math.ceil(k / 2)
    rows = max(half, k - half)
    groups_depth = 0.35 * len(board.groups)
    bottom = 0.6 + groups_depth + 0.45 * rows
    fig, ax = plt.subplots(figsize=(7.0, 0.7 + 0.5 * (bottom + 1.6)))
    ax.set_xlim(low - 0.6, high + 0.6)
    ax.set_ylim(-bottom, 1.6)
    ax.axis("off")
    ax.plot([low, high], [0, 0], color="black", lw=1)
    for tick in range(low, high + 1):
        ax.plot([tick, tick], [0, 0.12], color="black", lw=1)
        ax.text(tick, 0.22, str(tick), ha="center", va="bottom", fontsize=9)
    cd = board.critical_difference
    if cd is not None and math.isfinite(cd):
        ax.plot([low, low + cd], [1.05, 1.05], color="black", lw=1.5)
        for x in (low, low + cd):
            ax.plot([x, x], [0.95, 1.15], color="black", lw=1)
        ax.text(
            low + cd / 2, 1.2, f"CD = {cd:.2f} (Nemenyi, α = {ALPHA})", ha="center", va="bottom", fontsize=8
        )
    for i, (name, value) in enumerate(zip(names, values, strict=True)):
        left = i < half
        row = i if left else k - 1 - i
        y = -(0.6 + groups_depth + 0.45 * row)
        x_end = low - 0.45 if left else high + 0.45
        ax.plot([value, value, x_end], [0, y, y], color="tab:blue", lw=1)
        label = f"{name} ({value:.2f})"
        ax.text(x_end, y, label, ha="right" if left else "left", va="center", fontsize=9)
    for number, group in enumerate(board.groups):
        xs = [float(board.average_ranks[g]) for g in group]
        y = -(0.25 + 0.3 * number)
        ax.plot([min(xs) - 0.03, max(xs) + 0.03], [y, y], color="black", lw=3.5, solid_capstyle="round")
    if title:
        ax.set_title(title, fontsize=10)
    fig.tight_layout()
    fig.savefig(out, dpi=110, format="png")
    plt.close(fig)
