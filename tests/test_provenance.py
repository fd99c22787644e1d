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
            str(ROOT / "configs/table1-fast.yaml"),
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


# Each damage makes the package be parsed again: make test-fast tries the first, make test all.
DAMAGED_CACHE = [
    "{not json",
    *(pytest.param(damaged, marks=pytest.mark.slow) for damaged in ('{"runs.sweep": 1}', "[1, 2]", "")),
    pytest.param("[" * 100_000, id="deep", marks=pytest.mark.slow),
]


@pytest.mark.parametrize("damaged", DAMAGED_CACHE)
def test_a_damaged_code_hash_cache_is_computed_again(tmp_path, monkeypatch, damaged):
    """The cache of the modules a run can reach is only a cache: any damaged entry gives the
    same sources as no cache at all."""
    from seater_bench.runs import provenance

    monkeypatch.setenv("SEATER_BENCH_CACHE_DIR", str(tmp_path))
    provenance.result_sources.cache_clear()
    try:
        fresh = provenance.result_sources()
        (entry,) = (tmp_path / "code-hash").glob("*.json")
        entry.write_text(damaged)
        provenance.result_sources.cache_clear()
        assert provenance.result_sources() == fresh, damaged[:20]
        rewritten = json.loads(entry.read_text())
        assert rewritten and all(isinstance(name, str) for name in rewritten)
    finally:
        provenance.result_sources.cache_clear()
