"""Benchmarks no other test runs stay runnable: the scaling study in its smoke mode, the
rockit peer, the noise probe, the max_obstacles measurement."""

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from seater_bench import load_scenario, run_spec
from seater_bench.control.factory import build_controller
from seater_bench.control.ocp import Structure
from seater_bench.control.protocol import StepProblem

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "benchmarks"))


def run_smoke(script: str, output: Path, tmp_path: Path) -> Path:
    """benchmarks/<script> --smoke --output <output>, in a clean environment with its own cache."""
    subprocess.run(
        [sys.executable, str(ROOT / "benchmarks" / script), "--smoke", "--output", str(output)],
        check=True,
        timeout=600,
        capture_output=True,
        env={
            "SEATER_BENCH_CACHE_DIR": str(tmp_path / "cache"),
            "PATH": "/usr/bin:/bin",
            "HOME": str(tmp_path),
        },
    )
    return output


@pytest.mark.slow
def test_scaling_smoke_writes_the_plot_and_both_tables(tmp_path):
    output = run_smoke("scaling.py", tmp_path / "scaling.md", tmp_path)
    text = output.read_text()
    assert output.with_suffix(".png").stat().st_size > 10_000
    rows = [line for line in text.splitlines() if line.startswith(("| 5 |", "| 10 |", "| 0 |", "| 2 |"))]
    assert len(rows) == 4
    for row in rows:  # three variants, each a positive time in ms
        times = [float(cell) for cell in row.strip("|").split("|")[1:]]
        assert len(times) == 3 and all(t > 0 for t in times)


@pytest.mark.slow
def test_obstacles_k_smoke_writes_the_ratio_and_one_row_per_k(tmp_path):
    text = run_smoke("obstacles_k.py", tmp_path / "obstacles-k.md", tmp_path).read_text()
    assert "Median solve time ratio (world K = 8 / cell): " in text and "CPU: " in text
    rows = [line for line in text.splitlines() if line.startswith(("| 0.5, 20 |", "| 0.2, 25 |"))]
    assert [row.split("|")[2].strip() for row in rows] == ["4", "8", "16", "every"] * 2


@pytest.mark.slow
def test_guidance_smoke_writes_one_row_per_guidance(tmp_path):
    text = run_smoke("guidance.py", tmp_path / "guidance.md", tmp_path).read_text()
    rows = [line for line in text.splitlines() if "| worlds-corridor.yaml:fast | 0.5, 20 |" in line]
    assert [row.split("|")[4].strip() for row in rows] == ["none", "waypoints", "path"]
    assert all(row.split("|")[5].strip().endswith("/ 1") for row in rows) and "CPU: " in text


@pytest.mark.slow
def test_rockit_peer_finds_our_optimum():
    peer_rockit = pytest.importorskip("peer_rockit")
    if peer_rockit.available():
        pytest.skip(peer_rockit.available())
    spec = run_spec(load_scenario(ROOT / "configs" / "obstacles.yaml"), 0.5, 10, 0, 0)
    start = np.array([0.2, -0.1, 0.3])
    obstacles = np.array([(o.x, o.y, r) for o, r in zip(spec.obstacles, spec.keep_out_radii_m)])
    problem = StepProblem(start, np.array(spec.target), obstacles, spec.vehicle)
    plan = peer_rockit.RockitController(spec).solve(problem)
    ours = build_controller(Structure.of(spec)).solve(problem)
    assert plan.success and ours.success
    assert plan.cost == pytest.approx(ours.cost, rel=1e-5)
    np.testing.assert_allclose(plan.controls, ours.controls, atol=1e-4)


def test_noise_probe_is_a_fixed_computation_of_the_length_asked(tmp_path, monkeypatch):
    monkeypatch.setenv("SEATER_BENCH_CACHE_DIR", str(tmp_path / "cache"))
    import noise_probe

    probe = noise_probe.NoiseProbe(100e-6)
    sample = probe.solve(None, None, None)  # what bench_cell reads of a plan
    assert sample.success and sample.phases is None and sample.solve_time_s > 0
    # Its length is work, not a deadline: 8 times the chain takes longer (medians: robust to load).
    short = np.median([probe.solve(None, None, None).solve_time_s for _ in range(21)])
    probe.iterations *= 8
    long = np.median([probe.solve(None, None, None).solve_time_s for _ in range(21)])
    assert long > 3 * short


@pytest.mark.slow
def test_million_study_in_slices_smoke_resumes_each_slice_and_writes_the_page(tmp_path):
    # 2 seeds in 2 slices (120 runs): slice 2 reuses slice 1's 60 runs and computes 60 more.
    output = tmp_path / "million.md"
    done = subprocess.run(
        [sys.executable, str(ROOT / "benchmarks/scale_million.py"), "--seeds", "2", "--slices", "2"]
        + ["--scratch", str(tmp_path), "--output", str(output)],
        check=True,
        timeout=600,
        capture_output=True,
        text=True,
        env={
            "SEATER_BENCH_CACHE_DIR": str(tmp_path / "cache"),
            "PATH": "/usr/bin:/bin",
            "HOME": str(tmp_path),
        },
    )
    text = output.read_text()
    slices = [line for line in text.splitlines() if line.startswith(("| 1 |", "| 2 |"))]
    assert [line.split("|")[2].strip() for line in slices] == ["60", "120"]  # runs in the folder
    for command in ("everything reused", "`table`", "`report`", "`compare A A`"):
        assert sum(command in line and line.startswith("| ") for line in text.splitlines()) == 1, command
    assert "16 workers would compute about" in text
    assert not list(tmp_path.glob("seater-bench-million-*"))  # the scratch folder removed
    assert '"whole": true' in done.stdout
