"""`seater-bench migrate FOLDER`: a results folder of an older format brought to the current one,
in place, by the steps of runs/store_format.py (what a sweep does too when it takes the folder).
"""

from __future__ import annotations

from pathlib import Path

from ..errors import SeaterBenchError
from .batches import FORMAT_VERSION
from .store import ResultStore
from .store_format import Migration


def migrate_folder(folder: str | Path) -> Migration:
    """Migrate one results folder (see store_format.upgrade) and say what was done.
    SeaterBenchError if it is no results folder, is of the current format already, is of a
    newer one, or cannot be written; a step interrupted leaves the folder of its old version."""
    folder = Path(folder)
    if not any((folder / name).exists() for name in ("manifest.json", "batches", "runs")):
        raise SeaterBenchError(f"{folder}: not a results folder (no manifest.json, batches/ or runs/)")
    store = ResultStore(folder)
    with store.lock():
        migration = store.migration
    if migration is None:
        raise SeaterBenchError(
            f"{folder}: already of format version {FORMAT_VERSION}, the current one: nothing to migrate"
        )
    return migration
