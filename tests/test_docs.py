"""The README and docs/: every relative link resolves, the README stays a short front door.

No CasADi here: these read files only, in well under a second.
"""

import re
import sys
import unicodedata
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
README = ROOT / "README.md"
PAGES = [README, *sorted((ROOT / "docs").glob("*.md")), *sorted((ROOT / "results").glob("*.md"))]

# Linked before they exist: generated from the schema by their own change. Each entry must go as
# soon as its file is committed (test_pending_links_are_still_pending fails then).
PENDING: set[str] = set()

LINK = re.compile(r"!?\[(?:[^\[\]]|\[[^\]]*\])*\]\(([^()\s]+)(?:\s+\"[^\"]*\")?\)")
FENCE = re.compile(r"^(```|~~~).*?^\1", re.MULTILINE | re.DOTALL)
HEADING = re.compile(r"^#{1,6}\s+(.+?)\s*#*\s*$", re.MULTILINE)


def prose(text: str) -> str:
    """The text without fenced code blocks (a link there is an example, not a link)."""
    return FENCE.sub("", text)


def links(page: Path) -> list[str]:
    return LINK.findall(prose(page.read_text(encoding="utf-8")))


def slug(heading: str) -> str:
    """GitHub's anchor for a heading: lower case, punctuation dropped, spaces to hyphens."""
    text = re.sub(r"\[([^\]]*)\]\([^)]*\)", r"\1", heading)  # a link in a heading keeps its text
    text = text.lower().replace("`", "")
    kept = "".join(c for c in text if c in " -_" or unicodedata.category(c)[0] in "LN")
    return kept.replace(" ", "-")


def anchors(page: Path) -> set[str]:
    seen: dict[str, int] = {}
    result = set()
    for heading in HEADING.findall(prose(page.read_text(encoding="utf-8"))):
        base = slug(heading)
        count = seen.get(base, 0)
        seen[base] = count + 1
        result.add(base if count == 0 else f"{base}-{count}")
    return result


def broken_links(page: Path) -> list[str]:
    problems = []
    for target in links(page):
        if re.match(r"^[a-z][a-z0-9+.-]*:", target):  # https:, mailto: ... not checked here
            continue
        path_part, _, fragment = target.partition("#")
        resolved = (page.parent / path_part).resolve() if path_part else page
        relative = resolved.relative_to(ROOT).as_posix() if resolved.is_relative_to(ROOT) else str(resolved)
        if relative in PENDING:
            continue
        if not resolved.exists():
            problems.append(f"{page.relative_to(ROOT)}: {target} -> {relative} does not exist")
        elif fragment and resolved.suffix == ".md" and fragment not in anchors(resolved):
            problems.append(f"{page.relative_to(ROOT)}: {target}: no heading #{fragment} in {relative}")
    return problems


def test_slug_follows_github():
    assert slug("Table 2 at dt 0.5, N 20 and 25") == "table-2-at-dt-05-n-20-and-25"
    assert (
        slug('"Total Time Iteration" is ambiguous in the paper')
        == "total-time-iteration-is-ambiguous-in-the-paper"
    )
    assert slug("`make bench`") == "make-bench"
    assert slug("The controller (paper eq. 4–8)") == "the-controller-paper-eq-48"


def test_link_checker_catches_a_broken_link(tmp_path, monkeypatch):
    monkeypatch.setattr(sys.modules[__name__], "ROOT", tmp_path)
    (tmp_path / "there.md").write_text("# A heading\n")
    page = tmp_path / "page.md"
    page.write_text(
        "[ok](there.md) [ok](there.md#a-heading) [gone](missing.md) [bad anchor](there.md#nope)\n"
        "```\n[in code](ignored.md)\n```\n[web](https://example.org/x)\n"
    )
    assert broken_links(page) == [
        "page.md: missing.md -> missing.md does not exist",
        "page.md: there.md#nope: no heading #nope in there.md",
    ]


@pytest.mark.parametrize("page", PAGES, ids=lambda p: p.relative_to(ROOT).as_posix())
def test_relative_links_resolve(page):
    assert broken_links(page) == []


def test_every_docs_page_is_linked_from_the_readme():
    linked = {(README.parent / t.partition("#")[0]).resolve() for t in links(README)}
    unlinked = [p.name for p in sorted((ROOT / "docs").glob("*.md")) if p.resolve() not in linked]
    assert unlinked == [], f"docs pages the README does not link: {unlinked}"


def test_pending_links_are_still_pending():
    done = sorted(name for name in PENDING if (ROOT / name).exists())
    assert done == [], f"{done} exist now: remove them from PENDING so their links are checked"


def test_readme_is_a_short_front_door():
    text = README.read_text(encoding="utf-8")
    assert len(text.encode("utf-8")) < 15_000
    code = "".join(m.group(0) for m in FENCE.finditer(text))  # shown as commands, not prose
    for command in ("make reproduce-tables", "make test"):
        assert re.search(rf"^{re.escape(command)}(\s|$)", code, re.MULTILINE), f"README shows no `{command}`"


def test_every_registered_metric_has_its_formula_in_docs():
    from seater_bench.scenario.metric_registry import METRICS

    table = "\n".join(
        line for line in (ROOT / "docs" / "metrics.md").read_text().splitlines() if line.startswith("| `")
    )
    missing = [m.name for m in METRICS if f"`{m.name}`" not in table]
    assert missing == [], f"metrics without a row in docs/metrics.md: {missing}"


def test_scenario_reference_is_generated_from_the_schema():
    from seater_bench.scenario.reference import scenario_reference

    committed = (ROOT / "docs" / "scenario-reference.md").read_text()
    assert committed == scenario_reference(), "docs/scenario-reference.md is stale: run `make docs`"
    assert "`horizon` | integer (>= 1, <= 500)" in committed and "Sampling time ΔT [s]." in committed


# Where the why belongs in the text itself, not in a pointer to an issue: an issue number means
# nothing to a reader of the code or the docs (results/*.md are dated records and may cite one).
ISSUE_REFERENCE = re.compile(r"\bissues?[\s#]*\d+|\bissue-\d+|\(#\d+\)|\bGH-\d+", re.IGNORECASE)
WITHOUT_ISSUES = ("seater_bench", "docs", "benchmarks", "tests", "configs", "Makefile", "README.md")


def issue_references(text: str) -> list[str]:
    return [match.group(0) for match in ISSUE_REFERENCE.finditer(text)]


def test_no_code_doc_or_config_names_an_issue_number():
    found = {}
    for top in WITHOUT_ISSUES:
        for path in [ROOT / top] if (ROOT / top).is_file() else sorted((ROOT / top).rglob("*")):
            if path.is_file() and "__pycache__" not in path.parts:
                try:
                    text = path.read_text(encoding="utf-8")
                except UnicodeDecodeError:
                    continue  # a picture or another binary
                if hits := issue_references(text):
                    found[path.relative_to(ROOT).as_posix()] = hits
    assert found == {}
    word = "iss" + "ue"  # so that this file names none itself
    pr = "(" + "#12)"
    examples = (f"({word} 23, item 6)", f"{word}s 21", f"# {word}\n# 25", f"{word} #7", f"{word}-24", pr)
    assert all(issue_references(text) for text in examples)
    assert issue_references(f"an {word} of timing, 4 x slower") == []


def test_the_delay_page_gives_the_schema_s_slowdown_bounds():
    from seater_bench.scenario.loop_schema import MAX_SLOWDOWN, SLOWDOWN_LIMIT

    text = (ROOT / "docs" / "delay.md").read_text()
    row = next(line for line in text.splitlines() if line.startswith("| `slowdown` |"))
    assert f"s ∈ [1, {SLOWDOWN_LIMIT:g}]" in row and f"bisects in [1, {MAX_SLOWDOWN:g}]" in row, row
