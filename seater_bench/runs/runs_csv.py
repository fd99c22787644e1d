"""Reading a results folder's table of runs: runs.parquet, the sweep's own table (written from the
store's batches), or else runs.csv (folders committed without their batches, and those of older
versions), streamed and checked against the folder (its manifest's run count, its records'
statuses) before pandas parses it; anything else is one line, exit 2."""

from __future__ import annotations

import csv
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING

from ..errors import SeaterBenchError
from ..files import checked_file
from .record import REQUIRED_METRICS, SUMMARY_METRICS
from .status import RunStatus
from .store import ResultStore
from .store_format import folder_version
from .table_export import TABLE_ONLY

if TYPE_CHECKING:  # pandas is imported where it is used: sweep workers never need it
    import pandas as pd


def check_results_folder(folder: str | Path) -> None:
    """Raise the first SeaterBenchError load_results would raise for what the folder lacks, in
    milliseconds and without pandas: a manifest that cannot be read or is of a newer format, no
    runs.parquet and no runs.csv, or one that is not a regular file within its size cap. (The
    table's own content is checked when it is read.) The CLI calls it before it imports the
    report or analysis layers, so that a command on a wrong folder fails at once."""
    folder = Path(folder)
    ResultStore(folder, create=False).format_version()  # reads and checks the manifest
    table = folder / "runs.parquet"
    if table.exists() or table.is_symlink():
        checked_file(table, "runs table")
        return
    path = folder / "runs.csv"
    if not path.exists() and not path.is_symlink():
        raise SeaterBenchError(f"{path}: no results here (expected the runs.csv of a sweep)")
    checked_file(path, "runs.csv")


def load_results(folder: str | Path, columns: Sequence[str] | None = None) -> pd.DataFrame:
    """The table of a finished (or interrupted) sweep as a DataFrame (see read_sweep_table), with
    every column the tables read (a sweep whose runs all failed has no metric columns: they are
    added, empty). columns: only these (and the few every reader needs), read from the store's
    columns and nothing else."""
    if columns is not None:
        columns = list(dict.fromkeys(["run_id", "scenario", "dt_s", "horizon", "status", *columns]))
    frame = read_sweep_table(folder, columns)
    path = Path(folder) / "runs.csv"
    missing = [c for c in ("run_id", "scenario", "dt_s", "horizon", "status") if c not in frame]
    if missing:
        raise SeaterBenchError(f"{path}: no column {', '.join(missing)} (expected the runs.csv of a sweep)")
    _check_keys(frame, Path(folder))
    # A sweep whose every run failed without metrics (crashed, timeout) has no metric columns.
    for column in (*REQUIRED_METRICS, *SUMMARY_METRICS):
        if column not in frame and (columns is None or column in columns):
            frame[column] = False if column in ("passed", "reached") else float("nan")
    for text_column in ("error", "fail_reasons"):
        if text_column in frame:
            frame[text_column] = frame[text_column].astype(object).fillna("").astype(str)
    return frame


def _check_keys(frame: pd.DataFrame, folder: Path) -> None:
    """Refuse a table whose keys no sweep writes: a status outside RunStatus, a dt_s that is not
    a sampling time > 0, a horizon that is not a whole number >= 1 (one line: the file, the row,
    the column, what was expected). The tables group and judge by these: a NaN dt_s would be a
    cell of its own, a status `weird` a run that is neither finished nor failed."""
    import numpy as np
    import pandas as pd

    where = folder / "runs.parquet" if (folder / "runs.parquet").exists() else folder / "runs.csv"
    fix = "rerun the sweep on this folder to rewrite it from its batches"
    allowed = [status.value for status in RunStatus]
    status = frame["status"].astype(object)
    bad = ~status.isin(allowed)
    dt = pd.to_numeric(frame["dt_s"], errors="coerce").to_numpy(dtype=float)
    horizon = pd.to_numeric(frame["horizon"], errors="coerce").to_numpy(dtype=float)
    checks = (
        ("status", bad.to_numpy(), f"expected one of {', '.join(allowed)}"),
        ("dt_s", ~(np.isfinite(dt) & (dt > 0)), "expected a sampling time > 0 [s]"),
        ("horizon", ~(np.isfinite(horizon) & (horizon >= 1) & (horizon % 1 == 0)), "expected a whole N >= 1"),
    )
    for column, wrong, expected in checks:
        if wrong.any():
            row = int(np.flatnonzero(wrong)[0])
            value = frame[column].iloc[row]
            value = value.item() if isinstance(value, np.generic) else value
            run = f"run {frame['run_id'].iloc[row]}" if "run_id" in frame else f"row {row + 1}"
            raise SeaterBenchError(f"{where}: {run}: {column}: {expected}, got {value!r}; {fix}")


def read_sweep_table(folder: str | Path, columns: Sequence[str] | None = None) -> pd.DataFrame:
    """A results folder's table of runs as written, once it is known to agree with the folder:
    its row count is the manifest's runs.total (fewer only if the sweep was interrupted), and
    (for the runs.csv of a folder of format version 1, beside its per-run records) every row's
    status is its record's.

    runs.parquet is read when it is there (only `columns`, if given; JSON record columns only on
    request), else runs.csv. A table that disagrees is refused (SeaterBenchError, one line):
    rerunning the sweep on the folder rewrites it from the batches (nothing is recomputed)."""
    folder = Path(folder)
    manifest = ResultStore(folder, create=False).manifest()
    per_run_files = folder_version(folder, manifest) == 1
    total = manifest.get("runs", {}).get("total")
    fix = "rerun the sweep on this folder to rewrite it from its batches"
    path = folder / "runs.parquet"

    def check_rows(rows: int, complete: bool, where: Path) -> None:
        """Refuse more rows than the sweep had runs, or (once all are counted) fewer."""
        if not isinstance(total, int):
            return  # an older manifest, or none: nothing to count against
        if rows > total or (complete and rows < total and not manifest.get("interrupted")):
            raise SeaterBenchError(
                f"{where}: {rows} rows, but manifest.json counts {total} runs (a truncated or edited "
                f"table); {fix}"
            )

    if not path.exists() and not path.is_symlink():
        csv_path = folder / "runs.csv"
        return _read_csv_table(folder, lambda rows, done: check_rows(rows, done, csv_path), per_run_files)
    import pyarrow as pa
    import pyarrow.parquet as pq

    try:
        checked_file(path, "runs table")
        names = pq.read_schema(path).names
        # Without `columns`: those of runs.csv (the record as JSON is read on request only).
        wanted = [c for c in names if c not in TABLE_ONLY] if columns is None else list(columns)
        table = pq.ParquetFile(path).read(
            columns=[c for c in dict.fromkeys([*wanted, "order"]) if c in names]
        )
    except (OSError, pa.ArrowException) as exc:
        detail = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise SeaterBenchError(f"{path}: cannot read the runs table: {detail}; {fix}") from None
    check_rows(len(table), True, path)
    if "order" in table.column_names:
        table = table.sort_by("order").drop_columns(["order"])
    return table.to_pandas()


def _read_csv_table(
    folder: Path, check_rows: Callable[[int, bool], None], per_run_files: bool
) -> pd.DataFrame:
    """runs.csv, where a folder has no runs.parquet: checked as read_sweep_table says (against
    the folder's per-run records if it is of format version 1)."""
    from .legacy import LegacyFolder

    path = folder / "runs.csv"
    # The rows are counted while streaming, so a runs.csv far longer than its sweep is refused
    # before pandas holds it in memory.
    hint = " (expected the runs.csv of a sweep)"
    frame = read_runs_csv(path, "results", hint, kind="runs.csv", check_rows=check_rows)
    legacy = LegacyFolder(folder)
    if per_run_files and "run_id" in frame and "status" in frame:
        for number, (run_id, status) in enumerate(zip(frame["run_id"], frame["status"], strict=True)):
            record, _ = legacy.read(str(run_id))
            if record is None:
                continue  # missing or damaged: a rerun recomputes it; the row is all there is
            if record.status != status:
                raise SeaterBenchError(
                    f"{path}: row {number + 2}: run {run_id} is {status!r} here but "
                    f"{record.status.value!r} in runs/{run_id}.json (an edited runs.csv); "
                    "rerun the sweep on this folder to rewrite it from the records"
                )
    return frame


# A runs.csv row is a few KB (its longest cell is an error message): a longer line is damage.
MAX_CSV_LINE = 1_000_000
_SCAN_CHUNK = 1 << 20


def _scan_csv(
    path: Path, what: str, kind: str, check_rows: Callable[[int, bool], None] | None = None
) -> None:
    """Stream the file once, in chunks, before it is parsed whole: refuse NUL bytes, lines over
    MAX_CSV_LINE, rows with another field count than the header, and a last row cut short.
    check_rows(count, complete) is called with the number of data rows every 1000 rows and at the
    end (complete=True): it raises to refuse a file with the wrong number of rows."""
    checked_file(path, kind)
    line, length, tail = 1, 0, b""
    try:
        with open(path, "rb") as handle:
            while chunk := handle.read(_SCAN_CHUNK):
                if b"\0" in chunk:
                    at = line + chunk[: chunk.index(b"\0")].count(b"\n")
                    raise SeaterBenchError(f"{path}:{at}: a NUL byte; cannot read {what} (not CSV text)")
                *complete, rest = chunk.split(b"\n")
                for piece in complete:
                    if length + len(piece) > MAX_CSV_LINE:
                        break
                    line, length = line + 1, 0
                else:
                    length += len(rest)
                    piece = b""
                if length + len(piece) > MAX_CSV_LINE:
                    raise SeaterBenchError(
                        f"{path}:{line}: a line longer than {MAX_CSV_LINE} bytes; cannot read {what}"
                    )
                tail = chunk[-1:]
        if tail not in (b"", b"\n"):
            raise SeaterBenchError(f"{path}:{line}: ends mid-row (truncated); cannot read {what}")
        with open(path, newline="", encoding="utf-8", errors="replace") as text:
            reader = csv.reader(text)
            header, rows = next(reader, None), 0
            for row in reader:
                if header is not None and len(row) != len(header) and row:
                    raise SeaterBenchError(
                        f"{path}: row {reader.line_num}: {len(row)} fields, the header has "
                        f"{len(header)} (a truncated or damaged file); cannot read {what}"
                    )
                rows += bool(row)
                if check_rows is not None and rows % 1000 == 0:
                    check_rows(rows, False)
            if check_rows is not None:
                check_rows(rows, True)
    except csv.Error as exc:
        raise SeaterBenchError(f"{path}: cannot read {what}: {exc}") from None
    except OSError as exc:
        raise SeaterBenchError(f"{path}: cannot read {what}: {exc.strerror}") from None


def read_runs_csv(
    path: Path,
    what: str,
    hint: str = "",
    kind: str = "runs.csv",
    check_rows: Callable[[int, bool], None] | None = None,
) -> pd.DataFrame:
    """A CSV of runs, or SeaterBenchError in one line if it is missing, over its kind's size cap,
    damaged (see _scan_csv) or cannot be parsed."""
    import pandas as pd

    if not path.exists() and not path.is_symlink():
        raise SeaterBenchError(f"{path}: no {what} here{hint}")
    _scan_csv(path, what, kind, check_rows)
    try:
        return pd.read_csv(path)
    except (OSError, ValueError, UnicodeDecodeError, pd.errors.ParserError) as exc:
        detail = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise SeaterBenchError(f"{path}: cannot read {what}: {detail}") from None
