"""One closed loop over a real ROS graph (scenario `transport: ros`), the ROS twin of
closed_loop.simulate: its own rosmaster on a free loopback port, the sim and controller nodes as
separate processes, `rosbag record` of every topic the metrics need; the metrics come from the
bag (bags.py), so they are what happened on the graph.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import time
import xmlrpc.client
from pathlib import Path
from typing import Any

from ..errors import SeaterBenchError
from ..scenario.spec import RunSpec
from ..sim.closed_loop import RunCrashed, RunTimeout
from ..sim.trajectory import RunResult
from ..solver_stack import casadi_version
from .env import pid_alive, private_master, scratch_folder, start_group, stop_process, stop_recorder
from .protocol import DONE_TOPIC, ODOM_TOPIC, RECORDED


def check_watchdog(spec: RunSpec) -> None:
    """In realtime a cmd_vel comes every dt: a watchdog no longer than dt would stop the vehicle
    between any two of them."""
    if spec.ros.mode == "realtime" and spec.ros.watchdog_s <= spec.dt_s:
        raise SeaterBenchError(
            f"ros.watchdog_s {spec.ros.watchdog_s:g} s must exceed dt {spec.dt_s:g} s in realtime mode "
            "(a cmd_vel comes once per dt); e.g. 2 dt"
        )


# Wall-clock time a run may take when no --timeout is given: the nodes' start-up and solver build,
# then RUN_LIMIT_FACTOR x the scenario's max_time_s (lockstep may run slower than real time).
STARTUP_S = 60.0
RUN_LIMIT_FACTOR = 10.0
POLL_S = 0.1
# A bag is recorded under this name (in the bag's own folder) and renamed once rosbag has closed
# it: a recorder that outlives its run can only ever write a file no finished run uses.
RECORDING_SUFFIX = ".recording"


class NodeCrashed(RunCrashed):
    """A node of a ROS run (or its recorder) exited before the run was done."""


def run_limit_s(spec: RunSpec, timeout_s: float | None) -> float:
    """How long simulate_ros waits for the sim node: timeout_s, else derived from max_time_s."""
    budget = timeout_s if timeout_s is not None else RUN_LIMIT_FACTOR * spec.stop.max_time_s
    return STARTUP_S + budget


def recording_name(bag: Path) -> Path:
    """Where `bag` is recorded until complete: a hidden name carrying our pid."""
    return bag.with_name(f".{bag.stem}.{os.getpid()}{RECORDING_SUFFIX}.bag")


def remove_stale_recordings(folder: Path) -> list[Path]:
    """Remove the partial recordings in `folder` whose recording process is gone."""
    removed = []
    for path in folder.glob(f".*{RECORDING_SUFFIX}.bag*"):
        owner = path.name.split(RECORDING_SUFFIX)[0].rsplit(".", 1)[-1]
        if owner.isdigit() and not pid_alive(int(owner)):
            path.unlink(missing_ok=True)
            removed.append(path)
    return removed


def node_command(role: str, spec_path: Path, peers: int, ros_args: tuple[str, ...] = ()) -> list[str]:
    return [
        sys.executable,
        "-m",
        "seater_bench.ros.nodes",
        role,
        str(spec_path),
        "--peers",
        str(peers),
        *ros_args,
    ]


def simulate_ros(
    spec: RunSpec, timeout_s: float | None = None, bag_path: str | Path | None = None
) -> RunResult:
    """Run `spec` over ROS; the bag is kept at bag_path (a sweep: <results>/bags/<run_id>.bag),
    else recorded to a temporary file and removed. Raises RunTimeout past timeout_s (+60 s for
    the nodes' start-up) of wall-clock time, or without timeout_s past 10 x max_time_s (+60 s);
    NodeCrashed, naming the node, if a node or the recorder exits before the run is done. Every
    process of the graph is killed if this process dies (env.Reaper)."""
    from ..sim.metrics import compute_metrics
    from .bags import bag_metrics, read_bag, trajectory_from_bag

    check_watchdog(spec)

    scratch = scratch_folder("seater-run-")
    # Absolute: rosbag runs in the master's own folder, where a relative path would not exist.
    bag = Path(bag_path).resolve() if bag_path is not None else scratch / "run.bag"
    bag.parent.mkdir(parents=True, exist_ok=True)
    remove_stale_recordings(bag.parent)
    recording = recording_name(bag)
    spec_path = scratch / "spec.json"
    spec_path.write_text(spec.model_dump_json())
    processes: list[subprocess.Popen] = []
    try:
        with private_master() as master:
            logs = master.home
            # Removed by the reaper even if we are killed; the scratch folder only if the bag is
            # elsewhere (a temporary bag is read from there after the graph is gone).
            partials = [recording, recording.with_name(recording.name + ".active")]
            for path in partials if bag_path is None else [scratch, *partials]:
                master.reaper.remove_at_exit(path)

            def start(command: list[str], name: str) -> subprocess.Popen:
                log = open(logs / f"{name}.log", "wb")  # noqa: SIM115 - closed with the process
                process = start_group(
                    master.reaper, command, env=master.env, cwd=logs, stdout=log, stderr=subprocess.STDOUT
                )
                processes.append(process)
                return process

            def crashed(name: str, code: int) -> NodeCrashed:
                tails = {name: _tail(logs / f"{name}.log") for name in ("sim", "controller", "rosbag")}
                detail = " || ".join(f"{name}: {tail}" for name, tail in tails.items())
                return NodeCrashed(f"the {name} node exited with {code}: {detail}")

            recorder = start(["rosbag", "record", "--quiet", "-O", str(recording), *RECORDED], "rosbag")
            controller = start(node_command("controller", spec_path, peers=2), "controller")
            started = time.perf_counter()
            sim = start(node_command("sim", spec_path, peers=2), "sim")
            deadline = time.monotonic() + run_limit_s(spec, timeout_s)
            while (code := sim.poll()) is None:
                # The controller and the recorder live until we stop them: either exiting is a crash
                # that the sim alone would not notice in realtime (its watchdog only stops the vehicle).
                for name, process in (("controller", controller), ("rosbag", recorder)):
                    if process.poll() is not None:
                        raise crashed(name, process.returncode)
                if time.monotonic() > deadline:
                    limit = f"{timeout_s:g} s" if timeout_s is not None else "its max_time_s allowance"
                    raise RunTimeout(f"still running after {limit} of wall-clock time over ROS")
                time.sleep(POLL_S)
            wall_time = time.perf_counter() - started
            build_time = _param(master.uri, "/seater_controller/build_time_s", 0.0)
            impl = _param_value(master.uri, "/seater_controller/controller_impl") or "unknown"
            if code != 0:
                raise crashed("sim", code)
            stop_process(controller)
            stop_recorder(recorder, recording)
            os.replace(recording, bag)  # complete: under its real name only now
            processes.clear()
        data = read_bag(bag)
        trajectory = trajectory_from_bag(data, spec)
        receipt = data.receipt_s
        if len(receipt.get(ODOM_TOPIC, ())) and len(receipt.get(DONE_TOPIC, ())):
            # The loop's own wall time, first odometry to done, as simulate() times its loop.
            wall_time = float(receipt[DONE_TOPIC][0] - receipt[ODOM_TOPIC][0])
        metrics = compute_metrics(spec, trajectory, wall_time, build_time)
        extra = bag_metrics(bag, spec)
        metrics.update({k: v for k, v in extra.items() if k.startswith(("ros_", "cmd_"))})
        metrics.update(controller_impl=f"{impl} over ros", casadi_version=casadi_version())
        return RunResult(spec, metrics, trajectory)
    finally:
        for process in processes:
            stop_process(process)
        for partial in (recording, recording.with_name(recording.name + ".active")):
            partial.unlink(missing_ok=True)
        shutil.rmtree(scratch, ignore_errors=True)


def _param(uri: str, name: str, default: float) -> float:
    value = _param_value(uri, name)
    return default if value is None else float(value)


def _param_value(uri: str, name: str) -> Any:
    """A parameter of the run's private master; None if it is not set."""
    reply: Any = xmlrpc.client.ServerProxy(uri).getParam("/seater_bench_run", name)
    return reply[2] if reply[0] == 1 else None


def _tail(path: Path, lines: int = 2) -> str:
    text = path.read_text(errors="replace").strip().splitlines() if path.exists() else []
    return " | ".join(text[-lines:]) or "(no output)"
