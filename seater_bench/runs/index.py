"""The store's index: where each run's latest record is, and each batch's part of it as a sweep
saves it (.index.parquet) so that the next sweep reads only new or changed batches."""

from __future__ import annotations

import contextlib
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import SeaterBenchError
from ..files import atomic_write, checked_file

BATCH_NAME = re.compile(r"^(\d{8})-([0-9a-f]{8})\.parquet$")
RUN_ID_BYTES = 16


@dataclass
class RunIndex:
    """Where each run's latest record is: run ids sorted (fixed-width bytes, for searchsorted),
    with the batch number and row of each, whether it finished ok with every required metric, and
    the code hash that computed it, whether its trajectory is stored and whether it passed (what
    a store policy of `failed` keeps). `damaged`: batches skipped, with why (one line each)."""

    ids: np.ndarray
    batch: np.ndarray
    row: np.ndarray
    finished: np.ndarray
    code_hash: np.ndarray
    stored: np.ndarray
    passed: np.ndarray
    damaged: list[str] = field(default_factory=list)

    def position(self, run_id: str) -> int | None:
        key = run_id.encode()
        at = int(np.searchsorted(self.ids, key))
        return at if at < len(self.ids) and self.ids[at] == key else None

    def locate(self, run_id: str) -> tuple[int, int, bool] | None:
        """(batch number, row, finished) of the run's latest record, or None."""
        at = self.position(run_id)
        return None if at is None else (int(self.batch[at]), int(self.row[at]), bool(self.finished[at]))

    def is_finished(self, run_id: str) -> bool:
        at = self.position(run_id)
        return at is not None and bool(self.finished[at])

    def has_trajectory(self, run_ids: list[str]) -> np.ndarray:
        """For each of `run_ids`, whether the store holds its trajectory (False if not there)."""
        return self._flags(run_ids, self.stored)

    def are_finished(self, run_ids: list[str]) -> np.ndarray:
        """is_finished of each of `run_ids`, at once (100,020 one by one took 0.64 s)."""
        return self._flags(run_ids, self.finished)

    def _flags(self, run_ids: list[str], flags: np.ndarray) -> np.ndarray:
        if not len(self.ids) or not run_ids:
            return np.zeros(len(run_ids), dtype=bool)
        keys = np.array(run_ids, dtype=f"S{RUN_ID_BYTES}")
        at = np.searchsorted(self.ids, keys).clip(max=len(self.ids) - 1)
        return (self.ids[at] == keys) & flags[at]

    def __len__(self) -> int:
        return len(self.ids)


def empty_index(damaged: list[str]) -> RunIndex:
    empty = np.array([], dtype=f"S{RUN_ID_BYTES}")
    ints, no = np.array([], dtype=np.int64), np.array([], dtype=bool)
    return RunIndex(empty, ints, ints, no, np.array([], dtype=object), no, no, damaged)


def column_values(column: Any, ids: bool = False) -> np.ndarray:
    """An Arrow column (ChunkedArray) without nulls as numpy: int64 and bool columns from their
    buffers; with ids=True strings as fixed-width bytes (run ids: all RUN_ID_BYTES long), else
    as an object array of str.
    Not to_numpy(): pyarrow imports pandas for it (half a second of a cached sweep's start-up)."""
    import pyarrow as pa

    array = column.combine_chunks() if isinstance(column, pa.ChunkedArray) else column
    kind, count, offset = array.type, len(array), array.offset
    if array.null_count or not count:
        return np.array(array.to_pylist(), dtype=object)
    if pa.types.is_boolean(kind):
        bits = np.frombuffer(array.buffers()[1], dtype=np.uint8)
        return np.unpackbits(bits, bitorder="little")[offset : offset + count].astype(bool)
    if pa.types.is_integer(kind) or pa.types.is_floating(kind):
        dtype = np.dtype(kind.to_pandas_dtype())
        return np.frombuffer(array.buffers()[1], dtype=dtype)[offset : offset + count].copy()
    if ids and pa.types.is_string(kind):
        ends = np.frombuffer(array.buffers()[1], dtype=np.int32)[offset : offset + count + 1]
        if np.all(np.diff(ends) == RUN_ID_BYTES):
            data = np.frombuffer(array.buffers()[2], dtype=np.uint8)[ends[0] : ends[-1]]
            return data.view(f"S{RUN_ID_BYTES}").copy()
    return np.array(array.to_pylist(), dtype=object)


def read_saved_parts(path: Path) -> dict[str, tuple[tuple[int, int], Any]]:
    """The parts a sweep saved in `path` (.index.parquet; {} if it is missing or damaged:
    the batches are then read again, as they are for one saved by older code without the
    `stored` and `passed` columns)."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    try:
        checked_file(path, "batch")
        table = pq.ParquetFile(path, page_checksum_verification=True).read()
        columns = {name: column_values(table.column(name), name == "run_id") for name in table.column_names}
    except (SeaterBenchError, OSError, pa.ArrowException):
        return {}
    if not {"stored", "passed"} <= set(columns):
        return {}
    parts: dict[str, tuple[tuple[int, int], Any]] = {}
    names = columns["batch"]
    if not len(names):
        return parts
    starts = np.flatnonzero(np.append(True, names[1:] != names[:-1]))
    for start, end in zip(starts, [*starts[1:], len(names)], strict=True):
        match = BATCH_NAME.match(str(names[start]))
        if match is None:
            continue
        rows = slice(start, end)
        part = (
            columns["run_id"][rows].astype(f"S{RUN_ID_BYTES}"),
            np.full(end - start, int(match.group(1))),
            columns["row"][rows].astype(np.int64),
            columns["finished"][rows].astype(bool),
            np.asarray(columns["code_hash"][rows], dtype=object),
            columns["stored"][rows].astype(bool),
            columns["passed"][rows].astype(bool),
        )
        parts[str(names[start])] = ((int(columns["size"][start]), int(columns["mtime_ns"][start])), part)
    return parts


def write_saved_parts(path: Path, parts: dict[str, tuple[tuple[int, int], Any]]) -> None:
    """The parts into `path` (a cache: if it cannot be written, the batches are read again)."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    entries = list(parts.items())
    lengths = [len(part[0]) for _, (_, part) in entries]
    table = pa.table(
        {
            "batch": pa.array(np.repeat([name for name, _ in entries], lengths).tolist(), pa.string()),
            "size": np.repeat([stamp[0] for _, (stamp, _) in entries], lengths).astype(np.int64),
            "mtime_ns": np.repeat([stamp[1] for _, (stamp, _) in entries], lengths).astype(np.int64),
            "run_id": pa.array([i.decode() for _, (_, p) in entries for i in p[0]], pa.string()),
            "row": np.concatenate([p[2] for _, (_, p) in entries] or [np.array([], np.int64)]),
            "finished": np.concatenate([p[3] for _, (_, p) in entries] or [np.array([], bool)]),
            "code_hash": pa.array([h for _, (_, p) in entries for h in p[4]], pa.string()),
            "stored": np.concatenate([p[5] for _, (_, p) in entries] or [np.array([], bool)]),
            "passed": np.concatenate([p[6] for _, (_, p) in entries] or [np.array([], bool)]),
        }
    )
    with contextlib.suppress(OSError):
        atomic_write(path, lambda f: pq.write_table(table, f, write_page_checksum=True))
