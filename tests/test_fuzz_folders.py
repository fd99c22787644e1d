"""Damaged, mistyped and huge results folders through check, table, report and compare.

The listed cases first (each failed before its fix), then one Hypothesis property per input
surface: tolerance and baseline files, batches, runs.parquet, runs.csv, manifests. The
property: exit 0 or 2 (1 only for a real regression), at most 3 lines on stderr, no traceback,
within 5 s. Huge files are sparse (truncate), so they cost no disk; their memory is measured in a
subprocess."""

import json
import resource
import shutil
import subprocess
import sys
import time
from pathlib import Path

import pytest
from hypothesis import example, given
from hypothesis import strategies as st
from typer.testing import CliRunner

from seater_bench.cli import app
from seater_bench.runs.store import ResultStore
from tests.helpers import fuzz_settings, one_error_line, tiny_sweep, to_version1

runner = CliRunner()
GB = 2**30
MAX_RSS_MB = 500
PROPERTY = fuzz_settings(15)


@pytest.fixture(scope="module")
def base(tmp_path_factory):
    """A real results folder of 4 runs and its baseline (ci.csv)."""
    root = tmp_path_factory.mktemp("fuzz-folders")
    folder, config = tiny_sweep(root)
    baseline = root / "ci.csv"
    result = runner.invoke(app, ["check", str(folder), "--baseline", str(baseline), "--update-baseline"])
    assert result.exit_code == 0, result.output
    return folder, baseline, config


@pytest.fixture
def copy(base, tmp_path):
    """A fresh copy of the base folder (and its baseline) for one test or example."""
    counter = iter(range(10**6))

    def make() -> tuple[Path, Path]:
        target = tmp_path / f"copy{next(counter)}"
        shutil.copytree(base[0], target / "results")
        shutil.copy(base[1], target / "ci.csv")
        return target / "results", target / "ci.csv"

    return make


def _csv_only(results: Path) -> Path:
    """The folder as committed: runs.csv, the manifest and plots, no batches and no runs.parquet
    (readers then read runs.csv)."""
    shutil.rmtree(results / "batches")
    (results / "runs.parquet").unlink()
    return results


def _batches(results: Path) -> list[Path]:
    """The folder's batch files, in order (each holds one of its 4 runs)."""
    return sorted((results / "batches").glob("*.parquet"))


def _run_of(batch: Path) -> str:
    import pyarrow.parquet as pq

    return pq.read_table(batch, columns=["run_id"]).column("run_id")[0].as_py()


def _invoke(*args: object):
    """The CLI's result and the CPU seconds it took (wall time would count the other processes
    sharing this machine's cores)."""
    started = time.process_time()
    result = runner.invoke(app, [str(a) for a in args])
    return result, time.process_time() - started


def assert_clean(result, elapsed: float, regression_allowed: bool = False) -> None:
    """Exit 0 or 2 (1 only when the gate reports a regression), <= 3 lines on stderr, no
    traceback, within 5 CPU seconds."""
    allowed = (0, 1, 2) if regression_allowed else (0, 2)
    assert result.exit_code in allowed, (result.exit_code, result.output, result.exception)
    assert result.exception is None or isinstance(result.exception, SystemExit), repr(result.exception)
    assert "Traceback" not in result.output
    assert len(result.stderr.strip().splitlines()) <= 3, result.stderr
    if result.exit_code == 1:
        assert "check: FAIL" in result.stdout, result.output
    assert elapsed <= 5, elapsed


# --- class 2: the regression gate --------------------------------------------------------------


def test_a_tolerance_file_that_is_a_list_is_exit_2(copy):
    results, baseline = copy()
    baseline.with_suffix(".tolerances.yaml").write_text("- position_error_m\n- 1\n")
    result, _ = _invoke("check", results, "--baseline", baseline)
    one_error_line(result, "ci.tolerances.yaml", "list", "mapping")


@pytest.mark.parametrize("cut", ["mid_row", "whole_row"])
def test_check_of_a_truncated_runs_csv_is_exit_2_not_regressed(copy, cut):
    results, baseline = copy()
    _csv_only(results)
    text = (results / "runs.csv").read_text()
    text = text[:-30] if cut == "mid_row" else "".join(text.splitlines(keepends=True)[:-1])
    (results / "runs.csv").write_text(text)
    result, _ = _invoke("check", results, "--baseline", baseline)
    one_error_line(result, "runs.csv")


@pytest.mark.parametrize("command", ["check", "table", "report", "compare"])
@pytest.mark.parametrize("manifest", ['{"config": 3}', '{"config": {"regression": [1]}}', '{"conf', "[]"])
def test_a_corrupt_or_mistyped_manifest_is_exit_2(copy, command, manifest):
    results, baseline = copy()
    reference, _ = copy()
    (results / "manifest.json").write_text(manifest)
    args = {
        "check": ("check", results, "--baseline", baseline),
        "table": ("table", results),
        "report": ("report", results, "-o", results / "r.html"),
        "compare": ("compare", reference, results),
    }[command]
    result, _ = _invoke(*args)
    one_error_line(result, "manifest.json")
    assert not (results / "r.html").exists()


# --- class 3: damaged results folders ----------------------------------------------------------


@pytest.mark.parametrize("command", ["table", "report", "compare"])
@pytest.mark.parametrize("cut", ["mid_row", "whole_row"])
def test_a_truncated_runs_csv_is_refused_by_table_report_compare(copy, command, cut):
    results, _ = copy()
    reference, _ = copy()
    _csv_only(results)
    text = (results / "runs.csv").read_text()
    text = text[:-30] if cut == "mid_row" else "".join(text.splitlines(keepends=True)[:-1])
    (results / "runs.csv").write_text(text)
    args = {
        "table": ("table", results),
        "report": ("report", results, "-o", results / "r.html"),
        "compare": ("compare", reference, results),
    }[command]
    result, _ = _invoke(*args)
    one_error_line(result, "runs.csv")


@pytest.mark.parametrize("command", ["table", "check"])
def test_a_runs_parquet_with_rows_missing_is_refused(copy, command):
    import pyarrow.parquet as pq

    results, baseline = copy()
    path = results / "runs.parquet"
    pq.write_table(pq.read_table(path).slice(0, 2), path)
    args = ("table", results) if command == "table" else ("check", results, "--baseline", baseline)
    result, _ = _invoke(*args)
    one_error_line(result, "runs.parquet", "2 rows, but manifest.json counts 4 runs")


@pytest.mark.parametrize("command", ["table", "compare"])
@pytest.mark.parametrize(
    "column, value, expected",
    [
        ("status", "weird", ": status: expected one of ok, error, crashed, timeout, got 'weird'"),
        ("dt_s", float("nan"), ": dt_s: expected a sampling time > 0 [s], got nan"),
        ("dt_s", -0.5, ": dt_s: expected a sampling time > 0 [s], got -0.5"),
        ("horizon", 2.5, ": horizon: expected a whole N >= 1, got 2.5"),
    ],
)
def test_a_runs_parquet_with_a_key_no_sweep_writes_is_refused(copy, command, column, value, expected):
    import pyarrow as pa
    import pyarrow.parquet as pq

    results, _ = copy()
    reference, _ = copy()
    path = results / "runs.parquet"
    table = pq.read_table(path)
    values = table.column(column).to_pylist()
    values[1] = value
    run_id = table.column("run_id").to_pylist()[1]
    kind = pa.string() if column == "status" else pa.float64()
    table = table.set_column(table.schema.get_field_index(column), column, pa.array(values, kind))
    pq.write_table(table, path)
    args = ("table", results) if command == "table" else ("compare", reference, results)
    result, _ = _invoke(*args)
    line = one_error_line(result, f"runs.parquet: run {run_id}{expected}; rerun the sweep")
    assert line.endswith("rerun the sweep on this folder to rewrite it from its batches"), line


def _without_finished_runs(results: Path) -> None:
    """Mark every run of the folder 'crashed': a later batch of crashed records, then the table."""
    from seater_bench.runs.record import RunRecord
    from seater_bench.runs.runs_csv import load_results

    store = ResultStore(results)
    run_ids = list(load_results(results)["run_id"])
    crashed = [
        RunRecord(r.run_id, "crashed", r.spec, error="worker died", case_id=r.case_id)
        for r in (store.load(run_id) for run_id in run_ids)
    ]
    store.commit(store.next_batch_number(), crashed, [None] * len(crashed))
    store.write_table(run_ids)


def test_compare_states_a_side_without_a_finished_run(copy):
    a, _ = copy()
    b, _ = copy()
    _without_finished_runs(b)
    result, _ = _invoke("compare", a, b)
    assert result.exit_code == 0, (result.output, result.exception)
    assert "no metric compared" in result.stdout and "has no finished run" in result.stdout
    result, _ = _invoke("compare", a, b, "--format", "md")
    assert result.exit_code == 0, (result.output, result.exception)
    assert "has no finished run" in result.stdout


@pytest.mark.slow
def test_the_report_states_a_side_without_a_finished_run(copy):
    a, _ = copy()
    b, _ = copy()
    _without_finished_runs(b)
    page = a.parent / "r.html"
    result, _ = _invoke("report", a, b, "-o", page)
    assert result.exit_code == 0, (result.output, result.exception)
    assert "has no finished run" in page.read_text()


@pytest.mark.parametrize("seed", ["-5", "-1"])
def test_compare_with_a_negative_seed_is_one_line(base, seed):
    result, _ = _invoke("compare", base[0], base[0], "--seed", seed)
    one_error_line(result, "--seed")


# --- class 4: unbounded reads ------------------------------------------------------------------


def _measured(*args: object) -> tuple[int, float, float, str]:
    """Run the CLI in a child of a child: (exit code, its peak RSS in MB, seconds, stderr). The
    extra level keeps this process's other children out of RUSAGE_CHILDREN."""
    script = (
        "import resource, subprocess, sys, time\n"
        "started = time.perf_counter()\n"
        "done = subprocess.run(sys.argv[1:], capture_output=True, text=True)\n"
        "elapsed = time.perf_counter() - started\n"
        "peak = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024\n"
        "print(done.returncode, peak, elapsed)\n"
        "sys.stderr.write(done.stderr)\n"
    )
    cli = [sys.executable, "-c", "import sys; from seater_bench.cli.app import main; main()"]
    done = subprocess.run(
        [sys.executable, "-c", script, *cli, *map(str, args)], capture_output=True, text=True, timeout=120
    )
    code, peak, elapsed = done.stdout.split()
    assert resource.RUSAGE_CHILDREN  # the measure used above
    return int(code), float(peak), float(elapsed), done.stderr


def _sparse(path: Path, size: int = GB) -> None:
    with open(path, "wb") as handle:
        handle.truncate(size)


@pytest.mark.slow  # two CLI processes; make test-fast bounds a huge runs.csv (below)
def test_a_huge_file_named_like_a_batch_stays_small_and_fast(base, copy):
    results, _ = copy()
    _sparse(results / "batches" / "00000099-00000000.parquet")
    code, peak, elapsed, stderr = _measured("sweep", base[2], "--out", results, "--dry-run")
    assert code == 0 and peak < MAX_RSS_MB and elapsed < 5, (code, peak, elapsed, stderr)
    code, peak, _, stderr = _measured("table", results)
    assert code == 0 and peak < MAX_RSS_MB, (code, peak, stderr)


@pytest.mark.parametrize("name", ["runs.csv", pytest.param("manifest.json", marks=pytest.mark.slow)])
def test_table_of_a_huge_runs_csv_or_manifest_is_refused_within_bounds(copy, name):
    results, _ = copy()
    _csv_only(results)
    _sparse(results / name)
    code, peak, _, stderr = _measured("table", results)
    assert code == 2 and peak < MAX_RSS_MB, (code, peak, stderr)
    assert len(stderr.strip().splitlines()) == 1 and name in stderr, stderr


def test_a_long_runs_csv_of_real_rows_is_refused_while_streaming(copy):
    results, _ = copy()
    _csv_only(results)
    path = results / "runs.csv"
    header, *rows = path.read_text().splitlines(keepends=True)
    with open(path, "w") as handle:  # 4 runs in the manifest, 80 000 rows (about 30 MB) here
        handle.write(header)
        for _ in range(20_000):
            handle.writelines(rows)
    code, peak, _, stderr = _measured("table", results)
    assert code == 2 and peak < MAX_RSS_MB, (code, peak, stderr)
    # Refused at its 1000th row, while streaming: not after parsing all 80 000.
    assert "1000 rows, but manifest.json counts 4 runs" in stderr, stderr


@pytest.mark.slow  # a CLI process drawing a report; make test-fast refuses a plot that is no PNG
def test_report_refuses_huge_files_named_like_plots(copy):
    results, _ = copy()
    _csv_only(results)  # the report then embeds plots/*.png
    (results / "plots").mkdir()
    for name in ("solve-times.png", "paths-dt0.5-N5.png", "paths-dt0.5-N10.png"):
        _sparse(results / "plots" / name)
    page = results / "r.html"
    code, peak, _, stderr = _measured("report", results, "-o", page)
    assert code == 2 and peak < MAX_RSS_MB, (code, peak, stderr)
    assert "plots" in stderr and len(stderr.strip().splitlines()) == 1, stderr
    assert not page.exists()


def test_report_refuses_a_plot_that_is_not_a_png(copy):
    results, _ = copy()
    _csv_only(results)
    (results / "plots").mkdir()
    (results / "plots" / "solve-times.png").write_bytes(b"<script>alert(1)</script>")
    result, _ = _invoke("report", results, "-o", results / "r.html")
    one_error_line(result, "not a PNG")


def test_report_refuses_a_fifo_as_the_table2_investigation(copy):
    import os

    results, _ = copy()
    manifest = json.loads((results / "manifest.json").read_text())
    manifest["config"]["paper_table"] = 2  # the report then quotes the investigation beside it
    (results / "manifest.json").write_text(json.dumps(manifest))
    os.mkfifo(results.parent / "table2-investigation.md")
    result, _ = _invoke("report", results, "-o", results / "r.html")
    one_error_line(result, "table2-investigation.md", "not a regular file")


# --- properties --------------------------------------------------------------------------------

json_values = st.recursive(
    st.none() | st.booleans() | st.integers() | st.floats() | st.text(max_size=8),
    lambda children: (
        st.lists(children, max_size=3) | st.dictionaries(st.text(max_size=8), children, max_size=3)
    ),
    max_leaves=10,
)
TOLERANCE_KEYS = st.sampled_from(["abs", "rel", "position_error_m", "steps", "x"])
tolerance_values = st.recursive(
    st.none() | st.booleans() | st.integers() | st.floats() | st.text(max_size=8),
    lambda children: (
        st.lists(children, max_size=3) | st.dictionaries(TOLERANCE_KEYS | st.integers(), children, max_size=3)
    ),
    max_leaves=10,
)


def _mutated(data: bytes, draw_ops: list[tuple[str, int, bytes]]) -> bytes:
    """`data` with each operation applied: cut at, flip a byte at, or insert bytes at a position."""
    for op, where, piece in draw_ops:
        where = where % (len(data) + 1)
        if op == "cut":
            data = data[:where]
        elif op == "flip" and where < len(data):
            data = data[:where] + bytes([data[where] ^ 0xFF]) + data[where + 1 :]
        else:
            data = data[:where] + piece + data[where:]
    return data


byte_mutations = st.lists(
    st.tuples(st.sampled_from(["cut", "flip", "insert"]), st.integers(0, 10**6), st.binary(max_size=8)),
    min_size=1,
    max_size=4,
)


@PROPERTY
@given(tolerances=tolerance_values)
@example(tolerances=["position_error_m", 1])
@example(tolerances={"position_error_m": {"abs": "x"}})
@example(tolerances={0: 1})
def test_property_tolerance_files_through_check(copy, tolerances):
    results, baseline = copy()
    import yaml

    baseline.with_suffix(".tolerances.yaml").write_text(yaml.safe_dump(tolerances))
    assert_clean(*_invoke("check", results, "--baseline", baseline))


@PROPERTY
@given(mutations=byte_mutations)
@example(mutations=[("insert", 0, b"- [")])
def test_property_tolerance_file_bytes_through_check(copy, mutations):
    results, baseline = copy()
    text = b"position_error_m: {abs: 0.001, rel: 0.001}\nsteps: {abs: 2}\n"
    baseline.with_suffix(".tolerances.yaml").write_bytes(_mutated(text, mutations))
    assert_clean(*_invoke("check", results, "--baseline", baseline))


@PROPERTY
@given(mutations=byte_mutations)
def test_property_baseline_files_through_check(copy, mutations):
    results, baseline = copy()
    baseline.write_bytes(_mutated(baseline.read_bytes(), mutations))
    assert_clean(*_invoke("check", results, "--baseline", baseline), regression_allowed=True)


@PROPERTY
@given(
    mutations=byte_mutations,
    command=st.sampled_from(["check", "table", "compare"]),
    table=st.sampled_from(["runs.parquet", "runs.csv"]),
)
@example(mutations=[("cut", 10**6 - 30, b"")], command="table", table="runs.csv")
def test_property_runs_tables_through_check_table_compare(copy, mutations, command, table):
    """A sweep's table, runs.parquet, or runs.csv where a folder has only that (as committed)."""
    results, baseline = copy()
    reference, _ = copy()
    if table == "runs.csv":
        _csv_only(results)
    path = results / table
    path.write_bytes(_mutated(path.read_bytes(), mutations))
    args = {
        "check": ("check", results, "--baseline", baseline),
        "table": ("table", results),
        "compare": ("compare", reference, results),
    }[command]
    assert_clean(*_invoke(*args), regression_allowed=command == "check")


@PROPERTY
@given(
    manifest=json_values | st.dictionaries(st.sampled_from(["config", "runs", "machine"]), json_values),
    command=st.sampled_from(["check", "table", "compare"]),
)
@example(manifest={"config": 3}, command="check")
@example(manifest={"runs": {"total": True}}, command="table")
@example(manifest={"machine": []}, command="table")
def test_property_manifests_through_check_table_compare(copy, manifest, command):
    results, baseline = copy()
    reference, _ = copy()
    (results / "manifest.json").write_text(json.dumps(manifest))
    args = {
        "check": ("check", results, "--baseline", baseline),
        "table": ("table", results),
        "compare": ("compare", reference, results),
    }[command]
    assert_clean(*_invoke(*args))


@PROPERTY
@given(mutations=byte_mutations)
def test_property_manifest_bytes_through_table(copy, mutations):
    results, _ = copy()
    path = results / "manifest.json"
    path.write_bytes(_mutated(path.read_bytes(), mutations))
    assert_clean(*_invoke("table", results))


@PROPERTY
@given(mutations=byte_mutations)
def test_property_batches_through_the_store_table_and_dry_run(base, copy, mutations):
    results, _ = copy()
    path = _batches(results)[0]
    run_id = _run_of(path)
    path.write_bytes(_mutated(path.read_bytes(), mutations))
    record, problem = ResultStore(results, create=False).check_finished(run_id)
    assert record is not None or len(problem.splitlines()) <= 1
    assert_clean(*_invoke("table", results))
    assert_clean(*_invoke("sweep", base[2], "--out", results, "--dry-run"))


def test_the_report_names_runs_whose_batch_is_damaged(copy):
    results, _ = copy()
    path = _batches(results)[0]
    path.write_bytes(path.read_bytes()[:100])
    page = results / "r.html"
    result, _ = _invoke("report", results, "-o", page)
    assert result.exit_code == 0, (result.output, result.exception)
    assert "1 of 4 finished runs left out of the plots" in page.read_text()
    assert path.name in page.read_text()


def test_the_report_refuses_a_trajectory_with_foreign_arrays(copy):
    import numpy as np

    results, _ = copy()
    store = ResultStore(results)
    record = store.load(_run_of(_batches(results)[0]))
    path = store.commit(
        store.next_batch_number(), [record], [{"true_states": np.zeros((3, 3)), "surprise": np.zeros(2)}]
    )
    result, _ = _invoke("report", results, "-o", results / "r.html")
    one_error_line(result, path.name, "damaged trajectory")


# A report draws its plots (about 1 CPU second each): few examples, and marked slow.
@pytest.mark.slow
@fuzz_settings(4)
@given(mutations=byte_mutations)
def test_property_batches_through_report(copy, mutations):
    results, _ = copy()
    path = _batches(results)[0]
    path.write_bytes(_mutated(path.read_bytes(), mutations))
    assert_clean(*_invoke("report", results, "-o", results / "r.html"))


# --- folders of format version 1 (one file per run): `seater-bench migrate` ---------------------


@PROPERTY
@given(mutations=byte_mutations, which=st.sampled_from(["record", "trajectory"]))
@example(mutations=[("flip", 81423, b"")], which="trajectory")  # a zip of an unknown version
def test_property_old_folders_through_migrate(copy, mutations, which):
    results, _ = copy()
    victim = to_version1(results)[0]
    path = (
        results / "runs" / f"{victim}.json"
        if which == "record"
        else results / "trajectories" / f"{victim}.npz"
    )
    path.write_bytes(_mutated(path.read_bytes(), mutations))
    result, elapsed = _invoke("migrate", results)
    assert_clean(result, elapsed)
    if result.exit_code == 0:  # the damaged run is left out (one warning line), the rest moved
        printed = " ".join(result.stdout.split())
        assert "3 runs in" in printed or "4 runs in" in printed, printed
        assert_clean(*_invoke("table", results))
