"""Sweeps on a real Dask cluster: LocalClusters of worker processes, on loopback only."""

import logging
import os
import signal
import sys
from concurrent.futures import Executor

import pytest
from typer.testing import CliRunner

from seater_bench.cli import app
from seater_bench.errors import SeaterBenchError
from seater_bench.runs.executors import dask_cluster, local_pool
from seater_bench.runs.runs_csv import load_results
from seater_bench.runs.store import ResultStore
from seater_bench.runs.sweep import execute, execute_batch, run_sweep
from tests.helpers import SMALL, assert_same_results, committed_runs, small_specs, statuses, write

distributed = pytest.importorskip("distributed")
pytestmark = [pytest.mark.dask, pytest.mark.slow]


def local_cluster(**scheduler_kwargs):
    return distributed.LocalCluster(
        n_workers=2,
        threads_per_worker=1,
        processes=True,
        host="127.0.0.1",
        dashboard_address=None,
        silence_logs=logging.ERROR,
        scheduler_kwargs={"dashboard_address": "127.0.0.1:0", **scheduler_kwargs},  # HTTP: free port
    )


@pytest.fixture(scope="module")
def cluster():
    with local_cluster() as running:
        yield running


def test_cluster_gives_the_local_pools_metrics_and_trajectories(tmp_path, cluster):
    specs = small_specs()[:8]
    pool = run_sweep(specs, ResultStore(tmp_path / "pool"), local_pool(2), max_in_flight=2)
    dask = run_sweep(
        specs, ResultStore(tmp_path / "dask"), dask_cluster(cluster.scheduler_address), max_in_flight=8
    )
    assert pool.computed == dask.computed == 8 and pool.failed == dask.failed == 0
    assert_same_results(tmp_path / "pool", tmp_path / "dask", specs)


def test_resume_against_the_cluster_reuses_everything_and_force_recomputes(tmp_path, cluster):
    specs = small_specs()[:4]
    store = ResultStore(tmp_path)
    make = dask_cluster(cluster.scheduler_address)
    first = run_sweep(specs, store, make, max_in_flight=4)
    again = run_sweep(specs, store, make, max_in_flight=4)
    forced = run_sweep(specs, store, make, max_in_flight=4, force=True)
    assert (first.computed, again.computed, again.reused, forced.computed) == (4, 0, 4, 4)


def test_identical_submissions_are_separate_tasks(cluster):
    # Dask's default pure=True would key both calls by a hash of (execute, spec) and run it once.
    spec = small_specs()[0]
    executor = dask_cluster(cluster.scheduler_address)()
    try:
        first, second = (executor.submit(execute, spec, None) for _ in range(2))
        (a, _), (b, _) = first.result(timeout=60), second.result(timeout=60)
    finally:
        executor.shutdown()
    assert a.status == b.status == "ok"
    assert a.metrics["wall_time_s"] != b.metrics["wall_time_s"]  # two runs, two clocks


def test_a_worker_killed_mid_sweep_loses_and_duplicates_nothing(tmp_path):
    specs = small_specs()  # 16 runs, dt 0.1 (the longer ones) first
    store = ResultStore(tmp_path)
    settled, killed = [], {}
    with local_cluster() as fragile, distributed.Client(fragile) as observer:

        def kill_a_busy_worker_once(record, reused):
            settled.append(record.run_id)
            if killed:
                return
            busy = [address for address, keys in observer.processing().items() if keys]
            address = busy[0]
            killed["key"] = observer.processing()[address][0]
            killed["pid"] = observer.run(os.getpid, workers=[address])[address]
            os.kill(killed["pid"], signal.SIGKILL)

        report = run_sweep(
            specs,
            store,
            dask_cluster(fragile.scheduler_address),
            max_in_flight=16,
            on_record=kill_a_busy_worker_once,
        )
        # The run that was on the killed worker went back to processing: Dask ran it again.
        story = [event for event in fragile.scheduler.story(killed["key"]) if event[2] == "processing"]
        pids = observer.run(os.getpid).values()
    assert len(story) >= 2
    assert killed["pid"] not in pids  # the nanny replaced the process
    assert sorted(settled) == sorted(s.run_id for s in specs)  # each run settled exactly once
    assert set(statuses(tmp_path).values()) == {"ok"} and report.computed == 16
    assert committed_runs(tmp_path) == 16 and len(load_results(tmp_path)) == 16


def _die_on_target_1(specs, *args):
    if any(spec.target_index == 1 and spec.seed == 1 for spec in specs):
        os.kill(os.getpid(), signal.SIGKILL)
    return execute_batch(specs, *args)


class Killing(Executor):
    """A Dask executor whose worker SIGKILLs itself on batches with chosen runs."""

    def __init__(self, inner):
        self.inner = inner

    def submit(self, fn, *args, **kwargs):
        return self.inner.submit(_die_on_target_1, *args, **kwargs)

    def shutdown(self, wait=True, *, cancel_futures=False):
        self.inner.shutdown(wait, cancel_futures=cancel_futures)


def test_a_run_that_keeps_killing_its_worker_is_recorded_as_crashed(tmp_path):
    specs = small_specs()[:8]  # dt 0.5: N 5 and 10, targets 0 and 1, seeds 0 and 1
    killers = {s.run_id for s in specs if s.target_index == 1 and s.seed == 1}
    store = ResultStore(tmp_path)
    # allowed_failures=1: Dask reruns a task whose worker died once, gives up (KilledWorker) the second time.
    with local_cluster(allowed_failures=1) as fragile:
        make = dask_cluster(fragile.scheduler_address)
        report = run_sweep(specs, store, lambda: Killing(make()), max_in_flight=8)
        found = statuses(tmp_path)
        crashed = {run_id for run_id, status in found.items() if status == "crashed"}
        # Dask cannot tell a killer from a run that was on (or queued at) the same worker when it
        # died: each counts a failure, so a neighbour can be given up on too. All others are ok.
        assert killers <= crashed and len(found) == 8 and report.computed == 8
        assert {status for run_id, status in found.items() if run_id not in crashed} == {"ok"}
        assert all("KilledWorker" in record.error for record in report.failures)
        assert {record.run_id for record in report.failures} == crashed
        # Crashed runs are not cached: a rerun (here without the killing) does just those, ok.
        rerun = run_sweep(specs, store, make, max_in_flight=8)
    assert (rerun.computed, rerun.reused, rerun.failed) == (len(crashed), 8 - len(crashed), 0)


# --- the command line -------------------------------------------------------------------------

runner = CliRunner()


def test_cli_sweeps_on_its_own_local_cluster_and_resumes(tmp_path):
    config = write(tmp_path, "small.yaml", SMALL.replace("seeds: 2", "seeds: 1").replace("0.5, 0.1", "0.5"))
    out = tmp_path / "out"
    args = ["sweep", str(config), "--out", str(out), "--executor", "dask", "--workers", "2"]
    first = runner.invoke(app, args)
    assert first.exit_code == 0, first.output
    printed = " ".join(first.stdout.split())  # rich wraps long lines
    assert "(Dask LocalCluster, 2 workers)" in printed and "done: 4 computed, 0 reused" in printed
    again = runner.invoke(app, args)
    assert again.exit_code == 0 and "done: 0 computed, 4 reused, 0 failed" in " ".join(again.stdout.split())
    assert len(load_results(out)) == 4


def test_cli_explains_bad_executor_options(tmp_path, monkeypatch):
    import dask

    config = write(tmp_path, "small.yaml", SMALL)
    sweep = ["sweep", str(config), "--out", str(tmp_path / "out")]
    cases = [
        (["--executor", "ray"], "--executor: expected local or dask, got 'ray'"),
        (
            ["--address", "tcp://127.0.0.1:8786"],
            "--address is the Dask scheduler to use: it needs --executor dask",
        ),
        (["--executor", "dask", "--address", "tcp://127.0.0.1:1", "--workers", "2"], "--workers sizes"),
    ]
    # Nothing listens on port 1 of loopback: connecting fails (after a 1 s connect timeout).
    with dask.config.set({"distributed.comm.timeouts.connect": "1s"}):
        cases.append(
            (
                ["--executor", "dask", "--address", "tcp://127.0.0.1:1"],
                "--address tcp://127.0.0.1:1: cannot connect",
            )
        )
        for extra, message in cases:
            result = runner.invoke(app, sweep + extra)
            assert result.exit_code == 2 and message in " ".join(result.stderr.split()), (
                extra,
                result.output,
            )
            assert "Traceback" not in result.output
    # Without the extra installed: one line saying how to install it.
    monkeypatch.setitem(sys.modules, "distributed", None)  # makes `import distributed` fail
    with pytest.raises(SeaterBenchError, match=r"pip install 'seater-bench\[dask\]'"):
        dask_cluster()
    result = runner.invoke(app, sweep + ["--executor", "dask"])
    assert result.exit_code == 2 and "pip install 'seater-bench[dask]'" in result.stderr


def test_cli_help_documents_the_new_options():
    result = runner.invoke(app, ["sweep", "--help"])
    assert result.exit_code == 0
    for text in ("--executor", "--address", "tcp://HOST:8786", "LocalCluster"):
        assert text in result.output


ACTUATED = """\
name: actuated
grid: {dt_s: [0.1], horizon: [10]}
start: [0.0, 0.0, 0.0]
targets: [[1.5, 0.5, 0.0], [1.0, -1.0, 0.0]]
controller: {kind: pure_pursuit}
noise: {control_rel: 0.1, localisation_sigma_m: 0.02, seeds: 2}
plant: {actuator: {delay_s: 0.25, tau_s: 0.2, accel_max_per_s2: 1.0, noise_sigma: 0.02}}
stop: {max_time_s: 8.0}
"""


def test_command_hashes_are_identical_on_1_and_2_workers_and_dask(tmp_path, cluster):
    # `check --identical` against the 1-worker sweep: every command of every run the same bits
    # on 2 workers and on the cluster (noise, actuator delay and its noise stream included).
    from seater_bench import expand, parse_scenario

    specs = expand(parse_scenario(ACTUATED))
    makers = {"one": local_pool(1), "two": local_pool(2), "dask": dask_cluster(cluster.scheduler_address)}
    for name, make in makers.items():
        assert run_sweep(specs, ResultStore(tmp_path / name), make).computed == len(specs) == 4
    baseline = tmp_path / "one.csv"
    runner = CliRunner()
    written = runner.invoke(
        app, ["check", str(tmp_path / "one"), "--baseline", str(baseline), "--update-baseline"]
    )
    assert written.exit_code == 0, written.output
    for name in ("two", "dask"):
        result = runner.invoke(
            app, ["check", str(tmp_path / name), "--baseline", str(baseline), "--identical"]
        )
        assert result.exit_code == 0, (name, result.output)
    assert len(set(load_results(tmp_path / "dask")["command_hash"])) == 4  # four different runs
