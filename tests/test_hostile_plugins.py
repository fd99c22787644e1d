"""A plugin is untrusted code: whatever it does at import, in its factory, in start or in
compute, `validate` and `sweep` end with exit 0 or 2, a few lines and no traceback, in bounded
time, with every run recorded and no process of the plugin's left behind."""

import math
import signal
import sys

import pandas as pd
import pytest
from hypothesis import given
from hypothesis import strategies as st
from typer.testing import CliRunner

from seater_bench import parse_scenario
from seater_bench.cli import app
from seater_bench.scenario import plugin_loader
from tests.helpers import ACTIONS, PLACES, fuzz_settings, hostile_config, run_command

# Loading a plugin to validate it: 8 s here (a hanging import is given up on after that; a
# loaded machine can take seconds to import NumPy and seater_bench in the child).
FAST_LOAD = {"SEATER_BENCH_PLUGIN_LOAD_TIMEOUT_S": "8"}
TWO_RUNS = "noise: {seeds: 2}\n"


def sweep(tmp_path, action, place, *options, runs=1):
    config = hostile_config(tmp_path, action, place)
    if runs == 2:
        config.write_text(config.read_text() + TWO_RUNS)
    out = tmp_path / "out"
    outcome = run_command(
        tmp_path, "sweep", str(config), "--out", str(out), "--workers", "1", *options, **FAST_LOAD
    )
    return outcome, out


def quiet(outcome, codes=(0, 2)):
    """Exit 0 or 2, at most 3 lines on stderr, no traceback, nothing left running."""
    lines = [line for line in outcome.stderr.splitlines() if line.strip()]
    assert not outcome.timed_out, f"still running (or its output held open) after {outcome.elapsed_s:.0f} s"
    assert outcome.returncode in codes, (outcome.returncode, outcome.stderr[-2000:])
    assert len(lines) <= 3 and "Traceback" not in outcome.stderr + outcome.stdout, outcome.stderr[-2000:]
    assert not outcome.leftovers, f"processes left: {outcome.leftovers}"
    return lines


def runs_table(out):
    return pd.read_csv(out / "runs.csv")


@pytest.mark.parametrize(
    ("action", "place", "expected"),
    [
        ("sys_exit", "compute", "SystemExit: 3"),
        ("keyboard_interrupt", "compute", "KeyboardInterrupt"),
        pytest.param("base_exception", "compute", "Hostile: hostile", marks=pytest.mark.slow),
        pytest.param("sys_exit", "start", "SystemExit: 3", marks=pytest.mark.slow),
        pytest.param("base_exception", "start", "Hostile: hostile", marks=pytest.mark.slow),
    ],
)
def test_a_plugin_that_ends_its_run_is_that_runs_failure_and_the_sweep_goes_on(
    tmp_path, action, place, expected
):
    outcome, out = sweep(tmp_path, action, place, runs=2)
    quiet(outcome, codes=(0,))
    runs = runs_table(out)
    assert len(runs) == 2 and set(runs["status"]) == {"error"}, runs[["status", "error"]]
    assert all(expected in error for error in runs["error"]), list(runs["error"])


@pytest.mark.parametrize("action", ["sleep", pytest.param("spin", marks=pytest.mark.slow)])
def test_a_step_that_does_not_return_is_killed_and_recorded_as_timeout(tmp_path, action):
    outcome, out = sweep(tmp_path, action, "compute", "--timeout", "1")
    quiet(outcome, codes=(0,))
    assert outcome.elapsed_s < 30, outcome.elapsed_s
    (status,) = runs_table(out)["status"]
    assert status == "timeout"


def test_what_a_forking_plugin_starts_dies_with_its_worker(tmp_path):
    outcome, out = sweep(tmp_path, "fork", "compute")
    quiet(outcome, codes=(0,))
    assert outcome.children, "the plugin forked no child"
    assert (runs_table(out)["status"] == "ok").all()


@pytest.mark.parametrize(
    ("action", "fragment"),
    [
        ("sleep", "took more than 2 s"),
        ("sys_exit", "does not import (SystemExit)"),
        ("os_exit", "exited with code 7"),
        ("segfault", "killed by SIGSEGV"),
        ("base_exception", "does not import (Hostile)"),
        ("keyboard_interrupt", "does not import (KeyboardInterrupt)"),
    ],
)
def test_validate_loads_a_plugin_in_a_child_process_with_a_time_bound(tmp_path, action, fragment):
    config = hostile_config(tmp_path, action, "import")
    # a plugin that sleeps at import overruns any bound: a short one keeps this test short
    bound = {"SEATER_BENCH_PLUGIN_LOAD_TIMEOUT_S": "2"} if action == "sleep" else FAST_LOAD
    outcome = run_command(tmp_path, "validate", str(config), timeout_s=30, **bound)
    (line,) = quiet(outcome, codes=(2,))
    assert line.startswith("error: ") and fragment in line, line
    assert outcome.elapsed_s < 20, outcome.elapsed_s


def test_validate_kills_what_a_plugin_forks_at_import(tmp_path):
    config = hostile_config(tmp_path, "fork", "import")
    outcome = run_command(tmp_path, "validate", str(config), timeout_s=30, **FAST_LOAD)
    quiet(outcome, codes=(0,))
    assert outcome.children, "the plugin forked no child"


def test_validation_never_imports_the_plugin_here(tmp_path, monkeypatch):
    config = hostile_config(tmp_path, "raise", "compute")
    monkeypatch.syspath_prepend(str(tmp_path))
    plugin_loader._resolved.cache_clear()
    try:
        scenario = parse_scenario(config.read_text())
    finally:
        plugin_loader._resolved.cache_clear()
    assert scenario.controller.params.version.startswith("hostile_raise_compute sha256 ")
    assert "hostile_raise_compute" not in sys.modules


@pytest.mark.slow  # each example is a sweep or validation in a fresh process, seconds each
@fuzz_settings(10)
@given(st.sampled_from(sorted(ACTIONS)), st.sampled_from(PLACES))
def test_property_a_hostile_plugin_never_breaks_the_sweep(tmp_path_factory, action, place):
    folder = tmp_path_factory.mktemp("hostile")
    outcome, out = sweep(folder, action, place, "--timeout", "2")
    quiet(outcome)
    assert outcome.elapsed_s <= 20, (action, place, outcome.elapsed_s)
    if outcome.returncode == 2:  # refused at validation: nothing was to be computed
        assert place in ("import", "factory") and not (out / "runs.csv").exists()
    else:  # nothing lost: the run is recorded, as what happened to it
        (status,) = runs_table(out)["status"]
        assert status in ("ok", "error", "crashed", "timeout"), status


# --- `run`: the plugin's run in a child process, never in the command's own -------------------


@pytest.mark.slow  # a command in a fresh process, seconds each
@pytest.mark.parametrize(
    ("action", "fragment"),
    [
        ("sys_exit", "compute failed at step 0: SystemExit: 3"),
        ("keyboard_interrupt", "the run raised KeyboardInterrupt"),
        ("base_exception", "compute failed at step 0: Hostile: hostile"),
        ("os_exit", "crashed: the process running it exited with code 7"),
        ("segfault", "crashed: the process running it was killed by SIGSEGV"),
        ("sleep", "timeout: a step did not return: killed with its process 6 s after"),
    ],
)
def test_run_executes_a_plugin_apart_and_its_failure_is_one_line(tmp_path, action, fragment):
    config = hostile_config(tmp_path, action, "compute")
    outcome = run_command(tmp_path, "run", str(config), "--timeout", "1", timeout_s=40, **FAST_LOAD)
    (line,) = quiet(outcome, codes=(2,))
    assert line.startswith("error: run ") and fragment in line, line
    assert outcome.elapsed_s < 30, outcome.elapsed_s


@pytest.mark.slow
@pytest.mark.parametrize("action", ["fork", "daemon"])
def test_run_kills_what_a_plugin_starts(tmp_path, action):
    config = hostile_config(tmp_path, action, "compute")
    outcome = run_command(tmp_path, "run", str(config), timeout_s=40, **FAST_LOAD)
    quiet(outcome, codes=(0,))
    assert outcome.children and "verdict: PASS" in outcome.stdout


@pytest.mark.slow  # 25 commands through the CLI runner, about 1.5 s
@fuzz_settings(25)
@given(st.one_of(st.floats(max_value=0.0), st.sampled_from([math.nan, math.inf, -math.inf])))
def test_property_run_refuses_a_timeout_that_is_not_seconds_in_one_line(tmp_path, value):
    config = hostile_config(tmp_path, "raise", "compute")
    result = CliRunner().invoke(app, ["run", str(config), "--timeout", repr(value)])
    assert result.exit_code == 2, result.output
    assert "--timeout: expected a finite number of seconds > 0" in result.output
    assert "Traceback" not in result.output and len(result.output.splitlines()) == 1


# --- processes: a double-forked daemon, and a sweep ended by a signal ----------------------------


@pytest.mark.slow
@pytest.mark.parametrize("ending", [None, signal.SIGINT, signal.SIGTERM])
def test_no_process_a_plugin_starts_outlives_the_sweep_however_it_ends(tmp_path, ending):
    config = hostile_config(tmp_path, "daemon", "compute")
    config.write_text(config.read_text() + "noise: {seeds: 4}\n")
    out = tmp_path / "out"
    outcome = run_command(
        tmp_path, "sweep", str(config), "--out", str(out), "--workers", "2", signal_at=ending, **FAST_LOAD
    )
    quiet(outcome, codes=(0,) if ending is None else (130,))
    assert outcome.children, "the plugin started no daemon"


# --- Dask: each worker runs its runs in a child process it supervises --------------------------


@pytest.mark.dask
@pytest.mark.slow
@pytest.mark.parametrize(
    ("action", "status", "fragment"),
    [
        ("sys_exit", "error", "SystemExit: 3"),
        ("keyboard_interrupt", "error", "KeyboardInterrupt"),
        ("base_exception", "error", "Hostile: hostile"),
        ("os_exit", "crashed", "the process running it exited with code 7"),
        ("segfault", "crashed", "the process running it was killed by SIGSEGV"),
        ("sleep", "timeout", "a step did not return: killed with its process 6 s after"),
    ],
)
def test_on_dask_a_plugin_that_ends_or_hangs_its_run_is_that_runs_record(tmp_path, action, status, fragment):
    pytest.importorskip("distributed")
    outcome, out = sweep(tmp_path, action, "compute", "--executor", "dask", "--timeout", "1", runs=2)
    quiet(outcome, codes=(0,))
    runs = runs_table(out)
    assert len(runs) == 2 and set(runs["status"]) == {status}, runs[["status", "error"]]
    assert all(fragment in error for error in runs["error"]), list(runs["error"])


@pytest.mark.dask
@pytest.mark.slow
@pytest.mark.parametrize("action", ["fork", "daemon"])
def test_on_dask_what_a_plugin_starts_dies_with_the_sweep(tmp_path, action):
    pytest.importorskip("distributed")
    outcome, out = sweep(tmp_path, action, "compute", "--executor", "dask", runs=2)
    quiet(outcome, codes=(0,))
    assert outcome.children, "the plugin forked no child"
    assert (runs_table(out)["status"] == "ok").all()
