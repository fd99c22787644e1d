"""Shared test data and helpers (test modules import from here, never from each other)."""

import functools
import os
import signal
import subprocess
import sys
import textwrap
import time
import uuid
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from seater_bench import expand, parse_scenario
from seater_bench.control.protocol import Plan
from seater_bench.runs.runs_csv import load_results
from seater_bench.runs.store import ResultStore
from seater_bench.scenario.metric_registry import TIMING_METRICS
from seater_bench.scenario.schema import Controller

ROOT = Path(__file__).resolve().parent.parent
CONFIGS = ROOT / "configs"

# The paper's three obstacles (Table 2) and a minimal valid scenario to build tests from.
PAPER_OBSTACLES = [
    {"x": 0.8, "y": 0.3, "diameter_m": 0.2},
    {"x": 0.8, "y": -0.3, "diameter_m": 0.2},
    {"x": 1.0, "y": 0.0, "diameter_m": 0.2},
]

MINIMAL_YAML = textwrap.dedent(
    """\
    name: tiny
    grid:
      dt_s: [0.5]
      horizon: [10]
    start: [0.0, 0.0, 0.0]
    targets:
      - [1.5, 0.0, 0.0]
    """
)


# Shipped scenarios whose data the user brings (BARN's dataset, which is not shipped): without it
# loading them is one line (tests/test_barn_dataset.py), so tests that load every config skip them.
USER_DATA_CONFIGS = ("worlds-barn.yaml:dataset",)


def shipped_scenarios() -> list[str]:
    """Every shipped scenario: each file of configs/ and each of its variants (`FILE:NAME`)."""
    from seater_bench.scenario.loading import scenario_variants

    files = sorted(CONFIGS.glob("*.yaml"))
    return [
        ref for path in files for ref in [str(path), *(f"{path}:{name}" for name in scenario_variants(path))]
    ]


def scenario_id(ref: str) -> str:
    """A shipped scenario's test id: `table1`, `table1:fast`."""
    return Path(ref).name.replace(".yaml", "")


def loadable_configs() -> list[str]:
    """The shipped scenarios that load with what the repository holds."""
    return [ref for ref in shipped_scenarios() if Path(ref).name not in USER_DATA_CONFIGS]


@functools.cache
def config_named(name: str) -> str:
    """The shipped scenario whose `name:` is `name` (the results folder it writes)."""
    from seater_bench.scenario.loading import compose_file

    (ref,) = [ref for ref in shipped_scenarios() if compose_file(ref).data.get("name") == name]
    return ref


def copy_pieces(folder: Path) -> None:
    """configs/base/ into `folder`/base: the pieces a shipped config copied there extends."""
    import shutil

    shutil.copytree(CONFIGS / "base", folder / "base", dirs_exist_ok=True)


def write(tmp_path, name, text):
    path = tmp_path / name
    path.write_text(text)
    return path


SMALL = (
    MINIMAL_YAML.replace("dt_s: [0.5]\n  horizon: [10]", "dt_s: [0.5, 0.1]\n  horizon: [5, 10]").replace(
        "  - [1.5, 0.0, 0.0]\n", "  - [1.5, 0.0, 0.0]\n  - [1.5, 1.5, 0.0]\n"
    )
    + "noise: {control_rel: 0.1, localisation_sigma_m: 0.02, seeds: 2}\n"
)


def one_error_line(result, *fragments: str) -> str:
    """A CLI result that exited 2 with one line on stderr, `error: ...`, naming every fragment
    and no traceback; the line."""
    lines = [line for line in result.stderr.splitlines() if line.strip()]
    assert result.exit_code == 2, (result.exit_code, result.output, result.exception)
    assert len(lines) == 1 and lines[0].startswith("error:"), result.stderr
    assert "Traceback" not in result.output, result.output
    for fragment in fragments:
        assert fragment in lines[0], (fragment, lines[0])
    return lines[0]


def statuses(folder) -> dict[str, str]:
    """Each run's status in a results folder's table, by run id."""
    frame = load_results(folder)
    return dict(zip(frame["run_id"], frame["status"], strict=True))


def committed_runs(folder) -> int:
    """Runs in the committed batches of a results folder (counted from the Parquet footers)."""
    import pyarrow.parquet as pq

    batches = Path(folder) / "batches"
    if not batches.is_dir():
        return 0
    return sum(pq.read_metadata(path).num_rows for path in batches.glob("*.parquet"))


def small_specs():
    return expand(parse_scenario(SMALL))  # 2 dt x 2 N x 2 targets x 2 seeds = 16 runs


def deterministic(frame: pd.DataFrame) -> pd.DataFrame:
    """Everything but wall-clock timings, and the verdict without its real-time part (decided by
    a timing, so a loaded machine may flip it)."""
    frame = frame.drop(columns=[c for c in TIMING_METRICS if c in frame])
    frame["fail_reasons"] = frame["fail_reasons"].map(
        lambda reasons: ";".join(r for r in reasons.split(";") if r and r != "real_time")
    )
    frame["passed"] = frame["fail_reasons"] == ""
    return frame.sort_values("run_id").reset_index(drop=True)


def assert_same_results(folder_a, folder_b, specs):
    """Two results folders hold the same deterministic metrics and the same trajectories."""
    pd.testing.assert_frame_equal(
        deterministic(load_results(folder_a)), deterministic(load_results(folder_b))
    )
    for spec in specs:
        a = ResultStore(folder_a).load_trajectory(spec.run_id)
        b = ResultStore(folder_b).load_trajectory(spec.run_id)
        np.testing.assert_array_equal(a["true_states"], b["true_states"])


# The property tests' budget. `make test`: each property's own small number of examples, the same
# ones every run (derandomized). `make fuzz` sets FUZZ_EXAMPLES=N: N random examples per property.
FUZZ_EXAMPLES = int(os.environ.get("FUZZ_EXAMPLES", "0"))


def fuzz_settings(examples: int):
    """Hypothesis settings for a property with `examples` examples in `make test` (see above)."""
    from hypothesis import HealthCheck, settings

    return settings(
        max_examples=FUZZ_EXAMPLES or examples,
        deadline=None,
        derandomize=not FUZZ_EXAMPLES,
        suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow],
    )


def map_metas(number):
    """Hypothesis: a ROS map YAML's keys, each optional, its numbers drawn from `number`."""
    from hypothesis import strategies as st

    return st.fixed_dictionaries(
        {},
        optional={
            "image": st.sampled_from(["m.pgm", "m.png", "", "missing.pgm", 3]),
            "resolution": number,
            "origin": st.one_of(number, st.lists(number, max_size=4)),
            "negate": number,
            "occupied_thresh": number,
            "free_thresh": number,
            "mode": st.sampled_from(["trinary", "scale", "raw", "", 3]),
        },
    )


def _png(width: int, height: int, mode: str, body: bytes) -> bytes:
    import io

    from PIL import Image

    channels = {"L": 1, "LA": 2, "RGB": 3, "RGBA": 4}[mode]
    raw = (body * (width * height * channels // max(len(body), 1) + 1))[: width * height * channels]
    buffer = io.BytesIO()
    Image.frombytes(mode, (width, height), raw).save(buffer, "PNG")
    return buffer.getvalue()


def map_images():
    """Hypothesis: a map image's bytes: any bytes, PGM headers of any size over any bytes, small
    plain PGMs, and PNGs of each mode (grey, with alpha, colour)."""
    from hypothesis import strategies as st

    return st.one_of(
        st.binary(max_size=300),
        st.builds(
            lambda w, h, body: f"P5\n{w} {h}\n255\n".encode() + body,
            st.integers(0, 100_000),
            st.integers(0, 100_000),
            st.binary(max_size=500),
        ),
        st.builds(
            lambda w, h: f"P2\n{w} {h}\n255\n".encode() + b"0 254 " * (w * h // 2),
            st.integers(1, 30),
            st.integers(1, 30),
        ),
        st.builds(
            _png,
            st.integers(1, 60),
            st.integers(1, 60),
            st.sampled_from(["L", "LA", "RGB", "RGBA"]),
            st.binary(min_size=1, max_size=64),
        ),
    )


def map_yaml(image: str, **changes) -> str:
    """A ROS map_server map YAML (as JSON, which is YAML) for `image`, its keys changed by `changes`."""
    import json

    meta = {
        "image": image,
        "resolution": 0.05,
        "origin": [0.0, 0.0, 0.0],
        "negate": 0,
        "occupied_thresh": 0.65,
        "free_thresh": 0.196,
    }
    return json.dumps({**meta, **changes})


# Controllers and scenarios the solver tests (NMPC, obstacle slots, compiled RTI) share.
OBSTACLES_YAML = "safety_margin_m: 0.05\nobstacles:\n" + "".join(
    f"  - {{x: {o['x']}, y: {o['y']}, diameter_m: {o['diameter_m']}}}\n" for o in PAPER_OBSTACLES
)


def spec_with(controller: dict, *, obstacles=False, target=(1.5, 1.5, 0.0), extra=""):
    text = MINIMAL_YAML.replace("[1.5, 0.0, 0.0]", str(list(target))) + (OBSTACLES_YAML if obstacles else "")
    spec = expand(parse_scenario(text + extra))[0]
    fields = {**spec.controller.model_dump(), **controller}
    return spec.model_copy(update={"controller": Controller.model_validate(fields)})


MS = {"transcription": "multiple_shooting"}
SQP_CONVERGED = {"solver": "sqp_gn", "qp_solver": "daqp", "sqp_max_iter": 100, "sqp_tol": 1e-10}


def cluttered(controller: dict, seed=0, count=60):
    """A 5 x 4 m field of up to `count` discs between (0, 0) and the target (3, 0)."""
    rng = np.random.default_rng(seed)
    centres = [c for c in rng.uniform((-1.0, -2.0), (4.0, 2.0), (count, 2)) if np.hypot(*c) > 0.6]
    centres = [c for c in centres if np.hypot(c[0] - 3.0, c[1]) > 0.6]
    text = MINIMAL_YAML.replace("[1.5, 0.0, 0.0]", "[3.0, 0.0, 0.0]") + "safety_margin_m: 0.05\nobstacles:\n"
    text += "".join(f"  - {{x: {x:.3f}, y: {y:.3f}, diameter_m: 0.15}}\n" for x, y in centres)
    spec = expand(parse_scenario(text))[0]
    fields = {**spec.controller.model_dump(), **controller}
    spec = spec.model_copy(update={"controller": spec.controller.model_validate(fields)})
    return spec.model_copy(update={"stop": spec.stop.model_copy(update={"max_time_s": 6.0})})


def run_row(dt, n, seed, passed, position, status="ok", reasons=""):
    """A row of a runs table, as report.tables reads it."""
    return {
        "run_id": f"{dt}-{n}-{seed}",
        "scenario": "s",
        "dt_s": dt,
        "horizon": n,
        "seed": seed,
        "status": status,
        "passed": passed,
        "fail_reasons": reasons,
        "position_error_m": position,
        "rotation_error_rad": 0.1,
        "wall_time_s": 1.0,
        "solve_time_max_s": 0.01,
        "sim_time_s": 5.0,
        "solve_time_total_s": 0.5,
    }


# --- results folders of each format version (runs/store_format.py) --------------------------

# Two cells, two seeds, one Gauss-Newton SQP step per control: 4 runs in about 2 s.
TINY = """\
name: tiny
grid:
  dt_s: [0.5]
  horizon: [5, 10]
start: [0.0, 0.0, 0.0]
targets:
  - [1.5, 0.0, 0.0]
noise: {control_rel: 0.1, localisation_sigma_m: 0.02, seeds: 2}
controller: {solver: sqp_gn, qp_solver: daqp, sqp_max_iter: 1}
"""


def tiny_sweep(root: Path) -> tuple[Path, Path]:
    """A real results folder of the 4 runs of TINY, swept by the CLI, and its config file."""
    from typer.testing import CliRunner

    from seater_bench.cli import app

    config = root / "tiny.yaml"
    config.write_text(TINY)
    folder = root / "base"
    result = CliRunner().invoke(app, ["sweep", str(config), "--out", str(folder), "--workers", "1"])
    assert result.exit_code == 0, result.output
    return folder, config


def _unstamped_manifest(results: Path) -> None:
    """manifest.json as versions 1 and 2 wrote it: without format_version, indent 1."""
    import json

    path = results / "manifest.json"
    manifest = json.loads(path.read_text())
    manifest.pop("format_version")
    path.write_text(json.dumps(manifest, indent=1))


def to_version1(results: Path) -> list[str]:
    """Turn a results folder into one of format version 1, as that code wrote it: runs/<id>.json
    (one line of JSON, inf and nan as text), trajectories/<id>.npz (np.savez), runs.csv and an
    unstamped manifest; no batches, runs.parquet or caches. The run ids, in runs.csv's order."""
    import json
    import shutil

    from seater_bench.runs.batches import clean, json_default

    store = ResultStore(results, create=False)
    run_ids = list(load_results(results)["run_id"])
    (results / "runs").mkdir()
    (results / "trajectories").mkdir()
    for run_id in run_ids:
        record = store.load(run_id)
        data = {
            "run_id": run_id,
            "status": record.status,
            "error": record.error,
            "spec": record.spec,
            "metrics": {k: clean(v) for k, v in record.metrics.items()},
            "computed_with": record.computed_with,
        }
        (results / "runs" / f"{run_id}.json").write_text(json.dumps(data, default=json_default))
        if record.status == "ok":
            np.savez(results / "trajectories" / f"{run_id}.npz", **store.load_trajectory(run_id))
    shutil.rmtree(results / "batches")
    for name in ("runs.parquet", ".index.parquet", ".tables.json"):
        (results / name).unlink(missing_ok=True)
    _unstamped_manifest(results)
    return run_ids


def to_version2(results: Path) -> list[Path]:
    """Turn a results folder into one of format version 2, as that code wrote it: each batch
    without a stamp (the same table and encoding, so a new CRC in its name), an unstamped
    manifest. The batch files, in order."""
    import pyarrow.parquet as pq

    from seater_bench.runs.batches import crc32, encode_table

    written = []
    for path in sorted((results / "batches").glob("*.parquet")):
        data = encode_table(pq.read_table(path), version=None)
        path.unlink()
        written.append(path.with_name(f"{path.name[:8]}-{crc32(data):08x}.parquet"))
        written[-1].write_bytes(data)
    for name in (".index.parquet", ".tables.json"):
        (results / name).unlink(missing_ok=True)
    _unstamped_manifest(results)
    return written


def batch_stamp(path: Path) -> bytes | None:
    """The format_version in a batch's Parquet key-value metadata (None: unstamped)."""
    import pyarrow.parquet as pq

    return (pq.read_metadata(path).metadata or {}).get(b"format_version")


# A fake controller and a scenario the loop's tests (delays, actuator) share.
class RampController:
    """A fake controller of known behaviour: the n-th solve commands v = 0.1 (n + 1), omega = 0,
    and reports `cpu_s` of CPU time (sleeping `sleep_s` of wall time)."""

    build_time_s = 0.0

    def __init__(self, cpu_s: float = 1e-4, sleep_s: float = 0.0):
        self.calls, self.cpu_s, self.sleep_s = 0, cpu_s, sleep_s

    def solve(self, problem):
        started = time.perf_counter()
        if self.sleep_s:
            time.sleep(self.sleep_s)
        self.calls += 1
        controls = np.tile([0.1 * self.calls, 0.0], (5, 1))
        return Plan(controls, 0.0, True, "ok", 1, time.perf_counter() - started, cpu_time_s=self.cpu_s)


def scenario_text(dt=0.1, loop="", max_time=1.0, extra=""):
    text = MINIMAL_YAML.replace("[0.5]", f"[{dt}]").replace("[1.5, 0.0, 0.0]", "[100.0, 0.0, 0.0]")
    text += f"stop: {{max_time_s: {max_time}}}\n" + extra
    return text + (f"loop: {loop}\n" if loop else "")


# --- hostile plugins: a module that does one hostile thing at import, in its factory, in start
# or in compute, and a way to run a command on it in a child process and see what it left behind.
# What each hostile action does, as Python source (one statement block).
ACTIONS = {
    "raise": "raise RuntimeError('hostile')",
    "sys_exit": "sys.exit(3)",
    "keyboard_interrupt": "raise KeyboardInterrupt",
    "base_exception": "raise Hostile('hostile')",
    "os_exit": "os._exit(7)",
    "segfault": "import ctypes\nctypes.string_at(0)",
    "sleep": "time.sleep(10**6)",
    "spin": "while True:\n    pass",
    # A double-forked daemon: its own session, so no process group kill reaches it.
    "daemon": (
        "child = os.fork()\n"
        "if child == 0:\n"
        "    os.setsid()\n"
        "    grandchild = os.fork()\n"
        "    if grandchild == 0:\n"
        "        time.sleep(10**6)\n"
        "        os._exit(0)\n"
        "    with open(os.environ['HOSTILE_PIDS'], 'a') as pids:\n"
        "        pids.write(f'{grandchild}\\n')\n"
        "    os._exit(0)\n"
        "os.waitpid(child, 0)\n"
    ),
    "fork": (
        "for _ in range(3):\n"
        "    child = os.fork()\n"
        "    if child == 0:\n"
        "        time.sleep(10**6)\n"
        "        os._exit(0)\n"
        "    with open(os.environ['HOSTILE_PIDS'], 'a') as pids:\n"
        "        pids.write(f'{child}\\n')\n"
    ),
}
PLACES = ("import", "factory", "start", "compute")

TEMPLATE = """\
import os, sys, time
import numpy as np
from seater_bench.control.interface import timed


class Hostile(BaseException):
    pass


def hostile():
{action}


if {at_import}:
    hostile()


class Plugin:
    def start(self, spec):
        if {at_start}:
            hostile()
        return 0

    def compute(self, observation, state):
        if {at_compute}:
            hostile()

        def law(obs, steps):
            dx = obs.target[0] - obs.measured[0]
            return np.array([min(0.5, dx), 0.0]), steps + 1, None, abs(dx)

        return timed(law, observation, state)


def Factory(options):
    if {at_factory}:
        hostile()
    return Plugin()
"""


def hostile_source(action: str, place: str) -> str:
    flags = {f"at_{p}": p == place for p in PLACES}
    return TEMPLATE.format(action=textwrap.indent(ACTIONS[action], "    "), **flags)


def hostile_config(folder: Path, action: str, place: str) -> Path:
    """A plugin module `hostile_<action>_<place>` in folder and a one-run scenario using it."""
    name = f"hostile_{action}_{place}"
    (folder / f"{name}.py").write_text(hostile_source(action, place))
    config = folder / f"{name}.yaml"
    config.write_text(
        MINIMAL_YAML + f"controller:\n  kind: plugin\n  params: {{factory: '{name}:Factory'}}\n"
    )
    return config


@dataclass
class Outcome:
    returncode: int
    stdout: str
    stderr: str
    elapsed_s: float
    leftovers: list[int]  # processes of the command still alive after it ended (now killed)
    children: list[int]  # the pids a forking plugin recorded
    timed_out: bool  # the command, or a process holding its output open, outlived timeout_s


def _tagged(tag: str) -> list[int]:
    """Live processes whose environment holds `tag` (every descendant of the command inherits it)."""
    found = []
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            if tag.encode() not in (entry / "environ").read_bytes():
                continue
            state = (entry / "stat").read_text().rsplit(")", 1)[1].split()[0]
        except OSError:
            continue
        if state not in ("Z", "X"):
            found.append(int(entry.name))
    return found


def run_command(
    folder: Path,
    *arguments: str,
    timeout_s: float = 60.0,
    signal_at: int | None = None,
    **env: str,
) -> Outcome:
    """`python -m seater_bench ARGUMENTS` in folder, with the plugin importable; killed (and
    recorded as taking timeout_s) if it runs longer. signal_at: a signal to send it once a
    forking plugin has recorded its first child (mid-run). Every process it left is killed after."""
    tag = f"HOSTILE_TAG_{uuid.uuid4().hex}"
    pids_file = folder / "hostile-pids.txt"
    environment = {
        **os.environ,
        "PYTHONPATH": os.pathsep.join([str(folder), *sys.path]),
        "HOSTILE_PIDS": str(pids_file),
        tag: "1",
        **env,
    }
    started = time.monotonic()
    process = subprocess.Popen(
        [sys.executable, "-m", "seater_bench", *arguments],
        cwd=folder,
        env=environment,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
    )
    timed_out = False
    while signal_at is not None and process.poll() is None and time.monotonic() - started < timeout_s:
        if pids_file.exists() and pids_file.read_text().strip():
            time.sleep(0.5)  # a step or two later: the run is under way
            process.send_signal(signal_at)
            break
        time.sleep(0.05)
    try:
        stdout, stderr = process.communicate(timeout=max(1.0, timeout_s - (time.monotonic() - started)))
    except subprocess.TimeoutExpired:
        timed_out = True
        leftover = _tagged(tag)  # the command and what it left, while they hold its output open
        os.killpg(process.pid, signal.SIGKILL)
        for pid in leftover:
            try:
                os.kill(pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
        stdout, stderr = process.communicate(timeout=10)
    elapsed = time.monotonic() - started
    time.sleep(0.2)  # let a worker killed as the command ended go
    leftovers = _tagged(tag)
    for pid in leftovers:
        try:
            os.kill(pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
    children = [int(line) for line in pids_file.read_text().split()] if pids_file.exists() else []
    for pid in children:
        try:
            os.kill(pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
    return Outcome(process.returncode, stdout, stderr, elapsed, leftovers, children, timed_out)


# --- BARN's dataset formats (the-barn-challenge's world and path files), for the importer tests --

BARN_CYLINDER = """    <model name='unit_cylinder_{n}'>
      <static>1</static>
      <pose frame=''>{x:f} {y:f} 0.000000 0.000000 0.000000 0.000000</pose>
      <link name='link'>
        <collision name='collision'>
          <geometry>
            <cylinder>
              <radius>0.075000</radius>
              <length>1</length>
            </cylinder>
          </geometry>
        </collision>
      </link>
    </model>
"""
BARN_GROUND = """    <model name='ground_plane'>
      <static>1</static>
      <link name='link'>
        <collision name='collision'>
          <geometry><plane><normal>0 0 1</normal><size>100 100</size></plane></geometry>
        </collision>
      </link>
    </model>
"""


def barn_cylinders(grid: np.ndarray) -> list[tuple[float, float]]:
    """The cylinder centres BARN's world writer (jackal-map-creation world_writer.py) places for a
    30 x 30 grid: the containment walls behind the field, then each filled cell (row r, column c) at
    (-4.425 + 0.15 r, 5.175 + 0.15 c) unless all 8 neighbours are filled."""
    centres = [(-0.075 - 0.15 * k, 0.075) for k in range(30)]
    for k in range(1, 34):
        centres += [(-0.075, 0.075 + 0.15 * k), (-4.425, 0.075 + 0.15 * k)]
    padded = np.pad(grid, 1)
    for r, c in np.argwhere(grid):
        if not padded[r : r + 3, c : c + 3].all() or r in (0, 29) or c in (0, 29):
            centres.append((-4.425 + 0.15 * r, 5.175 + 0.15 * c))
    return centres


def write_barn_world(folder: Path, index: int, grid: np.ndarray, path_cells) -> list[tuple[float, float]]:
    """World `index` in BARN's formats in `folder`: world_<i>.world (SDF, the cylinders of `grid`
    and a ground plane, each model repeated in a <state> as Gazebo saves it) and
    path_files/path_<i>.npy (int64 (row, column) cells); the cylinder centres written."""
    centres = barn_cylinders(grid)
    models = "".join(BARN_CYLINDER.format(n=n, x=x, y=y) for n, (x, y) in enumerate(centres))
    state = "".join(
        f"      <model name='unit_cylinder_{n}'><pose frame=''>{x:f} {y:f} 0 0 0 0</pose></model>\n"
        for n, (x, y) in enumerate(centres)
    )
    text = (
        "<sdf version='1.6'>\n  <world name='default'>\n"
        + BARN_GROUND
        + models
        + f"    <state world_name='default'>\n{state}    </state>\n  </world>\n</sdf>\n"
    )
    folder.mkdir(parents=True, exist_ok=True)
    (folder / f"world_{index}.world").write_text(text)
    (folder / "path_files").mkdir(exist_ok=True)
    np.save(folder / "path_files" / f"path_{index}.npy", np.asarray(path_cells, dtype=np.int64))
    return centres


def moving_crossing_run(transport: str):
    """One run of configs/moving.yaml (dt 0.5, N 10, 0.4 m/s, constant velocity, one
    seed) over `transport`."""
    text = (CONFIGS / "moving.yaml").read_text()
    text = text.replace("  dt_s: [0.2, 0.5]\n  horizon: [10, 20]\n", "  dt_s: [0.5]\n  horizon: [10]\n")
    text = text.replace("[0.2, 0.4, 0.6]", "[0.4]").replace(
        "[static, constant_velocity, oracle]", "[constant_velocity]"
    )
    text = text.replace("seeds: 2", "seeds: 1") + f"transport: {transport}\n"
    (spec,) = expand(parse_scenario(text, base_dir=CONFIGS))  # its extends: from configs/
    return spec


def moving_run_equals_inprocess(folder: Path, transport: str) -> tuple[dict, object]:
    """One lockstep moving-crossing run swept over `transport` into `folder`; asserts that its
    metrics equal the in-process run's (assert_same_metrics); its metrics and spec."""
    from seater_bench.runs.executors import local_pool
    from seater_bench.runs.sweep import run_sweep
    from seater_bench.sim.closed_loop import simulate

    spec = moving_crossing_run(transport)
    store = ResultStore(folder)
    report = run_sweep([spec], store, local_pool(1), timeout_s=120)
    assert report.failed == 0, [r.error for r in report.failures]
    over = store.load(spec.run_id).metrics
    inprocess = simulate(spec.model_copy(update={"transport": "inprocess"})).metrics
    assert inprocess["spacetime_collisions"] == 0 and inprocess["reached"]
    assert_same_metrics(over, inprocess, transport)
    return over, spec


def assert_same_metrics(over: dict, inprocess: dict, transport: str) -> None:
    """A lockstep run's metrics over a ROS transport equal the in-process run's, timing apart;
    the controller node solves step by step (the compiled RTI without its C loop)."""
    assert (inprocess["controller_impl"], over["controller_impl"]) == (
        "compiled_rti+c_loop",
        f"compiled_rti over {transport}",
    )
    for name, expected in inprocess.items():
        # command_hash hashes the commands' bits: over ROS they agree to 1e-6, not bit for bit.
        if name in TIMING_METRICS or name in ("controller_impl", "command_hash"):
            continue
        if isinstance(expected, float):
            assert over[name] == pytest.approx(expected, abs=1e-6, nan_ok=True), name
        else:
            assert over[name] == expected, name


# --- a realtime ROS 1 run for the lifecycle tests (its subprocesses import it from here too) ----

ROS_SCENARIO = (
    "name: lifecycle\ngrid: {cases: [{dt_s: 0.2, horizon: 8}]}\ntargets: [[3.0, 0.0, 0.0]]\n"
    "stop: {max_time_s: 60.0}\ntransport: ros\n"
    "ros: {mode: realtime, odom_rate_hz: 50.0, watchdog_s: 0.5}\n"
)


def lifecycle_spec(target_x: float = 3.0):
    from seater_bench.scenario.loading import parse_scenario
    from seater_bench.scenario.spec import expand

    text = ROS_SCENARIO.replace("[[3.0, 0.0, 0.0]]", f"[[{target_x}, 0.0, 0.0]]")
    return expand(parse_scenario(text, "lifecycle.yaml"))[0]


# --- a command measured in a child: its exit, output, wall time and peak memory --------------


@dataclass
class Measured:
    returncode: int
    stdout: str
    stderr: str
    elapsed_s: float
    peak_mb: float  # the child's peak resident memory (wait4's ru_maxrss)
    left_behind: bool = False  # a process of the command's session outlived it (then killed)

    def stderr_lines(self) -> list[str]:
        return [line for line in self.stderr.splitlines() if line.strip()]


def measured_command(folder: Path, *arguments: str, timeout_s: float = 60.0, **env: str) -> Measured:
    """`python -m seater_bench ARGUMENTS` in folder (importable there: a plugin beside it), in its
    own session (killed with its group past timeout_s), measured: the property tests' bounds are
    on the whole command."""
    out, err = folder / ".measured-out", folder / ".measured-err"
    started = time.monotonic()
    with out.open("w") as stdout, err.open("w") as stderr:
        process = subprocess.Popen(
            [sys.executable, "-m", "seater_bench", *arguments],
            cwd=folder,
            stdout=stdout,
            stderr=stderr,
            stdin=subprocess.DEVNULL,
            start_new_session=True,
            env={**os.environ, "PYTHONPATH": os.pathsep.join([str(folder), *sys.path]), **env},
        )
    while True:
        pid, status, usage = os.wait4(process.pid, os.WNOHANG)
        if pid:
            break
        if time.monotonic() - started > timeout_s:
            os.killpg(process.pid, signal.SIGKILL)
        time.sleep(0.02)
    elapsed = time.monotonic() - started
    process.returncode = os.waitstatus_to_exitcode(status)
    left_behind = False
    for _ in range(20):  # a child the command killed as it ended may take a moment to go
        try:
            os.killpg(process.pid, 0)
        except ProcessLookupError:
            break
        time.sleep(0.05)
    else:
        left_behind = True
        os.killpg(process.pid, signal.SIGKILL)  # nothing of the command outlives the test
    text = out.read_text(), err.read_text()
    return Measured(process.returncode, *text, elapsed, usage.ru_maxrss / 1024, left_behind)
