"""The results store's format versions: which one a folder or a batch is of.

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
"""

from __future__ import annotations

import json
from pathlib import Path

from ..errors import SeaterBenchError
from .batches import FORMAT_KEY, FORMAT_VERSION

FIRST_STAMPED = 3  # versions 1 and 2 wrote no stamp
UNSTAMPED_BATCH = 2  # a batch without a stamp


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
