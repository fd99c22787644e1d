"""Sweeps on a Dask cluster started the way users start one: `dask scheduler` and `dask worker`
as separate processes from the command line, on loopback, each worker in a folder of its own (no
shared results folder), and `seater-bench sweep --address` as a process of its own too."""

import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from seater_bench import __version__, expand, parse_scenario
from seater_bench.errors import SeaterBenchError
from seater_bench.runs.executors import DaskExecutor, from_options, local_pool
from seater_bench.runs.provenance import fingerprint
from seater_bench.runs.runs_csv import load_results
from seater_bench.runs.store import ResultStore
from seater_bench.runs.sweep import run_sweep
from tests.helpers import SMALL, assert_same_results, committed_runs

distributed = pytest.importorskip("distributed")
pytestmark = [pytest.mark.dask, pytest.mark.slow]

BIN = Path(sys.executable).parent  # the venv's entry points
PACKAGE = Path(__file__).resolve().parents[1] / "seater_bench"
# Dask's statistical profiler samples each task's stack every 10 ms, which slows the solves down;
# the LocalClusters of `--executor dask` turn it off, and a worker started from the command line
# is told the same by this environment variable (Dask maps it to distributed.worker.profile.enabled).
NO_PROFILER = {"DASK_DISTRIBUTED__WORKER__PROFILE__ENABLED": "False"}
START_TIMEOUT_S = 60


def _group_members(pgid: int) -> list[int]:
    """Live (not zombie) processes of process group `pgid`, from /proc."""
    members = []
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except OSError:  # the process ended while we looked
            continue
        if int(fields[2]) == pgid and fields[0] != "Z":
            members.append(int(stat.parent.name))
    return members


class Processes:
    """Processes started each in its own process group, so that stop() can end them and everything
    they started, and tell whether anything was left behind."""

    def __init__(self, logs: Path):
        self.logs, self.started = logs, []

    def start(self, name: str, args: list, cwd: Path, env: dict | None = None) -> subprocess.Popen:
        cwd.mkdir(parents=True, exist_ok=True)
        with open(self.logs / f"{name}.log", "wb") as log:
            process = subprocess.Popen(
                [str(a) for a in args],
                cwd=cwd,
                env={**os.environ, **NO_PROFILER, **(env or {})},
                stdout=log,
                stderr=subprocess.STDOUT,
                start_new_session=True,
            )
        self.started.append(process)
        return process

    def log(self, name: str) -> str:
        return (self.logs / f"{name}.log").read_text(errors="replace")

    def stop(self) -> list[str]:
        """Stop the groups one at a time, last started first (the sweep, the workers, then the
        scheduler), each with SIGTERM and 20 s to go; return what was still there, then SIGKILL it.
        (A worker sent SIGTERM while it is already closing because its scheduler went away can
        hang in Dask's close, so the scheduler goes last.)"""
        left = []
        for process in reversed(self.started):
            if _group_members(process.pid):
                os.killpg(process.pid, signal.SIGTERM)
            deadline = time.monotonic() + 20
            while _group_members(process.pid) and time.monotonic() < deadline:
                time.sleep(0.05)
            left += [f"{pid} {_command(pid)}" for pid in _group_members(process.pid)]
            if _group_members(process.pid):
                os.killpg(process.pid, signal.SIGKILL)
            process.wait(timeout=10)
        return left


@pytest.fixture
def processes(tmp_path):
    (tmp_path / "logs").mkdir()
    started = Processes(tmp_path / "logs")
    yield started
    left = started.stop()
    assert not left, f"processes left behind: {left}"


def _command(pid: int) -> str:
    try:
        return Path(f"/proc/{pid}/cmdline").read_bytes().replace(b"\0", b" ").decode().strip()
    except OSError:
        return "?"


def wait_for(predicate, what: str, timeout_s: float = START_TIMEOUT_S):
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        value = predicate()
        if value:
            return value
        time.sleep(0.05)
    raise AssertionError(f"timed out after {timeout_s} s waiting for {what}")


def start_scheduler(processes: Processes, folder: Path) -> str:
    # --port 0 and --scheduler-file: the scheduler takes a free port and writes its address there.
    # --no-dashboard; its small HTTP endpoint still listens, so on a free loopback port too.
    file = folder / "scheduler.json"
    processes.start(
        "scheduler",
        [BIN / "dask", "scheduler", "--host", "127.0.0.1", "--port", "0", "--no-dashboard"]
        + ["--dashboard-address", "127.0.0.1:0", "--scheduler-file", file],
        cwd=folder,
    )
    wait_for(file.exists, "the scheduler's address file")
    return wait_for(lambda: json.loads(file.read_text() or "{}").get("address"), "its address")


def start_worker(processes: Processes, name: str, address: str, folder: Path, env=None):
    # --no-nanny: the worker is one process, so SIGKILL takes the whole worker away (a machine
    # lost), not just a process its nanny would restart. --death-timeout: a worker whose
    # scheduler is gone for 60 s stops itself.
    return processes.start(
        name,
        [BIN / "dask", "worker", address, "--nthreads", "1", "--no-nanny", "--host", "127.0.0.1"]
        + ["--no-dashboard", "--dashboard-address", "127.0.0.1:0", "--local-directory", folder]
        + ["--death-timeout", "60"],
        cwd=folder,
        env=env,
    )


def sweep_command(config: Path, address: str, out: Path) -> list[str]:
    return [BIN / "seater-bench", "sweep", config, "--executor", "dask", "--address", address, "--out", out]


def test_sweep_on_a_command_line_cluster_survives_a_worker_killed_mid_sweep(tmp_path, processes):
    config = tmp_path / "small.yaml"
    config.write_text(SMALL)
    specs = expand(parse_scenario(SMALL))  # 16 runs
    address = start_scheduler(processes, tmp_path / "scheduler")
    folders = [tmp_path / f"worker{i}" for i in range(2)]
    workers = [start_worker(processes, f"worker{i}", address, folders[i]) for i in range(2)]
    out = tmp_path / "out"
    with distributed.Client(address, timeout=START_TIMEOUT_S) as observer:
        observer.wait_for_workers(2, timeout=START_TIMEOUT_S)
        pid_of = observer.run(os.getpid)  # worker address -> pid
        sweep = processes.start("sweep", sweep_command(config, address, out), cwd=tmp_path)

        def busy_worker_once_a_run_is_saved():
            if not committed_runs(out):
                return None
            busy = [(a, keys) for a, keys in observer.processing().items() if keys]
            return busy[0] if busy else None

        victim, keys = wait_for(busy_worker_once_a_run_is_saved, "a saved run and a busy worker")
        os.kill(pid_of[victim], signal.SIGKILL)
        sweep.wait(timeout=120)
        left = list(observer.scheduler_info()["workers"])
        # Per run the victim held: how often the scheduler gave it to a worker.
        given = [sum(event[2] == "processing" for event in observer.story(key)) for key in keys]
    log = processes.log("sweep")
    assert sweep.returncode == 0, log
    # 16 computed: each run settled once (a run saved twice would count twice).
    assert "done: 16 computed, 0 reused, 0 failed" in " ".join(log.split())
    (killed,) = [w for w in workers if w.pid == pid_of[victim]]
    assert killed.wait(timeout=10) == -signal.SIGKILL
    assert left == [a for a in pid_of if a != victim]  # the sweep finished on the other worker
    assert max(given) >= 2  # a run of the killed worker went back to processing: Dask ran it again
    # Every run has exactly one record, in the client's folder and nowhere else.
    assert committed_runs(out) == len(specs)
    frame = load_results(out)
    assert sorted(frame["run_id"]) == sorted(s.run_id for s in specs) and set(frame["status"]) == {"ok"}
    assert json.loads((out / "manifest.json").read_text())["code_hash"] == fingerprint()["code_hash"]
    for folder in folders:
        assert not [p for p in folder.rglob("*") if p.suffix in (".json", ".parquet", ".csv")], folder
    # ... and the same metrics and trajectories as the local pool gives.
    run_sweep(specs, ResultStore(tmp_path / "pool"), local_pool(2))
    assert_same_results(tmp_path / "pool", out, specs)


def other_install(
    folder: Path, version: str | None = None, edit: str = "", module: str = "control/ocp.py"
) -> dict:
    """A copy of the package with `edit` appended to `module`, installed as `version` if given:
    what a worker with another checkout or release has on its path. Returns the environment of a
    process that imports it ahead of the installed package."""
    shutil.copytree(PACKAGE, folder / "seater_bench", ignore=shutil.ignore_patterns("__pycache__"))
    edited = folder / "seater_bench" / module
    edited.write_text(edited.read_text() + edit)
    if version:
        info = folder / f"seater_bench-{version}.dist-info"
        info.mkdir()
        (info / "METADATA").write_text(f"Metadata-Version: 2.1\nName: seater-bench\nVersion: {version}\n")
    return {"PYTHONPATH": str(folder)}


def fingerprint_of(env: dict, cwd: Path) -> dict:
    """What an install reports, asked outside Dask."""
    code = "import json, seater_bench.runs.provenance as p; print(json.dumps(p.fingerprint()))"
    return json.loads(
        subprocess.run(
            [sys.executable, "-c", code],
            env={**os.environ, **env},
            cwd=cwd,
            capture_output=True,
            text=True,
            timeout=60,
            check=True,
        ).stdout
    )


def refused(config: Path, address: str, out: Path) -> str:
    """Run the sweep CLI against `address`; it must exit 2 with one error line and run nothing."""
    result = subprocess.run(sweep_command(config, address, out), capture_output=True, text=True, timeout=120)
    assert result.returncode == 2, result.stdout + result.stderr
    assert "Traceback" not in result.stdout + result.stderr
    assert not committed_runs(out)  # nothing ran
    # One error line (the progress bar's last state may stand above it).
    (line,) = [line for line in result.stderr.splitlines() if line.startswith("error:")]
    return line


def test_a_worker_with_other_code_is_refused_at_connect_and_by_each_task(tmp_path, processes):
    config = tmp_path / "small.yaml"
    config.write_text(SMALL)
    edited = other_install(tmp_path / "edited", "0.1.9", edit="\n# edited on this worker only\n")
    theirs, ours = fingerprint_of(edited, tmp_path), fingerprint()
    assert theirs["version"] == "0.1.9" and ours["version"] == __version__
    assert theirs["code_hash"] != ours["code_hash"]
    address = start_scheduler(processes, tmp_path / "scheduler")
    worker = start_worker(processes, "edited", address, tmp_path / "edited-worker", env=edited)
    with distributed.Client(address, timeout=START_TIMEOUT_S) as observer:
        observer.wait_for_workers(1, timeout=START_TIMEOUT_S)
        (worker_address,) = observer.scheduler_info()["workers"]
        line = refused(config, address, tmp_path / "out")
        assert line == (
            f"error: Dask worker {worker_address} runs seater-bench 0.1.9 (code hash "
            f"{theirs['code_hash']}, CasADi {ours['casadi']}, DAQP {ours['daqp']}), this client "
            f"seater-bench {__version__} (code hash {ours['code_hash']}, CasADi {ours['casadi']}, "
            f"DAQP {ours['daqp']}): install the same seater-bench and CasADi on every worker and on "
            "the client"
        )
        assert worker.poll() is None  # refusing a worker does not stop it

        # A worker that joins after the client checked (here: a client that skips the check) is
        # caught by the first task it runs, and the sweep stops with the same line.
        def unchecked():
            return DaskExecutor(distributed.Client(address, timeout=START_TIMEOUT_S))

        with pytest.raises(SeaterBenchError) as caught:
            run_sweep(expand(parse_scenario(SMALL))[:2], ResultStore(tmp_path / "late"), unchecked)
        assert str(caught.value) == line.removeprefix("error: ")
        assert not committed_runs(tmp_path / "late")
        # A worker whose checkout is broken (here a syntax error in the module that answers; one
        # in a solver module is only imported by a run, and its code hash differs) cannot answer.
        worker.terminate()
        worker.wait(timeout=30)
        broken = other_install(tmp_path / "broken", edit="\ndef half_edited(:\n", module="runs/provenance.py")
        start_worker(processes, "broken", address, tmp_path / "broken-worker", env=broken)
        wait_for(
            lambda: list(observer.scheduler_info()["workers"]) not in ([], [worker_address]),
            "the broken worker alone",
        )
        line = refused(config, address, tmp_path / "out")
    assert "cannot report its seater-bench version and code hash (SyntaxError" in line, line
    assert f"this client runs seater-bench {__version__} (code hash {ours['code_hash']}, CasADi" in line


def test_workers_are_bounded_by_the_runs_left_to_compute(tmp_path):
    specs = expand(parse_scenario(SMALL))[:3]
    seen = []

    def count_workers(record, reused):
        # Reused runs are settled before any cluster starts; computed ones while it runs.
        seen.append(None if reused else len(distributed.default_client().scheduler_info()["workers"]))

    make = from_options("dask", workers=6)  # what `--executor dask --workers 6` uses
    run_sweep(specs[:1], ResultStore(tmp_path), make, on_record=count_workers)
    run_sweep(specs, ResultStore(tmp_path), make, on_record=count_workers)  # 1 reused, 2 to compute
    assert seen == [1, None, 2, 2]
    pool = from_options("local", workers=6)(runs=2)
    try:
        assert pool._max_workers == 2
    finally:
        pool.shutdown()
