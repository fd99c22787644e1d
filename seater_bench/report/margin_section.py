"""The HTML report's predicted verdicts for another computer beside a margin folder's heatmap
(`report --target-profile FILE`; docs/delay.md#calibrate): the margin table of the folder with
the verdict that the target profile's computer is predicted to reach in each cell."""

from __future__ import annotations

import html
from typing import Any

VERDICT_CLASS = {"works": "pass", "fails": "fail", "marginal": "na"}


def prediction_html(
    head: str, rows: list[dict[str, Any]], target: str, slowdown: float, workload: str
) -> str:
    """A heading, what the target is relative to this machine, and the table (rows of
    analysis.calibrate.predicted_rows)."""
    body = "".join(
        f"<tr><td>{float(r['dt_s']):g}</td><td>{int(float(r['horizon']))}</td>"
        f"<td>{html.escape(str(r['label']))}</td>"
        f'<td class="{VERDICT_CLASS.get(r["predicted"], "")}">{html.escape(str(r["predicted"]))}</td></tr>'
        for r in rows
    )
    return (
        f"<h3>Predicted on {html.escape(target)}</h3>"
        f'<p class="muted">{html.escape(head)} The target runs the {html.escape(workload)} workload '
        f"{slowdown:.3g}x as long as the reference: a cell works there when its margin exceeds that "
        "(by the bisection's tolerance), is marginal inside the margin's bracket, fails beyond it.</p>"
        f"<table><tr><th>ΔT [s]</th><th>N</th><th>margin</th><th>predicted on {html.escape(target)}</th></tr>"
        f"{body}</table>"
    )
