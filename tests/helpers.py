"""Shared test data and helpers (test modules import from here, never from each other)."""

import os
import textwrap
from pathlib import Path

import numpy as np
import pandas as pd

from seater_bench import expand, parse_scenario
from seater_bench.runs.runs_csv import load_results
from seater_bench.runs.store import ResultStore
from seater_bench.scenario.metric_registry import TIMING_METRICS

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
