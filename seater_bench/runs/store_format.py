"""The results store's format versions, and the migration from each version to the next.

    version 1  one record and one trajectory file per run: runs/<run_id>.json,
               trajectories/<run_id>.npz, runs.csv, manifest.json (read by runs/legacy.py)
    version 2  batches/<number>-<crc32>.parquet, runs.parquet, runs.csv, manifest.json, and
               no stamp of the version anywhere
    version 3  version 2 with `format_version` in manifest.json and in each batch's Parquet
               key-value metadata (batches.FORMAT_KEY); the current one (batches.FORMAT_VERSION)

A folder's version is its manifest's `format_version`. Versions 1 and 2 wrote none: a folder
without one is of version 1 if it holds runs/, else of version 2. A batch's version is its own
stamp, 2 if it has none. A version newer than this code's, of the folder or of one batch, is
refused in one line (SeaterBenchError): what it changed cannot be known here.

MIGRATIONS holds one function per step, from version n to n + 1. upgrade() applies them in order
when a writer takes the folder's lock (ResultStore.lock: a sweep, `seater-bench migrate`); each
step leaves the folder of its old version until its last write, so an interrupted one is started
again. Readers read every version in place and change nothing (docs/results-store.md).
"""

from __future__ import annotations

import csv
import json
import shutil
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

from ..errors import SeaterBenchError
from . import batches
from .batches import FORMAT_KEY, FORMAT_VERSION
from .legacy import LegacyFolder
from .record import DamagedTrajectory, RunRecord
from .status import RunStatus

if TYPE_CHECKING:
    from .store import ResultStore

FIRST_STAMPED = 3  # versions 1 and 2 wrote no stamp
UNSTAMPED_BATCH = 2  # a batch without a stamp
MIGRATION_BATCH = 256  # runs per batch when version 1's files are moved into batches


def manifest_version(manifest: dict, folder: Path) -> int | None:
    """The manifest's `format_version` (None if it has none). SeaterBenchError if it is not a
    version any seater-bench stamped, or one newer than this code reads."""
    if FORMAT_KEY not in manifest:
        return None
    value = manifest[FORMAT_KEY]
    if not isinstance(value, int) or isinstance(value, bool) or value < FIRST_STAMPED:
        raise SeaterBenchError(
            f"{folder / 'manifest.json'}: {FORMAT_KEY} is {_shown(value)}; expected a whole number "
            f"from {FIRST_STAMPED} to {FORMAT_VERSION}"
        )
    return _readable(value, folder, "a results folder")


def folder_version(folder: Path, manifest: dict) -> int:
    """The format version of the results folder whose manifest is `manifest` ({} if none)."""
    stamped = manifest_version(manifest, folder)
    if stamped is not None:
        return stamped
    return 1 if (folder / "runs").is_dir() else 2


def batch_version(key_values: dict[bytes, bytes] | None, path: Path) -> int:
    """The format version of the batch at `path` from its Parquet key-value metadata. ValueError
    (a damaged batch) for a stamp that is no version a batch has had; SeaterBenchError for one
    newer than this code reads."""
    stamp = (key_values or {}).get(FORMAT_KEY.encode())
    if stamp is None:
        return UNSTAMPED_BATCH
    if not stamp.isdigit() or len(stamp) > 30 or int(stamp) < FIRST_STAMPED:
        raise ValueError(f"its {FORMAT_KEY} is {_shown(stamp.decode('utf-8', 'replace'))}")
    return _readable(int(stamp), path, "a batch")


def _readable(version: int, where: Path, what: str) -> int:
    if version > FORMAT_VERSION:
        raise SeaterBenchError(
            f"{where}: {what} of format version {_shown(version)}, written by a newer seater-bench; "
            f"this one reads versions up to {FORMAT_VERSION}: upgrade seater-bench to use it"
        )
    return version


def _shown(value: object) -> str:
    text = json.dumps(value)
    return text if len(text) <= 40 else f"{text[:37]}..."


@dataclass
class Migration:
    """What upgrade() did to one folder."""

    folder: Path
    version: int  # the folder's version before
    runs: int = 0  # runs written into batches (version 1's records, or batches stamped)
    batches: int = 0
    skipped: list[str] = field(default_factory=list)  # one line per run or batch left out


def upgrade(store: ResultStore) -> Migration | None:
    """Bring the store's folder to FORMAT_VERSION, one step of MIGRATIONS after another (the
    caller holds its lock); None if it is of that version already."""
    version = store.format_version()
    if version == FORMAT_VERSION:
        return None
    migration = Migration(store.folder, version)
    try:
        for step in range(version, FORMAT_VERSION):
            MIGRATIONS[step](store, migration)
    except OSError as exc:
        raise SeaterBenchError(
            f"{store.folder}: cannot migrate it from format version {version} to {FORMAT_VERSION}: "
            f"{exc.strerror}"
        ) from None
    return migration


def _files_per_run_into_batches(store: ResultStore, migration: Migration) -> None:
    """1 -> 2: every record the old checks trust (LegacyFolder.read) into batches of
    MIGRATION_BATCH runs, with its trajectory; runs.parquet and runs.csv written in the order of
    the old runs.csv; only then runs/ and trajectories/ removed. A record that cannot be trusted,
    or a finished run whose trajectory is missing or damaged, is left out (one line each): a
    sweep computes it again."""
    legacy = LegacyFolder(store.folder)
    run_ids = legacy.run_ids()
    store.batches_dir.mkdir(exist_ok=True)
    number = store.next_batch_number()
    pending: tuple[list[RunRecord], list[dict | None]] = ([], [])
    for done, run_id in enumerate(run_ids, start=1):
        moved = _legacy_run(legacy, run_id, migration)
        if moved is not None:
            pending[0].append(moved[0])
            pending[1].append(moved[1])
        if len(pending[0]) == MIGRATION_BATCH or (done == len(run_ids) and pending[0]):
            store.commit(number, *pending)
            number += 1
            migration.batches += 1
            migration.runs += len(pending[0])
            pending = ([], [])
    store.write_table(_table_order(store.folder, run_ids))
    shutil.rmtree(legacy.runs_dir)
    shutil.rmtree(legacy.trajectories_dir, ignore_errors=True)


def _legacy_run(
    legacy: LegacyFolder, run_id: str, migration: Migration
) -> tuple[RunRecord, dict | None] | None:
    record, problem = legacy.read(run_id)
    if record is None:
        migration.skipped.append(f"{legacy.record_path(run_id)}: {problem or 'unreadable'}; left out")
        return None
    if record.status != RunStatus.OK:
        return record, None
    try:
        return record, legacy.load_trajectory(run_id)
    except FileNotFoundError:
        problem = "missing"
    except DamagedTrajectory as exc:
        problem = f"damaged ({exc.reason})"
    migration.skipped.append(f"{legacy.trajectory_path(run_id)}: {problem}; run {run_id} left out")
    return None


def _table_order(folder: Path, run_ids: list[str]) -> list[str]:
    """The runs of the old runs.csv in its order (the sweep's expansion order), else all."""
    path = folder / "runs.csv"
    if not path.is_file():
        return run_ids
    known = set(run_ids)
    try:
        with open(path, newline="", encoding="utf-8", errors="replace") as handle:
            ordered = [row["run_id"] for row in csv.DictReader(handle) if row.get("run_id") in known]
    except (csv.Error, OSError):
        return run_ids  # a damaged runs.csv: the order is all it gave
    return ordered or run_ids


def _stamp_batches_and_manifest(store: ResultStore, migration: Migration) -> None:
    """2 -> 3: the batches that fail their check moved to damaged/ (as a sweep does); every other
    batch without a stamp written again with it (the same table and encoding, under its new
    CRC-32, the old file removed once the new one is in place); then the manifest stamped (one
    holding only the stamp where the folder had none). Stamped batches are left as they are."""
    import pyarrow as pa

    migration.skipped.extend(store.quarantine_damaged())
    for number, path in store.batch_files().items():
        try:
            opened = store.open_batch(number)
            if batch_version(opened.metadata.metadata, path) != UNSTAMPED_BATCH:
                continue
            data = batches.encode_table(opened.read(), version=3)
        except (SeaterBenchError, ValueError, OSError, pa.ArrowException) as exc:
            reason = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
            migration.skipped.append(f"{path}: cannot be read whole ({reason}); left unstamped")
            continue
        if store.commit_bytes(number, data) != path:
            path.unlink(missing_ok=True)
        migration.batches += 1
        migration.runs += opened.metadata.num_rows
    store.write_manifest(store.manifest(), version=3)


# From version n to n + 1, for every n below FORMAT_VERSION.
MIGRATIONS: dict[int, Callable[[ResultStore, Migration], None]] = {
    1: _files_per_run_into_batches,
    2: _stamp_batches_and_manifest,
}
