"""A sweep's table: runs.parquet (the latest record of each of its runs, with `order`) and
runs.csv (the same, in expansion order, as pandas would write it), written from the batches."""

from __future__ import annotations

import contextlib
import csv
import hashlib
import io
import json
import math
import os
from collections.abc import Iterable
from pathlib import Path
from typing import IO, TYPE_CHECKING, Any

import numpy as np

from ..errors import SeaterBenchError
from ..files import atomic_write, read_text
from . import batches
from .index import RUN_ID_BYTES

if TYPE_CHECKING:
    import pyarrow as pa

    from ..scenario.named_axes import AxisLabels
    from .store import ResultStore

# What runs.parquet and runs.csv were last written from, and their size and mtime (a sweep's cache).
TABLES = ".tables.json"
CSV_CHUNK = 20_000
TABLE_GROUP = 4096  # runs per row group of runs.parquet, about


def write_tables(store: ResultStore, run_ids: Iterable[str], labels: AxisLabels | None = None) -> Path:
    """runs.parquet and runs.csv: the latest record of each of `run_ids` (the sweep's runs, in
    expansion order) that has one; `labels`: the study's named axes, a column each
    (`controller_name`, ...) given by each run's place in the expansion. Written batch by batch,
    so memory holds the index and one batch's records (and, for the CSV, the table), whatever
    the number of runs."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    encoded = (i.encode() for i in run_ids)
    wanted = np.frombuffer(b"".join(i for i in encoded if len(i) == RUN_ID_BYTES), dtype=f"S{RUN_ID_BYTES}")
    by_id = np.argsort(wanted, kind="stable")
    wanted_sorted = wanted[by_id]
    index = store.index(refresh=True)
    files = store.batch_files()
    # The tables follow from the runs asked for and the batches: when neither changed (a
    # resumed sweep that computed nothing) and the tables are as written, they stand.
    content = wanted.tobytes() + "\0".join(p.name for p in files.values()).encode()
    content += (labels.key() if labels else "").encode()
    written = {"content": hashlib.sha256(content).hexdigest()}
    if _tables_as_written(store.folder, written):
        return store.folder / "runs.parquet"
    pieces: list[tuple[int, Any, np.ndarray, np.ndarray]] = []
    schemas = []
    for number in np.unique(index.batch):
        schemas.append(pq.read_schema(files[int(number)]))  # its footer: checked by the index
        names = [c for c in schemas[-1].names if not _is_trajectory_column(c)]
        mine = index.batch == number
        at = np.searchsorted(wanted_sorted, index.ids[mine]).clip(0, max(len(wanted) - 1, 0))
        hit = (wanted_sorted[at] == index.ids[mine]) if len(wanted) else np.zeros(mine.sum(), bool)
        if hit.any():
            pieces.append((int(number), names, index.row[mine][hit], by_id[at[hit]]))
        else:
            schemas.pop()  # no run of this sweep: none of its columns
    schema = _unified_schema(schemas)
    label_columns = labels.columns if labels else []
    for column in label_columns:
        schema = schema.append(pa.field(column, pa.string()))
    path = store.folder / "runs.parquet"

    def write(handle: IO[bytes]) -> None:
        # Row groups of about TABLE_GROUP runs, not one per batch (a small batch's group costs
        # its columns' headers and dictionaries once more); no min/max statistics (no reader
        # filters on them, and those of the JSON columns are whole records).
        with pq.ParquetWriter(handle, schema, compression="zstd", write_statistics=False) as writer:
            held: list[pa.Table] = []
            for number, names, rows, order in pieces:
                table = store.open_batch(number).read(columns=names).take(pa.array(rows))
                table = table.append_column("order", pa.array(order, type=pa.int64()))
                for column in label_columns:
                    assert labels is not None
                    table = table.append_column(column, pa.array(labels.values(column, order), pa.string()))
                held.append(_conform(table, schema))
                if sum(map(len, held)) >= TABLE_GROUP:
                    writer.write_table(pa.concat_tables(held))
                    held = []
            if held:
                writer.write_table(pa.concat_tables(held))

    atomic_write(path, write)
    _write_csv(store.folder)
    _tables_as_written(store.folder, written, record=True)
    return path


def _tables_as_written(folder: Path, written: dict, record: bool = False) -> bool:
    """Whether runs.parquet and runs.csv are the ones written for `written` (the content
    they were made from), unchanged since (size and mtime, in .tables.json); with
    record=True, note that they are."""
    stamps = {}
    for name in ("runs.parquet", "runs.csv"):
        try:
            info = os.stat(folder / name)
        except OSError:
            return False
        stamps[name] = [info.st_size, info.st_mtime_ns]
    path = folder / TABLES
    if record:
        with contextlib.suppress(OSError):  # a cache: without it the tables are written again
            atomic_write(path, lambda f: f.write(json.dumps({**written, **stamps}).encode()))
        return True
    try:
        return json.loads(read_text(path, "manifest")) == {**written, **stamps}
    except (SeaterBenchError, ValueError, RecursionError):
        return False


def _write_csv(folder: Path) -> None:
    """runs.csv from runs.parquet, in expansion order, as pandas' to_csv(index=False) would
    write it (floats by repr, missing cells empty), without importing pandas.

    In chunks of CSV_CHUNK rows of the expansion order, each read from the row groups that
    hold them (a sweep writes runs.parquet batch after batch, and a batch is cut from one
    window of the expansion, so a chunk reads few groups): memory holds the `order` column
    and one chunk, whatever the number of runs."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    opened = pq.ParquetFile(folder / "runs.parquet")
    columns = [c for c in opened.schema_arrow.names if c not in (*TABLE_ONLY, "order")]
    sizes = np.array([opened.metadata.row_group(g).num_rows for g in range(opened.num_row_groups)], int)
    first_row = np.concatenate([[0], np.cumsum(sizes)[:-1]])
    group_of = np.repeat(np.arange(len(sizes)), sizes)
    in_order = np.argsort(opened.read(columns=["order"]).column("order").to_numpy(), kind="stable")

    def write(handle: IO[bytes]) -> None:
        text = io.TextIOWrapper(handle, encoding="utf-8", newline="")
        writer = csv.writer(text, lineterminator="\n")
        writer.writerow(columns)
        for start in range(0, len(in_order), CSV_CHUNK):
            rows = in_order[start : start + CSV_CHUNK]
            groups = np.unique(group_of[rows])
            table = opened.read_row_groups(groups.tolist(), columns=columns)
            # Where each row sits in what was read: its group's start there, plus its place in it.
            starts = np.concatenate([[0], np.cumsum(sizes[groups])[:-1]])
            at = starts[np.searchsorted(groups, group_of[rows])] + rows - first_row[group_of[rows]]
            chunk = table.take(pa.array(at))
            writer.writerows([_csv_cell(v) for v in row.values()] for row in chunk.to_pylist())
        text.flush()
        text.detach()

    atomic_write(folder / "runs.csv", write)


# Columns of runs.parquet that runs.csv leaves out: the record as JSON, the code's hash.
TABLE_ONLY = ("spec", "metrics", "computed_with", "code_hash")


def _csv_cell(value: object) -> str:
    """One runs.csv cell as pandas writes it: missing and NaN empty, floats by repr."""
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return ""
    return repr(value) if isinstance(value, float) else str(value)


def _is_trajectory_column(name: str) -> bool:
    return name == "trajectory" or name.startswith(batches.TRAJECTORY_PREFIX)


def _unified_schema(schemas: list[pa.Schema]) -> pa.Schema:
    """One schema for every batch's record columns (columns in order of first appearance; a
    column that is an integer in one batch and a float in another is a float), plus `order`."""
    import pyarrow as pa

    fields: dict[str, pa.DataType] = {}
    for schema in schemas:
        for item in schema:
            if _is_trajectory_column(item.name):
                continue
            known = fields.get(item.name)
            if known is None or known == item.type or pa.types.is_null(item.type):
                fields.setdefault(item.name, item.type)
            elif pa.types.is_null(known):
                fields[item.name] = item.type
            elif pa.types.is_integer(known) and pa.types.is_floating(item.type):
                fields[item.name] = item.type
            elif not (pa.types.is_floating(known) and pa.types.is_integer(item.type)):
                fields[item.name] = pa.string()  # of two kinds: as text
    return pa.schema([*fields.items(), ("order", pa.int64())])


def _conform(table: pa.Table, schema: pa.Schema) -> pa.Table:
    """`table` with every column of `schema`, in its order and type (missing ones null)."""
    import pyarrow as pa

    columns = []
    present = dict(zip(table.column_names, table.columns))  # by name: a table's lookup is linear
    for item in schema:
        column = present.get(item.name)
        if column is None:
            columns.append(pa.nulls(len(table), item.type))
            continue
        if column.type != item.type:
            if pa.types.is_string(item.type) and not pa.types.is_string(column.type):
                column = pa.array(
                    [None if v is None else json.dumps(v) for v in column.to_pylist()], pa.string()
                )
            else:
                column = column.cast(item.type)
        columns.append(column)
    return pa.table(columns, schema=schema)
