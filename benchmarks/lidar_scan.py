"""How long one lidar scan takes (sim/sensing.py): 720 rays over 270 deg against 200 discs.

    .venv/bin/python benchmarks/lidar_scan.py [--rays 720] [--discs 200] [--repeats 30]

The discs (radius 0.1-0.4 m) are drawn uniformly over a 20 x 20 m world around the robot, as
configs/worlds-random-fast.yaml's densest worlds (0.5 discs/m^2 gives 200). Times scan_ranges
alone (the ray-disc intersection: the target is <= 100 us a scan on a quiet machine), then the
whole step of a lidar sensor (the scan, its noise, the local map's update and its discs), and a
range sensor's line-of-sight test over the same discs. Each figure is the minimum and the median
over `repeats` batches of 200 calls; the load average is printed with them: on a shared machine
the minimum is the figure to read.
"""

from __future__ import annotations

import argparse
import os
import platform
import sys
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from seater_bench.scenario.sensing_schema import Lidar  # noqa: E402
from seater_bench.sim.sensing import LocalMap, ray_angles, scan_ranges, visible_discs  # noqa: E402

BATCH = 200


def timed(call: Callable[[], object], repeats: int) -> tuple[float, float]:
    """(minimum, median) microseconds per call over `repeats` batches of BATCH calls."""
    for _ in range(20):
        call()
    per_call = []
    for _ in range(repeats):
        started = time.perf_counter()
        for _ in range(BATCH):
            call()
        per_call.append((time.perf_counter() - started) / BATCH * 1e6)
    return float(np.min(per_call)), float(np.median(per_call))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rays", type=int, default=720)
    parser.add_argument("--discs", type=int, default=200)
    parser.add_argument("--repeats", type=int, default=30)
    args = parser.parse_args()
    rng = np.random.default_rng(0)
    discs = np.column_stack([rng.uniform(-10.0, 10.0, (args.discs, 2)), rng.uniform(0.1, 0.4, args.discs)])
    discs = discs[np.hypot(discs[:, 0], discs[:, 1]) > discs[:, 2] + 0.3]  # the robot stands free
    lidar = Lidar(kind="lidar", rays=args.rays)
    angles = ray_angles(lidar)
    pose = np.array([0.0, 0.0, 0.3])
    local_map = LocalMap(lidar)
    noise = rng.standard_normal(len(angles))

    def lidar_step() -> np.ndarray:
        ranges = scan_ranges(pose, angles, discs) + lidar.noise_sigma_m * noise
        hit = (ranges >= lidar.range_min_m) & (ranges <= lidar.range_m)
        bearing = pose[2] + angles[hit]
        points = np.column_stack([ranges[hit] * np.cos(bearing), ranges[hit] * np.sin(bearing)])
        local_map.update(points, pose, 0.0)
        return local_map.discs()

    load_before = os.getloadavg()
    scan = timed(lambda: scan_ranges(pose, angles, discs), args.repeats)
    step = timed(lidar_step, args.repeats)
    sight = timed(lambda: visible_discs(pose, discs, 5.0), args.repeats)
    load_after = os.getloadavg()
    print(
        f"{platform.processor() or platform.machine()}, {os.cpu_count()} cores; load average "
        f"{load_before[0]:.2f} before, {load_after[0]:.2f} after"
    )
    print(f"{len(angles)} rays over {lidar.fov_deg:g} deg, {len(discs)} discs; us per call, min / median:")
    print(f"  scan_ranges (ray-disc intersection): {scan[0]:7.1f} / {scan[1]:7.1f}")
    print(f"  lidar step (scan, noise, local map): {step[0]:7.1f} / {step[1]:7.1f}")
    print(f"  range sensor (line of sight, 5 m):  {sight[0]:7.1f} / {sight[1]:7.1f}")


if __name__ == "__main__":
    main()
