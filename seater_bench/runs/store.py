"""The results folder of a sweep: runs in committed batches, the sweep's table, a manifest.

    <folder>/batches/<number>-<crc32>.parquet  one committed batch of runs: records and
                                               trajectories (runs/batches.py)
    <folder>/runs.parquet                      the sweep's table: the latest record of each of its
                                               runs (no trajectories), `order` = expansion order
    <folder>/runs.csv                          the same table as CSV, in expansion order (export)
    <folder>/manifest.json                     config, versions, machine, times, counts

A batch is written to a temporary file and renamed into place: it is there whole or not at all,
and a crash loses at most the batches in flight. Its name carries the CRC-32 of its bytes, which
every reader checks first; a batch that fails the check is skipped (and moved to damaged/ by the
next sweep, which computes its runs again). Where batches hold the same run, the highest
number wins. "Is run X done?" is answered by the index (RunIndex): the run ids, statuses and
required metrics of every batch, read once per sweep. docs/results-store.md has the layout.

The manifest and every batch carry the format version they were written in; a writer brings an
older folder to the current version when it takes the lock, and a newer one is refused
(runs/store_format.py).
"""

from __future__ import annotations

import contextlib
import fcntl
import json
import os
import zlib
from collections.abc import Iterable, Iterator
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from ..errors import SeaterBenchError
from ..files import atomic_write, checked_file, read_text
from . import batches, store_format
from .index import BATCH_NAME, RUN_ID_BYTES, RunIndex, empty_index, read_saved_parts, write_saved_parts
from .manifest import checked_manifest
from .record import REQUIRED_METRICS, DamagedTrajectory, RunRecord
from .status import RunStatus

if TYPE_CHECKING:
    from ..scenario.named_axes import AxisLabels

# A cache in the results folder, written by sweeps: the index as last read, each batch's part with
# the batch's size and mtime then (its CRC was checked when the part was read).
SAVED_INDEX = ".index.parquet"


class ResultStore:
    """A results folder (created on first use); see the module docstring for its layout."""

    def __init__(self, folder: str | Path, create: bool = True):
        """create=False only reads (tables, plots, the gate, a dry run): nothing is created."""
        self.folder = Path(folder)
        self.batches_dir = self.folder / "batches"
        self._index: RunIndex | None = None
        self._cached_batch: tuple[int, Any] | None = None  # the last batch read (plots read runs in runs)
        # Each batch's part of the index, by file name, with the (size, mtime) it was read at.
        self._parts: dict[str, tuple[tuple[int, int], Any]] = {}
        self._unsaved = False  # parts noted (note_batch) but not yet in .index.parquet
        self.writable = create
        # What taking the lock last did to bring the folder to the current format (None: nothing).
        self.migration: store_format.Migration | None = None
        if not create:
            return
        self.format_version()  # a folder of a newer format is refused before anything is created
        try:
            self.batches_dir.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise SeaterBenchError(f"{self.folder}: cannot create results folder: {exc.strerror}") from None
        if not os.access(self.folder, os.W_OK):
            raise SeaterBenchError(f"{self.folder}: results folder is not writable")

    @contextlib.contextmanager
    def lock(self) -> Iterator[None]:
        """Held by a sweep while it writes here: a second sweep on the same folder refuses. Once
        it is held, a folder of an older format is brought to the current one (self.migration
        says what was done)."""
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
                self.migration = store_format.upgrade(self)
                yield
            finally:
                fcntl.flock(handle, fcntl.LOCK_UN)

    # --- batches ---------------------------------------------------------------------------

    def batch_files(self) -> dict[int, Path]:
        """Every committed batch by number (files of other names are not batches: ignored)."""
        if not self.batches_dir.is_dir():
            return {}
        found = {}
        for path in self.batches_dir.iterdir():
            match = BATCH_NAME.match(path.name)
            if match:
                found[int(match.group(1))] = path
        return dict(sorted(found.items()))

    def next_batch_number(self) -> int:
        files = self.batch_files()
        damaged = self.folder / "damaged"
        numbers = [int(p.name[:8]) for p in damaged.glob("*.parquet")] if damaged.is_dir() else []
        return max([*files, *numbers], default=-1) + 1

    def commit_bytes(self, number: int, data: bytes) -> Path:
        """Write one encoded batch (batches.encode) as batch `number`, atomically."""
        path = self.batches_dir / f"{number:08d}-{batches.crc32(data):08x}.parquet"
        atomic_write(path, lambda f: f.write(data))
        self._index, self._cached_batch = None, None
        return path

    def commit(self, number: int, records: list[RunRecord], trajectories: list[dict | None]) -> Path:
        """Encode and commit one batch: records[i] with trajectories[i] (None: a failed run)."""
        for record, trajectory in zip(records, trajectories, strict=True):
            record.trajectory_kept = trajectory is not None
        path = self.commit_bytes(number, batches.encode(records, trajectories))
        self.note_batch(path.name, records)
        return path

    def note_batch(self, name: str, records: list[RunRecord]) -> None:
        """Take batch `name`'s part of the index from its records, as this sweep (or its worker)
        just committed them, instead of reading the file back; the saved index then holds it as
        checked. Nothing if the file is not there (it is then read as any other)."""
        match = BATCH_NAME.match(name)
        try:
            info = os.stat(self.batches_dir / name)
        except OSError:
            return
        if match is None:
            return
        finished = [
            r.status == RunStatus.OK and all(r.metrics.get(m) is not None for m in REQUIRED_METRICS)
            for r in records
        ]
        part = (
            np.array([r.run_id for r in records], dtype=f"S{RUN_ID_BYTES}"),
            np.full(len(records), int(match.group(1))),
            np.arange(len(records)),
            np.array(finished, dtype=bool),
            np.array([r.computed_with.get("code_hash") for r in records], dtype=object),
            np.array([r.trajectory_kept for r in records], dtype=bool),
            np.array([r.metrics.get("passed") is True for r in records], dtype=bool),
        )
        self._parts[name] = ((info.st_size, info.st_mtime_ns), part)
        self._index, self._unsaved = None, True

    @staticmethod
    def _check_crc(path: Path) -> str:
        """ "" if the batch's bytes match the CRC-32 in its name, else why not (read in chunks:
        memory stays small whatever the file's size)."""
        expected = BATCH_NAME.match(path.name)
        assert expected is not None
        try:
            checked_file(path, "batch")
            crc = 0
            with open(path, "rb") as handle:
                # A Parquet file starts and ends with its marker: a file without one (a huge
                # sparse file, text) is told at once, not after reading all of it.
                head = handle.read(4)
                handle.seek(max(0, os.fstat(handle.fileno()).st_size - 4))
                if head != b"PAR1" or handle.read(4) != b"PAR1":
                    return "not a Parquet file (no PAR1 marker at its start and end)"
                handle.seek(0)
                while chunk := handle.read(1 << 22):
                    crc = zlib.crc32(chunk, crc)
        except SeaterBenchError as exc:
            return str(exc).removeprefix(f"{path}: ")
        except OSError as exc:
            return exc.strerror or type(exc).__name__
        if f"{crc & 0xFFFFFFFF:08x}" != expected.group(2):
            return f"its CRC-32 is not {expected.group(2)} (truncated or changed after it was written)"
        return ""

    def open_batch(self, number: int) -> Any:
        """The ParquetFile of batch `number`, reading only the pages asked for (each checked
        against its page checksum); the whole file's CRC was checked when the index was read,
        which leaves out batches that fail it. SeaterBenchError if it is gone or unreadable."""
        import pyarrow as pa
        import pyarrow.parquet as pq

        if self._cached_batch is not None and self._cached_batch[0] == number:
            return self._cached_batch[1]
        path = self.batch_files().get(number)
        if path is None:
            raise SeaterBenchError(f"{self.batches_dir}: batch {number} is gone (a sweep replaced it)")
        try:
            opened = pq.ParquetFile(path, page_checksum_verification=True)
        except (OSError, pa.ArrowException) as exc:
            raise SeaterBenchError(f"{path}: damaged batch ({str(exc).splitlines()[0]})") from None
        self._cached_batch = (number, opened)
        return opened

    def index(self, refresh: bool = False) -> RunIndex:
        """The index of every committed batch (cached; refresh=True reads the batches again)."""
        if self._index is None or refresh:
            self._index = self._read_index()
        return self._index

    def _read_index(self) -> RunIndex:
        """The index from every batch's own part (_batch_part). A batch is read once: its part is
        kept here, and by a sweep in .index.parquet with the batch's size and mtime, so a
        later sweep reads only the batches that are new or changed since."""
        self.format_version()  # a folder of a newer format is refused
        if not self._parts:
            self._parts = read_saved_parts(self.folder / SAVED_INDEX)
        parts, damaged, changed = {}, [], False
        for number, path in self.batch_files().items():
            try:
                info = os.stat(path)
            except OSError:
                continue  # replaced or moved since it was listed
            stamp = (info.st_size, info.st_mtime_ns)
            cached = self._parts.get(path.name)
            if cached is None or cached[0] != stamp:
                self._parts[path.name] = cached = (stamp, self._batch_part(number, path))
                changed = True
            if isinstance(cached[1], str):
                damaged.append(cached[1])
            else:
                parts[path.name] = cached[1]
        if changed or self._unsaved or len(parts) != len(self._parts):
            self._parts = {name: self._parts[name] for name in parts}
            if self.writable:  # readers change nothing in a results folder
                write_saved_parts(self.folder / SAVED_INDEX, self._parts)
            self._unsaved = False
        if not parts:
            return empty_index(damaged)
        all_ids = np.concatenate([part[0] for part in parts.values()])
        # Stable sort by id keeps batch order within an id: the last of each run is its latest.
        order = np.argsort(all_ids, kind="stable")
        sorted_ids = all_ids[order]
        last = np.append(sorted_ids[1:] != sorted_ids[:-1], True)
        keep = order[last]
        numbers, rows, finished, hashes, stored, passed = (
            np.concatenate([part[column] for part in parts.values()])[keep] for column in range(1, 7)
        )
        return RunIndex(sorted_ids[last], numbers, rows, finished, hashes, stored, passed, damaged)

    def _batch_part(self, number: int, path: Path) -> tuple | str:
        """One batch's part of the index (run ids, batch number, row, finished, code hash,
        trajectory stored, passed), or the one line saying why it is left out: its whole file's
        CRC-32 is checked, then the columns read, against their page checksums."""
        import pyarrow as pa
        import pyarrow.parquet as pq

        problem = self._check_crc(path)
        try:
            if problem:
                raise ValueError(problem)
            opened = pq.ParquetFile(path, page_checksum_verification=True)
            store_format.batch_version(opened.metadata.metadata, path)  # a newer one is refused
            present = set(opened.schema_arrow.names)
            wanted = ["run_id", "status", "code_hash", "trajectory", *REQUIRED_METRICS]
            table = opened.read(columns=[c for c in wanted if c in present])
            run_ids = table.column("run_id").to_numpy(zero_copy_only=False).astype(f"S{RUN_ID_BYTES}")
            ok = np.asarray(table.column("status").to_numpy(zero_copy_only=False) == RunStatus.OK.value)
            for metric in REQUIRED_METRICS:
                ok &= np.asarray(table.column(metric).is_valid()) if metric in present else False
            code = table.column("code_hash") if "code_hash" in present else pa.nulls(len(table))
            stored = np.asarray(table.column("trajectory").is_valid()) if "trajectory" in present else None
            passed = table.column("passed").to_pylist() if "passed" in present else []
        except (ValueError, OSError, pa.ArrowException, KeyError) as exc:
            reason = problem or str(exc).splitlines()[0] or type(exc).__name__
            return f"{path}: damaged batch ({reason}); its runs are computed again"
        count = len(run_ids)
        hashes = np.asarray(code.to_numpy(zero_copy_only=False), dtype=object)
        kept = np.zeros(count, dtype=bool) if stored is None else stored
        passing = np.array([v is True for v in passed], dtype=bool) if passed else np.zeros(count, bool)
        return run_ids, np.full(count, number), np.arange(count), ok, hashes, kept, passing

    def quarantine_damaged(self) -> list[str]:
        """Move batches that fail their check to <folder>/damaged/ (a sweep does, holding the
        lock), so they are read no more; return one line per batch moved."""
        index = self.index(refresh=True)
        moved = []
        for line in index.damaged:
            path = Path(line.split(": damaged batch", 1)[0])
            target = self.folder / "damaged" / path.name
            target.parent.mkdir(exist_ok=True)
            with contextlib.suppress(FileNotFoundError):
                os.replace(path, target)
                moved.append(f"{line} (moved to {target})")
        return moved

    # --- per run ---------------------------------------------------------------------------

    def _row(self, run_id: str, columns: list[str] | None = None) -> dict | None:
        located = self.index().locate(run_id)
        if located is None:
            return None
        number, row, _ = located
        opened = self.open_batch(number)
        group, offset = divmod(row, batches.ROW_GROUP)
        present = opened.schema_arrow.names
        table = opened.read_row_group(
            group, columns=[c for c in columns if c in present] if columns else None
        )
        return table.slice(offset, 1).to_pylist()[0]

    def read(self, run_id: str) -> tuple[RunRecord | None, str]:
        """The run's latest record and "", or None and why there is none to trust ("" if the
        store has no record of it). See checked_record for what is trusted."""
        try:
            row = self._row(run_id, ["run_id", "status", "error", *batches.RECORD_JSON])
        except SeaterBenchError as exc:
            return None, str(exc)
        return (None, "") if row is None else batches.trusted_record(row, run_id)

    def batch_records(self, number: int) -> list[RunRecord]:
        """The trusted records of one batch (SeaterBenchError if the batch is damaged)."""
        table = self.open_batch(number).read(columns=["run_id", "status", "error", *batches.RECORD_JSON])
        trusted = (batches.trusted_record(row, str(row["run_id"]))[0] for row in table.to_pylist())
        return [record for record in trusted if record is not None]

    def load(self, run_id: str) -> RunRecord | None:
        """The run's record if it is there and can be trusted (see read), else None."""
        return self.read(run_id)[0]

    def check_finished(self, run_id: str) -> tuple[RunRecord | None, str]:
        """The record of a run that finished ok, and "", or None and why it cannot be reused
        ("" if it never finished: missing, or a failed run)."""
        record, problem = self.read(run_id)
        if record is None or record.status != RunStatus.OK:
            return None, problem
        missing = [m for m in REQUIRED_METRICS if m not in record.metrics]
        if missing:
            return None, f"its metrics lack {', '.join(missing)}"
        return record, ""

    def finished(self, run_id: str) -> RunRecord | None:
        """The record of a run that finished ok, else None."""
        return self.check_finished(run_id)[0]

    def _rows(self, run_ids: Iterable[str], columns: list[str] | None = None) -> Iterator[tuple[str, dict]]:
        """Each of `run_ids` that finished, with its batch row's values (only `columns`, if
        given), batch by batch: each batch opened once, only the row groups of the runs asked for
        read. Runs in a batch that cannot be read are left out."""
        import pyarrow as pa

        index, wanted = self.index(), dict[int, list[tuple[str, int]]]()
        for run_id in run_ids:
            located = index.locate(run_id)
            if located is not None and located[2]:
                wanted.setdefault(located[0], []).append((run_id, located[1]))
        for number, runs in sorted(wanted.items()):
            try:
                opened = self.open_batch(number)
                groups = sorted({row // batches.ROW_GROUP for _, row in runs})
                present = opened.schema_arrow.names
                table = opened.read_row_groups(
                    groups, columns=[c for c in columns if c in present] if columns else None
                )
            except (SeaterBenchError, OSError, pa.ArrowException):
                continue
            first_row = {
                group: sum(opened.metadata.row_group(g).num_rows for g in groups[:at])
                for at, group in enumerate(groups)
            }
            for run_id, row in runs:
                group, offset = divmod(row, batches.ROW_GROUP)
                yield run_id, batches.row_values(table.slice(first_row[group] + offset, 1))

    def load_runs(self, run_ids: Iterable[str]) -> dict[str, tuple[RunRecord, dict[str, np.ndarray]]]:
        """The record and arrays of each of `run_ids` that finished ok and can be read (see
        _rows). Runs that are missing, failed or damaged are left out (check_finished says why)."""
        loaded = {}
        for run_id, values in self._rows(run_ids):
            record, _ = batches.trusted_record(values, run_id)
            if record is None or values.get("trajectory") is None:
                continue
            try:
                loaded[run_id] = (record, batches.decode_trajectory(values))
            except (ValueError, TypeError, KeyError):
                continue
        return loaded

    def load_arrays(self, run_ids: Iterable[str], names: list[str]) -> dict[str, dict[str, np.ndarray]]:
        """The arrays `names` of each of `run_ids` that finished ok with a stored trajectory,
        read alone: no record, no other array (the row's run id and status are checked). For a
        plot of one array of many runs: 1,020 runs' solve times in 0.3 s, not the 2.6 s of
        load_runs (results/scale.md)."""
        columns = ["run_id", "status", "trajectory", *(batches.TRAJECTORY_PREFIX + n for n in names)]
        loaded = {}
        for run_id, values in self._rows(run_ids, columns):
            stored = values.get("trajectory")  # (None: the run's store policy kept none)
            if values.get("run_id") != run_id or values.get("status") != RunStatus.OK or not stored:
                continue
            try:
                loaded[run_id] = batches.decode_trajectory(values, names)
            except KeyError:  # an array stored as the same as one not read: the whole row, then
                with contextlib.suppress(FileNotFoundError, DamagedTrajectory, KeyError):
                    arrays = self.load_trajectory(run_id)
                    loaded[run_id] = {name: arrays[name] for name in names}
            except (ValueError, TypeError):
                continue
        return loaded

    def load_trajectory(self, run_id: str) -> dict[str, np.ndarray]:
        """The run's arrays. FileNotFoundError if the store has none for it; DamagedTrajectory
        (one line) if its batch cannot be read."""
        try:
            located = self.index().locate(run_id)
            if located is None:
                raise FileNotFoundError(run_id)
            opened = self.open_batch(located[0])
            names = [
                c
                for c in opened.schema_arrow.names
                if c == "trajectory" or c.startswith(batches.TRAJECTORY_PREFIX)
            ]
            row = self._row(run_id, names)
        except SeaterBenchError as exc:
            raise DamagedTrajectory(self.batches_dir, str(exc)) from None
        if row is None or row.get("trajectory") is None:
            raise FileNotFoundError(run_id)
        try:
            return batches.decode_trajectory(row)
        except (ValueError, TypeError, KeyError) as exc:
            raise DamagedTrajectory(self.batches_dir, f"run {run_id}: {type(exc).__name__}") from None

    def trajectory_path(self, run_id: str) -> Path:
        """The batch file that holds the run (for messages), or the batches folder."""
        located = self.index().locate(run_id)
        path = self.batch_files().get(located[0]) if located else None
        return path or self.batches_dir

    # --- the sweep's table -----------------------------------------------------------------

    def write_table(self, run_ids: Iterable[str], labels: AxisLabels | None = None) -> Path:
        """runs.parquet and runs.csv of `run_ids` (the sweep's runs, in expansion order), with
        the named axes' columns of `labels`: see table_export.write_tables."""
        from .table_export import write_tables

        return write_tables(self, run_ids, labels)

    # --- manifest --------------------------------------------------------------------------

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
        checked = checked_manifest(manifest, path)
        store_format.manifest_version(checked, self.folder)
        return checked

    def format_version(self) -> int:
        """The folder's format version (runs/store_format.py). SeaterBenchError if this code does
        not read it: a newer one, or a manifest that cannot be read (its version is not known)."""
        return store_format.folder_version(self.folder, self.manifest())

    @property
    def paper_table(self) -> int | None:
        """The paper table the swept scenario reproduces (its `paper_table`), if any."""
        return self.manifest().get("config", {}).get("paper_table")

    def write_manifest(self, manifest: dict, version: int = batches.FORMAT_VERSION) -> Path:
        """manifest.json: `manifest`, stamped with format `version` (the current one, but where a
        migration writes that of its step)."""
        path = self.folder / "manifest.json"
        key = batches.FORMAT_KEY
        stamped = {key: version, **{k: v for k, v in manifest.items() if k != key}}
        text = json.dumps(stamped, indent=1, default=batches.json_default).encode()
        atomic_write(path, lambda f: f.write(text))
        return path
