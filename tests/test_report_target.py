"""`report --target-profile`: the predicted verdicts beside a margin folder's heatmap, and a bad
profile file as one line and exit 2; `margin` writes the profile it was measured on."""

import json

import pandas as pd
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from typer.testing import CliRunner

from seater_bench.analysis.calibrate import PROFILE_SCHEMA, PROFILE_VERSION, hypothetical_profile
from seater_bench.cli import app
from tests.helpers import MINIMAL_YAML

runner = CliRunner()
MARGINS = (
    "dt_s,horizon,runs,margin,failed_at,probes,label,deterministic\n"
    "0.5,10,1,22.6,24.2,8,22.6x,False\n0.5,5,1,0.0,1.0,1,<1x,False\n"
)
FAST = "controller: {solver: sqp_gn, qp_solver: daqp, sqp_max_iter: 1}\n"


def profile(paper: float = 8e-3, fast: float = 3e-5) -> dict:
    workloads = {
        name: {"cpu_median_s": value, "cpu_min_s": value * 0.9}
        for name, value in (("paper", paper), ("fast", fast))
    }
    return {"schema": PROFILE_SCHEMA, "version": PROFILE_VERSION, "label": "here", "workloads": workloads}


@pytest.fixture(scope="module")
def margin_folder(tmp_path_factory):
    """A small real sweep (the fast controller, one cell) with a margin.csv and profile.json."""
    root = tmp_path_factory.mktemp("target")
    config = root / "tiny.yaml"
    config.write_text(MINIMAL_YAML + FAST)
    folder = root / "out"
    result = runner.invoke(app, ["sweep", str(config), "--out", str(folder), "--workers", "1"])
    assert result.exit_code == 0, result.output
    (folder / "margin.csv").write_text(MARGINS)
    (folder / "profile.json").write_text(json.dumps(profile()))
    return folder


@pytest.mark.slow
def test_report_shows_the_predicted_verdict_for_the_target(margin_folder, tmp_path):
    target = tmp_path / "slow.json"
    target.write_text(json.dumps(hypothetical_profile(profile(), 30.0, "slowbox")))
    out = tmp_path / "r.html"
    args = [
        "report",
        str(margin_folder),
        "-o",
        str(out),
        "--target-profile",
        str(target),
        "--workload",
        "fast",
    ]
    result = runner.invoke(app, args)
    assert result.exit_code == 0, result.output
    page = out.read_text()
    assert "Predicted on slowbox (hypothetical)" in page
    # 22.6x margin, a target 30x slower: fails; the <1x cell fails anyway
    assert page.count('class="fail">fails<') == 2 and "30x as long" in page
    # the workload follows the folder's controller (sqp_gn: the fast workload) when not given
    result = runner.invoke(app, args[:-2])
    assert result.exit_code == 0, result.output


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(st.text(max_size=40) | st.sampled_from(["{}", "[]", json.dumps(profile() | {"version": 0})]))
def test_report_with_a_bad_target_profile_is_one_line_and_exit_2(tmp_path, content):
    bad = tmp_path / "bad.json"
    bad.write_text(content)
    result = runner.invoke(app, ["report", str(tmp_path), "--target-profile", str(bad)])
    assert result.exit_code == 2
    lines = [line for line in result.output.splitlines() if line.strip()]
    assert len(lines) == 1 and "bad.json" in result.output and "Traceback" not in result.output


def test_report_target_profile_needs_a_margin_folder(tmp_path):
    good = tmp_path / "good.json"
    good.write_text(json.dumps(profile()))
    result = runner.invoke(app, ["report", str(tmp_path), "--target-profile", str(good)])
    assert result.exit_code == 2 and "margin.csv" in result.output


def test_margin_writes_the_profile_it_was_measured_on(tmp_path, monkeypatch):
    import seater_bench.analysis.calibrate as calibrate

    monkeypatch.setattr(calibrate, "calibrate", lambda: profile())
    config = tmp_path / "c.yaml"
    config.write_text(MINIMAL_YAML + FAST)
    out = tmp_path / "m"
    result = runner.invoke(app, ["margin", str(config), "--out", str(out), "--workers", "1"])
    assert result.exit_code == 0, result.output
    assert json.loads((out / "profile.json").read_text())["workloads"] == profile()["workloads"]
    assert set(pd.read_csv(out / "margin.csv")["workload"]) == {"fast"}  # the controller's: jit RTI
    # A table on another computer predicts with that workload, whatever the folder's manifest says.
    (out / "manifest.json").unlink(missing_ok=True)
    target = tmp_path / "slow.json"
    target.write_text(json.dumps(hypothetical_profile(profile(), 30.0, "slowbox")))
    result = runner.invoke(app, ["table", str(out), "--target-profile", str(target)])
    assert result.exit_code == 0, result.output
    assert "this machine's fast workload time" in " ".join(result.output.split())
