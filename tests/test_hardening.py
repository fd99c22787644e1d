"""Bad input, damaged results and faults: one line, exit 2, bounded, nothing computed is lost."""

import errno
import os
import shutil
import stat
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd
import pytest
from typer.testing import CliRunner

from seater_bench import expand, parse_scenario
from seater_bench.cli import app
from seater_bench.runs.store import ResultStore
from seater_bench.runs.sweep import run_sweep
from tests.helpers import MINIMAL_YAML, committed_runs, write

runner = CliRunner()
TWO_SEEDS = MINIMAL_YAML + "noise: {seeds: 2}\n"


def one_error_line(result, *fragments):
    """The command exited 2 with exactly one line on stderr, naming every fragment."""
    lines = [line for line in result.stderr.splitlines() if line.strip()]
    assert result.exit_code == 2, (result.exit_code, result.output)
    assert len(lines) == 1 and "Traceback" not in result.output, result.stderr
    for fragment in fragments:
        assert fragment in lines[0], (fragment, lines[0])
    return lines[0]


# --- 1. a damaged or misplaced record is never trusted ------------------------------------------


@pytest.fixture(scope="module")
def swept_once(tmp_path_factory):
    """One sweep of TWO_SEEDS for the module (a solver build and a worker start cost seconds)."""
    root = tmp_path_factory.mktemp("swept")
    config = write(root, "two.yaml", TWO_SEEDS)
    result = runner.invoke(app, ["sweep", str(config), "--out", str(root / "out"), "--workers", "1"])
    assert result.exit_code == 0, result.output
    return root / "out"


@pytest.fixture
def swept(swept_once, tmp_path):
    """A private copy of that sweep's results folder: each test may damage its own."""
    config = write(tmp_path, "two.yaml", TWO_SEEDS)
    out = tmp_path / "out"
    shutil.copytree(swept_once, out)
    specs = expand(parse_scenario(TWO_SEEDS))
    return config, out, specs


def _batch_of(out: Path, run_id: str) -> Path:
    """The batch file that holds a run (each batch of these folders holds one run)."""
    store = ResultStore(out, create=False)
    located = store.index().locate(run_id)
    assert located is not None
    return store.batch_files()[located[0]]


@pytest.mark.parametrize(
    "damage",
    # Each case reruns one run in a fresh worker: one in the quick loop, all in `make test`.
    ["truncated", *(pytest.param(d, marks=pytest.mark.slow) for d in ("bit_flip", "empty", "not_parquet"))],
)
def test_a_damaged_batch_is_recomputed_with_a_warning(swept, damage):
    config, out, specs = swept
    victim = specs[0].run_id
    batch = _batch_of(out, victim)
    data = batch.read_bytes()
    if damage == "truncated":
        batch.write_bytes(data[: len(data) // 2])
    elif damage == "bit_flip":
        batch.write_bytes(data[:1000] + bytes([data[1000] ^ 0x10]) + data[1001:])
    elif damage == "empty":
        batch.write_bytes(b"")
    else:
        batch.write_text("run_id,status\n" + victim + ",ok\n")
    dry = runner.invoke(app, ["sweep", str(config), "--out", str(out), "--dry-run"])
    assert dry.exit_code == 0 and "1 to run, 1 to reuse" in dry.output, dry.output
    again = runner.invoke(app, ["sweep", str(config), "--out", str(out), "--workers", "1"])
    assert again.exit_code == 0, again.output
    assert "1 computed, 1 reused" in again.output
    warnings = [line for line in again.stderr.splitlines() if line.startswith("warning:")]
    assert len(warnings) == 1 and batch.name in warnings[0] and "computed again" in warnings[0]
    assert (out / "damaged" / batch.name).exists() and not batch.exists()  # kept aside, read no more
    assert ResultStore(out).finished(victim) is not None  # computed again, in a new batch
    assert runner.invoke(app, ["plot", str(out)]).exit_code == 0


# --- 2. the gate says exit 2, never "regression", for malformed input ---------------------------


@pytest.fixture
def gate_inputs(swept, tmp_path):
    _, out, _ = swept
    baseline = tmp_path / "baseline.csv"
    assert (
        runner.invoke(app, ["check", str(out), "--baseline", str(baseline), "--update-baseline"]).exit_code
        == 0
    )
    return out, baseline


def _check(out, baseline):
    return runner.invoke(app, ["check", str(out), "--baseline", str(baseline)])


def test_gate_rejects_a_baseline_with_a_repeated_case(gate_inputs):
    out, baseline = gate_inputs
    frame = pd.read_csv(baseline)
    pd.concat([frame, frame.iloc[[0]]]).to_csv(baseline, index=False)
    one_error_line(_check(out, baseline), str(baseline), "rows 2, 4", "more than once")


def test_gate_rejects_text_in_a_metric_and_a_missing_status(gate_inputs):
    out, baseline = gate_inputs
    frame = pd.read_csv(baseline)
    frame["position_error_m"] = frame["position_error_m"].astype(object)
    frame.loc[1, "position_error_m"] = "far"
    frame.to_csv(baseline, index=False)
    one_error_line(_check(out, baseline), str(baseline), "row 3", "position_error_m", "expected a number")
    frame = pd.read_csv(baseline)
    frame["position_error_m"] = 0.01
    frame.loc[0, "status"] = None
    frame.to_csv(baseline, index=False)
    one_error_line(_check(out, baseline), str(baseline), "row 2", "status")


@pytest.mark.parametrize("table", ["runs.parquet", "runs.csv"])
@pytest.mark.parametrize("content", ["", 'garbage,\n\x00\x01\n"unclosed', "run_id,status\nabc,ok\n"])
def test_gate_rejects_garbage_results(gate_inputs, content, table):
    out, baseline = gate_inputs
    if table == "runs.csv":
        (out / "runs.parquet").unlink()  # a folder as committed: the gate reads runs.csv
    (out / table).write_text(content)
    one_error_line(_check(out, baseline), str(out / table))


def test_duplicate_seeds_are_rejected_at_load(tmp_path):
    config = write(tmp_path, "dup.yaml", MINIMAL_YAML + "noise: {seeds: [0, 0]}\n")
    one_error_line(runner.invoke(app, ["validate", str(config)]), f"{config}:8", "noise.seeds", "distinct")


# --- 3. a scenario name cannot leave the results folder -----------------------------------------


@pytest.mark.parametrize("name", ["..", ".hidden", "a/b"])
def test_a_name_cannot_escape_the_results_folder(tmp_path, name):
    config = write(tmp_path, "escape.yaml", MINIMAL_YAML.replace("name: tiny", f"name: '{name}'"))
    one_error_line(runner.invoke(app, ["validate", str(config)]), f"{config}:1", "name")


# --- 4. bounded resources -------------------------------------------------------------------------


# Runs the command given as its arguments and prints its exit code, peak RSS (MB) and seconds; its
# stdout and stderr go to the two files named first.
_MEASURE = """
import resource, subprocess, sys, time
started = time.perf_counter()
with open(sys.argv[1], "w") as out, open(sys.argv[2], "w") as err:
    code = subprocess.run(sys.argv[3:], stdout=out, stderr=err, timeout=120).returncode
elapsed = time.perf_counter() - started
print(code, resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024, elapsed)
"""


def _bounded(tmp_path, text, *command, limit_mb=500):
    """Run a CLI command in a real process; its own peak memory and the one error line.

    The command runs as the child of a small Python process that measures it: a child of this
    (large, by then) pytest process would count its parent's pages at fork time, and
    RUSAGE_CHILDREN here would count every process the earlier tests started."""
    config = write(tmp_path, "bounded.yaml", text)
    args = [
        sys.executable,
        "-m",
        "seater_bench",
        *command,
        str(config),
        *(["--out", str(tmp_path / "o")] if command == ("sweep", "--dry-run") else []),
    ]
    stdout, stderr = tmp_path / "stdout.txt", tmp_path / "stderr.txt"
    measured = subprocess.run(
        [sys.executable, "-c", _MEASURE, str(stdout), str(stderr), *args],
        capture_output=True,
        text=True,
        timeout=150,
        check=True,
    )
    code, peak_mb, elapsed = measured.stdout.split()
    done = subprocess.CompletedProcess(args, int(code), stdout.read_text(), stderr.read_text())
    assert float(peak_mb) < limit_mb, peak_mb
    return done, float(elapsed), config


def test_billion_laughs_is_refused_quickly(tmp_path):
    lines = [MINIMAL_YAML.rstrip(), "a0: &a0 [1, 1, 1, 1, 1, 1, 1, 1, 1, 1]"]
    lines += [f"a{i}: &a{i} [{', '.join([f'*a{i - 1}'] * 10)}]" for i in range(1, 12)]
    done, _, config = _bounded(tmp_path, "\n".join(lines) + "\n", "validate")
    assert done.returncode == 2 and "through YAML aliases" in done.stderr and str(config) in done.stderr


@pytest.mark.slow
def test_huge_grids_are_counted_not_built(tmp_path):
    grid = (
        "grid:\n  dt_s: ["
        + ", ".join(f"0.{i:03d}1" for i in range(1, 101))
        + "]\n  horizon: ["
        + ", ".join(str(n) for n in range(1, 101))
        + "]\n"
    )
    text = MINIMAL_YAML.replace("grid:\n  dt_s: [0.5]\n  horizon: [10]\n", grid).replace(
        "start: [0.0, 0.0, 0.0]\n", "start: [0.0, 0.0, 0.0]\nstop: {max_time_s: 1.0}\n"
    )
    # 10^6 runs: counted, never built (within 200 MB, whatever the machine's speed).
    ok, _, _ = _bounded(tmp_path, text + "noise: {seeds: 100}\n", "validate", limit_mb=200)
    assert ok.returncode == 0 and "(1000000 runs)" in ok.stdout, ok.stderr
    dry, _, _ = _bounded(tmp_path, text + "noise: {seeds: 100}\n", "sweep", "--dry-run", limit_mb=200)
    assert dry.returncode == 0 and "first 20 of 1000000" in dry.stdout and "1000000 runs to run" in dry.stdout
    too_many, _, config = _bounded(tmp_path, text + "noise: {seeds: 10000}\n", "validate")
    assert (
        too_many.returncode == 2
        and "expected at most 10000000" in too_many.stderr
        and str(config) in too_many.stderr
    )


@pytest.mark.parametrize(
    "change, fragment",
    [("[10]", "less than or equal to 500"), ("[0.5]", "control steps; expected at most 100000")],
)
def test_runs_that_would_never_end_are_refused(tmp_path, change, fragment):
    text = (
        MINIMAL_YAML.replace("[10]", "[100000]")
        if change == "[10]"
        else MINIMAL_YAML.replace("[0.5]", "[0.00001]")  # the shortest dt the schema allows
    )
    config = write(tmp_path, "long.yaml", text)
    one_error_line(runner.invoke(app, ["validate", str(config)]), str(config), fragment)


# --- 5. one line, not a traceback ---------------------------------------------------------------


def test_a_config_that_is_not_utf8(tmp_path):
    config = tmp_path / "latin1.yaml"
    config.write_bytes(MINIMAL_YAML.encode() + b"description: caf\xe9\n")
    one_error_line(runner.invoke(app, ["validate", str(config)]), f"{config}:8", "not UTF-8")


@pytest.mark.parametrize(
    "options, fragment",
    [
        (["--dt", "nan"], "dt_s"),
        (["--dt", "inf"], "dt_s"),
        (["--dt", "-1"], "dt_s"),
        (["--horizon", "0"], "horizon"),
        (["--seed", "-1"], "seed"),
    ],
)
def test_bad_run_options(tmp_path, options, fragment):
    config = write(tmp_path, "run.yaml", MINIMAL_YAML)
    one_error_line(runner.invoke(app, ["run", str(config), *options]), fragment)


def test_bad_sweep_timeout(tmp_path):
    config = write(tmp_path, "run.yaml", MINIMAL_YAML)
    for value in ("nan", "0", "-3"):
        one_error_line(runner.invoke(app, ["sweep", str(config), "--timeout", value]), "--timeout")


def test_invalid_solver_options_are_named_at_load_time(tmp_path):
    config = write(
        tmp_path, "opts.yaml", MINIMAL_YAML + "controller:\n  solver_options: {tol: -1, max_iter: 5}\n"
    )
    one_error_line(runner.invoke(app, ["validate", str(config)]), f"{config}:9", "ipopt rejects tol: -1")
    config = write(
        tmp_path, "opts.yaml", MINIMAL_YAML + "controller:\n  solver_options: {no_such_option: 1}\n"
    )
    one_error_line(runner.invoke(app, ["run", str(config)]), "no_such_option", "No such IPOPT option")


@pytest.mark.parametrize("saved_by", ["worker", pytest.param("sweep", marks=pytest.mark.slow)])
def test_a_full_disk_mid_sweep_keeps_the_finished_runs(tmp_path, monkeypatch, saved_by):
    from concurrent.futures import ThreadPoolExecutor

    import seater_bench.runs.executors as executors
    import seater_bench.runs.store as store_module

    config = write(tmp_path, "three.yaml", MINIMAL_YAML + "noise: {seeds: 3}\n")
    out = tmp_path / "out"
    real, saved = store_module.ResultStore.commit_bytes, []

    def save_until_full(self, number, data):
        if len(saved) == 1:  # the second batch (of one run) finds the disk full
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
        saved.append(real(self, number, data))
        return saved[-1]

    # One worker thread (it sees the patched commit): a local pool's worker commits its batches
    # itself (same_filesystem); other executors' batches are committed by the sweep.
    pool = executors.ExecutorFactory(
        lambda runs: ThreadPoolExecutor(1), 1, "1 thread", same_filesystem=saved_by == "worker"
    )
    monkeypatch.setattr(executors, "from_options", lambda *args: pool)
    monkeypatch.setattr(store_module.ResultStore, "commit_bytes", save_until_full)
    result = runner.invoke(app, ["sweep", str(config), "--out", str(out), "--workers", "1"])
    line = one_error_line(result, str(out), "No space left on device", "1 runs finished before it are saved")
    assert "resume" in line
    monkeypatch.setattr(store_module.ResultStore, "commit_bytes", real)
    assert committed_runs(out) == 1 and saved[0].exists()
    resumed = runner.invoke(app, ["sweep", str(config), "--out", str(out), "--workers", "1"])
    assert resumed.exit_code == 0 and "2 computed, 1 reused" in resumed.output


# --- 6. smaller points ------------------------------------------------------------------------------


def test_numbers_are_numbers(tmp_path):
    for text, key in (
        (MINIMAL_YAML.replace("[10]", "[true]"), "grid.horizon[0]"),
        (MINIMAL_YAML.replace("[0.5]", "['0.5']"), "grid.dt_s[0]"),
        (MINIMAL_YAML + "noise: {seeds: true}\n", "noise.seeds"),
    ):
        config = write(tmp_path, "types.yaml", text)
        one_error_line(runner.invoke(app, ["validate", str(config)]), key)
    exponent = write(tmp_path, "exponent.yaml", MINIMAL_YAML.replace("[0.5]", "[5e-1]"))
    assert runner.invoke(app, ["validate", str(exponent)]).exit_code == 0  # YAML 1.1 reads 5e-1 as text


def test_an_integer_key_is_reported_at_its_own_line(tmp_path):
    config = write(tmp_path, "intkey.yaml", MINIMAL_YAML + "\n\n7: seven\n")
    one_error_line(runner.invoke(app, ["validate", str(config)]), f"{config}:10")


def test_results_files_are_as_readable_as_the_folder(swept):
    _, out, specs = swept
    umask = os.umask(0)
    os.umask(umask)
    expected = 0o666 & ~umask
    for path in (
        out / "runs.csv",
        out / "runs.parquet",
        out / "manifest.json",
        _batch_of(out, specs[0].run_id),
    ):
        assert stat.S_IMODE(path.stat().st_mode) == expected, path


def test_a_second_sweep_on_the_same_folder_refuses(tmp_path):
    config = write(tmp_path, "lock.yaml", MINIMAL_YAML)
    out = tmp_path / "out"
    store = ResultStore(out)
    with store.lock():
        result = runner.invoke(app, ["sweep", str(config), "--out", str(out)])
        one_error_line(result, str(out), "another sweep", f"pid {os.getpid()}")
    assert run_sweep(expand(parse_scenario(MINIMAL_YAML)), out).computed == 1  # free again


@pytest.mark.slow
def test_a_sweep_whose_every_run_timed_out_still_tabulates_plots_and_reports(tmp_path):
    config = write(tmp_path, "slow.yaml", MINIMAL_YAML.replace("[0.5]", "[0.1]"))
    out = tmp_path / "out"
    swept = runner.invoke(
        app, ["sweep", str(config), "--out", str(out), "--workers", "1", "--timeout", "0.001"]
    )
    assert swept.exit_code == 0 and "1 failed" in swept.output
    table = runner.invoke(app, ["table", str(out)])
    assert table.exit_code == 0 and "run_timeout 1/1" in table.output and "FAIL" in table.output
    assert runner.invoke(app, ["plot", str(out)]).exit_code == 0
    assert runner.invoke(app, ["report", str(out), "--output", str(tmp_path / "page.html")]).exit_code == 0


# --- 6. scenario parsing: every YAML shape, not just the ones a scenario uses ---------------------


@pytest.mark.parametrize(
    "extra, line",
    [("? [a, b]\n: 2\n", 8), ("? {a: 1}\n: 2\n", 8), ("grid2: {? [1]: 2}\n", 8)],
)
def test_a_complex_key_is_one_line_naming_its_line(tmp_path, extra, line):
    config = write(tmp_path, "complex.yaml", MINIMAL_YAML + extra)
    one_error_line(runner.invoke(app, ["validate", str(config)]), f"{config}:{line}", "key")


@pytest.mark.parametrize("opening", ["[", pytest.param("{a: ", marks=pytest.mark.slow)])
def test_deep_nesting_is_refused_quickly_in_one_line(tmp_path, opening):
    closing = "]" if opening == "[" else "}"
    text = MINIMAL_YAML + "description: " + opening * 5000 + "1" + closing * 5000 + "\n"
    done, elapsed, config = _bounded(tmp_path, text, "validate")
    assert done.returncode == 2 and elapsed < 5, (elapsed, done.stderr[-500:])
    assert done.stderr.count("\n") == 1 and "Traceback" not in done.stderr, done.stderr[-500:]
    assert str(config) in done.stderr and "nested deeper than" in done.stderr, done.stderr


@pytest.mark.parametrize(
    "extra, fragment",
    [("? [a, b]\n: 2\n", "key"), ("description: " + "[" * 5000 + "]" * 5000 + "\n", "nested deeper than")],
)
def test_bag_metrics_scenario_gets_the_same_parsing_checks(tmp_path, extra, fragment):
    config = write(tmp_path, "bag.yaml", MINIMAL_YAML + extra)
    result = runner.invoke(app, ["bag-metrics", str(tmp_path / "none.bag"), "--scenario", str(config)])
    one_error_line(result, str(config), fragment)


# --- 7. CLI options and output ------------------------------------------------------------------


@pytest.mark.parametrize(
    "options, fragment",
    [
        (["--horizon", "100000"], "--horizon: horizon: Input should be less than or equal to 500"),
        (["--dt", "0.00001"], "--dt: dt_s: max_time_s"),
        (["--dt", "0.00001"], "control steps; expected at most 100000"),
        (["--dt", "0"], "--dt: dt_s: Input should be greater than 0"),
    ],
)
def test_run_options_get_the_bounds_of_the_schema(tmp_path, options, fragment):
    config = write(tmp_path, "run.yaml", MINIMAL_YAML)
    started = time.perf_counter()
    one_error_line(runner.invoke(app, ["run", str(config), *options]), fragment)
    assert time.perf_counter() - started < 5


def test_run_plot_into_a_folder_writes_a_file_inside_it(tmp_path):
    config = write(tmp_path, "run.yaml", MINIMAL_YAML)
    folder = tmp_path / "plots"
    folder.mkdir()
    result = runner.invoke(app, ["run", str(config), "--plot", str(folder)])
    assert result.exit_code == 0, result.output
    written = list(folder.iterdir())
    assert len(written) == 1 and written[0].suffix == ".png", written
    assert f"plot: {written[0]}" in result.output.replace("\n", "")
    assert not (tmp_path / "plots.png").exists()


def _cli(*arguments, **options):
    return subprocess.run(
        [sys.executable, "-m", "seater_bench", *arguments], text=True, timeout=120, **options
    )


def test_validate_into_a_full_stdout_ends_quietly(tmp_path):
    config = write(tmp_path, "ok.yaml", MINIMAL_YAML)
    with open("/dev/full", "w") as full:
        done = _cli("validate", str(config), stdout=full, stderr=subprocess.PIPE)
    assert done.returncode == 141 and "Traceback" not in done.stderr, done.stderr
    assert done.stderr.count("\n") <= 1, done.stderr


@pytest.mark.parametrize("stdout", ["closed", pytest.param("broken pipe", marks=pytest.mark.slow)])
def test_a_sweep_whose_stdout_is_gone_saves_everything_and_ends_quietly(tmp_path, stdout):
    config = write(tmp_path, "ok.yaml", MINIMAL_YAML)
    out = tmp_path / "out"
    arguments = ["sweep", str(config), "--out", str(out), "--workers", "1"]
    if stdout == "closed":
        done = _cli(
            *arguments,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.PIPE,
            pass_fds=(),
            preexec_fn=lambda: os.close(1),
        )
    else:
        reader, writer = os.pipe()
        os.close(reader)
        done = _cli(*arguments, stdout=writer, stderr=subprocess.PIPE)
        os.close(writer)
    assert done.returncode == 141 and "Traceback" not in done.stderr, done.stderr
    assert done.stderr.count("\n") <= 3, done.stderr
    assert committed_runs(out) == 1 and (out / "runs.csv").exists()


@pytest.mark.parametrize("where", ["file", "under a file"])
def test_dry_run_into_a_file_refuses_as_the_sweep_does(tmp_path, where):
    config = write(tmp_path, "ok.yaml", MINIMAL_YAML)
    blocker = write(tmp_path, "taken", "not a folder\n")
    out = blocker if where == "file" else blocker / "out"
    sweep = runner.invoke(app, ["sweep", str(config), "--out", str(out), "--workers", "1"])
    dry = runner.invoke(app, ["sweep", str(config), "--out", str(out), "--dry-run"])
    assert one_error_line(dry, str(out)) == one_error_line(sweep, str(out))


@pytest.mark.parametrize(
    "options, fragment",
    [(["--dt", "0.00001"], "--dt: dt_s: max_time_s"), (["--horizon", "100000"], "--horizon: horizon")],
)
def test_bag_metrics_options_get_the_bounds_of_the_schema(tmp_path, options, fragment):
    config = write(tmp_path, "bag.yaml", MINIMAL_YAML)
    arguments = ["bag-metrics", str(tmp_path / "none.bag"), "--scenario", str(config), *options]
    one_error_line(runner.invoke(app, arguments), fragment)
