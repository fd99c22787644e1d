"""The results folder of a sweep: one record and one trajectory file per run, a manifest, runs.csv.

    <folder>/runs/<run_id>.json          spec, status, error message, metrics
    <folder>/trajectories/<run_id>.npz   the closed loop's arrays (ok runs only)
    <folder>/manifest.json               config, versions, machine, start/end times, counts
    <folder>/runs.csv                    one row per run, in the scenario's expansion order

Every file is written atomically (temporary file in the same folder, then rename), so an
interrupted sweep never leaves a half-written record that a rerun would trust.
"""

from __future__ import annotations

import contextlib
import csv
import fcntl
import io
import json
import math
import os
import platform
import tempfile
import zipfile
from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO, TYPE_CHECKING

import numpy as np

from ..errors import SeaterBenchError
from ..files import SIZE_LIMITS, checked_file, read_bytes, read_text
from ..scenario.spec import RunSpec

if TYPE_CHECKING:  # pandas is imported where it is used: sweep workers never need it
    pass
from .status import RunStatus

# A finished record without these was not written by a sweep: it is not reused.
REQUIRED_METRICS = ("position_error_m", "rotation_error_rad", "reached", "steps", "passed")
# What the tables read of every run (see runs_csv.load_results).
SUMMARY_METRICS = ("fail_reasons", "wall_time_s", "sim_time_s", "solve_time_total_s", "solve_time_max_s")


@dataclass
class RunRecord:
    """What a sweep keeps of one run. Only RunStatus.OK counts as a finished, reusable result."""

    run_id: str
    status: RunStatus
    spec: dict
    metrics: dict = field(default_factory=dict)
    error: str = ""
    case_id: str = ""  # of the spec; filled in when known, else computed by row()
    # The code that computed it: {"code_hash": ..., "git_commit": ...} (provenance.py).
    computed_with: dict = field(default_factory=dict)

    def row(self) -> dict:
        spec = self.spec
        row = {
            "run_id": self.run_id,
            "case_id": self.case_id or RunSpec.model_validate(spec).case_id,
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


def _json_default(value: object) -> bool | int | float:
    if isinstance(value, (np.floating, np.integer, np.bool_)):
        return value.item()
    raise TypeError(f"not JSON serialisable: {type(value).__name__}")


def _clean(value: object) -> object:
    # JSON has no inf/nan: store them as strings that pandas and json both read back.
    if isinstance(value, float) and not math.isfinite(value):
        return str(value)
    return value


def _csv_cell(value: object) -> str:
    """One runs.csv cell as pandas writes it: missing and NaN empty, floats by repr."""
    if isinstance(value, np.generic):
        value = value.item()
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return ""
    return repr(value) if isinstance(value, float) else str(value)


def _current_umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


_UMASK = _current_umask()


def atomic_write(path: Path, write: Callable[[IO[bytes]], object]) -> None:
    """Call write(file_object) on a temporary file beside `path`, then rename it over `path`."""
    descriptor, temporary = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        os.fchmod(descriptor, 0o666 & ~_UMASK)  # as open() would: mkstemp makes it 0600
        with os.fdopen(descriptor, "wb") as handle:
            write(handle)
        os.replace(temporary, path)
    except BaseException:
        Path(temporary).unlink(missing_ok=True)
        raise


class ResultStore:
    """A results folder (created on first use); see the module docstring for its layout."""

    def __init__(self, folder: str | Path, create: bool = True):
        """create=False only reads (tables, plots, the gate, a dry run): nothing is created."""
        self.folder = Path(folder)
        self.runs_dir = self.folder / "runs"
        self.trajectories_dir = self.folder / "trajectories"
        if not create:
            return
        try:
            self.runs_dir.mkdir(parents=True, exist_ok=True)
            self.trajectories_dir.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise SeaterBenchError(f"{self.folder}: cannot create results folder: {exc.strerror}") from None
        if not os.access(self.folder, os.W_OK):
            raise SeaterBenchError(f"{self.folder}: results folder is not writable")

    @contextlib.contextmanager
    def lock(self) -> Iterator[None]:
        """Held by a sweep while it writes here: a second sweep on the same folder refuses."""
        path = self.folder / ".lock"
        with open(path, "a+") as handle:
            try:
                fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                handle.seek(0)
                holder = handle.read().strip() or "another process"
                raise SeaterBenchError(
                    f"{self.folder}: another sweep ({holder}) is writing to this results folder; "
                    "wait for it to finish or use another --out"
                ) from None
            handle.seek(0)
            handle.truncate()
            handle.write(f"pid {os.getpid()}")
            handle.flush()
            try:
                yield
            finally:
                fcntl.flock(handle, fcntl.LOCK_UN)

    # --- per run ---------------------------------------------------------------------------

    def record_path(self, run_id: str) -> Path:
        return self.runs_dir / f"{run_id}.json"

    def trajectory_path(self, run_id: str) -> Path:
        return self.trajectories_dir / f"{run_id}.npz"

    def save(self, record: RunRecord, trajectory: dict[str, np.ndarray] | None = None) -> None:
        """Write one run: the trajectory first, so a record marked ok always has its arrays."""
        if trajectory is not None:
            # Uncompressed: the arrays are mostly noise-driven floats (zlib saved about a third of
            # the bytes for about 12x the time, the most a sweep's parent spent per run). np.load
            # reads compressed files too.
            # numpy's stub would let **trajectory fill savez's `allow_pickle: bool`.
            atomic_write(
                self.trajectory_path(record.run_id),
                lambda f: np.savez(f, **trajectory),  # type: ignore[arg-type]
            )
        data = {
            "run_id": record.run_id,
            "status": record.status,
            "error": record.error,
            "spec": record.spec,
            "metrics": {k: _clean(v) for k, v in record.metrics.items()},
            "computed_with": record.computed_with,
        }
        # One line: json's C encoder (an indent would run its Python one, 3x slower per record).
        text = json.dumps(data, default=_json_default).encode()
        atomic_write(self.record_path(record.run_id), lambda f: f.write(text))

    def read(self, run_id: str) -> tuple[RunRecord | None, str]:
        """The run's record and "", or None and why there is none to trust ("" if it is missing).

        A record is trusted only if it is UTF-8 JSON of the expected shape, names this run id,
        and its spec hashes to it (a file copied or renamed from another run is not)."""
        path = self.record_path(run_id)
        if not path.exists() and not path.is_symlink():
            return None, ""
        try:
            data = json.loads(read_bytes(path, "run record").decode("utf-8"))
        except SeaterBenchError as exc:  # not a regular file, or larger than its cap
            return None, f"unreadable ({str(exc).removeprefix(f'{path}: ')})"
        except (UnicodeDecodeError, ValueError, RecursionError) as exc:
            return None, f"unreadable ({type(exc).__name__})"
        if not isinstance(data, dict):
            return None, "not a run record (expected a JSON object)"
        shape = {"run_id": str, "status": str, "spec": dict, "metrics": dict, "error": str}
        wrong = [
            key
            for key, kind in shape.items()
            if not isinstance(data.get(key, "" if key == "error" else None), kind)
        ]
        if wrong:
            return None, f"not a run record (missing or mistyped: {', '.join(wrong)})"
        if data["run_id"] != run_id:
            return None, f"belongs to run {data['run_id']}, not {run_id}"
        if data["status"] not in tuple(RunStatus):
            return None, f"unknown status {data['status']!r}"
        try:
            spec = RunSpec.model_validate(data["spec"])
        except ValueError:
            return None, "its spec is not a valid run spec"
        if spec.run_id != run_id:
            return None, f"its spec is that of run {spec.run_id}, not {run_id}"
        metrics = {k: float(v) if v in ("inf", "-inf", "nan") else v for k, v in data["metrics"].items()}
        computed_with = data.get("computed_with")
        record = RunRecord(
            run_id,
            RunStatus(data["status"]),
            data["spec"],
            metrics,
            data.get("error", ""),
            case_id=spec.case_id,
            computed_with=computed_with if isinstance(computed_with, dict) else {},
        )
        return record, ""

    def load(self, run_id: str) -> RunRecord | None:
        """The run's record if it is there and can be trusted (see read), else None."""
        return self.read(run_id)[0]

    def check_finished(self, run_id: str) -> tuple[RunRecord | None, str]:
        """The record of a run that finished ok and whose trajectory loads, and "", or None and
        why it cannot be reused ("" if it never finished: missing, or a failed run)."""
        record, problem = self.read(run_id)
        if record is None or record.status != RunStatus.OK:
            return None, problem
        missing = [m for m in REQUIRED_METRICS if m not in record.metrics]
        if missing:
            return None, f"its metrics lack {', '.join(missing)}"
        try:
            arrays = self.load_trajectory(run_id)
        except FileNotFoundError:
            return None, f"its trajectory {self.trajectory_path(run_id)} is missing"
        except DamagedTrajectory as exc:
            return None, f"its trajectory {self.trajectory_path(run_id)} is damaged ({exc.reason})"
        if "true_states" not in arrays:
            return None, f"its trajectory {self.trajectory_path(run_id)} has no true_states"
        return record, ""

    def finished(self, run_id: str) -> RunRecord | None:
        """The record of a run that finished ok and whose trajectory loads, else None."""
        return self.check_finished(run_id)[0]

    def load_trajectory(self, run_id: str) -> dict[str, np.ndarray]:
        """The run's arrays. FileNotFoundError if there is no file; DamagedTrajectory (one line)
        if it is not a regular .npz file whose arrays fit the trajectory cap, once unpacked."""
        path = self.trajectory_path(run_id)
        if not path.exists() and not path.is_symlink():
            raise FileNotFoundError(path)
        limit = SIZE_LIMITS["trajectory"]
        try:
            checked_file(path, "trajectory")
            with zipfile.ZipFile(path) as archive:
                # The sizes the members unpack to: a small archive may inflate far beyond its own size.
                unpacked = sum(member.file_size for member in archive.infolist())
            if unpacked > limit:
                raise DamagedTrajectory(path, f"its arrays unpack to {unpacked} bytes, over {limit}")
            # allow_pickle=False: a results folder from elsewhere must not run code when read.
            with np.load(path, allow_pickle=False) as data:
                return {name: data[name] for name in data.files}
        except DamagedTrajectory:
            raise
        except SeaterBenchError as exc:
            raise DamagedTrajectory(path, str(exc).removeprefix(f"{path}: ")) from None
        except (OSError, ValueError, EOFError, KeyError, AttributeError, zipfile.BadZipFile) as exc:
            raise DamagedTrajectory(path, type(exc).__name__) from None

    # --- whole folder ----------------------------------------------------------------------

    def write_table(self, run_ids: list[str], known: Mapping[str, RunRecord] | None = None) -> Path:
        """runs.csv: one row per run id that has a record, in the given order. known: records
        already in memory (a sweep's, just saved or checked), used instead of reading them back.

        Written as pandas' DataFrame(rows).to_csv(index=False) would (columns in order of first
        appearance, floats as repr, missing cells empty), without importing pandas: a sweep's
        parent would spend more on that import than on the table."""
        known = known or {}
        records = [r for r in (known.get(i) or self.load(i) for i in run_ids) if r is not None]
        rows = [r.row() for r in records]
        columns = list(dict.fromkeys(key for row in rows for key in row))
        buffer = io.StringIO()
        writer = csv.writer(buffer, lineterminator="\n")
        if columns:
            writer.writerow(columns)
        else:
            buffer.write("\n")  # what pandas writes for no rows
        writer.writerows([_csv_cell(row.get(c)) for c in columns] for row in rows)
        text = buffer.getvalue().encode()
        path = self.folder / "runs.csv"
        atomic_write(path, lambda f: f.write(text))
        return path

    def manifest(self) -> dict:
        """The sweep's manifest.json ({} if there is none). One that cannot be read, or whose
        fields the readers use have the wrong type, is SeaterBenchError: a damaged manifest is
        never replaced by defaults (the gate's tolerances and the paper table come from it)."""
        path = self.folder / "manifest.json"
        if not path.exists() and not path.is_symlink():
            return {}
        try:
            manifest = json.loads(read_text(path, "manifest"))
        except (ValueError, RecursionError) as exc:
            detail = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
            raise SeaterBenchError(
                f"{path}: not valid JSON ({detail}); expected a sweep's manifest"
            ) from None
        return checked_manifest(manifest, path)

    @property
    def paper_table(self) -> int | None:
        """The paper table the swept scenario reproduces (its `paper_table`), if any."""
        return self.manifest().get("config", {}).get("paper_table")

    def write_manifest(self, manifest: dict) -> Path:
        path = self.folder / "manifest.json"
        text = json.dumps(manifest, indent=1, default=_json_default).encode()
        atomic_write(path, lambda f: f.write(text))
        return path


class DamagedTrajectory(SeaterBenchError):
    """A trajectory file that is there but cannot be used; `reason` says why, in a few words."""

    def __init__(self, path: Path, reason: str):
        super().__init__(f"{path}: damaged trajectory ({reason})")
        self.reason = reason


# Fields of a manifest that its readers use, with the type each must have when present.
MANIFEST_FIELDS: dict[str, type | tuple[type, ...]] = {
    "config": dict,
    "machine": dict,
    "runs": dict,
    "interrupted": bool,
    "config_path": str,
    "scenario": str,
}
CONFIG_FIELDS: dict[str, type | tuple[type, ...]] = {
    "regression": dict,
    "controller": dict,
    "paper_table": (int, type(None)),
    "description": str,
}


def checked_manifest(manifest: object, path: Path) -> dict:
    """`manifest` if it is a JSON object whose known fields have the types readers expect."""
    if not isinstance(manifest, dict):
        raise SeaterBenchError(
            f"{path}: a JSON {type(manifest).__name__}; expected a sweep's manifest (an object)"
        )
    config = manifest.get("config", {})
    for where, fields, values in (("", MANIFEST_FIELDS, manifest), ("config.", CONFIG_FIELDS, config)):
        if not isinstance(values, dict):
            continue  # reported as config's own type, above
        for key, kind in fields.items():
            value = values.get(key)
            # A JSON true is a Python int too: only a bool field may hold one.
            wrong = not isinstance(value, kind) or (isinstance(value, bool) and kind is not bool)
            if key in values and wrong:
                expected = kind.__name__ if isinstance(kind, type) else kind[0].__name__
                raise SeaterBenchError(
                    f"{path}: {where}{key} is a JSON {type(value).__name__}; expected {_json_type(expected)}"
                )
    runs = manifest.get("runs", {})
    total = runs.get("total")
    if total is not None and (not isinstance(total, int) or isinstance(total, bool) or total < 0):
        raise SeaterBenchError(f"{path}: runs.total is {total!r}; expected a whole number >= 0")
    return manifest


def _json_type(python_name: str) -> str:
    return {"dict": "an object", "str": "a string", "bool": "true or false", "int": "a whole number"}.get(
        python_name, python_name
    )


def machine_info() -> dict:
    return {
        "python": platform.python_version(),
        "platform": platform.platform(),
        "processor": platform.processor() or platform.machine(),
        "cpu_count": os.cpu_count(),
    }
