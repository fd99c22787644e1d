"""The report's controllers section: the leaderboard of its folders (report.leaderboard_output),
each board's tables and its critical-difference diagram inline. Empty for one folder."""

from __future__ import annotations

import base64
import html
import io
from collections.abc import Sequence
from pathlib import Path

from ..errors import SeaterBenchError
from ..runs.store import ResultStore
from .leaderboard_output import NEMENYI_NOTE, SOLVE_NOTE, load_study, pair_cells, summary_cells, test_lines


def _table(header: list[str], body: list[list[str]]) -> str:
    head = "".join(f"<th>{html.escape(h)}</th>" for h in header)
    rows = "".join("<tr>" + "".join(f"<td>{html.escape(c)}</td>" for c in row) + "</tr>" for row in body)
    return f'<div class="wrap"><table><tr>{head}</tr>{rows}</table></div>'


def has_controller_axis(folder: str | Path) -> bool:
    """Whether the folder's study has a controller axis (its manifest's scenario names controllers)."""
    try:
        config = ResultStore(folder, create=False).manifest().get("config")
    except SeaterBenchError:
        return False  # the report says what is wrong with the folder elsewhere
    return isinstance(config, dict) and bool(config.get("controllers"))


def controllers_section(folders: Sequence[str | Path], seed: int = 0) -> str:
    """'<h2 id="controllers">Controllers</h2>' and the leaderboard; '' unless two controllers ran
    the same tasks (two folders that share a case id, or a study folder with a controller axis)."""
    if len(folders) < 2 and not any(map(has_controller_axis, folders)):
        return ""
    from ..analysis.leaderboard import leaderboard
    from .cd_diagram import plot_cd_diagram

    out = ['<h2 id="controllers">Controllers</h2>']
    try:
        runs = load_study(folders)
        if not (runs.groupby("suite")["controller"].nunique() > 1).any():
            return ""  # no two folders ran the same task: nothing to rank
        result = leaderboard(runs, seed=seed)
    except SeaterBenchError as exc:
        return out[0] + f'<p class="note">No leaderboard: {html.escape(str(exc))}</p>'
    for board in result.boards:
        title = "Overall (every suite's tasks)" if board is result.overall else f"Suite {board.name}"
        out.append(f"<h3>{html.escape(title)}</h3>")
        out.append(_table(*summary_cells(board)))
        out.append("<ul>" + "".join(f"<li>{html.escape(line)}</li>" for line in test_lines(board)) + "</ul>")
        png = io.BytesIO()
        plot_cd_diagram(board, png, board.name)
        data = base64.b64encode(png.getvalue()).decode()
        caption = f"Critical-difference diagram of {board.name} (Nemenyi, Demšar 2006)"
        out.append(
            f'<figure class="big"><img src="data:image/png;base64,{data}" alt="{html.escape(caption)}">'
            f"<figcaption>{html.escape(caption)}</figcaption></figure>"
        )
        if len(board.pairs):
            out.append(_table(*pair_cells(board)))
    if result.single:
        out.append(
            '<p class="note">Suites with one controller, not ranked: '
            f"{html.escape(', '.join(result.single))}."
            "</p>"
        )
    out.append(f'<p class="muted">{html.escape(SOLVE_NOTE)} {html.escape(NEMENYI_NOTE)}</p>')
    return "\n".join(out)
