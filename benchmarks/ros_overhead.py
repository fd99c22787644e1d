"""What a real ROS 1 graph costs the controller: odom -> cmd_vel latency, deadline misses, and how
far a realtime run departs from the in-process run of the same spec.

For ΔT 0.5 and 0.1 s and two controllers (the paper's single-shooting IPOPT, and the fast RTI on
DAQP of configs/table1.yaml:fast), one waypoint-and-obstacle run (configs/waypoints-obstacle.yaml:ros,
MuJoCo plant, wheel odometry, seed 0) three ways:
- in-process (closed_loop.simulate): the reference, and its wall time;
- ROS lockstep (sim-time, the sim waits for each period's cmd_vel): must equal the reference;
- ROS realtime (wall clock, the controller's ROS timer every ΔT, odometry at 50 Hz): latency
  (the odometry's stamp -> cmd_vel publish: median / p95 / max), deadline misses (a cmd_vel
  that left more than ΔT after its timer was due), messages dropped, and its departure from the reference
  (final position error, time to goal).

Then the per-step overhead of the graph against in-process, ROS 1 beside ROS 2 (--transports):
for each lockstep run over a graph, per control step k, the graph's period (the recorder's
receipt of odom k+1 minus that of odom k) minus step k's own solve time, less the in-process
loop's mean non-solve time per step ((wall_time_s - solve_time_total_s) / steps): what the graph
adds to each step (messages both ways, serialisation, discovery-free delivery, callbacks, the
sim's publishing). p50 and p99 over the steps of --repeats lockstep runs (3), the in-process
cost the median of 2 in-process runs right before each; the target is <= 2 ms p50.

Run it on a quiet machine (it takes a few minutes; every run is real time):

    python benchmarks/ros_overhead.py --output results/ros-overhead.md
    python benchmarks/ros_overhead.py --quick --output /tmp/ros-overhead.md   # a tiny check
"""

from __future__ import annotations

import argparse
import math
import os
import tempfile
import time
from pathlib import Path

import numpy as np

from seater_bench.ros.bags import read_bag, step_halves_s, step_overhead_s
from seater_bench.ros.ros2_run import simulate_ros2
from seater_bench.ros.run import simulate_ros
from seater_bench.scenario.loading import load_scenario, parse_scenario
from seater_bench.scenario.spec import run_spec
from seater_bench.sim.closed_loop import simulate

ROOT = Path(__file__).resolve().parents[1]
FAST = {"solver": "sqp_gn", "qp_solver": "daqp", "sqp_max_iter": 1}
QUICK = """
name: ros-overhead-quick
grid: {cases: [{dt_s: 0.5, horizon: 10}]}
targets: [[1.0, 0.5, 0.0]]
noise: {control_rel: 0.1, localisation_sigma_m: 0.02, seeds: [0]}
stop: {max_time_s: 20.0}
transport: ros
"""


def specs(quick: bool):
    if quick:
        scenario = parse_scenario(QUICK, "quick")
        cases = [(0.5, 10)]
    else:
        scenario = load_scenario(f"{ROOT}/configs/waypoints-obstacle.yaml:ros")
        cases = [(0.5, 20), (0.1, 20)]
    for controller_name, options in (("paper (IPOPT)", {}), ("fast (RTI, DAQP)", FAST)):
        for dt, horizon in cases:
            spec = run_spec(scenario, dt, horizon, 0, scenario.noise.seed_list()[0])
            controller = spec.controller.model_copy(update=options)
            ros = spec.ros.model_copy(update={"watchdog_s": max(spec.ros.watchdog_s, 2 * dt)})
            yield controller_name, spec.model_copy(update={"controller": controller, "ros": ros})


def with_mode(spec, mode: str):
    return spec.model_copy(update={"ros": spec.ros.model_copy(update={"mode": mode})})


def row(controller_name, spec) -> list[str]:
    inprocess = simulate(spec.model_copy(update={"transport": "inprocess"})).metrics
    started = time.perf_counter()
    lockstep = simulate_ros(with_mode(spec, "lockstep"), timeout_s=900).metrics
    lockstep_wall = time.perf_counter() - started
    started = time.perf_counter()
    realtime = simulate_ros(with_mode(spec, "realtime"), timeout_s=900).metrics
    realtime_wall = time.perf_counter() - started
    same = abs(lockstep["position_error_m"] - inprocess["position_error_m"]) <= 1e-6 and (
        lockstep["steps"] == inprocess["steps"]
    )
    ms = 1000.0
    ttg = realtime["time_to_goal_s"]
    return [
        controller_name,
        f"{spec.dt_s:g}",
        str(spec.horizon),
        f"{realtime['ros_latency_median_s'] * ms:.1f} / {realtime['ros_latency_p95_s'] * ms:.1f} / "
        f"{realtime['ros_latency_max_s'] * ms:.1f}",
        f"{realtime['ros_deadline_misses']} / {realtime['steps']}",
        str(realtime["ros_dropped_messages"]),
        f"{lockstep['ros_latency_median_s'] * ms:.1f} / {lockstep['ros_latency_max_s'] * ms:.1f}",
        "yes" if same else "NO",
        f"{inprocess['wall_time_s']:.3f}",
        f"{lockstep['wall_time_s']:.3f} ({lockstep_wall:.1f})",
        f"{realtime_wall:.1f}",
        f"{inprocess['position_error_m']:.3f} / {realtime['position_error_m']:.3f}",
        f"{inprocess['time_to_goal_s']:.1f} / " + ("—" if math.isnan(ttg) else f"{ttg:.1f}"),
        "yes" if realtime["reached"] else "no",
    ]


HEADER = [
    "controller",
    "ΔT (s)",
    "N",
    "realtime latency median / p95 / max (ms)",
    "deadline misses / steps",
    "dropped",
    "lockstep latency median / max (ms)",
    "lockstep = in-process",
    "in-process loop wall (s)",
    "lockstep loop wall (s) (with start-up)",
    "realtime run wall (s)",
    "position error in-process / realtime (m)",
    "time to goal in-process / realtime (s)",
    "realtime reached",
]


# transport -> (how a lockstep run is run, its bag's name in a folder)
GRAPHS = {"ros": (simulate_ros, "run.bag"), "ros2": (simulate_ros2, "run")}


def overhead_row(transport: str, controller_name: str, spec, repeats: int) -> list[str]:
    """The row of one graph: `repeats` lockstep runs over it, their steps pooled, against the
    median non-solve time per step of 2 in-process runs before each (one run's moved by 1.5 ms
    between two quiet runs of this benchmark, the machine's drift: the in-process runs are
    taken beside the lockstep runs they are the baseline of)."""
    run, name = GRAPHS[transport]
    inprocess_runs, overheads, halves, same = [], [], [], True
    for _ in range(repeats):
        for _ in range(2):
            inprocess_runs.append(simulate(spec.model_copy(update={"transport": "inprocess"})).metrics)
        with tempfile.TemporaryDirectory(prefix="seater-overhead-") as folder:
            graph = with_mode(spec.model_copy(update={"transport": transport}), "lockstep")
            metrics = run(graph, timeout_s=900, bag_path=Path(folder) / "run.bag").metrics
            bag = read_bag(Path(folder) / name)
            overheads.append(step_overhead_s(bag))
            halves.append(step_halves_s(bag))
        inprocess = inprocess_runs[-1]
        same &= abs(metrics["position_error_m"] - inprocess["position_error_m"]) <= 1e-6
        same &= metrics["steps"] == inprocess["steps"]
    per_step = [(m["wall_time_s"] - m["solve_time_total_s"]) / max(m["steps"], 1) for m in inprocess_runs]
    baseline = float(np.median(per_step))
    overhead = np.concatenate(overheads) - baseline
    p50, p99 = np.percentile(overhead, [50, 99]) * 1000.0
    controller_side, sim_side = (np.median(np.concatenate(side)) * 1000.0 for side in zip(*halves))
    return [
        {"ros": "ROS 1 (rospy, TCPROS)", "ros2": "ROS 2 (rclpy, Fast DDS)"}[transport],
        controller_name,
        f"{spec.dt_s:g}",
        str(spec.horizon),
        f"{len(overhead)} ({repeats})",
        f"{baseline * 1000:.3f}",
        f"{p50:.2f}",
        f"{p99:.2f}",
        f"{controller_side:.2f} / {sim_side:.2f}",
        "yes" if p50 <= 2.0 else "NO",
        "yes" if same else "NO",
    ]


OVERHEAD_HEADER = [
    "transport",
    "controller",
    "ΔT (s)",
    "N",
    "steps (runs)",
    "in-process non-solve per step (ms)",
    "graph overhead per step p50 (ms)",
    "p99 (ms)",
    "p50 controller side (odom -> cmd_vel, less the solve) / sim side (cmd_vel -> next odom) (ms)",
    "p50 <= 2 ms",
    "lockstep = in-process",
]


def machine() -> str:
    cpuinfo = Path("/proc/cpuinfo")
    models = [
        line.split(":", 1)[1].strip()
        for line in cpuinfo.read_text().splitlines()
        if line.startswith("model name")
    ]
    return models[0] if models else "unknown CPU"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--output", type=Path, default=ROOT / "results" / "ros-overhead.md")
    parser.add_argument("--quick", action="store_true", help="one tiny run per controller (a check)")
    parser.add_argument(
        "--transports", default="ros,ros2", help="the graphs of the per-step overhead table (ros, ros2)"
    )
    parser.add_argument("--skip-realtime", action="store_true", help="only the per-step overhead table")
    parser.add_argument(
        "--repeats", type=int, default=3, help="lockstep runs per overhead row (steps pooled)"
    )
    args = parser.parse_args()
    transports = [t for t in args.transports.split(",") if t]
    rows = [] if args.skip_realtime else [row(name, spec) for name, spec in specs(args.quick)]
    repeats = 1 if args.quick else args.repeats
    overhead = [overhead_row(t, name, spec, repeats) for name, spec in specs(args.quick) for t in transports]
    load = Path("/proc/loadavg").read_text().split()[:3] if Path("/proc/loadavg").exists() else ["?"]
    flags = "".join(f" {a}" for a in ("--quick", "--skip-realtime") if getattr(args, a[2:].replace("-", "_")))
    lines = [
        "# ROS overhead: the controller over a real ROS 1 graph, and ROS 2's per step",
        "",
        f"`python benchmarks/ros_overhead.py{flags}` on {os.cpu_count()} cores ({machine()}), "
        f"load average {' '.join(load)} at the end. Task: "
        + ("a tiny target run (--quick)." if args.quick else "configs/waypoints-obstacle.yaml:ros, seed 0.")
        + " Latency: from the measurement (realtime: the odometry's stamp, so the wait for the 50 Hz"
        " odometry and for the timer count too; lockstep: its receipt) to the cmd_vel's publication,"
        " the solve included. A deadline miss: a cmd_vel that left more than ΔT after it was due."
        " Lockstep wall: the loop (first odometry to done) and, in brackets, the whole run with"
        " master and node start-up.",
        "",
        *(["| " + " | ".join(HEADER) + " |", "|" + "---|" * len(HEADER)] if rows else []),
        *("| " + " | ".join(r) + " |" for r in rows),
        "",
        "## Per-step overhead of the graph against in-process (lockstep)",
        "",
        "Per control step k: the graph's period (the recorder's receipt of odom k+1 minus that of"
        " odom k) minus step k's solve time, less the in-process loop's mean non-solve time per step"
        " ((wall_time_s - solve_time_total_s) / steps), the median of that over 2 in-process runs"
        f" right before each lockstep run ({repeats} a row, their steps pooled)."
        " Target: <= 2 ms p50. The period split where the recorder received cmd_vel k: the"
        " controller's side (odom k -> cmd_vel k, less the solve: its own Python work and one hop) and"
        " the simulator's (cmd_vel k -> odom k+1: the plant step, the sim's publishing and one hop);"
        " the in-process non-solve time (the controller's Python work and the plant step) is"
        " subtracted from their sum only.",
        "",
        "| " + " | ".join(OVERHEAD_HEADER) + " |",
        "|" + "---|" * len(OVERHEAD_HEADER),
        *("| " + " | ".join(r) + " |" for r in overhead),
        "",
    ]
    args.output.parent.mkdir(parents=True, exist_ok=True)
    args.output.write_text("\n".join(lines))
    print(args.output)


if __name__ == "__main__":
    main()
