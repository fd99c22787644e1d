"""The code hash and the run ids see a one-byte change to the compiled controller's C sources."""

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
PACKAGE = ROOT / "seater_bench"

# In a process that imports the package from sys.argv[1]: the code hash, the run id of one fast
# run, and how a sweep of it into the results folder sys.argv[2] went.
SWEEP_ONE_FAST_RUN = """
import json, sys
sys.path.insert(0, sys.argv[1])
from seater_bench import load_scenario, run_spec, run_sweep
from seater_bench.runs.provenance import code_hash
spec = run_spec(load_scenario(sys.argv[3]), dt_s=0.5, horizon=10, target_index=0, seed=0)
spec = spec.model_copy(update={"stop": spec.stop.model_copy(update={"max_time_s": 2.0})})
report = run_sweep([spec], sys.argv[2])
assert __import__("seater_bench").__file__.startswith(sys.argv[1]), "imported the wrong copy"
print(json.dumps({"code_hash": code_hash(), "run_id": spec.run_id, "computed": report.computed,
                  "reused": report.reused}))
"""


def sweep_one_fast_run(package_parent: Path, results: Path) -> dict:
    done = subprocess.run(
        [
            sys.executable,
            "-c",
            SWEEP_ONE_FAST_RUN,
            str(package_parent),
            str(results),
            str(ROOT / "configs/table1.yaml:fast"),
        ],
        capture_output=True,
        text=True,
        timeout=300,
        env={k: v for k, v in os.environ.items() if k != "PYTHONPATH"},
        cwd=package_parent,
    )
    assert done.returncode == 0, done.stderr[-2000:]
    return json.loads(done.stdout.strip().splitlines()[-1])


@pytest.mark.slow
def test_a_one_byte_change_to_a_c_source_recomputes_a_fast_run(tmp_path):
    original, edited = tmp_path / "original", tmp_path / "edited"
    for copy in (original, edited):
        shutil.copytree(PACKAGE, copy / "seater_bench", ignore=shutil.ignore_patterns("__pycache__"))
    source = edited / "seater_bench" / "control" / "rti" / "rti_qp.c"
    source.write_bytes(source.read_bytes() + b"\n")  # one byte, and no change to what it computes
    results = tmp_path / "results"

    first = sweep_one_fast_run(original, results)
    again = sweep_one_fast_run(original, results)
    changed = sweep_one_fast_run(edited, results)

    assert (first["computed"], again["computed"], again["reused"]) == (1, 0, 1)  # the cache works
    assert changed["code_hash"] != first["code_hash"]
    assert changed["run_id"] != first["run_id"]
    assert (changed["computed"], changed["reused"]) == (1, 0)  # recomputed, not reused with a warning


class _Client:
    """What check_workers asks of a Dask client: run(fingerprint) on every worker."""

    def __init__(self, answers):
        self.answers = answers

    def run(self, function, on_error):
        return self.answers


def test_a_worker_on_another_casadi_or_on_the_daqp_fallback_is_refused_in_one_line():
    from seater_bench.errors import SeaterBenchError
    from seater_bench.runs.provenance import check_workers, fingerprint

    ours = fingerprint()
    check_workers(_Client({"tcp://127.0.0.1:1": dict(ours)}))  # the same stack: accepted
    for field, value in (("casadi", "9.9.9"), ("daqp", "unverified")):
        theirs = {**ours, field: value}
        with pytest.raises(SeaterBenchError) as caught:
            check_workers(_Client({"tcp://127.0.0.1:1": theirs}))
        line = str(caught.value)
        assert "\n" not in line and line.startswith("Dask worker tcp://127.0.0.1:1 runs seater-bench")
        assert (f"CasADi {value}" if field == "casadi" else f"DAQP {value}") in line


def test_the_run_id_covers_the_casadi_version_and_the_daqp_check(monkeypatch):
    from seater_bench import load_scenario, run_spec, solver_stack

    fast = run_spec(load_scenario(ROOT / "configs/table1.yaml:fast"), 0.1, 10, 0, 0)
    paper = run_spec(load_scenario(ROOT / "configs/table1.yaml"), 0.1, 10, 0, 0)
    from seater_bench.scenario.named_axes import variants

    study = variants(load_scenario(ROOT / "configs/table1.yaml:baselines"))
    mppi = run_spec(next(v for labels, v in study if labels["controller_name"] == "mppi"), 0.1, 10, 0, 0)
    ids = [spec.run_id for spec in (fast, paper, mppi)]
    for stack in (("9.9.9", True), (solver_stack.casadi_version(), False)):
        monkeypatch.setattr(solver_stack, "stack_identity", lambda stack=stack: stack)
        again = [spec.model_copy().run_id for spec in (fast, paper, mppi)]
        assert again[0] != ids[0]  # compiled: CasADi and the DAQP check
        assert (again[1] != ids[1]) == (stack[0] == "9.9.9")  # IPOPT: CasADi only
        assert again[2] == ids[2]  # numpy's MPPI: neither
