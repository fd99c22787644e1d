"""One batch of runs as one Parquet file: the encoding of the results store (runs/store.py).

A batch holds the records of some runs and their trajectories, one row per run:

- the columns of runs.csv (run_id, case_id, scenario, dt_s, ..., status, error, every metric), so
  tables read only the columns they use;
- `spec`, `metrics`, `computed_with`: the record as JSON, read back exactly (RunRecord);
- `trajectory`: the shapes and dtypes of the run's arrays (JSON), and one list column per array
  (`t.<name>`, flattened in C order). An array equal to an earlier one of the same run (odometry
  is often the true state) is stored once: its shape entry names the array it equals.

Files are written with zstd, byte-stream-split floats (full precision: the bytes of each double
are only regrouped), page checksums and row groups of ROW_GROUP runs, so one run's trajectory is
read without the rest of the batch. The file's CRC-32 is in its name (see store.py), and its
key-value metadata holds FORMAT_KEY: the results store's format version (runs/store_format.py).
"""

from __future__ import annotations

import io
import json
import math
import zlib
from collections.abc import Iterable, Mapping, Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

from .record import RunRecord, checked_record

if TYPE_CHECKING:
    import pyarrow as pa

ROW_GROUP = 16
# The results store's format version, which this code writes (in every batch and the manifest):
# runs/store_format.py has each version and the migrations from one to the next.
FORMAT_VERSION = 3
FORMAT_KEY = "format_version"
RECORD_JSON = ("spec", "metrics", "computed_with")
TRAJECTORY_PREFIX = "t."


def json_default(value: object) -> bool | int | float:
    if isinstance(value, (np.floating, np.integer, np.bool_)):
        return value.item()
    raise TypeError(f"not JSON serialisable: {type(value).__name__}")


def clean(value: object) -> object:
    # JSON has no inf/nan: store them as strings that pandas and json both read back.
    if isinstance(value, float) and not math.isfinite(value):
        return str(value)
    return value


def _dumps(value: object) -> str:
    return json.dumps(value, default=json_default, separators=(",", ":"))


def _column(values: list) -> pa.Array:
    """An Arrow column of one field over the runs: its own type where Arrow infers one, else the
    values as JSON text (a metric that is a number in one run and text in another)."""
    import pyarrow as pa

    values = [v.item() if isinstance(v, np.generic) else v for v in values]
    try:
        return pa.array(values)
    except (pa.ArrowInvalid, pa.ArrowTypeError, TypeError, OverflowError):
        return pa.array([None if v is None else v if isinstance(v, str) else _dumps(v) for v in values])


def encode(records: Sequence[RunRecord], trajectories: Sequence[Mapping[str, np.ndarray] | None]) -> bytes:
    """The Parquet bytes of one batch (records[i] with trajectories[i], None for a failed run)."""
    import pyarrow as pa

    rows = [record.row() for record in records]
    names = list(dict.fromkeys(key for row in rows for key in row))
    columns = {name: _column([row.get(name) for row in rows]) for name in names}
    columns["spec"] = pa.array([_dumps(r.spec) for r in records])
    columns["metrics"] = pa.array([_dumps({k: clean(v) for k, v in r.metrics.items()}) for r in records])
    columns["computed_with"] = pa.array([_dumps(r.computed_with) for r in records])
    columns["code_hash"] = pa.array([r.computed_with.get("code_hash") for r in records], type=pa.string())
    shapes: list[str | None] = []
    arrays: dict[str, list] = {}
    for number, trajectory in enumerate(trajectories):
        if trajectory is None:
            shapes.append(None)
            continue
        described: dict[str, Any] = {}
        stored: list[tuple[str, np.ndarray]] = []
        for name, array in trajectory.items():
            array = np.asarray(array)
            same = next((o for o, a in stored if a.dtype == array.dtype and np.array_equal(a, array)), None)
            described[name] = {"shape": list(array.shape), "dtype": array.dtype.str, "same_as": same}
            if same is None:
                stored.append((name, array))
                arrays.setdefault(name, [None] * len(records))[number] = array.ravel()
        shapes.append(_dumps(described))
    columns["trajectory"] = pa.array(shapes, type=pa.string())
    for name, values in arrays.items():
        dtype = next(v.dtype for v in values if v is not None)
        columns[f"{TRAJECTORY_PREFIX}{name}"] = pa.array(values, type=pa.list_(pa.from_numpy_dtype(dtype)))
    return encode_table(pa.table(columns))


def encode_table(table: pa.Table, version: int | None = FORMAT_VERSION) -> bytes:
    """The Parquet bytes of a batch's table, stamped with format `version` (None: no stamp, as
    version 2 wrote them)."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    floats = [
        item.name
        for item in table.schema
        if item.name.startswith(TRAJECTORY_PREFIX)
        and pa.types.is_list(item.type)
        and pa.types.is_floating(item.type.value_type)
    ]
    table = table.replace_schema_metadata(None)
    buffer = io.BytesIO()
    with pq.ParquetWriter(
        buffer,
        table.schema,
        compression="zstd",
        # No dictionaries: zstd finds a batch's repeated values (its scenario, spec and grid
        # values) as well, without a dictionary page per column and row group (at 240 runs in
        # 19 batches that keep no trajectory, 13 % of their bytes).
        use_dictionary=False,
        # Named by their leaf (a list's values): the column's own name is silently ignored.
        use_byte_stream_split=[f"{column}.list.element" for column in floats] or False,
        write_page_checksum=True,
        # No reader filters on min/max, and those of the JSON columns (a whole record each, per
        # row group of 16) were half of a batch that keeps no trajectory.
        write_statistics=False,
        # Nor the Arrow schema a second time in the footer (ARROW:schema): every column's type
        # reads back the same from the Parquet schema, and it was 17 % of such a batch's bytes.
        store_schema=False,
    ) as writer:
        writer.write_table(table, row_group_size=ROW_GROUP)
        if version is not None:  # the file's key-value metadata (without the Arrow schema's)
            writer.add_key_value_metadata({FORMAT_KEY: str(version)})
    return buffer.getvalue()


def crc32(data: bytes) -> int:
    return zlib.crc32(data) & 0xFFFFFFFF


def decode_trajectory(row: Mapping[str, Any], names: Iterable[str] | None = None) -> dict[str, np.ndarray]:
    """The arrays of one run (only `names`, if given) from its batch row: `trajectory` (JSON)
    and the `t.` columns. KeyError if an array's column, or the one it is the same as, is not
    in the row."""
    described = json.loads(row["trajectory"])
    arrays: dict[str, np.ndarray] = {}
    for name in described if names is None else names:
        entry = described[name]
        stored = entry["same_as"] or name  # an array equal to one before it is stored once
        array = np.asarray(row[f"{TRAJECTORY_PREFIX}{stored}"], dtype=np.dtype(entry["dtype"]))
        arrays[name] = (
            array.reshape(entry["shape"]).copy() if entry["same_as"] else array.reshape(entry["shape"])
        )
    return arrays


def record_data(row: Mapping[str, Any]) -> dict[str, Any]:
    """One batch row's record as record.checked_record takes it: its plain fields and its JSON
    ones parsed (ValueError, TypeError or KeyError if they are not there or not JSON)."""
    data = {"run_id": row["run_id"], "status": row["status"], "error": row["error"] or ""}
    return {**data, **{name: json.loads(row[name]) for name in RECORD_JSON}}


def row_values(row: pa.Table) -> dict[str, Any]:
    """A one-row table's values by column: the trajectory's arrays (the `t.` columns) as numpy,
    the rest as Python values. (The arrays as Python lists cost most of a report's reading: 4,000
    runs' solve times were a few million floats made and unmade.)"""
    import pyarrow as pa

    values: dict[str, Any] = {}
    for name, column in zip(row.column_names, row.columns):
        array = name.startswith(TRAJECTORY_PREFIX) and pa.types.is_list(column.type)
        if array and not column.null_count:
            values[name] = column.combine_chunks().flatten().to_numpy(zero_copy_only=False)
        else:  # (a column of another type: decode_trajectory says the row is damaged)
            values[name] = column[0].as_py()
    return values


def trusted_record(row: dict, run_id: str) -> tuple[RunRecord | None, str]:
    """The record in one batch row, if checked_record trusts it, and "", else None and why."""
    try:
        data = record_data(row)
    except (ValueError, TypeError, KeyError) as exc:
        return None, f"unreadable ({type(exc).__name__})"
    return checked_record(run_id, data)
