"""Two clocks per solve, the real-time rule's clock choice, replay, per-phase times, the manifest's
machine state and the gate's reference ratio (see docs/timing.md)."""

import json
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from seater_bench import SeaterBenchError, expand, parse_scenario
from seater_bench.control.factory import build_controller, get_controller
from seater_bench.control.nmpc_policy import NMPC
from seater_bench.control.ocp import Structure
from seater_bench.runs.machine import overload_note, reference_cpu_time
from seater_bench.runs.runs_csv import load_results
from seater_bench.runs.store import ResultStore
from seater_bench.runs.sweep import run_sweep
from seater_bench.sim.closed_loop import _SlowStep, keep_slowest, simulate
from seater_bench.sim.metrics import replay_max, verdict
from tests.helpers import MINIMAL_YAML

ROOT = Path(__file__).resolve().parent.parent
# Longer than dt 0.5 s; other steps stay far below dt even on a heavily loaded test machine.
SLEEP_S = 0.6


def spec_at(dt=0.1, horizon=10, extra=""):
    text = MINIMAL_YAML.replace("[0.5]", f"[{dt}]").replace("[10]", f"[{horizon}]")
    return expand(parse_scenario(text + extra))[0]


def with_clock(spec, clock: str):
    return spec.model_copy(
        update={"thresholds": spec.thresholds.model_copy(update={"real_time_clock": clock})}
    )


def test_thread_cpu_time_excludes_a_sleep():
    cpu, wall = time.thread_time_ns(), time.perf_counter()
    time.sleep(0.2)
    assert time.perf_counter() - wall >= 0.2
    assert (time.thread_time_ns() - cpu) * 1e-9 < 0.02


@pytest.fixture
def sleepy_solver(monkeypatch):
    """The cached IPOPT of spec_at() with a sleep inside its 4th solver call (inside the timed
    region: the wall clock sees it, this thread's CPU time does not; a replay does not repeat it)."""
    spec = spec_at(dt=0.5)
    controller, _ = get_controller(Structure.of(spec))
    inner, calls = controller.solver, []

    def solver(**kwargs):
        calls.append(1)
        if len(calls) == 4:
            time.sleep(SLEEP_S)
        return inner(**kwargs)

    solver.stats = inner.stats
    monkeypatch.setattr(controller, "solver", solver)
    return spec


def test_a_sleep_in_one_solve_fails_the_wall_rule_only(sleepy_solver):
    spec = with_clock(sleepy_solver, "replay")
    result = simulate(spec)
    m, trajectory = result.metrics, result.trajectory
    assert m["solve_time_max_s"] >= SLEEP_S > spec.dt_s  # the sleep, on the wall clock
    assert m["solve_cpu_time_max_s"] < spec.dt_s, trajectory.cpu_solve_times
    assert m["solve_time_replay_max_s"] < spec.dt_s, (trajectory.solve_times, trajectory.replay_times)
    assert 3 in trajectory.replay_steps  # the slept step (index 3) was among the replayed ones
    assert m["deadline_misses_wall"] == 1 and m["deadline_misses_cpu"] == 0
    # This run was judged on the replay clock, and says so.
    assert m["real_time_clock"] == "replay" and "real_time" not in m["fail_reasons"].split(";")
    # The same measured run under each rule.
    assert verdict(m, with_clock(spec, "wall")).reasons == ("real_time",)
    assert verdict(m, with_clock(spec, "cpu")).clock == "cpu"
    assert "real_time" not in verdict(m, with_clock(spec, "cpu")).reasons
    assert "real_time" not in verdict(m, with_clock(spec, "replay")).reasons


def test_replay_max_counts_steps_that_were_not_replayed():
    wall = np.array([1.0, 9.0, 2.0, 8.0, 3.0])
    # Steps 1 and 3 replayed at 1.5 and 8.5 (min with their own 8.0): 8.0; the rest as measured.
    assert replay_max(wall, np.array([1, 3]), np.array([1.5, 8.5])) == 8.0
    assert replay_max(wall, np.array([1, 3]), np.array([1.5, 0.5])) == 3.0  # step 4, not replayed
    assert replay_max(wall, np.array([], dtype=int), np.array([])) == 9.0
    assert replay_max(np.array([]), np.array([], dtype=int), np.array([])) == 0.0


def test_keep_slowest_holds_the_k_slowest_steps():
    heap = []
    times = [0.3, 0.1, 0.9, 0.5, 0.2, 0.8, 0.4]
    for k, t in enumerate(times):
        keep_slowest(heap, 3, _SlowStep(t, k, None, None))
    assert sorted(s.k for s in heap) == [2, 3, 5]
    keep_slowest(heap, 0, _SlowStep(1.0, 9, None, None))
    assert len(heap) == 3


def test_clock_field_default_and_run_ids():
    spec = spec_at()
    assert spec.thresholds.real_time_clock == "cpu" and spec.model_version == "5"
    wall, replay = with_clock(spec, "wall"), with_clock(spec, "replay")
    assert len({spec.run_id, wall.run_id, replay.run_id}) == 3
    assert len({spec.case_id, wall.case_id, replay.case_id}) == 3  # the rule is part of the task

    def steps(s, k):
        return s.model_copy(update={"thresholds": s.thresholds.model_copy(update={"replay_steps": k})})

    # Every field counts: the replay settings decide what is measured under any clock.
    assert steps(replay, 7).run_id != replay.run_id
    assert steps(spec, 7).run_id != spec.run_id
    with pytest.raises(SeaterBenchError, match="real_time_clock"):
        parse_scenario(MINIMAL_YAML + "thresholds: {real_time_clock: sundial}\n")


def test_sqp_phases_add_up_to_the_solve():
    spec = spec_at(extra="controller: {solver: sqp_gn, qp_solver: daqp, sqp_max_iter: 3}\n")
    result = simulate(spec)
    phases, m = result.trajectory.phase_times, result.metrics
    assert phases.shape == (m["steps"], 3) and (phases > 0).all()
    # Linearisation + QP lie inside the timed solver loop, which lies inside solve().
    assert (phases[:, 0] + phases[:, 1] <= result.trajectory.solve_times + 1e-9).all()
    assert m["sqp_linearise_time_total_s"] + m["sqp_qp_time_total_s"] <= m["solve_time_total_s"] + 1e-9
    assert m["sqp_python_time_total_s"] > 0
    assert "sqp_qp_time_total_s" not in simulate(spec_at()).metrics  # IPOPT: no phases


def test_simulate_takes_a_controller_object():
    spec = spec_at()
    own = build_controller(Structure.of(spec))
    given, cached = simulate(spec, controller=NMPC(own)), simulate(spec)
    assert np.array_equal(given.trajectory.true_states, cached.trajectory.true_states)
    assert given.metrics["solver_build_time_s"] == own.build_time_s


def test_manifest_carries_the_machine_state_and_a_reference_solve(tmp_path):
    specs = [spec_at(0.5, 5)]
    run_sweep(specs, ResultStore(tmp_path), max_in_flight=1)
    manifest = json.loads((tmp_path / "manifest.json").read_text())
    for when in ("start", "end"):
        state = manifest["machine"][when]
        assert len(state["load_average"]) == 3 and state["cpu_count"] >= 1
        assert "frequency_governor" in state and state["cpu_model"]
    reference = manifest["reference_solve"]
    assert 0 < reference["cpu_min_s"] and 0 < reference["wall_min_s"] < 1.0
    runs = load_results(tmp_path)
    assert runs.loc[0, "real_time_clock"] == "cpu"
    assert runs.loc[0, "real_time_max_s"] == runs.loc[0, "solve_cpu_time_max_s"]
    # The ratio's reference is the one timed in the run's worker, under the sweep's concurrency.
    worker_reference = runs.loc[0, "reference_cpu_time_s"]
    assert 0.2 * reference_cpu_time(reference) < worker_reference < 5 * reference_cpu_time(reference)
    expected = runs.loc[0, "solve_cpu_time_median_s"] / worker_reference
    assert runs.loc[0, "solve_time_ratio"] == pytest.approx(expected)


def test_overload_note():
    machine = {"cpu_count": 2, "usable_cores": 2, "start": {"load_average": [1.5, 1, 1]}}
    assert overload_note({"machine": {**machine, "end": {"load_average": [1.9, 1, 1]}}}) is None
    note = overload_note({"machine": {**machine, "end": {"load_average": [3.5, 2, 1]}}})
    assert "3.5 at the end" in note and "2 cores" in note
    assert overload_note({}) is None


@pytest.mark.slow
def test_bench_smoke_runs_the_variants_and_the_peer(tmp_path):
    out = tmp_path / "smoke.md"
    done = subprocess.run(
        [sys.executable, str(ROOT / "benchmarks" / "bench.py"), "--smoke", "--output", str(out)],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert done.returncode == 0, done.stderr[-2000:]
    text = out.read_text()
    for row in ("| ss-ipopt-cold |", "| ss-rti-daqp |", "| do-mpc (ms, ipopt) |"):
        assert row in text
    assert "Per-phase breakdown" in text


def test_realtime_agreement_counts_per_rule():
    import importlib.util

    path = ROOT / "benchmarks" / "realtime_agreement.py"
    module_spec = importlib.util.spec_from_file_location("realtime_agreement", path)
    agreement = importlib.util.module_from_spec(module_spec)
    module_spec.loader.exec_module(agreement)

    def runs(wall, cpu, replay):
        return agreement.rule_verdicts(
            pd.DataFrame(
                {
                    "run_id": ["a", "b", "c"],
                    "status": ["ok"] * 3,
                    "dt_s": [0.01] * 3,
                    "solve_time_max_s": wall,
                    "solve_cpu_time_max_s": cpu,
                    "solve_time_replay_max_s": replay,
                }
            )
        )

    quiet = runs([0.005, 0.009, 0.02], [0.004, 0.004, 0.004], [0.005, 0.009, 0.009])
    loaded = runs([0.03, 0.009, 0.05], [0.005, 0.005, 0.005], [0.005, 0.012, 0.009])
    table = agreement.agreement(quiet, loaded).set_index("rule")
    assert table.loc["wall", "agree"] == 2 and table.loc["wall", "real_time failures (loaded)"] == 2
    assert table.loc["cpu", "agreement"] == 1.0 and table.loc["cpu", "real_time failures (quiet)"] == 0
    assert table.loc["replay", "agree"] == 2 and table.loc["replay", "runs"] == 3
    assert agreement.row_specs(1)[0].dt_s == 0.01 and len(agreement.row_specs(1)) == 15


@pytest.mark.slow
@pytest.mark.serial  # its verdict reads CPU times: beside four test workers it failed (1.43x, not 1.6x)
def test_a_controller_twice_as_slow_fails_the_gate(monkeypatch):
    from seater_bench.analysis.regression import REGRESSED, compare_speed
    from seater_bench.runs.machine import reference_solve
    from seater_bench.runs.sweep import execute, with_time_ratio
    from seater_bench.scenario.schema import RegressionTolerances

    spec = spec_at(dt=0.1, horizon=15)
    reference = reference_solve()
    execute(spec)  # build and warm the cached solver

    controller, _ = get_controller(Structure.of(spec))
    inner = controller.solver

    def twice_as_slow(**kwargs):  # spins for as long as the solve took: 2x the CPU time
        started = time.thread_time()
        solution = inner(**kwargs)
        spent = time.thread_time() - started
        while time.thread_time() - started < 2 * spent:
            pass
        return solution

    twice_as_slow.stats = inner.stats
    # Normal and slowed runs alternate, three of each, and each side keeps its fastest: a spell of
    # load on the machine (the CPU clock counts the hypervisor's time too) slows both alike.
    measured: dict[bool, list[pd.Series]] = {False: [], True: []}
    for _ in range(3):
        for slow in (False, True):
            monkeypatch.setattr(controller, "solver", twice_as_slow if slow else inner)
            measured[slow].append(pd.Series(with_time_ratio(execute(spec)[0], reference).row()))
    rows = [min(measured[slow], key=lambda row: row["solve_time_ratio"]) for slow in (False, True)]
    assert rows[1]["solve_time_ratio"] > 1.6 * rows[0]["solve_time_ratio"]
    normal, slowed = (pd.DataFrame([row.to_dict() | {"case_id": "c"}]) for row in rows)
    [(_, _, outcome, change)] = compare_speed(slowed, normal, RegressionTolerances())
    assert outcome == REGRESSED and change.startswith("solve_time_ratio"), change


def test_slow_list_takes_the_tests_over_the_threshold_ids_with_spaces_too(tmp_path):
    # make slow-list pipes pytest's --durations report into benchmarks/slow_tests.py
    report = "\n".join(
        [
            "0.70s call     tests/test_a.py::test_x[a b]",
            "0.20s setup    tests/test_a.py::test_x[a b]",
            "0.30s call     tests/test_b.py::test_y",
            "(12 durations < 0.01s hidden.)",
        ]
    )
    listed = tmp_path / "slow.txt"
    listed.write_text("# header\ntests/test_c.py::test_kept\n")
    script = [sys.executable, str(ROOT / "benchmarks" / "slow_tests.py")]
    done = subprocess.run([*script, "0.5", str(listed)], input=report, capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    names = [line for line in listed.read_text().splitlines() if not line.startswith("#")]
    assert names == ["tests/test_a.py::test_x[a b]", "tests/test_c.py::test_kept"]  # 0.9 s; kept
    usage = subprocess.run([*script, "--help"], capture_output=True, text=True)
    assert usage.returncode == 2 and usage.stderr.startswith("usage: ")
