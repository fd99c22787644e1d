"""The results folder of a sweep: one record and one trajectory file per run, a manifest, runs.csv.

    <folder>/runs/<run_id>.json          spec, status, error message, metrics
    <folder>/trajectories/<run_id>.npz   the closed loop's arrays (ok runs only)
    <folder>/manifest.json               config, versions, machine, start/end times, counts
    <folder>/runs.csv                    one row per run, in the scenario's expansion order

Every file is written atomically (temporary file in the same folder, then rename), so an
interrupted sweep never leaves a half-written record that a rerun would trust.
"""

from __future__ import annotations

import json
import math
import os
import platform
import tempfile
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd

from .errors import SeaterBenchError
from .spec import RunSpec

OK, ERROR, CRASHED, TIMEOUT = "ok", "error", "crashed", "timeout"


@dataclass
class RunRecord:
    """What a sweep keeps of one run. Only status 'ok' counts as a finished, reusable result."""

    run_id: str
    status: str
    spec: dict
    metrics: dict = field(default_factory=dict)
    error: str = ""

    def row(self) -> dict:
        spec = self.spec
        row = {
            "run_id": self.run_id,
            "case_id": RunSpec.model_validate(spec).case_id,
            "scenario": spec["scenario"],
            "dt_s": spec["dt_s"],
            "horizon": spec["horizon"],
            "target_index": spec["target_index"],
            "target_x": spec["target"][0],
            "target_y": spec["target"][1],
            "target_theta": spec["target"][2],
            "seed": spec["seed"],
            "status": self.status,
            "error": self.error,
        }
        return {**row, **self.metrics}


def _json_default(value):
    if isinstance(value, (np.floating, np.integer, np.bool_)):
        return value.item()
    raise TypeError(f"not JSON serialisable: {type(value).__name__}")


def _clean(value):
    # JSON has no inf/nan: store them as strings that pandas and json both read back.
    if isinstance(value, float) and not math.isfinite(value):
        return str(value)
    return value


def atomic_write(path: Path, write) -> None:
    """Call write(file_object) on a temporary file beside `path`, then rename it over `path`."""
    descriptor, temporary = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(descriptor, "wb") as handle:
            write(handle)
        os.replace(temporary, path)
    except BaseException:
        Path(temporary).unlink(missing_ok=True)
        raise


class ResultStore:
    """A results folder (created on first use); see the module docstring for its layout."""

    def __init__(self, folder: str | Path):
        self.folder = Path(folder)
        self.runs_dir = self.folder / "runs"
        self.trajectories_dir = self.folder / "trajectories"
        try:
            self.runs_dir.mkdir(parents=True, exist_ok=True)
            self.trajectories_dir.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise SeaterBenchError(f"{self.folder}: cannot create results folder: {exc.strerror}") from None
        if not os.access(self.folder, os.W_OK):
            raise SeaterBenchError(f"{self.folder}: results folder is not writable")

    # --- per run ---------------------------------------------------------------------------

    def record_path(self, run_id: str) -> Path:
        return self.runs_dir / f"{run_id}.json"

    def trajectory_path(self, run_id: str) -> Path:
        return self.trajectories_dir / f"{run_id}.npz"

    def save(self, record: RunRecord, trajectory: dict[str, np.ndarray] | None = None) -> None:
        """Write one run: the trajectory first, so a record marked ok always has its arrays."""
        if trajectory is not None:
            atomic_write(self.trajectory_path(record.run_id), lambda f: np.savez_compressed(f, **trajectory))
        data = {
            "run_id": record.run_id,
            "status": record.status,
            "error": record.error,
            "spec": record.spec,
            "metrics": {k: _clean(v) for k, v in record.metrics.items()},
        }
        text = json.dumps(data, indent=1, default=_json_default).encode()
        atomic_write(self.record_path(record.run_id), lambda f: f.write(text))

    def load(self, run_id: str) -> RunRecord | None:
        path = self.record_path(run_id)
        try:
            data = json.loads(path.read_text())
        except FileNotFoundError:
            return None
        except (OSError, json.JSONDecodeError):
            return None  # unreadable: treated as missing, so the run is done again
        metrics = {k: float(v) if v in ("inf", "-inf", "nan") else v for k, v in data["metrics"].items()}
        return RunRecord(data["run_id"], data["status"], data["spec"], metrics, data.get("error", ""))

    def finished(self, run_id: str) -> RunRecord | None:
        """The record of a run that finished ok and whose trajectory is on disk, else None."""
        record = self.load(run_id)
        if record is None or record.status != OK or not self.trajectory_path(run_id).exists():
            return None
        return record

    def load_trajectory(self, run_id: str) -> dict[str, np.ndarray]:
        with np.load(self.trajectory_path(run_id)) as data:
            return {name: data[name] for name in data.files}

    # --- whole folder ----------------------------------------------------------------------

    def write_table(self, run_ids: list[str]) -> Path:
        """runs.csv: one row per run id that has a record, in the given order."""
        records = [r for r in (self.load(run_id) for run_id in run_ids) if r is not None]
        frame = pd.DataFrame([r.row() for r in records])
        path = self.folder / "runs.csv"
        atomic_write(path, lambda f: frame.to_csv(f, index=False))
        return path

    def write_manifest(self, manifest: dict) -> Path:
        path = self.folder / "manifest.json"
        text = json.dumps(manifest, indent=1, default=_json_default).encode()
        atomic_write(path, lambda f: f.write(text))
        return path


def machine_info() -> dict:
    return {
        "python": platform.python_version(),
        "platform": platform.platform(),
        "processor": platform.processor() or platform.machine(),
        "cpu_count": os.cpu_count(),
    }


def load_results(folder: str | Path) -> pd.DataFrame:
    """The runs.csv of a finished (or interrupted) sweep as a DataFrame."""
    path = Path(folder) / "runs.csv"
    if not path.exists():
        raise SeaterBenchError(f"{path}: no results here (expected the runs.csv of a sweep)")
    frame = pd.read_csv(path)
    for text_column in ("error", "fail_reasons"):
        if text_column in frame:
            frame[text_column] = frame[text_column].astype(object).fillna("").astype(str)
    return frame
