import os
import signal
import subprocess
import sys
import time
from concurrent.futures import ProcessPoolExecutor, ThreadPoolExecutor
from pathlib import Path

import pytest

from seater_bench import expand, parse_scenario
from seater_bench.runs.executors import ExecutorFactory, local_pool
from seater_bench.runs.runs_csv import load_results
from seater_bench.runs.store import ResultStore
from seater_bench.runs.sweep import execute, execute_batch, run_sweep
from tests.helpers import MINIMAL_YAML, assert_same_results, committed_runs, small_specs, statuses


@pytest.mark.slow
def test_one_and_two_workers_give_identical_metrics_and_trajectories(tmp_path):
    specs = small_specs()
    one = run_sweep(specs, ResultStore(tmp_path / "one"), local_pool(1), max_in_flight=1)
    two = run_sweep(specs, ResultStore(tmp_path / "two"), local_pool(2), max_in_flight=2)
    assert one.computed == two.computed == 16 and one.failed == two.failed == 0
    assert_same_results(tmp_path / "one", tmp_path / "two", specs)
    # runs.csv follows the scenario's order, not the order runs finished in.
    assert list(load_results(tmp_path / "two")["run_id"]) == [s.run_id for s in specs]


@pytest.mark.slow
def test_rerun_reuses_and_force_recomputes(tmp_path):
    specs = small_specs()[:4]
    store = ResultStore(tmp_path)
    first = run_sweep(specs, store, local_pool(2), max_in_flight=2)
    again = run_sweep(specs, store, local_pool(2), max_in_flight=2)
    assert (first.computed, again.computed, again.reused) == (4, 0, 4)
    changed = [specs[0].model_copy(update={"seed": 99})] + specs[1:]
    assert (
        run_sweep(changed, store, local_pool(2), max_in_flight=2).computed == 1
    )  # a changed spec is a new run
    assert run_sweep(specs, store, local_pool(2), max_in_flight=2, force=True).computed == 4


def test_a_rerun_that_computes_nothing_keeps_the_machine_its_timings_came_from(tmp_path, monkeypatch):
    from seater_bench.runs import sweep

    specs = small_specs()[:1]
    store = ResultStore(tmp_path)
    run_sweep(specs, store, lambda: ThreadPoolExecutor(1), max_in_flight=1)
    computed = store.manifest()["machine"]
    monkeypatch.setattr(sweep, "machine_state", lambda: {"load_average": [99.0, 99.0, 99.0]})
    assert run_sweep(specs, store, lambda: ThreadPoolExecutor(1), max_in_flight=1).reused == 1
    assert store.manifest()["machine"] == computed  # not the idle rerun's load
    changed = [specs[0].model_copy(update={"seed": 99})]
    assert run_sweep(changed, store, lambda: ThreadPoolExecutor(1), max_in_flight=1).computed == 1
    assert store.manifest()["machine"]["end"] == {"load_average": [99.0, 99.0, 99.0]}


def test_a_run_that_raises_is_recorded_and_the_sweep_completes(tmp_path, monkeypatch):
    from seater_bench.runs import transports

    specs = small_specs()[:4]
    bad = specs[1].run_id
    real = transports.transport("inprocess")

    def flaky(spec, timeout_s=None, bag_path=None):
        if spec.run_id == bad:
            raise ValueError("boom in the model")
        return real(spec, timeout_s=timeout_s)

    monkeypatch.setitem(transports._TRANSPORTS, "inprocess", flaky)
    store = ResultStore(tmp_path)
    report = run_sweep(specs, store, lambda: ThreadPoolExecutor(2), max_in_flight=2)
    assert (report.computed, report.failed) == (4, 1)
    [failure] = report.failures
    assert failure.run_id == bad and failure.status == "error" and "boom in the model" in failure.error
    assert store.finished(bad) is None  # failed runs are not cached as successes
    monkeypatch.setitem(transports._TRANSPORTS, "inprocess", real)
    retry = run_sweep(specs, store, lambda: ThreadPoolExecutor(2), max_in_flight=2)
    assert (retry.computed, retry.reused, retry.failed) == (1, 3, 0)


def test_a_solver_that_fails_every_step_is_an_error(tmp_path):
    # A real IPOPT failure: a 1-iteration limit makes every solve return Maximum_Iterations_Exceeded.
    spec = expand(parse_scenario(MINIMAL_YAML + "controller: {solver_options: {max_iter: 1}}\n"))[0]
    record, trajectory = execute(spec)
    assert record.status == "error" and "failed in all" in record.error and trajectory is None


def _is_killer(spec):
    return spec.seed == 1 and spec.target_index == 0


def _die_if_seed_1(specs, *args):
    if any(_is_killer(spec) for spec in specs):
        os.kill(os.getpid(), signal.SIGKILL)
    return execute_batch(specs, *args)


class KillingPool(ProcessPoolExecutor):
    """A real process pool whose worker SIGKILLs itself on batches with chosen runs."""

    def submit(self, fn, *args, **kwargs):
        return super().submit(_die_if_seed_1, *args, **kwargs)


@pytest.mark.slow
def test_a_worker_killed_with_sigkill_is_recorded_as_crashed(tmp_path):
    specs = small_specs()[:8]  # dt 0.5: N 5 and 10, targets 0 and 1, seeds 0 and 1
    killers = {s.run_id for s in specs if _is_killer(s)}
    report = run_sweep(specs, ResultStore(tmp_path), lambda: KillingPool(2), max_in_flight=2)
    found = statuses(tmp_path)
    assert {run_id for run_id, s in found.items() if s == "crashed"} == killers
    assert all(s == "ok" for run_id, s in found.items() if run_id not in killers)
    assert len(found) == 8 and report.computed == 8


def _save_then_die_if_seed_1(specs, *args):
    outcome = execute_batch(specs, *args)
    if any(_is_killer(spec) for spec in specs):
        os.kill(os.getpid(), signal.SIGKILL)  # committed, but never returned
    return outcome


class SaveThenDiePool(ProcessPoolExecutor):
    """A real process pool whose workers commit their batches (as a local pool's do) and die on
    chosen runs between committing and returning."""

    def submit(self, fn, *args, **kwargs):
        return super().submit(_save_then_die_if_seed_1, *args, **kwargs)


@pytest.mark.slow
def test_a_run_its_worker_saved_before_dying_is_kept_not_run_again(tmp_path):
    specs = small_specs()[:8]
    pool = ExecutorFactory(lambda runs=None: SaveThenDiePool(2), 2, "2 workers", same_filesystem=True)
    report = run_sweep(specs, ResultStore(tmp_path), pool)
    # Run again, each of those would die again (and be recorded as crashed): they are kept instead.
    assert set(statuses(tmp_path).values()) == {"ok"} and len(statuses(tmp_path)) == 8
    assert report.computed == 8 and report.failed == 0


def test_timeout_is_recorded(tmp_path):
    spec = expand(parse_scenario(MINIMAL_YAML.replace("[0.5]", "[0.01]")))[0]  # 1000 steps
    record, _ = execute(spec, timeout_s=0.05)
    assert record.status == "timeout" and "0.05 s" in record.error


def _sweep_cli(config: Path, out: Path, *extra):
    return [
        sys.executable,
        "-m",
        "seater_bench",
        "sweep",
        str(config),
        "--out",
        str(out),
        "--workers",
        "2",
        *extra,
    ]


@pytest.mark.slow
@pytest.mark.parametrize("how", [signal.SIGINT, signal.SIGKILL])
def test_interrupted_sweep_resumes_with_only_the_missing_runs(tmp_path, how):
    # 12 runs of ~0.3 s each (dt 0.05); the parent is stopped once a few have been saved, while the
    # rest (about 1.5 s of work on 2 workers) is still to do.
    config = tmp_path / "slow.yaml"
    config.write_text(
        MINIMAL_YAML.replace("dt_s: [0.5]\n  horizon: [10]", "dt_s: [0.05]\n  horizon: [10, 15, 20]")
        + "noise: {control_rel: 0.1, localisation_sigma_m: 0.02, seeds: 4}\n"
    )
    out = tmp_path / "out"
    process = subprocess.Popen(
        _sweep_cli(config, out), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
    )
    deadline = time.time() + 60
    while committed_runs(out) < 3 and time.time() < deadline:
        time.sleep(0.02)
    at_signal = committed_runs(out)
    process.send_signal(how)
    _, stderr = process.communicate(timeout=30)
    kept = committed_runs(out)
    assert 3 <= kept < 12, "interrupt came too late to test resuming"
    if how == signal.SIGINT:
        assert process.returncode == 130 and "run the same command again to resume" in stderr
        assert kept > at_signal  # the runs the workers were on were finished and kept
    rerun = subprocess.run(_sweep_cli(config, out), capture_output=True, text=True, timeout=120)
    assert rerun.returncode == 0, rerun.stderr
    assert f"done: {12 - kept} computed, {kept} reused, 0 failed" in rerun.stdout
    assert len(load_results(out)) == 12


@pytest.mark.slow
def test_one_command_sweeps_several_configs_each_into_its_own_folder(tmp_path):
    first, second = tmp_path / "a.yaml", tmp_path / "b.yaml"
    first.write_text(MINIMAL_YAML)
    second.write_text(MINIMAL_YAML.replace("name: tiny", "name: tiny-too"))
    command = [sys.executable, "-m", "seater_bench", "sweep", str(first), str(second), "--workers", "2"]
    done = subprocess.run(command, cwd=tmp_path, capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    assert done.stdout.count("done: ") == 2
    assert len(load_results(tmp_path / "results" / "tiny")) == len(
        load_results(tmp_path / "results" / "tiny-too")
    )
    # --out is one folder: refused with two configs; two configs of one scenario would share one.
    for extra, message in (
        ([str(second), "--out", "x"], "--out names one results folder"),
        ([str(first)], "both would write"),
    ):
        refused = subprocess.run(
            [*command[:5], *extra], cwd=tmp_path, capture_output=True, text=True, timeout=60
        )
        assert refused.returncode == 2 and message in refused.stderr, refused.stderr
        assert len(refused.stderr.strip().splitlines()) == 1


def test_a_batch_reads_back_its_records_and_arrays_exactly(tmp_path):
    import numpy as np

    from seater_bench.runs.sweep import failed_record

    specs = small_specs()[:3]
    (ok, trajectory), (other, other_trajectory) = execute(specs[0]), execute(specs[1])
    failed = failed_record(specs[2], "error", "ValueError: boom")
    store = ResultStore(tmp_path)
    path = store.commit(0, [ok, other, failed], [trajectory, other_trajectory, None])
    assert path.name.startswith("00000000-") and path.suffix == ".parquet"
    assert store.index().is_finished(ok.run_id) and not store.index().is_finished(failed.run_id)
    asked = [ok.run_id, failed.run_id, other.run_id, "0" * 16]
    assert store.index().are_finished(asked).tolist() == [store.index().is_finished(r) for r in asked]
    assert store.index().are_finished(asked).tolist() == [True, False, True, False]
    reused, problem = store.check_finished(ok.run_id)
    assert problem == "" and reused is not None and reused.metrics == ok.metrics and reused.spec == ok.spec
    assert store.load(failed.run_id).error == "ValueError: boom"
    for record, arrays in ((ok, trajectory), (other, other_trajectory)):
        loaded = store.load_trajectory(record.run_id)
        assert loaded.keys() == arrays.keys()
        for name, values in arrays.items():
            np.testing.assert_array_equal(loaded[name], values, strict=True)
    # An array equal to an earlier one of its run (odometry is the truth here) is stored once.
    assert np.array_equal(trajectory["odometry_states"], trajectory["true_states"])
    import pyarrow.parquet as pq

    assert "t.odometry_states" not in pq.read_schema(path).names
    # Float arrays are stored byte-stream-split (lossless), the rest plainly.
    columns = pq.ParquetFile(path).metadata.row_group(0)
    encodings = {
        columns.column(i).path_in_schema: columns.column(i).encodings for i in range(columns.num_columns)
    }
    assert "BYTE_STREAM_SPLIT" in encodings["t.true_states.list.element"]
    assert "BYTE_STREAM_SPLIT" not in encodings["t.iterations.list.element"]
    # A later batch holding the same run wins.
    store.commit(1, [failed_record(specs[0], "timeout", "too slow")], [None])
    assert store.load(ok.run_id).status == "timeout" and not store.index().is_finished(ok.run_id)


def test_load_arrays_reads_the_arrays_asked_for_as_load_runs_does(tmp_path):
    """store.load_arrays (the solve-time figure's read): the named arrays of the finished runs
    only, equal to load_runs'; an array stored as the same as one it did not read (odometry, the
    truth here) comes from the whole row."""
    import numpy as np

    from seater_bench.runs.sweep import failed_record

    specs = small_specs()[:3]
    (ok, trajectory), (other, other_trajectory) = execute(specs[0]), execute(specs[1])
    store = ResultStore(tmp_path)
    failed = failed_record(specs[2], "error", "boom")
    store.commit(0, [ok, other, failed], [trajectory, other_trajectory, None])
    ids = [spec.run_id for spec in specs] + ["0" * 16]
    whole = store.load_runs(ids)
    names = ["solve_times", "odometry_states", "applied"]
    arrays = store.load_arrays(ids, names)
    assert list(arrays) == list(whole) == [ok.run_id, other.run_id]
    for run_id, found in arrays.items():
        assert list(found) == names
        for name in names:
            np.testing.assert_array_equal(found[name], whole[run_id][1][name], strict=True)
    np.testing.assert_array_equal(arrays[ok.run_id]["odometry_states"], trajectory["true_states"])
    # A later batch holding `other` without its trajectory (a store policy that keeps none).
    store.commit(1, [other], [None])
    assert list(store.load_arrays(ids, names)) == list(store.load_runs(ids)) == [ok.run_id]


def test_runs_csv_reads_back_as_the_dataframe_pandas_would_write(tmp_path):
    import numpy as np
    import pandas as pd

    from seater_bench.runs.record import RunRecord
    from seater_bench.runs.sweep import failed_record

    specs = small_specs()[:4]
    ok, trajectory = execute(specs[0])
    odd = RunRecord(
        specs[1].run_id,
        ok.status,
        specs[1].model_dump(mode="json"),
        {**ok.metrics, "steps": np.int64(7), "min_clearance_m": float("inf"), "extra": float("nan")},
    )
    failed = failed_record(specs[2], "error", 'ValueError: a "quoted", comma\nand a second line')
    timeout = failed_record(specs[3], "timeout", "still running after 0.05 s")
    store = ResultStore(tmp_path)
    for number, record in enumerate((ok, odd, failed, timeout)):
        store.commit(number, [record], [trajectory if record.status == "ok" else None])
    order = [specs[3].run_id, specs[0].run_id, specs[2].run_id, specs[1].run_id, "0000000000000000"]
    expected = pd.DataFrame([store.load(run_id).row() for run_id in order[:-1]])
    reference = tmp_path / "pandas.csv"
    expected.to_csv(reference, index=False)
    store.write_table(order)
    pd.testing.assert_frame_equal(pd.read_csv(tmp_path / "runs.csv"), pd.read_csv(reference))
    assert list(load_results(tmp_path)["run_id"]) == order[:-1]
    # Only ok runs, as a sweep that succeeded writes it: the same bytes as pandas.
    store.write_table([ok.run_id])
    pd.DataFrame([ok.row()]).to_csv(reference, index=False)
    assert (tmp_path / "runs.csv").read_text() == reference.read_text()


def test_local_pool_workers_start_with_the_solver_stack_loaded():
    import multiprocessing.forkserver

    factory = local_pool(2)
    assert factory.max_in_flight == 4  # a run waiting behind each running one
    factory.start_early()
    assert multiprocessing.forkserver._forkserver._forkserver_pid is not None
    with factory() as pool:
        # eval: a builtin, so unpickling the call imports nothing in the worker
        loaded = pool.submit(
            eval, "[m for m in ('casadi', 'seater_bench.sim.closed_loop') if m in __import__('sys').modules]"
        )
        assert loaded.result(timeout=60) == ["casadi", "seater_bench.sim.closed_loop"]
        # and with the git state its records name already found (seater_bench.runs.worker)
        cached = "__import__('seater_bench.runs.provenance').runs.provenance.git_state.cache_info().currsize"
        assert pool.submit(eval, cached).result(timeout=60) == 1


def test_the_cli_module_loads_no_solver_table_or_plot_stack():
    # `seater-bench sweep` starts its forkserver before loading these (they come with each command).
    code = "import sys, seater_bench.cli; print(sorted({m.split('.')[0] for m in sys.modules}))"
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    loaded = done.stdout
    assert "typer" in loaded
    for heavy in ("casadi", "pandas", "matplotlib", "numpy", "pydantic"):
        assert f"'{heavy}'" not in loaded, heavy


@pytest.mark.parametrize(
    "args, starts",
    [
        (["sweep", "CONFIG", "--workers", "2"], True),
        (["sweep", "CONFIG", "--dry-run"], False),
        (["sweep", "CONFIG", "--executor", "dask"], False),
        (["sweep", "CONFIG", "--executor=dask"], False),
        (["table", "results/ci"], False),
    ],
)
def test_the_cli_starts_the_forkserver_only_for_a_local_sweep(tmp_path, monkeypatch, args, starts):
    import multiprocessing.forkserver

    from typer.testing import CliRunner

    import seater_bench.runs.study as study
    from seater_bench.cli import app
    from seater_bench.runs.sweep import SweepReport

    config = tmp_path / "one.yaml"
    config.write_text(MINIMAL_YAML)
    started = []
    monkeypatch.setattr(multiprocessing.forkserver, "ensure_running", lambda: started.append(True))
    monkeypatch.setattr(study, "run_sweep", lambda specs, *args, **kwargs: SweepReport(kwargs["total"]))
    arguments = [str(config) if arg == "CONFIG" else arg for arg in args]
    CliRunner().invoke(app, [*arguments, "--out", str(tmp_path / "out")] if args[0] == "sweep" else arguments)
    assert bool(started) == starts


@pytest.mark.slow
def test_a_sweep_from_the_command_line_exits_with_its_output_and_files_complete(tmp_path):
    # main() freezes the garbage collector before the interpreter shuts down: nothing may be lost.
    config = tmp_path / "one.yaml"
    config.write_text(MINIMAL_YAML)
    out = tmp_path / "out"
    done = subprocess.run(
        [sys.executable, "-m", "seater_bench", "sweep", str(config), "--out", str(out), "--workers", "1"],
        capture_output=True,
        text=True,
        timeout=120,
        env={**os.environ, "COLUMNS": "1000"},  # rich wraps at 80 columns, inside a long path too
    )
    assert done.returncode == 0, done.stderr
    printed = " ".join(done.stdout.split())
    assert printed.endswith(f"done: 1 computed, 0 reused, 0 failed -> {out / 'runs.csv'}")
    assert len(load_results(out)) == 1 and ResultStore(out).manifest()["runs"]["computed"] == 1
    again = subprocess.run(
        [sys.executable, "-m", "seater_bench", "sweep", str(tmp_path / "missing.yaml"), "--out", str(out)],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert again.returncode == 2 and "missing.yaml" in again.stderr


def test_a_local_pools_workers_save_their_runs_themselves(tmp_path, monkeypatch):
    # The sweep's own process never commits a computed batch: its commit would fail here.
    def not_here(self, *args):
        raise AssertionError("committed by the sweep's process")

    specs = small_specs()[:3]
    with monkeypatch.context() as patch:
        patch.setattr(ResultStore, "commit_bytes", not_here)
        report = run_sweep(specs, ResultStore(tmp_path), local_pool(1))
    assert (report.computed, report.failed, report.batches) == (
        3,
        0,
        len(ResultStore(tmp_path).batch_files()),
    )
    store = ResultStore(tmp_path)
    for spec in specs:
        finished = store.finished(spec.run_id)
        assert finished is not None and finished.spec == spec.model_dump(mode="json")
        # with the time ratio to this job's reference solve, as the sweep's process would add
        assert "solve_time_ratio" in finished.metrics
    assert list(load_results(tmp_path)["run_id"]) == [s.run_id for s in specs]


def test_a_resume_that_computes_nothing_keeps_the_tables_unless_they_changed(tmp_path):
    specs = small_specs()[:2]
    run_sweep(specs, ResultStore(tmp_path), lambda: ThreadPoolExecutor(1), max_in_flight=1)
    csv, parquet = tmp_path / "runs.csv", tmp_path / "runs.parquet"
    written = (csv.stat().st_mtime_ns, parquet.stat().st_mtime_ns)
    again = run_sweep(specs, ResultStore(tmp_path), lambda: ThreadPoolExecutor(1), max_in_flight=1)
    assert again.reused == 2 and (csv.stat().st_mtime_ns, parquet.stat().st_mtime_ns) == written
    # An edited export is written again from the batches; so are the tables of another run set.
    text = csv.read_text()
    csv.write_text(text.replace(",ok,", ",crashed,"))
    run_sweep(specs, ResultStore(tmp_path), lambda: ThreadPoolExecutor(1), max_in_flight=1)
    assert csv.read_text() == text
    run_sweep(specs[:1], ResultStore(tmp_path), lambda: ThreadPoolExecutor(1), max_in_flight=1)
    assert list(load_results(tmp_path)["run_id"]) == [specs[0].run_id]


def test_a_batch_is_checked_whole_once_then_by_its_pages(tmp_path, monkeypatch):
    specs = small_specs()[:2]
    run_sweep(specs, ResultStore(tmp_path), lambda: ThreadPoolExecutor(1), max_in_flight=1)
    checked = []
    real = ResultStore._check_crc
    monkeypatch.setattr(
        ResultStore, "_check_crc", staticmethod(lambda path: checked.append(path) or real(path))
    )
    ResultStore(tmp_path).index()
    assert checked == []  # verified by the sweep that wrote them, and unchanged since
    batch = sorted((tmp_path / "batches").glob("*.parquet"))[0]
    batch.write_bytes(batch.read_bytes())  # the same bytes, a new modification time
    index = ResultStore(tmp_path).index()
    assert checked == [batch] and len(index) == 2 and not index.damaged


def test_a_stopping_sweep_commits_the_runs_a_batch_finished(tmp_path, monkeypatch):
    """After Ctrl-C the sweep leaves STOP_FILE in the folder: a worker finishes the run it is on
    and commits its batch's finished runs only (the rest are computed when the sweep resumes)."""
    from seater_bench.runs.run_batch import STOP_FILE

    store = ResultStore(tmp_path)
    specs = small_specs()[:3]
    (tmp_path / STOP_FILE).touch()
    assert execute_batch(specs, None, None, 6, str(tmp_path)).records == []  # not started: nothing
    calls = []

    def stop_after_the_first(spec, *args):
        calls.append(spec)
        (tmp_path / STOP_FILE).touch()
        return execute(spec, *args)

    (tmp_path / STOP_FILE).unlink()
    monkeypatch.setattr("seater_bench.runs.run_batch.execute", stop_after_the_first)
    outcome = execute_batch(specs, None, None, 7, str(tmp_path))
    monkeypatch.undo()
    assert [record.run_id for record in outcome.records] == [specs[0].run_id] and len(calls) == 1
    store.note_batch(outcome.committed, outcome.records)
    assert [record.run_id for record in store.batch_records(7)] == [specs[0].run_id]
    report = run_sweep(specs, ResultStore(tmp_path), max_in_flight=1)
    assert (report.reused, report.computed) == (1, 2) and not (tmp_path / STOP_FILE).exists()
