"""One closed loop over a real ROS graph (scenario `transport: ros`), the ROS twin of
closed_loop.simulate: its own rosmaster on a free loopback port, the sim and controller nodes as
separate processes, `rosbag record` of every topic the metrics need; the metrics come from the
bag (bags.py), so they are what happened on the graph.
"""

from __future__ import annotations

import shutil
import subprocess
import sys
import tempfile
import time
import xmlrpc.client
from pathlib import Path
from typing import Any

from ..errors import SeaterBenchError
from ..scenario.spec import RunSpec
from ..sim.closed_loop import RunTimeout
from ..sim.trajectory import RunResult
from .env import private_master, stop_process, stop_recorder
from .protocol import DONE_TOPIC, ODOM_TOPIC, RECORDED


def check_watchdog(spec: RunSpec) -> None:
    """In realtime a cmd_vel comes every dt: a watchdog no longer than dt would stop the vehicle
    between any two of them."""
    if spec.ros.mode == "realtime" and spec.ros.watchdog_s <= spec.dt_s:
        raise SeaterBenchError(
            f"ros.watchdog_s {spec.ros.watchdog_s:g} s must exceed dt {spec.dt_s:g} s in realtime mode "
            "(a cmd_vel comes once per dt); e.g. 2 dt"
        )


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
    the nodes' start-up) of wall-clock time."""
    from ..sim.metrics import compute_metrics
    from .bags import bag_metrics, read_bag, trajectory_from_bag

    check_watchdog(spec)

    scratch = Path(tempfile.mkdtemp(prefix="seater-run-"))
    # Absolute: rosbag runs in the master's own folder, where a relative path would not exist.
    bag = Path(bag_path).resolve() if bag_path is not None else scratch / "run.bag"
    bag.parent.mkdir(parents=True, exist_ok=True)
    spec_path = scratch / "spec.json"
    spec_path.write_text(spec.model_dump_json())
    processes: list[subprocess.Popen] = []
    try:
        with private_master() as master:
            logs = master.home

            def start(command: list[str], name: str) -> subprocess.Popen:
                log = open(logs / f"{name}.log", "wb")  # noqa: SIM115 - closed with the process
                process = subprocess.Popen(
                    command,
                    env=master.env,
                    cwd=logs,
                    stdout=log,
                    stderr=subprocess.STDOUT,
                    start_new_session=True,
                )
                processes.append(process)
                return process

            recorder = start(["rosbag", "record", "--quiet", "-O", str(bag), *RECORDED], "rosbag")
            controller = start(node_command("controller", spec_path, peers=2), "controller")
            started = time.perf_counter()
            sim = start(node_command("sim", spec_path, peers=2), "sim")
            limit = None if timeout_s is None else timeout_s + 60.0  # node start-up and the solver build
            try:
                code = sim.wait(limit)
            except subprocess.TimeoutExpired:
                raise RunTimeout(f"still running after {timeout_s:g} s of wall-clock time over ROS") from None
            wall_time = time.perf_counter() - started
            build_time = _param(master.uri, "/seater_controller/build_time_s", 0.0)
            if code != 0:
                tails = {name: _tail(logs / f"{name}.log") for name in ("sim", "controller", "rosbag")}
                detail = " || ".join(f"{name}: {tail}" for name, tail in tails.items())
                raise RuntimeError(f"the sim node exited with {code}: {detail}")
            stop_process(controller)
            stop_recorder(recorder, bag)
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
        return RunResult(spec, metrics, trajectory)
    finally:
        for process in processes:
            stop_process(process)
        shutil.rmtree(scratch, ignore_errors=True)


def _param(uri: str, name: str, default: float) -> float:
    reply: Any = xmlrpc.client.ServerProxy(uri).getParam("/seater_bench_run", name)
    return float(reply[2]) if reply[0] == 1 else default


def _tail(path: Path, lines: int = 2) -> str:
    text = path.read_text(errors="replace").strip().splitlines() if path.exists() else []
    return " | ".join(text[-lines:]) or "(no output)"
