# ruff: noqa: E501  (HTML and CSS templates: long lines read better unbroken)
"""One self-contained HTML page for one or more results folders (`seater-bench report`).

Everything is inline: CSS (report.css, package data) in a <style> element, plots as base64 PNG data URIs rendered in memory by
report.plots; no script, no font or stylesheet from the network, so the page opens offline from
disk or from a CI artifact. A thumbnail opens full size through a CSS :target overlay (no JS).

Sections: summary (per sweep: runs, pass rate with its Wilson interval, verdict agreement with the
paper), findings in words (cells whose verdict differs from the paper's, and for Table 2 the cost
comparison of results/table2-investigation.md when it is beside the folders), each table with ours
beside the paper's (cells coloured by whether the paper's number is inside our 95 % t interval,
verdicts by agreement), plots, for a worlds sweep its pass rate by difficulty quintile with the
difficulty-versus-outcome plot and thumbnails of its easiest, median and hardest world (the
driven paths over the world), failed / crashed / timed-out runs with the command that reruns each,
a comparison when exactly two folders are given, and each sweep's manifest.

A folder without trajectories/ (e.g. the committed results, which keep only runs.csv, the manifest
and a few PNGs) still gets its tables and heatmaps (made from runs.csv); its path and solve-time
plots are the PNGs under <folder>/plots when there are any, and the page says which are missing.
"""

from __future__ import annotations

import base64
import datetime
import html
import itertools
import json
import re
from collections.abc import Sequence
from importlib import resources
from pathlib import Path

import pandas as pd

from ..analysis.cells import CELL_PASS_RATE
from ..analysis.stats import wilson_interval
from ..errors import SeaterBenchError
from ..runs.status import RunStatus
from ..scenario.goal_rule import goal_rule_of_config
from .findings import differing_cells, table2_finding, world_finding
from .leaderboard_section import controllers_section
from .moving import moving_html
from .recommend_section import recommend_section
from .sweep_data import Figure, Sweep, load_sweeps
from .tables import (
    MARGIN_HEADER,
    PAPER_COLUMNS,
    TRIAL_COLUMNS,
    TRIAL_EXTRAS,
    _number,
    _trial_display,
    ci_text,
    margin_text,
    pass_ci_text,
)
from .world_tables import TITLE as WORLD_TITLE
from .world_tables import display_rows as world_display_rows

FAILED_STATUSES = (RunStatus.ERROR, RunStatus.CRASHED, RunStatus.TIMEOUT)
# (folder A, folder B) pairs to compare.
FolderPairs = Sequence[tuple[str | Path, str | Path]]


def _e(text: object) -> str:
    return html.escape(str(text), quote=True)


# --- HTML pieces ------------------------------------------------------------------------------

# The page's stylesheet, package data beside this module, inlined into every page.
CSS = resources.files(__package__).joinpath("report.css").read_text(encoding="utf-8")


class _Ids:
    def __init__(self) -> None:
        self.count = 0

    def __call__(self, prefix: str) -> str:
        self.count += 1
        return f"{prefix}-{self.count}"


def _figure(figure: Figure, ids: _Ids) -> str:
    anchor = ids("fig")
    data = base64.b64encode(figure.png).decode()
    kind = "" if figure.thumbnail else " big"
    return (
        f'<figure class="zoom{kind}" id="{anchor}"><a href="#{anchor}" title="open full size">'
        f'<img src="data:image/png;base64,{data}" alt="{_e(figure.caption)}"></a>'
        f'<a class="close" href="#_" title="close">×</a><figcaption>{_e(figure.caption)}</figcaption></figure>'
    )


def _verdict_html(verdict: str) -> str:
    return f'<span class="{"pass" if verdict == "PASS" else "fail"}">{verdict}</span>'


def _cell_table_html(table: pd.DataFrame) -> str:
    has_paper = "paper_verdict" in table
    head = ['<th rowspan="2">ΔT (s)</th><th rowspan="2">N</th><th rowspan="2">runs</th>']
    sub = []
    for title, _ in PAPER_COLUMNS.values():
        head.append(f'<th colspan="{2 if has_paper else 1}">{_e(title)}</th>')
        sub += ["ours: mean ± std [95 % CI, t]"] + (["paper"] if has_paper else [])
    head.append('<th colspan="2">pass rate</th>')
    sub += ["ours", "95 % CI (Wilson)"]
    has_margin = "real_time_margin_min" in table  # the normalised rule (docs/timing.md)
    head.append(f'<th rowspan="2">verdict{" (paper)" if has_paper else ""}</th>')
    head.append(f'<th rowspan="2">{_e(MARGIN_HEADER)}</th>' if has_margin else "")
    head.append('<th rowspan="2" class="l">failed thresholds</th>')
    rows = [f"<tr>{''.join(head)}</tr>", "<tr>" + "".join(f"<th>{_e(s)}</th>" for s in sub) + "</tr>"]
    for _, row in table.iterrows():
        cells = [f"<td>{row['dt_s']:g}</td><td>{int(row['horizon'])}</td><td>{int(row['runs'])}</td>"]
        for column in PAPER_COLUMNS:
            low, high = row[f"{column}_ci_low"], row[f"{column}_ci_high"]
            klass = ""
            if has_paper and pd.notna(row[f"paper_{column}"]) and pd.notna(low):
                klass = "in" if low <= row[f"paper_{column}"] <= high else "out"
            mean = f"{_number(row[column])} ± {_number(row[f'{column}_std'])}"
            cells.append(f'<td class="{klass}">{mean}<br><small>{ci_text(row, column)}</small></td>')
            if has_paper:
                cells.append(f'<td class="{klass}">{_number(row[f"paper_{column}"])}</td>')
        cells.append(f"<td>{row['pass_rate']:.0%}</td><td>{pass_ci_text(row)}</td>")
        verdict = _verdict_html(row["verdict"])
        klass = ""
        if has_paper and pd.notna(row["paper_verdict"]):
            klass = "agree" if row["verdicts_agree"] else "differ"
            verdict += (
                f" ({_verdict_html(row['paper_verdict'])}{'' if row['verdicts_agree'] else ', differs'})"
            )
        cells.append(f'<td class="{klass}">{verdict}</td>')
        cells.append(f"<td>{_e(margin_text(row))}</td>" if has_margin else "")
        cells.append(f'<td class="l">{_e(row["failed_thresholds"] or "—")}</td>')
        rows.append(f"<tr>{''.join(cells)}</tr>")
    legend = (
        '<p class="legend muted"><span class="in">paper inside our 95 % CI</span>'
        '<span class="out">paper outside our 95 % CI</span><span class="agree">verdicts agree</span>'
        '<span class="differ">verdicts differ</span> Timing columns depend on the machine and its load; '
        "the paper's ran on an i7 with ROS in the loop.</p>"
        if has_paper
        else ""
    )
    return f'{legend}<div class="wrap"><table>{"".join(rows)}</table></div>'


def _trial_table_html(table: pd.DataFrame) -> str:
    blocks = []
    for (dt, horizon), cell in table.groupby(["dt_s", "horizon"], sort=True):
        header, body = _trial_display(cell)
        rows = ["<tr>" + "".join(f"<th>{_e(h)}</th>" for h in header) + "</tr>"]
        average = cell[cell["trial"] == "average"]
        shown = [c for c in TRIAL_COLUMNS if c in cell] + [c for c in TRIAL_EXTRAS if c in cell]
        for cells, trial in zip(body, cell["trial"]):
            tds = [f'<td class="l">{_e(cells[0])}</td>'] + [f"<td>{_e(c)}</td>" for c in cells[1:-1]]
            verdict = cells[-1]
            klass = "pass" if verdict.startswith("PASS") else "fail" if verdict.startswith("FAIL") else ""
            tds.append(f'<td class="l {klass}">{_e(verdict)}</td>')
            rows.append(f"<tr>{''.join(tds)}</tr>")
            if trial == "average" and len(average):
                row = average.iloc[0]
                intervals = [ci_text(row, c) if f"{c}_ci_low" in cell else "" for c in shown]
                rows.append(
                    '<tr><td class="l">95 % CI of the average (t)</td><td></td>'
                    + "".join(f"<td><small>{_e(t)}</small></td>" for t in intervals)
                    + "<td></td></tr>"
                )
        blocks.append(
            f'<h4>ΔT = {dt:g} s, N = {horizon:g}</h4><div class="wrap"><table>{"".join(rows)}</table></div>'
        )
    note = (
        '<p class="muted">Trials are numbered by seed; the paper\'s trial of the same number is beside '
        "ours (in brackets) for layout only: compare the Average rows.</p>"
        if any(c.startswith("paper_") for c in table)
        else ""
    )
    return note + "".join(blocks)


def _worlds_html(sweep: Sweep, ids: _Ids) -> str:
    """A worlds sweep's section: the pass rate by difficulty quintile, the difficulty-versus-outcome
    plot, and the thumbnails of the easiest, median and hardest world with the driven paths."""
    table = sweep.world_table
    assert table is not None
    header, body = world_display_rows(table)
    rows = ["<tr>" + "".join(f"<th>{_e(h)}</th>" for h in header) + "</tr>"]
    rows += ["<tr>" + "".join(f"<td>{_e(c)}</td>" for c in cells) + "</tr>" for cells in body]
    big = [f for f in sweep.world_figures if not f.thumbnail]
    thumbs = [f for f in sweep.world_figures if f.thumbnail]
    parts = [
        "<h3>Worlds: pass rate by difficulty</h3>",
        f'<p class="muted">{_e(WORLD_TITLE)}</p><div class="wrap"><table>{"".join(rows)}</table></div>',
        *[_figure(f, ids) for f in big],
    ]
    if thumbs:
        parts.append(
            '<h3>Worlds and driven paths (black: the shortest path; click a picture to open it)</h3><div class="thumbs">'
        )
        parts += [_figure(f, ids) for f in thumbs]
        parts.append("</div>")
    parts += [f'<p class="note">{_e(n)}</p>' for n in sweep.world_notes]
    return "".join(parts)


def _rerun_commands(sweep: Sweep, run: pd.Series) -> str:
    config = sweep.manifest.get("config_path") or f"configs/{sweep.name}.yaml"
    return (
        f"seater-bench run {config} --dt {run['dt_s']:g} --horizon {int(run['horizon'])} "
        f"--target {int(run['target_index'])} --seed {int(run['seed'])}"
    )


def _failed_html(sweep: Sweep) -> str:
    failed = sweep.runs[sweep.runs["status"].isin(FAILED_STATUSES)]
    if failed.empty:
        return f'<p class="muted">No run of {_e(sweep.name)} failed, crashed or timed out.</p>'
    config = sweep.manifest.get("config_path") or f"configs/{sweep.name}.yaml"
    rows = [
        '<tr><th>status</th><th>ΔT</th><th>N</th><th>target</th><th>seed</th><th class="l">error</th>'
        '<th class="l">rerun this run</th></tr>'
    ]
    for _, run in failed.iterrows():
        rows.append(
            f'<tr><td class="fail">{_e(run["status"])}</td><td>{run["dt_s"]:g}</td><td>{int(run["horizon"])}</td>'
            f"<td>{int(run['target_index'])}</td><td>{int(run['seed'])}</td>"
            f'<td class="l"><code>{_e(run["error"] or "—")}</code></td>'
            f'<td class="l"><code>{_e(_rerun_commands(sweep, run))}</code></td></tr>'
        )
    return (
        f"<p>{len(failed)} of {len(sweep.runs)} runs did not finish. Rerunning the sweep "
        f"(<code>seater-bench sweep {_e(config)} --out {_e(sweep.folder)}</code>) redoes exactly these: "
        f'finished runs are reused.</p><div class="wrap"><table>{"".join(rows)}</table></div>'
    )


def _pass_counts(runs: pd.DataFrame) -> tuple[int, int]:
    passed = (runs["status"] == RunStatus.OK) & runs["passed"].fillna(False).astype(bool)
    return int(passed.sum()), len(runs)


def _summary_card(sweep: Sweep, anchor: str) -> str:
    passed, total = _pass_counts(sweep.runs)
    low, high = wilson_interval(passed, total)
    unfinished = int(sweep.runs["status"].isin(FAILED_STATUSES).sum())
    lines = [
        f'<b><a href="#{anchor}">{_e(sweep.name)}</a></b>'
        + (f" — paper Table {sweep.paper}" if sweep.paper else ""),
        f"{total} runs, {unfinished} failed/crashed/timed out",
        f"{passed}/{total} runs pass ({passed / total:.0%}; 95 % CI {low:.0%}–{high:.0%})"
        if total
        else "no runs",
    ]
    if "verdicts_agree" in sweep.table:
        known = sweep.table["verdicts_agree"].dropna()
        klass = "pass" if known.all() else "fail"
        lines.append(
            f'<span class="{klass}">verdicts agree with the paper in {int(known.sum())} of {len(known)} cells</span>'
        )
    elif not sweep.waypoints and len(sweep.table):
        lines.append(f"{int((sweep.table['verdict'] == 'PASS').sum())} of {len(sweep.table)} cells pass")
    return '<div class="card">' + "<br>".join(lines) + "</div>"


def _manifest_html(sweep: Sweep) -> str:
    if not sweep.manifest:
        return f'<p class="note">{_e(sweep.folder)}: no manifest.json</p>'
    rows, keys = [], []

    def add(key: str, value: object) -> None:
        if isinstance(value, dict):
            for k, v in value.items():
                add(f"{key}.{k}" if key else k, v)
        else:
            keys.append(key)
            rows.append(f'<tr><th class="l">{_e(key)}</th><td class="l">{_e(value)}</td></tr>')

    add("", {k: v for k, v in sweep.manifest.items() if k != "config"})
    recorded = " ".join(keys)  # dotted key names, e.g. machine.load_1min
    missing = [w for w, key in (("git commit", "git"), ("machine load", "load")) if key not in recorded]
    note = f'<p class="muted">Not recorded in this manifest: {", ".join(missing)}.</p>' if missing else ""
    config = json.dumps(sweep.manifest.get("config", {}), indent=1)
    return (
        f'{note}<div class="wrap"><table>{"".join(rows)}</table></div>'
        f"<details><summary>scenario as run</summary><pre>{_e(config)}</pre></details>"
    )


def _compare_html(a: Sweep, b: Sweep, seed: int) -> str:
    from ..analysis.compare import compare, metric_text

    try:
        result = compare(a.folder, b.folder, seed=seed)
    except SeaterBenchError as exc:
        return f'<p class="note">No comparison: {_e(exc)}</p>'
    rows = [
        "<tr><th>ΔT (s)</th><th>N</th><th>matched</th><th>pass rate A → B</th><th>verdict A → B</th>"
        "<th>runs changed</th></tr>"
    ]
    for r in result.cells.itertuples():
        klass = "agree" if r.verdicts_agree else "differ"
        rows.append(
            f"<tr><td>{r.dt_s:g}</td><td>{r.horizon}</td><td>{r.matched}</td>"
            f'<td>{r.pass_rate_a:.0%} → {r.pass_rate_b:.0%}</td><td class="{klass}">{r.verdict_a} → {r.verdict_b}</td>'
            f"<td>{r.runs_changed}</td></tr>"
        )
    metrics = result.metrics
    names = list(dict.fromkeys(metrics["metric"]))
    head = (
        "<tr><th>ΔT (s)</th><th>N</th>"
        + "".join(
            f"<th>{_e(n)}{' (timing)' if n in set(metrics.loc[metrics['timing'], 'metric']) else ''}</th>"
            for n in names
        )
        + "</tr>"
    )
    body = []
    for (dt, horizon), cell in metrics.groupby(["dt_s", "horizon"], sort=True):
        by_name = {r["metric"]: r for _, r in cell.iterrows()}
        tds = []
        for n in names:
            r = by_name.get(n)
            if r is None:
                tds.append('<td class="na">—</td>')
            else:
                klass = {"better": "sig in", "worse": "sig out", "changed": "sig"}.get(r["change"], "na")
                tds.append(f'<td class="{klass}">{_e(metric_text(r))}</td>')
        body.append(f"<tr><td>{dt:g}</td><td>{horizon}</td>{''.join(tds)}</tr>")
    changed = ""
    if len(result.changed):
        lines = "".join(
            f"<tr><td>{r.dt_s:g}</td><td>{r.horizon}</td><td>{r.target_index}</td><td>{r.seed}</td>"
            f'<td class="l">{_e(r.change)}</td></tr>'
            for r in result.changed.itertuples()
        )
        changed = (
            '<h3>Runs that changed verdict</h3><div class="wrap"><table><tr><th>ΔT (s)</th><th>N</th>'
            f'<th>target</th><th>seed</th><th class="l">A → B</th></tr>{lines}</table></div>'
        )
    per_metric = (
        f'<div class="wrap"><table>{head}{"".join(body)}</table></div>'
        if len(metrics)
        else f'<p class="note">{_e(result.unfinished_note or "no metric compared: no finite value")}.</p>'
    )
    return (
        f"<p>A = <b>{_e(result.label_a)}</b>, B = <b>{_e(result.label_b)}</b>. {_e(result.summary())}.</p>"
        f'<div class="wrap"><table>{"".join(rows)}</table></div>'
        "<h3>B − A per metric: mean difference over matched runs [95 % paired bootstrap CI]</h3>"
        '<p class="legend muted">Bold: the interval excludes 0 (a change beyond resampling noise), '
        '<span class="in">B better</span><span class="out">B worse</span>; grey: inside the noise.</p>'
        f"{per_metric}{changed}"
    )


def _slug(text: str) -> str:
    return re.sub(r"[^a-z0-9]+", "-", text.lower()).strip("-") or "sweep"


def _pairs(folders: list[Path], compare_pairs: FolderPairs | None) -> list[tuple[int, int]]:
    """Indices (A, B) of the folders to compare: the given pairs, or both of exactly two folders."""
    if compare_pairs is None:
        return [(0, 1)] if len(folders) == 2 else []
    resolved = [f.resolve() for f in folders]
    pairs = []
    for a, b in compare_pairs:
        try:
            pairs.append((resolved.index(Path(a).resolve()), resolved.index(Path(b).resolve())))
        except ValueError:
            raise SeaterBenchError(
                f"--compare {a}:{b}: both folders must be among the report's results folders"
            ) from None
    return pairs


def build_report(
    results_folders: Sequence[str | Path],
    compare_seed: int = 0,
    compare_pairs: FolderPairs | None = None,
    after_figures: dict[int, str] | None = None,
) -> str:
    """The page as HTML text; see the module docstring. compare_pairs: (folder A, folder B) pairs
    to compare, each among results_folders; default: the two folders when there are exactly two.
    after_figures: HTML to add after the figures of the i-th folder's sweep (report
    --target-profile: the predicted verdicts beside a margin heatmap)."""
    from .. import __version__

    folders = [Path(f) for f in results_folders]
    if not folders:
        raise SeaterBenchError("report: give at least one results folder")
    folder_pairs = _pairs(folders, compare_pairs)
    # A study folder with a controller axis is a sweep per controller; a folder's pairs and
    # after_figures go to its first.
    loaded = [load_sweeps(f) for f in folders]
    sweeps = [sweep for group in loaded for sweep in group]
    first = list(itertools.accumulate([0, *map(len, loaded[:-1])]))
    pairs = [(first[a], first[b]) for a, b in folder_pairs]
    after_figures = {first[i]: html for i, html in (after_figures or {}).items()}
    ids = _Ids()
    anchors = [f"sweep-{i}-{_slug(s.name)}" for i, s in enumerate(sweeps)]
    now = datetime.datetime.now(datetime.UTC).strftime("%Y-%m-%d %H:%M UTC")
    nav = ['<a href="#summary">Summary</a>', '<a href="#findings">Findings</a>']
    nav += [f'<a href="#{a}">{_e(s.name)}</a>' for a, s in zip(anchors, sweeps)]
    nav += ['<a href="#failed">Failed runs</a>'] + (['<a href="#compare">Comparison</a>'] if pairs else [])
    nav.append('<a href="#manifest">Manifest</a>')
    out = [
        '<!DOCTYPE html><html lang="en"><head><meta charset="utf-8">',
        '<meta name="viewport" content="width=device-width, initial-scale=1">',
        '<link rel="icon" href="data:,">',  # no favicon request: nothing leaves the page
        f"<title>seater-bench report: {_e(', '.join(s.name for s in sweeps))}</title><style>{CSS}</style></head><body><main>",
        f'<h1>seater-bench report</h1><p class="muted">{len(sweeps)} sweep(s): '
        f"{_e(', '.join(str(f) for f in folders))}. Generated {now} by seater-bench {__version__}. "
        "Our numbers are means over a cell's runs that finished ok, with a 95 % Student's t interval of "
        f"the mean; pass rates have a 95 % Wilson interval; a cell passes when at least {CELL_PASS_RATE:.0%} "
        "of its runs pass. The paper's verdicts are derived from its own numbers under its stated thresholds.</p>",
        f"<nav>{''.join(nav)}</nav>",
        '<h2 id="summary">Summary</h2><div class="cards">',
        *[_summary_card(s, a) for s, a in zip(sweeps, anchors)],
        "</div>",
        '<h2 id="findings">Findings</h2>',
    ]
    table2 = table2_finding(sweeps)
    out.append(f"<h3>Table 2</h3>{table2}" if table2 else "")
    for sweep in sweeps:
        if sweep.paper == 2:
            continue
        differing = differing_cells(sweep)
        if differing:
            out.append(
                f"<p><b>{_e(sweep.name)}</b>: {len(differing)} cell(s) differ from the paper:</p><ul>"
                + "".join(f"<li>{_e(t)}</li>" for t in differing)
                + "</ul>"
            )
        elif "verdicts_agree" in sweep.table:
            out.append(f"<p><b>{_e(sweep.name)}</b>: every verdict agrees with the paper.</p>")
    for sweep in sweeps:
        finding = world_finding(sweep)
        if finding:
            out.append(f"<p><b>{_e(sweep.name)}</b>: {_e(finding)}</p>")
    if not table2 and not any("verdicts_agree" in s.table for s in sweeps):
        out.append('<p class="muted">No sweep here is compared with a paper table of verdicts.</p>')
    for sweep, anchor in zip(sweeps, anchors):
        title = f"{sweep.name}" + (f" — paper Table {sweep.paper}" if sweep.paper else "")
        description = sweep.manifest.get("config", {}).get("description", "")
        out.append(f'<h2 id="{anchor}">{_e(title)}</h2><p class="muted">{_e(description)}</p>')
        out.append(_trial_table_html(sweep.table) if sweep.waypoints else _cell_table_html(sweep.table))
        rule = goal_rule_of_config(sweep.manifest.get("config"))
        out.append(f'<p class="muted">{_e(rule[0].upper() + rule[1:])}.</p>')
        out += [f'<p class="note">{_e(n)}</p>' for n in sweep.notes]
        big = [f for f in sweep.figures if not f.thumbnail]
        thumbs = [f for f in sweep.figures if f.thumbnail]
        out += [_figure(f, ids) for f in big]
        out.append((after_figures or {}).get(anchors.index(anchor), ""))
        if thumbs:
            out.append('<h3>Paths per cell (click a plot to open it full size)</h3><div class="thumbs">')
            out += [_figure(f, ids) for f in thumbs]
            out.append("</div>")
        if sweep.world_table is not None:
            out.append(_worlds_html(sweep, ids))
        out.append(moving_html(sweep.folder))  # moving obstacles: the run's GIF, if the folder has one
        out.append(recommend_section(sweep.folder))
    out.append('<h2 id="failed">Failed, crashed and timed-out runs</h2>')
    out += [f"<h3>{_e(s.name)}</h3>{_failed_html(s)}" for s in sweeps]
    for number, (a, b) in enumerate(pairs):
        anchor = ' id="compare"' if number == 0 else ""
        out.append(f"<h2{anchor}>Comparison: {_e(sweeps[b].name)} against {_e(sweeps[a].name)}</h2>")
        out.append(_compare_html(sweeps[a], sweeps[b], compare_seed))
    out.append(controllers_section(folders, compare_seed))  # several controllers: their leaderboard
    out.append('<h2 id="manifest">Manifest</h2>')
    out += [
        f'<h3>{_e(s.name)} <span class="muted">({_e(s.folder)})</span></h3>{_manifest_html(s)}'
        for s in sweeps
    ]
    out.append("</main></body></html>")
    return "\n".join(out)


def write_report(
    results_folders: Sequence[str | Path],
    output: str | Path,
    compare_seed: int = 0,
    compare_pairs: FolderPairs | None = None,
    after_figures: dict[int, str] | None = None,
) -> tuple[Path, int]:
    """Write the page to `output` (atomically); returns its path and size in bytes."""
    from ..files import atomic_write

    text = build_report(results_folders, compare_seed, compare_pairs, after_figures).encode()
    output = Path(output)
    try:
        output.parent.mkdir(parents=True, exist_ok=True)
        atomic_write(output, lambda f: f.write(text))
        output.chmod(0o644)  # a page to share (CI artifact, web server), not a private temp file
    except OSError as exc:
        raise SeaterBenchError(f"{output}: cannot write the report: {exc.strerror}") from None
    return output, len(text)
