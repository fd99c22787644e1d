"""calibrate (analysis/calibrate.py, cli/calibrate.py): the profile's checks, the monotone
prediction, a quick calibrate run, and `table --target-profile` on a margin CSV."""

import json
import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from typer.testing import CliRunner

from seater_bench.analysis.calibrate import (
    PROFILE_SCHEMA,
    PROFILE_VERSION,
    WORKLOADS,
    calibrate,
    hypothetical_profile,
    parse_profile,
    predict,
    profile_json,
    slowdown_of,
)
from seater_bench.cli import app
from seater_bench.errors import SeaterBenchError


def profile(paper=1e-2, fast=4e-5, **extra):
    workloads = {
        "paper": {"cpu_median_s": paper, "cpu_min_s": paper * 0.9},
        "fast": {"cpu_median_s": fast, "cpu_min_s": fast * 0.9},
    }
    return {"schema": PROFILE_SCHEMA, "version": PROFILE_VERSION, "workloads": workloads, **extra}


json_values = st.recursive(
    st.none() | st.booleans() | st.integers() | st.floats(allow_nan=False) | st.text(max_size=8),
    lambda inner: st.lists(inner, max_size=3) | st.dictionaries(st.text(max_size=12), inner, max_size=4),
    max_leaves=12,
)
numbers = (
    st.none() | st.booleans() | st.text(max_size=4) | st.floats() | st.integers(-3, 3) | st.just(10**400)
)


@settings(max_examples=200, deadline=None)
@given(
    st.one_of(
        json_values.map(json.dumps),  # any JSON at all
        st.text(max_size=30),  # any text, mostly not JSON
        st.builds(  # a profile with any values where the times go
            lambda w, k, v, version: json.dumps(
                profile(**{"version": version})
                | {"workloads": {**profile()["workloads"], w: {**profile()["workloads"][w], k: v}}}
            ),
            st.sampled_from(WORKLOADS),
            st.sampled_from(["cpu_median_s", "cpu_min_s"]),
            numbers,
            st.sampled_from([PROFILE_VERSION, PROFILE_VERSION + 1, "1", True, None]),
        ),
    )
)
def test_any_profile_text_is_accepted_with_positive_times_or_one_line_naming_the_file(text):
    try:
        checked = parse_profile(text, "target.json")
    except SeaterBenchError as exc:
        message = str(exc)
        assert message.startswith("target.json: ") and "\n" not in message
        return
    for name in WORKLOADS:  # accepted: every time is a positive finite number
        for key in ("cpu_median_s", "cpu_min_s"):
            value = checked["workloads"][name][key]
            assert math.isfinite(value) and value > 0 and not isinstance(value, bool)
    assert checked["schema"] == PROFILE_SCHEMA and checked["version"] == PROFILE_VERSION


@pytest.mark.parametrize(
    "text, field",
    [
        ("not json", "(file)"),
        ("[1]", "(file)"),
        (json.dumps(profile() | {"schema": "other"}), "schema"),
        (json.dumps(profile() | {"version": 2}), "version"),
        (json.dumps(profile(paper=0.0)), "workloads.paper.cpu_median_s"),
        (json.dumps(profile(fast=-1.0)), "workloads.fast.cpu_median_s"),
        (json.dumps({k: v for k, v in profile().items() if k != "workloads"}), "workloads"),
    ],
)
def test_bad_profile_names_the_field(text, field):
    with pytest.raises(SeaterBenchError, match=f"^x.json: {field.replace('(', '[(]').replace(')', '[)]')}"):
        parse_profile(text, "x.json")


@settings(max_examples=300, deadline=None)
@given(
    margin=st.sampled_from([0.0]) | st.floats(1.0, 64.0),
    step=st.floats(1.001, 2.0) | st.just(math.inf),
    slow=st.floats(0.05, 200.0),
    slower=st.floats(1.0, 10.0),
    tolerance=st.floats(0.0, 0.5),
)
def test_a_slower_target_never_turns_a_verdict_better(margin, step, slow, slower, tolerance):
    rank = {"works": 0, "marginal": 1, "fails": 2}
    failed_at = 1.0 if margin == 0.0 else margin * step
    first = predict(margin, failed_at, slow, tolerance)
    second = predict(margin, failed_at, slow * slower, tolerance)
    assert rank[second] >= rank[first]
    if margin > 0 and slow * (1 + tolerance) <= margin:
        assert first == "works"
    if margin > 0 and slow >= failed_at:
        assert first == "fails"


def test_slowdown_is_the_ratio_of_the_matching_workload():
    reference = profile(paper=0.01, fast=4e-5)
    target = hypothetical_profile(reference, 3.0, "three")
    assert target["kind"] == "hypothetical"
    for name in WORKLOADS:
        assert slowdown_of(target, reference, name) == pytest.approx(3.0)
    assert slowdown_of(profile(paper=0.05, fast=4e-5), reference, "paper") == pytest.approx(5.0)
    assert slowdown_of(profile(paper=0.05, fast=4e-5), reference, "fast") == pytest.approx(1.0)


def test_a_quick_calibrate_writes_a_profile_that_parses(tmp_path):
    measured = calibrate(repeats=2, label="test")
    checked = parse_profile(profile_json(measured), "measured")
    assert checked["kind"] == "measured" and checked["label"] == "test"
    for name in WORKLOADS:
        workload = checked["workloads"][name]
        assert workload["cpu_min_s"] <= workload["cpu_median_s"]
    # IPOPT on the paper's cell is the slower workload by far (ms against tens of us)
    assert checked["workloads"]["paper"]["cpu_median_s"] > 10 * checked["workloads"]["fast"]["cpu_median_s"]
    assert checked["elapsed_s"] < 60

    out = tmp_path / "p.json"
    result = CliRunner().invoke(app, ["calibrate", "--out", str(out), "--repeats", "1"])
    assert result.exit_code == 0, result.output
    assert str(out) in result.output and len(result.output.strip().splitlines()) == 1
    parse_profile(out.read_text(), str(out))


MARGINS = (
    "dt_s,horizon,runs,margin,failed_at,probes,label,deterministic\n"
    "0.1,5,15,22.6,24.2,8,22.6x,False\n0.1,20,15,11.1,11.8,8,11.1x,False\n"
    "0.01,5,15,0.0,1.0,1,<1x,False\n0.5,5,15,64.0,inf,2,>=64x,False\n"
)


def test_table_with_a_target_profile_predicts_each_cell(tmp_path):
    (tmp_path / "margin.csv").write_text(MARGINS)
    reference = profile()
    (tmp_path / "profile.json").write_text(json.dumps(reference))  # measured beside the margins
    target = tmp_path / "slow.json"
    target.write_text(json.dumps(hypothetical_profile(reference, 11.5, "slowbox")))
    args = ["table", str(tmp_path), "--target-profile", str(target), "--workload", "paper"]
    result = CliRunner().invoke(app, args)
    assert result.exit_code == 0, result.output
    verdicts = {
        line.split("|")[1].strip() + "/" + line.split("|")[2].strip(): line.split("|")[4].strip()
        for line in result.output.splitlines()
        if line.startswith("| 0")
    }
    assert verdicts == {"0.1/5": "works", "0.1/20": "marginal", "0.01/5": "fails", "0.5/5": "works"}
    assert "predicted on slowbox (hypothetical)" in result.output


@pytest.mark.parametrize(
    "content, workload, expected",
    [
        ("{", "paper", "slow.json: (file)"),
        (json.dumps(profile() | {"version": 0}), "paper", "slow.json: version"),
        (json.dumps(profile()), None, "--workload"),
        (json.dumps(profile()), "medium", "--workload"),
    ],
)
def test_table_with_a_bad_target_profile_is_one_line_and_exit_2(tmp_path, content, workload, expected):
    (tmp_path / "margin.csv").write_text(MARGINS)
    (tmp_path / "profile.json").write_text(json.dumps(profile()))
    (tmp_path / "slow.json").write_text(content)
    args = ["table", str(tmp_path), "--target-profile", str(tmp_path / "slow.json")]
    result = CliRunner().invoke(app, args + ([] if workload is None else ["--workload", workload]))
    assert result.exit_code == 2
    lines = [line for line in result.output.splitlines() if line.strip()]
    assert expected in result.output and len(lines) == 1 and "Traceback" not in result.output


def test_a_prediction_widens_by_the_tolerance_each_margin_was_bisected_with():
    from seater_bench.analysis.calibrate import predicted_rows

    # s_t 19: one 10 % step below 22.6 (works), not one 25 % step (marginal).
    rows = [
        {"margin": "22.6", "failed_at": "24.2"},
        {"margin": "22.6", "failed_at": "28.3", "tolerance": "0.25"},
    ]
    assert [r["predicted"] for r in predicted_rows(rows, 19.0)] == ["works", "marginal"]
    assert [r["predicted"] for r in predicted_rows(rows, 19.0, tolerance=0.1)] == ["works", "works"]


@pytest.mark.parametrize(
    "margins, extra, expected",
    [
        ("dt_s,horizon\n0.1,5\n", [], "margin.csv: column margin"),
        (
            MARGINS.replace("deterministic\n", "deterministic,tolerance\n").replace("False\n", "False,2\n"),
            [],
            "margin.csv:2: tolerance",
        ),
        ("", [], "margin.csv: column dt_s"),
        (MARGINS.replace("22.6,24.2", "lots,24.2"), [], "margin.csv:2: margin"),
        (
            MARGINS.replace("22.6,24.2", "nan,24.2"),
            [],
            "margin.csv:2: margin: expected a slowdown >= 1, or 0 (failed at 1), got nan",
        ),
        (MARGINS.replace("22.6,24.2", "0.5,24.2"), [], "margin.csv:2: margin: expected a slowdown >= 1"),
        (
            MARGINS.replace("11.1,11.8", "11.1,nan"),
            [],
            "margin.csv:3: failed_at: expected a slowdown above the margin (11.1), or inf (never failed), "
            "got nan",
        ),
        (MARGINS.replace("11.1,11.8", "11.1,5"), [], "margin.csv:3: failed_at: expected a slowdown above"),
        (MARGINS, ["--format", "csv"], "--format"),
    ],
)
def test_table_with_a_bad_margin_table_is_one_line_and_exit_2(tmp_path, margins, extra, expected):
    (tmp_path / "margin.csv").write_text(margins)
    (tmp_path / "profile.json").write_text(json.dumps(profile()))
    args = ["table", str(tmp_path), "--target-profile", str(tmp_path / "profile.json"), "--workload", "fast"]
    result = CliRunner().invoke(app, args + extra)
    assert result.exit_code == 2
    lines = [line for line in result.output.splitlines() if line.strip()]
    assert expected in result.output and len(lines) == 1 and "Traceback" not in result.output


@settings(max_examples=60, deadline=None, derandomize=True)
@given(
    cells=st.lists(
        st.lists(
            st.one_of(st.floats(allow_nan=True), st.text(max_size=4), st.just("")), min_size=0, max_size=10
        ),
        max_size=4,
    ),
    header=st.sampled_from([MARGINS.splitlines()[0], MARGINS.splitlines()[0] + ",tolerance", "dt_s,margin"]),
)
def test_any_margin_table_predicts_or_fails_in_one_line(tmp_path_factory, cells, header):
    folder = tmp_path_factory.mktemp("margins")
    body = "\n".join(",".join(str(c).replace(",", ";").replace("\n", " ") for c in row) for row in cells)
    (folder / "margin.csv").write_text(header + "\n" + body + "\n")
    (folder / "profile.json").write_text(json.dumps(profile()))
    args = ["table", str(folder), "--target-profile", str(folder / "profile.json"), "--workload", "fast"]
    result = CliRunner().invoke(app, args)
    assert result.exit_code in (0, 2), result.output
    assert "Traceback" not in result.output
    if result.exit_code == 2:
        lines = [line for line in result.output.splitlines() if line.strip()]
        assert len(lines) == 1 and "margin.csv" in result.output, result.output
