"""A command that fails on its input says so before it imports its heavy layers: counted in
modules imported (what the process has loaded when it exits), not in seconds, which a loaded
machine would make flaky. benchmarks/scale.py times the same commands."""

import json
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor

import pytest
from helpers import TINY, fuzz_settings
from hypothesis import given
from hypothesis import strategies as st

from seater_bench.errors import SeaterBenchError

# Imported at exit: the CLI in a fresh process, its sys.modules written to stderr as JSON.
_CLI = (
    "import atexit, json, sys\n"
    "atexit.register(lambda: sys.stderr.write('\\nMODULES ' + json.dumps(sorted(sys.modules)) + '\\n'))\n"
    # Whether a forkserver was started (a pool, or its early start): its pid, else None.
    "atexit.register(lambda: sys.stderr.write('\\nFORKSERVER %s\\n' % getattr(getattr(sys.modules.get("
    "'multiprocessing.forkserver'), '_forkserver', None), '_forkserver_pid', None)))\n"
    "from seater_bench.cli import main\n"
    "sys.argv[0] = 'seater-bench'\n"
    "main()\n"
)
# Each seconds to import (on the machine of results/scale.md); none is needed to refuse an input.
SOLVER_AND_PLOTS = ("casadi", "matplotlib", "seater_bench.sim.closed_loop", "seater_bench.report.html")
TABLES = ("pandas", "pyarrow", "seater_bench.report.plots", "seater_bench.analysis.compare")
# What the checks beyond the schema import (numpy, the world generators, the run expansion): a
# file the schema refuses needs none of them.
BEYOND_SCHEMA = (
    *("numpy", "seater_bench.scenario.generators", "seater_bench.scenario.spec"),
    "seater_bench.runs.executors",  # (and asyncio, which it imports: a sweep's options come next)
)
# The terminal's library: a refusal writes its one line without it (cli.app.print_error).
TERMINAL = ("rich", "rich.console")
BAD_FILE = "name: bad\ngrid:\n  dt_s: [0.5, -0.1]\n  horizon: [5]\ntargets: [[1, 0, 0]]\n"


def _modules(tmp_path, *args, code=2):
    """Run `seater-bench ARGS` in tmp_path; it must exit `code`. What it said (stdout, then
    stderr but for the lines of this probe), and the modules it imported."""
    done = subprocess.run(
        [sys.executable, "-c", _CLI, *map(str, args)],
        capture_output=True,
        text=True,
        cwd=tmp_path,
        timeout=120,
    )
    lines = [line for line in done.stderr.splitlines() if line.strip()]
    assert done.returncode == code, done.stderr
    assert lines and lines[-1].startswith("MODULES ") and lines[-2].startswith("FORKSERVER "), done.stderr
    loaded = set(json.loads(lines[-1].removeprefix("MODULES ")))
    if lines[-2] != "FORKSERVER None":
        loaded.add("a forkserver process")
    return done.stdout.splitlines() + lines[:-2], loaded


def _failing(tmp_path, *args):
    """Run `seater-bench ARGS` in tmp_path; it must exit 2 in one line. The modules it imported."""
    said, loaded = _modules(tmp_path, *args)
    assert len(said) == 1 and said[0].startswith("error:"), said  # (and nothing on stdout)
    return loaded


@pytest.mark.parametrize(
    "command",
    [["report", "empty"], ["plot", "empty"], ["table", "empty"], ["compare", "empty", "empty"]],
)
def test_a_folder_with_no_results_is_refused_before_the_report_loads(tmp_path, command):
    (tmp_path / "empty").mkdir()
    loaded = _failing(tmp_path, *command)
    heavy = {*SOLVER_AND_PLOTS, *TABLES, *TERMINAL}
    assert not loaded & heavy, sorted(loaded & heavy)


@pytest.mark.parametrize(
    "command", [["validate", "bad.yaml"], ["run", "bad.yaml"], ["sweep", "bad.yaml", "--out", "out"]]
)
def test_a_file_that_fails_its_schema_is_refused_before_the_solvers_load(tmp_path, command):
    (tmp_path / "bad.yaml").write_text(BAD_FILE)
    loaded = _failing(tmp_path, *command)
    heavy = {*SOLVER_AND_PLOTS, *TABLES, *BEYOND_SCHEMA, *TERMINAL}
    assert not loaded & heavy, sorted(loaded & heavy)
    assert not (tmp_path / "out").exists()  # nothing created for a sweep that never started


def test_a_sweep_of_a_missing_file_starts_no_pool(tmp_path):
    loaded = _failing(tmp_path, "sweep", "missing.yaml")
    assert "seater_bench.runs.sweep" not in loaded and "casadi" not in loaded


@pytest.mark.slow  # a second a command (a fresh process)
@pytest.mark.parametrize(
    "command",
    [
        ["check", "empty"],
        ["leaderboard", "empty", "empty"],
        ["migrate", "empty"],
        ["worlds", "bad.yaml"],
        ["recommend", "bad.yaml"],
        ["margin", "bad.yaml"],
        ["bag-metrics", "missing.bag", "--scenario", "bad.yaml"],
        ["calibrate", "--out", "bad.yaml/profile.json"],
        ["ros", "controller", "bad.yaml"],
        ["ros", "sim", "bad.yaml"],
    ],
)
def test_every_other_command_refuses_its_input_before_its_heavy_layers_load(tmp_path, command):
    # (ros: on a machine without ROS, its absence is the one line; with ROS, the file's problem.)
    (tmp_path / "empty").mkdir()
    (tmp_path / "bad.yaml").write_text(BAD_FILE)
    loaded = _failing(tmp_path, *command)
    heavy = {*SOLVER_AND_PLOTS, *TABLES, *TERMINAL}
    assert not loaded & heavy, sorted(loaded & heavy)


@pytest.mark.slow  # 4 runs, then the CLI in a fresh process
def test_a_sweep_with_every_run_cached_loads_no_solver_and_starts_no_pool(tmp_path):
    """The fixed cost of a cached sweep: no pool booted, no solver check, no closed loop (what
    the index says is reused needs none), no table or plot libraries."""
    from seater_bench.runs.executors import ExecutorFactory
    from seater_bench.runs.study import sweep_configs

    config = tmp_path / "tiny.yaml"
    config.write_text(TINY)
    threads = ExecutorFactory(lambda runs: ThreadPoolExecutor(2), 2, "2 threads")
    (first,) = sweep_configs([config], out=tmp_path / "out", make_executor=threads)
    assert first.report.computed == 4
    said, loaded = _modules(tmp_path, "sweep", "tiny.yaml", "--out", "out", "--workers", "2", code=0)
    assert any("0 computed, 4 reused" in line for line in said), said
    heavy = {*SOLVER_AND_PLOTS, "pandas", "seater_bench.control.controller", "a forkserver process"}
    assert not loaded & heavy, sorted(loaded & heavy)


def test_a_sweep_with_runs_to_compute_starts_its_pool_early(tmp_path):
    """The converse: a config never swept boots the forkserver while the sweep loads."""
    from seater_bench.runs.executors import local_pool
    from seater_bench.runs.study import swept_whole
    from seater_bench.scenario.loading import load_scenario

    config = tmp_path / "tiny.yaml"
    config.write_text(TINY)
    assert not swept_whole(load_scenario(config), tmp_path / "out")
    calls = []
    factory = local_pool(1)
    object.__setattr__(factory, "warm_up", lambda: calls.append("boot"))
    factory.start_early(computing=False)
    assert calls == []
    factory.start_early()
    assert calls == ["boot"]


@pytest.mark.slow  # 4 runs
def test_the_solver_check_of_a_config_swept_before_runs_once_a_run_is_to_compute(tmp_path, monkeypatch):
    """A config swept whole before skips its solver check while its runs are found reused, and
    runs it (refusing the sweep before anything is computed) when some turn out to be missing."""
    from seater_bench.runs import study
    from seater_bench.runs.executors import ExecutorFactory

    config = tmp_path / "tiny.yaml"
    config.write_text(TINY)
    out = tmp_path / "out"
    threads = ExecutorFactory(lambda runs: ThreadPoolExecutor(2), 2, "2 threads")
    study.sweep_configs([config], out=out, make_executor=threads)
    checked = []

    def refuse(scenario):
        checked.append(scenario.name)
        return [(("controller", "solver"), "not on this build")]

    monkeypatch.setattr(study, "RUNNABLE", (refuse,))
    (again,) = study.sweep_configs([config], out=out, make_executor=threads)
    assert again.report.reused == 4 and checked == []
    for batch in (out / "batches").iterdir():
        batch.unlink()
    with pytest.raises(SeaterBenchError, match="controller.solver: not on this build"):
        study.sweep_configs([config], out=out, make_executor=threads)
    assert checked == ["tiny"] and not list((out / "batches").iterdir())


# (No "..": a path through a folder not yet made and back out is not a path a user gives.)
_PARTS = st.lists(st.sampled_from(["a", "b", "file", "."]), min_size=1, max_size=4)


@fuzz_settings(60)
@given(parts=_PARTS)
def test_check_writable_refuses_exactly_the_paths_a_file_cannot_be_written_at(tmp_path_factory, parts):
    """check_writable (calibrate --out) refuses a path iff writing a file there (its folders
    made first) fails, and creates nothing either way."""
    from seater_bench.files import check_writable

    root = tmp_path_factory.mktemp("w")
    (root / "file").write_text("x")
    (root / "a").mkdir()
    path = root.joinpath(*parts)
    before = sorted(root.rglob("*"))
    try:
        check_writable(path, "profile")
        refused = None
    except SeaterBenchError as exc:
        refused = str(exc)
    assert sorted(root.rglob("*")) == before
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text("profile")
        wrote = True
    except OSError:
        wrote = False
    assert (refused is None) == wrote, (parts, refused)
    if refused is not None:
        assert refused.startswith(f"{path}: cannot write profile: ") and "\n" not in refused


@pytest.mark.slow  # a fresh process importing the report (seconds)
def test_the_report_loads_without_scipy_which_only_a_leaderboard_needs():
    done = subprocess.run(
        [sys.executable, "-c", "import sys, seater_bench.report.html; print('scipy' in sys.modules)"],
        capture_output=True,
        text=True,
        timeout=120,
        check=True,
    )
    assert done.stdout.strip() == "False", done.stderr
