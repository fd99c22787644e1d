"""Plain-text tables: one Markdown and one LaTeX renderer for every table the tool prints."""

from __future__ import annotations

from collections.abc import Sequence

_LATEX = (
    ("%", r"\%"),
    ("±", r"$\pm$"),
    ("ΔT", r"$\Delta T$"),
    ("—", "--"),
    ("_", r"\_"),
    ("×", r"$\times$"),
    ("†", r"$^\dagger$"),
)


def markdown_table(header: Sequence[str], body: Sequence[Sequence[str]]) -> list[str]:
    """A GitHub-flavoured Markdown table as lines (a '|' inside a cell is escaped)."""

    def line(cells: Sequence[str]) -> str:
        return "| " + " | ".join(str(c).replace("|", r"\|") for c in cells) + " |"

    return [line(header), "|" + "---|" * len(header)] + [line(cells) for cells in body]


def latex_escape(text: str) -> str:
    for plain, latex in _LATEX:
        text = text.replace(plain, latex)
    return text


def latex_table(header: Sequence[str], body: Sequence[Sequence[str]]) -> str:
    """A LaTeX tabular (left-aligned columns, rules above and below) with escaped cells."""
    lines = [r"\begin{tabular}{" + "l" * len(header) + "}", r"\hline"]
    lines.append(" & ".join(latex_escape(h) for h in header) + r" \\ \hline")
    lines += [" & ".join(latex_escape(c) for c in cells) + r" \\" for cells in body]
    lines += [r"\hline", r"\end{tabular}"]
    return "\n".join(lines)
