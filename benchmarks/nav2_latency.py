"""Nav2's MPPI latency benchmark reproduced with our controllers: results/nav2-latency.md.

    .venv/bin/python benchmarks/nav2_latency.py [--workers 2] [--seeds 3] [--only swath-mppi,...]

From configs/nav2-latency.yaml (the swath, Nav2's full plant grid, our MPPI without a delay
model): each of Nav2's three paths x each configuration below is swept into
results/nav2-latency-<path>-<configuration>/ (cached: a rerun runs only what is missing), Nav2's
two assertions are checked on them (seater_bench/analysis/nav2_rules.py, as `seater-bench check
--rule`), and the tables are written to results/nav2-latency.md with the differences from Nav2's
setup (docs/nav2-latency.md), with the CPU model, the load and the wall time of the sweeps (from
their manifests). --render-only writes the page from the folders as they are.
"""

from __future__ import annotations

import argparse
import copy
import json
import math
import sys
from datetime import datetime
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from seater_bench.analysis.nav2_rules import COMPLETES, HALVES_CTE, check_rule  # noqa: E402
from seater_bench.runs.executors import local_pool  # noqa: E402
from seater_bench.runs.manifest import sweep_manifest  # noqa: E402
from seater_bench.runs.runs_csv import load_results  # noqa: E402
from seater_bench.runs.sweep import run_sweep  # noqa: E402
from seater_bench.scenario.compose import deep_merge  # noqa: E402
from seater_bench.scenario.loading import compose_file  # noqa: E402
from seater_bench.scenario.reference_paths import nav2_path  # noqa: E402
from seater_bench.scenario.schema import Scenario  # noqa: E402
from seater_bench.scenario.spec import count_runs, iter_planned  # noqa: E402
from seater_bench.text import markdown_table  # noqa: E402

CONFIG = ROOT / "configs" / "nav2-latency.yaml"
OUT = ROOT / "results"  # each study in results/<its name>, as `seater-bench sweep` puts it
PATHS = {"swath": "nav2_swath", "s-curve": "nav2_s_curve", "straight": "nav2_straight"}
FAST_NMPC = compose_file(ROOT / "configs" / "base" / "fast-controller.yaml").data["controller"]
# Our configurations: Nav2's no_model, delay_model and delay_model_-30% on our MPPI (the fraction
# of the plant's transport delay the controller's model assumes), and two controllers of ours.
CONFIGURATIONS: dict[str, dict] = {
    "mppi": {},
    "mppi-delay": {"path": {"model_delay_fraction": 1.0}},
    "mppi-delay-low": {"path": {"model_delay_fraction": 0.7}},
    "nmpc-fast": {"controller": FAST_NMPC},
    "pure-pursuit": {"controller": {"kind": "pure_pursuit"}},
}


def path_time_s(kind: str, dt: float) -> float:
    """Nav2's step budget, int(4 L / 0.5 / dt) + 400 steps of dt, for a path of length L."""
    poses = nav2_path(kind)
    length = sum(math.hypot(b[0] - a[0], b[1] - a[1]) for a, b in zip(poses, poses[1:]))
    return round((int(4.0 * length / 0.5 / dt) + 400) * dt, 6)


def scenario(path: str, configuration: str, seeds: int) -> Scenario:
    data = copy.deepcopy(compose_file(CONFIG).data)
    override = CONFIGURATIONS[configuration]
    if "controller" in override:
        data["controller"] = override["controller"]  # another controller: its own keys alone
    data = deep_merge(data, {k: v for k, v in override.items() if k != "controller"})
    dt = data["grid"]["cases"][0]["dt_s"]
    data = deep_merge(
        data,
        {
            "name": f"nav2-latency-{path}-{configuration}",
            "path": {"kind": PATHS[path]},
            "stop": {"max_time_s": path_time_s(PATHS[path], dt)},
            "noise": {"seeds": list(range(seeds))},
        },
    )
    return Scenario.model_validate(data)


def nav2_name(label: str) -> str:
    """Nav2's name of a plant of the grid (d0.25_tau0.20, legged, legged_no_db) from our label."""
    values = dict(part.split("=") for part in label.split()) if label != "ideal" else {}
    if "omega.gain" in values:
        return "legged" if "v.deadband" in values else "legged_no_db"
    return f"d{float(values.get('delay_s', 0)):.2f}_tau{float(values.get('tau_s', 0)):.2f}"


def reached(runs):
    return runs["reached"].astype(str).str.lower().isin(("true", "1", "1.0"))


def aggregate(frame) -> list[tuple]:
    """Nav2's printRow per plant: ok, rms mean / min / max, max cte, mean time, max overshoot,
    max final yaw error, mean prediction error."""
    rows = []
    for plant, runs in frame.groupby("actuator", sort=False):
        ok = reached(runs)
        time_s = runs["time_to_goal_s"].where(ok, runs["sim_time_s"])
        rows.append(
            (
                nav2_name(plant),
                f"{int(ok.sum())}/{len(runs)}",
                f"{runs['cross_track_error_rms_m'].mean():.3f}",
                f"{runs['cross_track_error_rms_m'].min():.3f}",
                f"{runs['cross_track_error_rms_m'].max():.3f}",
                f"{runs['cross_track_error_max_m'].max():.3f}",
                f"{time_s.mean():.1f}",
                f"{runs['goal_overshoot_rad'].max():.3f}",
                f"{runs['rotation_error_rad'].max():.3f}",
                f"{runs['prediction_error_m'].mean():.3f}",
            )
        )
    return rows


INTRO = """# Nav2's MPPI latency benchmark, with our controllers

Nav2's closed-loop benchmark of its MPPI controller on a robot with transport delay, lag, gain
error and deadbands (`nav2_mppi_controller/benchmark/latency_benchmark.cpp` in
ros-navigation/navigation2, commit 1458110e): its three paths (swath, S-curve, straight with a
0.35 rad heading error), its full plant grid of 14 plants (delay {0, 0.1, 0.25, 0.4} s x lag
{0, 0.2, 0.4} s, and two legged-like plants), 3 seeds each, run with our MPPI without a delay
model, with one (`mppi-delay`: the plant's delay) and with one 30 % low (`mppi-delay-low`), the
fast NMPC and regulated pure pursuit ([docs/nav2-latency.md](../docs/nav2-latency.md) has the
setup, and every difference from Nav2's).

What differs from Nav2's setup, in short: **our MPPI is not Nav2's plugin** (our sampler and
costs, not its eight critics; the path reaches it as waypoints passed within 0.5 m, not as a 2 m
local plan), and **Nav2 runs in C++**, ours in Python: timing is not part of this comparison, and
no real-time rule applies. Nav2's acceleration-limited configurations are not run (our MPPI has
no acceleration limits), so its second assertion, stated for them, is checked here on our
default MPPI. Our plant steps once per piece of the hold with the lag's exact mean (Nav2's five
times per period, trapezoid mean); Nav2's goal checker latches the position, ours needs position
and heading at once; Nav2 repeats with its plant's noise fixed, ours are 3 deterministic seeds.

Columns as Nav2's printRow: runs that reached the goal, the rms cross-track error's mean, least
and largest over the runs, the largest cross-track error, the mean time (to the goal, or the
budget), the largest goal overshoot and final yaw error [rad], the mean prediction error 20 steps
ahead [m]. Plants by Nav2's names (`d0.25_tau0.20`: delay 0.25 s, lag 0.2 s).
"""

HEADER = ("plant", "ok", "rms", "rms min", "rms max", "max cte", "time s", "goal os", "yaw err", "pred err")


def sweep_time(folders: list[Path]) -> str:
    """When and where the folders were swept, from their manifests: CPU, load, wall time."""
    manifests = [json.loads((folder / "manifest.json").read_text()) for folder in folders]
    first = min(manifests, key=lambda m: m["started"])
    last = max(manifests, key=lambda m: m["finished"])
    span = datetime.fromisoformat(last["finished"]) - datetime.fromisoformat(first["started"])
    start, end = first["machine"]["start"], last["machine"]["end"]
    return (
        f"{start['cpu_model']}, {start['cpu_count']} cores (load average "
        f"{start['load_average'][0]:.2f} at the start, {end['load_average'][0]:.2f} at the end); "
        f"the sweeps ran under nice from {first['started'][:16]} to {last['finished'][:16]} UTC, "
        f"{span.total_seconds() / 60:.1f} min on 2 workers"
    )


def folder(out: Path, path: str, name: str) -> Path:
    """A study's results folder: results/nav2-latency-<path>-<configuration>."""
    return out / f"nav2-latency-{path}-{name}"


def minutes(folders) -> float:
    """The wall time of the sweeps of these folders, from their manifests [min]."""
    total = 0.0
    for results in folders:
        manifest = json.loads((results / "manifest.json").read_text())
        span = datetime.fromisoformat(manifest["finished"]) - datetime.fromisoformat(manifest["started"])
        total += span.total_seconds() / 60
    return total


def swept(results: Path) -> bool:
    """A folder whose sweep finished (its manifest says when)."""
    manifest = results / "manifest.json"
    return manifest.exists() and "finished" in json.loads(manifest.read_text())


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--seeds", type=int, default=3)
    parser.add_argument("--only", default="", help="comma-separated <path>-<configuration> names")
    parser.add_argument("--output", type=Path, default=ROOT / "results" / "nav2-latency.md")
    parser.add_argument("--out", type=Path, default=OUT, help="the results folders' parent")
    parser.add_argument("--render-only", action="store_true", help="write the page from the folders")
    args = parser.parse_args()
    chosen = [
        (path, name)
        for path in PATHS
        for name in CONFIGURATIONS
        if not args.only or f"{path}-{name}" in args.only.split(",")
    ]
    for path, name in [] if args.render_only else chosen:
        study = scenario(path, name, args.seeds)
        total = count_runs(study)
        manifest = sweep_manifest(study, str(CONFIG.relative_to(ROOT)))
        report = run_sweep(
            iter_planned(study),
            folder(args.out, path, name),
            local_pool(args.workers),
            total=total,
            manifest=manifest,
        )
        print(f"{path}-{name}: {total} runs, {report.failed} failed", flush=True)
    present = [(p, n) for p, n in chosen if swept(folder(args.out, p, n))]
    args.output.write_text(render(present, args.out))
    print(f"wrote {args.output}")


def render(chosen: list[tuple[str, str]], out: Path) -> str:
    folders = [folder(out, path, name) for path, name in chosen]
    frames = {key: load_results(results) for key, results in zip(chosen, folders)}
    runs = sum(len(frame) for frame in frames.values())
    lines = [INTRO.rstrip(), ""]
    lines += [f"Computed by `benchmarks/nav2_latency.py`, {runs} runs: {sweep_time(folders)}.", ""]
    lines += [
        "Minutes each configuration's sweeps took over the three paths, at the load above (the",
        "target: the full grid in at most 10 min on 2 workers, on a quiet machine):",
        "",
        *markdown_table(
            ("configuration", "minutes"),
            [
                (name, f"{minutes(folder(out, p, name) for p in PATHS if (p, name) in chosen):.1f}")
                for name in CONFIGURATIONS
                if any((p, name) in chosen for p in PATHS)
            ],
        ),
        "",
    ]
    lines += ["## Nav2's assertions, as `seater-bench check --rule`", ""]
    done = set(chosen)
    for path in PATHS:
        if (path, "mppi-delay") in done:
            outcome = check_rule(COMPLETES, folder(out, path, "mppi-delay"))
            lines.append(f"- {path}, MPPI with the delay model: {outcome.summary()}")
            lines += [f"  - {failure}" for failure in outcome.failures]
    if {("swath", "mppi-delay"), ("swath", "mppi")} <= done:
        outcome = check_rule(HALVES_CTE, folder(out, "swath", "mppi-delay"), folder(out, "swath", "mppi"))
        lines.append(f"- swath, MPPI with the delay model against without: {outcome.summary()}")
        lines += [f"  - {failure}" for failure in outcome.failures]
    lines += ["", "## Summary: runs that reached the goal, and the mean rms cross-track error [m]", ""]
    names = [n for n in CONFIGURATIONS if any((p, n) in done for p in PATHS)]
    body = []
    for path in [p for p in PATHS if any((p, n) in done for n in CONFIGURATIONS)]:
        cells = []
        for name in names:
            frame = frames.get((path, name))
            if frame is None:
                cells.append("—")
                continue
            cte = frame["cross_track_error_rms_m"].mean()
            cells.append(f"{int(reached(frame).sum())}/{len(frame)}, {cte:.3f}")
        body.append((path, *cells))
    lines += [*markdown_table(("path", *names), body), ""]
    for (path, name), frame in frames.items():
        lines += [f"## {path}, {name}", "", *markdown_table(HEADER, aggregate(frame)), ""]
    return "\n".join(lines).rstrip() + "\n"


if __name__ == "__main__":
    main()
