"""A command that fails on its input says so before it imports its heavy layers: counted in
modules imported (what the process has loaded when it exits), not in seconds, which a loaded
machine would make flaky. benchmarks/scale.py times the same commands."""

import json
import subprocess
import sys

import pytest

# Imported at exit: the CLI in a fresh process, its sys.modules written to stderr as JSON.
_CLI = (
    "import atexit, json, sys\n"
    "atexit.register(lambda: sys.stderr.write('\\nMODULES ' + json.dumps(sorted(sys.modules)) + '\\n'))\n"
    "from seater_bench.cli import main\n"
    "sys.argv[0] = 'seater-bench'\n"
    "main()\n"
)
# Each seconds to import (on the machine of results/scale.md); none is needed to refuse an input.
SOLVER_AND_PLOTS = ("casadi", "matplotlib", "seater_bench.sim.closed_loop", "seater_bench.report.html")
TABLES = ("pandas", "pyarrow", "seater_bench.report.plots", "seater_bench.analysis.compare")
BAD_FILE = "name: bad\ngrid:\n  dt_s: [0.5, -0.1]\n  horizon: [5]\ntargets: [[1, 0, 0]]\n"


def _failing(tmp_path, *args):
    """Run `seater-bench ARGS` in tmp_path; it must exit 2 in one line. The modules it imported."""
    done = subprocess.run(
        [sys.executable, "-c", _CLI, *map(str, args)],
        capture_output=True,
        text=True,
        cwd=tmp_path,
        timeout=120,
    )
    lines = [line for line in done.stderr.splitlines() if line.strip()]
    assert done.returncode == 2, done.stderr
    assert lines[0].startswith("error:") and lines[1].startswith("MODULES "), done.stderr
    return set(json.loads(lines[1].removeprefix("MODULES ")))


@pytest.mark.parametrize(
    "command",
    [["report", "empty"], ["plot", "empty"], ["table", "empty"], ["compare", "empty", "empty"]],
)
def test_a_folder_with_no_results_is_refused_before_the_report_loads(tmp_path, command):
    (tmp_path / "empty").mkdir()
    loaded = _failing(tmp_path, *command)
    assert not loaded & {*SOLVER_AND_PLOTS, *TABLES}, sorted(loaded & {*SOLVER_AND_PLOTS, *TABLES})


@pytest.mark.parametrize(
    "command", [["validate", "bad.yaml"], ["run", "bad.yaml"], ["sweep", "bad.yaml", "--out", "out"]]
)
def test_a_file_that_fails_its_schema_is_refused_before_the_solvers_load(tmp_path, command):
    (tmp_path / "bad.yaml").write_text(BAD_FILE)
    loaded = _failing(tmp_path, *command)
    assert not loaded & {*SOLVER_AND_PLOTS, *TABLES}, sorted(loaded & {*SOLVER_AND_PLOTS, *TABLES})
    assert not (tmp_path / "out").exists()  # nothing created for a sweep that never started


def test_a_sweep_of_a_missing_file_starts_no_pool(tmp_path):
    loaded = _failing(tmp_path, "sweep", "missing.yaml")
    assert "seater_bench.runs.sweep" not in loaded and "casadi" not in loaded
