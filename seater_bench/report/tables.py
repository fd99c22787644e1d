"""Per-cell tables in the paper's layout (Tables 1-2), with pass/fail and the paper beside ours.

A cell is one (dt, N). Its numbers are means (and standard deviations) over its runs (targets x
seeds) that finished ok. Its pass rate is the share of all its runs, failed ones included, that
passed; the cell's verdict is PASS when at least half of its runs pass (CELL_PASS_RATE).
"""

from __future__ import annotations

from collections import Counter

import pandas as pd

from .paper import paper_cells

CELL_PASS_RATE = 0.5

# The paper's columns and the run metric we report under each (see README, "Metrics").
PAPER_COLUMNS = {
    "total_time_s": ("Total Time Iteration (s)", "wall_time_s"),
    "max_time_s": ("Max Time Iteration (s)", "solve_time_max_s"),
    "position_error_m": ("Euclidean Position Error (m)", "position_error_m"),
    "rotation_error_rad": ("Rotation Error (rad)", "rotation_error_rad"),
}


def _reason_counts(reasons: pd.Series) -> str:
    counts = Counter(r for text in reasons for r in str(text).split(";") if r)
    return ", ".join(f"{name} {count}/{len(reasons)}" for name, count in counts.most_common())


def cell_table(runs: pd.DataFrame, paper_table: int | None = None) -> pd.DataFrame:
    """One row per (dt_s, horizon): our aggregates, pass rate, verdict; the paper's if given."""
    rows = []
    for (dt, horizon), cell in runs.groupby(["dt_s", "horizon"], sort=True):
        ok = cell[cell["status"] == "ok"]
        passed = ok["passed"].astype(bool)
        row = {"dt_s": dt, "horizon": horizon, "runs": len(cell), "failed_runs": len(cell) - len(ok)}
        for column, (_, metric) in PAPER_COLUMNS.items():
            row[column] = ok[metric].mean()
            row[f"{column}_std"] = ok[metric].std(ddof=0)
        row["sim_time_s"] = ok["sim_time_s"].mean()
        row["solve_time_total_s"] = ok["solve_time_total_s"].mean()
        row["solve_time_max_s_worst"] = ok["solve_time_max_s"].max()
        row["pass_rate"] = passed.sum() / len(cell)
        row["verdict"] = "PASS" if row["pass_rate"] >= CELL_PASS_RATE else "FAIL"
        failures = list(ok.loc[~passed, "fail_reasons"]) + [
            "run_" + s for s in cell.loc[cell["status"] != "ok", "status"]
        ]
        row["failed_thresholds"] = _reason_counts(pd.Series(failures, dtype=str)) if failures else ""
        rows.append(row)
    table = pd.DataFrame(rows)
    if paper_table is None or table.empty:
        return table
    paper = paper_cells(paper_table).rename(
        columns={c: f"paper_{c}" for c in [*PAPER_COLUMNS, "verdict", "fail_reasons"]}
    )
    table = table.merge(paper, on=["dt_s", "horizon"], how="left")
    # None where the paper has no such cell.
    table["verdicts_agree"] = [
        None if pd.isna(theirs) else ours == theirs
        for ours, theirs in zip(table["verdict"], table["paper_verdict"])
    ]
    return table


# --- rendering --------------------------------------------------------------------------------


def _number(value, digits=3) -> str:
    return "—" if pd.isna(value) else f"{value:.{digits}f}"


def _display_rows(table: pd.DataFrame) -> tuple[list[str], list[list[str]]]:
    has_paper = "paper_verdict" in table
    header = ["ΔT (s)", "N"]
    for title, _ in PAPER_COLUMNS.values():
        header.append(title + (" — ours (paper)" if has_paper else ""))
    header += ["pass rate", "verdict" + (" (paper)" if has_paper else ""), "failed thresholds"]
    body = []
    for _, row in table.iterrows():
        cells = [f"{row['dt_s']:g}", str(int(row["horizon"]))]
        for column in PAPER_COLUMNS:
            text = f"{_number(row[column])} ± {_number(row[f'{column}_std'])}"
            if has_paper:
                text += f" ({_number(row[f'paper_{column}'])})"
            cells.append(text)
        cells.append(f"{row['pass_rate']:.0%}")
        verdict = row["verdict"]
        if has_paper and not pd.isna(row["paper_verdict"]):
            verdict += f" ({row['paper_verdict']}{'' if row['verdicts_agree'] else ', differs'})"
        cells.append(verdict)
        cells.append(row["failed_thresholds"] or "—")
        body.append(cells)
    return header, body


def to_markdown(table: pd.DataFrame) -> str:
    header, body = _display_rows(table)
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(cells) + " |" for cells in body]
    if "verdicts_agree" in table:
        known = table["verdicts_agree"].dropna()
        lines.append("")
        lines.append(f"Verdicts agree with the paper in {int(known.sum())} of {len(known)} cells.")
    return "\n".join(lines) + "\n"


def to_latex(table: pd.DataFrame) -> str:
    header, body = _display_rows(table)

    def escape(text: str) -> str:
        for plain, latex in (("%", r"\%"), ("±", r"$\pm$"), ("ΔT", r"$\Delta T$"), ("—", "--"), ("_", r"\_")):
            text = text.replace(plain, latex)
        return text

    lines = [r"\begin{tabular}{" + "l" * len(header) + "}", r"\hline"]
    lines.append(" & ".join(escape(h) for h in header) + r" \\ \hline")
    lines += [" & ".join(escape(c) for c in cells) + r" \\" for cells in body]
    lines += [r"\hline", r"\end{tabular}"]
    return "\n".join(lines) + "\n"


def render(table: pd.DataFrame, fmt: str) -> str:
    """The table as 'md', 'csv' or 'tex' text."""
    if fmt == "md":
        return to_markdown(table)
    if fmt == "tex":
        return to_latex(table)
    if fmt == "csv":
        return table.to_csv(index=False, float_format="%.6g")
    raise ValueError(f"unknown table format {fmt!r}: expected md, csv or tex")
