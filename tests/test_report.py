"""The HTML report and `compare`, on small real sweeps made here (a few seconds of CasADi runs)."""

import base64
import math
import re
import shutil
from pathlib import Path

import pandas as pd
import pytest
from typer.testing import CliRunner

from seater_bench.analysis.compare import compare, to_csv, to_markdown
from seater_bench.cli import app
from seater_bench.errors import SeaterBenchError
from seater_bench.report.html import build_report, write_report
from tests.helpers import MINIMAL_YAML

runner = CliRunner()

# Paper Table 2's cells dt 0.5 / N 5 and 10 (the straight target, two seeds), and N 15 timed out.
TINY = MINIMAL_YAML.replace("horizon: [10]", "horizon: [5, 10]") + (
    "paper_table: 2\nnoise: {control_rel: 0.1, localisation_sigma_m: 0.02, seeds: 2}\n"
)
FAST = "controller: {solver: sqp_gn, qp_solver: daqp, sqp_max_iter: 1}\n"


def _sweep(config: Path, out: Path, *extra: str) -> None:
    result = runner.invoke(app, ["sweep", str(config), "--out", str(out), "--workers", "2", *extra])
    assert result.exit_code == 0, result.output


# Three CLI sweeps and their plots take seconds: the tests that use them are marked slow.
@pytest.fixture(scope="module")
def sweeps(tmp_path_factory):
    """Two results folders of the same 4 tasks: the paper's controller (IPOPT; plus two runs of an
    N 15 cell that time out) and the fast one (one Gauss-Newton SQP step on DAQP)."""
    root = tmp_path_factory.mktemp("report")
    config = root / "tiny.yaml"
    config.write_text(TINY)
    paper = root / "paper"
    _sweep(config, paper)
    # The same folder, one cell more, with a wall-clock limit no run can meet: 2 real timeouts.
    config.write_text(TINY.replace("horizon: [5, 10]", "horizon: [5, 10, 15]"))
    _sweep(config, paper, "--timeout", "0.001")
    fast_config = root / "tiny-fast.yaml"
    fast_config.write_text(TINY.replace("name: tiny", "name: tiny-fast") + FAST)
    fast = root / "fast"
    _sweep(fast_config, fast)
    return paper, fast


def _images(page: str) -> list[bytes]:
    return [base64.b64decode(data) for data in re.findall(r'src="data:image/png;base64,([^"]+)"', page)]


@pytest.mark.slow
def test_report_is_self_contained_with_tables_plots_and_failed_runs(sweeps, tmp_path):
    paper, _ = sweeps
    runs = pd.read_csv(paper / "runs.csv")
    assert sorted(runs["status"]) == ["ok"] * 4 + ["timeout"] * 2
    path, size = write_report([paper], tmp_path / "r.html")
    page = path.read_text()
    assert size == len(page.encode()) and page.startswith("<!DOCTYPE html>")
    # Nothing to fetch: no external URL in any src/href, no script.
    assert not re.search(r'(src|href)="(https?:)?//', page) and "<script" not in page
    images = _images(page)
    # heatmaps + solve times + one path plot per cell (3 cells)
    assert len(images) == 5 and all(png.startswith(b"\x89PNG\r\n\x1a\n") for png in images)
    assert page.count('<figure class="zoom') == 5 and 'href="#fig-3"' in page
    # The table beside the paper: Table 2 at dt 0.5, N 5 and 10 (paper numbers 0.796, 0.781).
    assert "0.796" in page and "0.781" in page and "95 % CI (Wilson)" in page
    assert "verdicts agree with the paper in" in page
    assert "Goal rule: reach within 0.05 m and 0.05 rad before 10 s" in page  # under its table
    # The two timed-out runs with the command that reruns each.
    for seed in (0, 1):
        assert f"--dt 0.5 --horizon 15 --target 0 --seed {seed}" in page
    assert page.count('<td class="fail">timeout</td>') == 2
    assert "seater_bench_version" in page and "casadi_version" in page  # the manifest


@pytest.mark.slow
def test_report_without_trajectories_uses_the_saved_plots(sweeps, tmp_path):
    paper, _ = sweeps
    copy = tmp_path / "committed"
    shutil.copytree(paper, copy, ignore=shutil.ignore_patterns("batches", "runs.parquet"))
    page = build_report([copy])
    assert "batches/ is missing" in page and "no path plot for 3 of 3 cells" in page
    assert len(_images(page)) == 1  # the heatmap, drawn from runs.csv
    result = runner.invoke(app, ["plot", str(paper), "--out", str(copy / "plots")])
    assert result.exit_code == 0, result.output
    page = build_report([copy])
    assert "(from plots/)" in page and len(_images(page)) == 5


@pytest.mark.slow
def test_report_of_two_folders_compares_them(sweeps, tmp_path):
    paper, fast = sweeps
    out = tmp_path / "both.html"
    result = runner.invoke(app, ["report", str(paper), str(fast), "--output", str(out)])
    assert result.exit_code == 0, result.output
    page = out.read_text()
    assert 'id="compare"' in page and "4 matched runs in 2 cells" in page
    assert "unmatched runs: 2 in A, 0 in B" in page  # the timed-out N 15 runs have no partner
    # More folders: only the pairs asked for; a pair must be among the folders.
    copy = tmp_path / "copy"
    shutil.copytree(paper, copy)
    pair = f"{fast}:{paper}"
    result = runner.invoke(
        app, ["report", str(paper), str(fast), str(copy), "-o", str(out), "--compare", pair]
    )
    assert result.exit_code == 0, result.output
    page = out.read_text()
    assert page.count('<h2 id="compare">Comparison: ') == 1 and "unmatched runs: 0 in A, 2 in B" in page
    result = runner.invoke(app, ["report", str(paper), str(copy), "--compare", f"{paper}:{fast}"])
    assert result.exit_code == 2 and "must be among the report's results folders" in result.stderr
    result = runner.invoke(app, ["report", str(paper), "--compare", "nocolon"])
    assert result.exit_code == 2 and "expected A:B" in result.stderr


@pytest.mark.slow
def test_compare_real_folders_and_formats(sweeps):
    paper, fast = sweeps
    result = compare(paper, fast)
    assert list(result.cells["matched"]) == [2, 2] and result.unmatched_a == 2
    a, b = pd.read_csv(paper / "runs.csv"), pd.read_csv(fast / "runs.csv")
    pairs = a.merge(b, on="case_id", suffixes=("_a", "_b"))
    for (_, horizon), cell in pairs.groupby(["dt_s_a", "horizon_a"]):
        metrics = result.metrics
        row = metrics[(metrics["horizon"] == horizon) & (metrics["metric"] == "position_error_m")].iloc[0]
        expected = (cell["position_error_m_b"] - cell["position_error_m_a"]).mean()
        assert math.isclose(row["diff"], expected, rel_tol=1e-12, abs_tol=1e-15)
        assert row["ci_low"] <= row["diff"] <= row["ci_high"]
    assert compare(paper, fast).metrics.equals(result.metrics)  # seeded: the same intervals again
    assert "| ΔT (s) | N | metric |" in to_markdown(result)
    assert pd.read_csv(pd.io.common.StringIO(to_csv(result)))["metric"].nunique() >= 4
    for fmt in ("md", "csv"):
        cli = runner.invoke(app, ["compare", str(paper), str(fast), "--format", fmt])
        assert cli.exit_code == 0 and "position_error_m" in cli.output
    cli = runner.invoke(app, ["compare", str(paper), str(fast)])
    assert cli.exit_code == 0 and "verdicts per cell" in cli.output


def _runs(positions, passed, seeds=(0, 1, 2, 3), status="ok"):
    return pd.DataFrame(
        {
            "run_id": [f"r{s}" for s in seeds],
            "case_id": [f"c{s}" for s in seeds],
            "scenario": "s",
            "dt_s": 0.5,
            "horizon": 10,
            "target_index": 0,
            "seed": list(seeds),
            "status": status,
            "passed": passed,
            "fail_reasons": ["" if p else "position" for p in passed],
            "position_error_m": positions,
        }
    )


def test_compare_by_hand():
    a = _runs([0.1, 0.2, 0.5, 0.6], [True, True, False, False])
    b = _runs([0.2, 0.3, 0.6, 0.1], [True, True, True, True])
    result = compare(a, b, resamples=500)
    row = result.metrics.iloc[0]
    # differences +0.1, +0.1, +0.1, -0.5: mean -0.05; a resample's mean lies in [-0.5, 0.1].
    assert row["diff"] == pytest.approx(-0.05) and -0.5 <= row["ci_low"] <= row["ci_high"] <= 0.1
    cell = result.cells.iloc[0]
    assert (cell["verdict_a"], cell["verdict_b"], cell["runs_changed"]) == ("PASS", "PASS", 2)
    assert list(result.changed["change"]) == ["FAIL (position) -> PASS"] * 2
    # A constant shift has a zero-width interval.
    shifted = compare(a, a.assign(position_error_m=a["position_error_m"] + 0.25)).metrics.iloc[0]
    assert shifted["ci_low"] == pytest.approx(0.25) and shifted["ci_high"] == pytest.approx(0.25)
    assert shifted["significant"]


def test_compare_errors(tmp_path):
    a = _runs([0.1, 0.2, 0.5, 0.6], [True] * 4)
    with pytest.raises(SeaterBenchError, match="no run in common"):
        compare(a, a.assign(case_id=["x0", "x1", "x2", "x3"]))
    with pytest.raises(SeaterBenchError, match="more than once"):
        compare(a.assign(case_id="c0"), a)
    result = runner.invoke(app, ["compare", str(tmp_path), str(tmp_path)])
    assert result.exit_code == 2 and "no results here" in result.stderr


# --- in a real browser: Debian's chromium driven by selenium -----------------------------------

CHROMIUM_FLAGS = (
    "--headless=new",
    "--no-sandbox",  # we run as root in CI
    "--disable-gpu",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--no-first-run",
    "--window-size=1400,1000",
)


def _chromium():
    """(webdriver module, chromium binary, chromedriver) or skip; under CI=true a missing piece fails."""
    import os

    missing = []
    try:
        from selenium import webdriver
    except ImportError:
        webdriver = None
        missing.append("selenium (pip install -e '.[dev]')")
    binary = shutil.which("chromium")
    # Debian's /usr/bin/chromium is a shell wrapper; the driver starts the real binary beside it.
    if binary and Path("/usr/lib/chromium/chromium").exists():
        binary = "/usr/lib/chromium/chromium"
    driver = shutil.which("chromedriver")
    if not binary:
        missing.append("chromium (apt-get install chromium)")
    if not driver:
        missing.append("chromedriver (apt-get install chromium-driver)")
    if missing:
        message = "browser test needs " + ", ".join(missing) + " (make browser-deps)"
        if os.environ.get("CI") == "true":
            pytest.fail(message)
        pytest.skip(message)
    return webdriver, binary, driver


@pytest.fixture
def browser(tmp_path, monkeypatch):
    webdriver, binary, driver_path = _chromium()
    monkeypatch.setenv("SE_OFFLINE", "true")  # selenium must not look for drivers on the network
    from selenium.webdriver.chrome.service import Service

    options = webdriver.ChromeOptions()
    options.binary_location = binary
    for flag in CHROMIUM_FLAGS:
        options.add_argument(flag)
    options.add_argument(f"--user-data-dir={tmp_path / 'profile'}")
    options.set_capability("goog:loggingPrefs", {"browser": "ALL"})
    driver = webdriver.Chrome(options=options, service=Service(executable_path=driver_path))
    driver.set_page_load_timeout(60)
    driver.set_script_timeout(30)
    try:
        yield driver
    finally:
        driver.quit()


@pytest.mark.browser
@pytest.mark.slow
def test_report_renders_in_chromium(sweeps, tmp_path, browser):
    import io

    import matplotlib.pyplot as plt
    from selenium.webdriver.common.by import By

    paper, fast = sweeps
    path, _ = write_report([paper, fast], tmp_path / "report.html")
    browser.get(path.resolve().as_uri())
    assert browser.execute_script("return document.readyState") == "complete"
    images = browser.execute_script(
        "return Array.from(document.images).map(i => [i.complete, i.naturalWidth, i.naturalHeight])"
    )
    # Heatmaps, solve times and a path plot per cell: 3 cells, then 2; then the controllers
    # section's critical-difference diagram (the two sweeps ran the same tasks).
    assert len(images) == 5 + 4 + 1
    assert all(done and width > 0 and height > 0 for done, width, height in images), images
    tables = browser.find_elements(By.TAG_NAME, "table")
    assert len(tables) >= 6 and "Euclidean Position Error (m)" in tables[0].text
    # A thumbnail opens full size (CSS :target), and closes again.
    thumbnail = browser.find_element(By.CSS_SELECTOR, ".thumbs figure.zoom")
    thumbnail.find_element(By.TAG_NAME, "a").click()
    position = "return getComputedStyle(document.getElementById(arguments[0])).position"
    assert browser.execute_script(position, thumbnail.get_attribute("id")) == "fixed"
    thumbnail.find_element(By.CSS_SELECTOR, "a.close").click()
    assert browser.execute_script(position, thumbnail.get_attribute("id")) == "static"
    errors = [entry for entry in browser.get_log("browser") if entry["level"] in ("SEVERE", "ERROR")]
    assert errors == []
    browser.execute_script("window.scrollTo(0, 0)")
    pixels = plt.imread(io.BytesIO(browser.get_screenshot_as_png()))
    assert pixels.shape[0] > 500 and pixels.shape[1] > 1000
    # Not blank: text, tables and plots give many distinct grey levels and a clear spread.
    grey = pixels[..., :3].mean(axis=2)
    assert grey.std() > 0.05 and len(set((grey * 255).astype(int).ravel().tolist())) > 50
