"""The results store's format versions (runs/store_format.py): folders of versions 1 and 2, as
that code wrote them, read in place and migrated step by step to the current one; a folder or a
batch of a newer version refused in one line, by every command."""

import io
import json
import shutil
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest
from hypothesis import example, given
from hypothesis import strategies as st
from typer.testing import CliRunner

from seater_bench.cli import app
from seater_bench.runs import store_format
from seater_bench.runs.batches import FORMAT_VERSION, crc32
from seater_bench.runs.store import ResultStore
from tests.helpers import batch_stamp, fuzz_settings, one_error_line, tiny_sweep, to_version1, to_version2

runner = CliRunner()


@pytest.fixture(scope="module")
def base(tmp_path_factory):
    """A results folder of the current version (4 runs, one batch each) and its config."""
    return tiny_sweep(tmp_path_factory.mktemp("store-format"))


@pytest.fixture
def copy(base, tmp_path):
    """A fresh copy of the base folder, for one test or example."""
    counter = iter(range(10**6))
    return lambda: Path(shutil.copytree(base[0], tmp_path / f"copy{next(counter)}"))


def invoke(*args: object):
    return runner.invoke(app, [str(a) for a in args])


def printed(result) -> str:
    return " ".join(result.stdout.split())  # rich wraps long lines at 80 columns


def manifest(folder: Path) -> dict:
    return json.loads((folder / "manifest.json").read_text())


def snapshot(folder: Path) -> dict[str, bytes]:
    return {str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()}


def batch_files(folder: Path) -> list[Path]:
    return sorted((folder / "batches").glob("*.parquet"))


def rewrite_batch(path: Path, metadata: dict[str, str]) -> Path:
    """The batch written again with this key-value metadata, under its new CRC-32."""
    buffer = io.BytesIO()
    pq.write_table(pq.read_table(path).replace_schema_metadata(metadata), buffer)
    data = buffer.getvalue()
    path.unlink()
    target = path.with_name(f"{path.name[:8]}-{crc32(data):08x}.parquet")
    target.write_bytes(data)
    return target


def assert_current(folder: Path) -> None:
    """Of the current version: the manifest and every batch stamped, no file per run left."""
    assert manifest(folder)["format_version"] == FORMAT_VERSION == 3
    assert [batch_stamp(p) for p in batch_files(folder)] == [b"3"] * len(batch_files(folder))
    assert ResultStore(folder, create=False).format_version() == 3
    assert not (folder / "runs").exists() and not (folder / "trajectories").exists()


def test_a_sweep_stamps_its_manifest_and_every_batch(base):
    folder, _ = base
    assert_current(folder)
    assert len(batch_files(folder)) == 4
    one_error_line(invoke("migrate", folder), str(folder), "already of format version 3")
    one_error_line(invoke("migrate", folder / "nothing"), "not a results folder")


@pytest.mark.slow  # the module's sweep (seconds), which test-fast would otherwise not run
def test_a_batch_keeps_its_stamp_but_not_the_arrow_schema_nor_dictionaries(base):
    """What a batch that keeps no trajectory is mostly made of, left out (results/scale.md,
    bytes per run): the footer holds the format stamp alone, no column chunk has a dictionary,
    and every column reads back with the type it was written with."""
    from seater_bench.runs.batches import encode_table

    folder, _ = base
    for path in batch_files(folder):
        opened = pq.ParquetFile(path)
        assert opened.metadata.metadata == {b"format_version": str(FORMAT_VERSION).encode()}
        chunks = [
            opened.metadata.row_group(g).column(c)
            for g in range(opened.num_row_groups)
            for c in range(opened.metadata.num_columns)
        ]
        assert not any("DICTIONARY" in encoding for chunk in chunks for encoding in chunk.encodings)
        table = opened.read()
        again = pq.read_table(io.BytesIO(encode_table(table)))
        assert again.schema.equals(table.schema) and again.equals(table)


def test_the_migrations_are_one_per_step_applied_in_order(copy, monkeypatch):
    assert sorted(store_format.MIGRATIONS) == list(range(1, FORMAT_VERSION))
    folder = copy()
    to_version1(folder)
    applied = []

    def recorded(step, migrate):
        def apply(store, migration):
            applied.append(step)
            migrate(store, migration)

        return apply

    for step, migrate in dict(store_format.MIGRATIONS).items():
        monkeypatch.setitem(store_format.MIGRATIONS, step, recorded(step, migrate))
    store = ResultStore(folder)
    with store.lock():
        assert applied == [1, 2] and store.migration.version == 1
    assert_current(folder)
    with store.lock():
        assert applied == [1, 2] and store.migration is None  # current: nothing to do


def test_a_version_1_folder_is_read_in_place_then_migrated(base, copy):
    folder = copy()
    before, config = invoke("table", folder).stdout, manifest(folder)["config"]
    store = ResultStore(folder, create=False)
    originals = {i: (store.load(i), store.load_trajectory(i)) for i in store.index().ids.astype(str)}
    run_ids = to_version1(folder)
    assert set(run_ids) == set(originals) and not (folder / "batches").exists()
    assert ResultStore(folder, create=False).format_version() == 1
    assert invoke("table", folder).stdout == before  # read in place: its runs.csv

    result = invoke("migrate", folder)
    assert result.exit_code == 0 and f"{folder}: 4 runs in 1 batch" in printed(result), result.output
    assert_current(folder)
    assert manifest(folder)["config"] == config  # the manifest keeps what it had
    assert invoke("table", folder).stdout == before
    store = ResultStore(folder, create=False)
    for run_id, (record, arrays) in originals.items():
        assert store.load(run_id) == record
        migrated = store.load_trajectory(run_id)
        assert migrated.keys() == arrays.keys()
        for name, array in arrays.items():
            np.testing.assert_array_equal(migrated[name], array)
    again = invoke("sweep", base[1], "--out", folder, "--workers", "1")
    assert again.exit_code == 0 and "0 computed, 4 reused" in printed(again), again.output


def test_a_version_1_runs_csv_is_still_checked_against_its_records(copy):
    folder = copy()
    to_version1(folder)
    csv = folder / "runs.csv"
    csv.write_text(csv.read_text().replace(",ok,", ",error,", 1))
    one_error_line(invoke("table", folder), "runs.csv", "an edited runs.csv")


def test_a_sweep_migrates_a_version_1_folder_and_computes_what_it_left_out(base, copy):
    folder = copy()
    victim = to_version1(folder)[0]
    (folder / "runs" / f"{victim}.json").write_text("{not json")
    result = invoke("sweep", base[1], "--out", folder, "--workers", "1")
    assert result.exit_code == 0 and "1 computed, 3 reused" in printed(result), result.output
    assert_current(folder)
    assert ResultStore(folder, create=False).finished(victim) is not None


def test_a_version_2_folder_is_read_in_place_then_stamped(copy):
    folder = copy()
    before = invoke("table", folder).stdout
    unstamped = to_version2(folder)
    assert [batch_stamp(p) for p in unstamped] == [None] * 4 and "format_version" not in manifest(folder)
    assert ResultStore(folder, create=False).format_version() == 2
    files = snapshot(folder)
    assert invoke("table", folder).stdout == before
    assert invoke("plot", folder, "--out", folder.parent / "plots").exit_code == 0  # reads the batches
    assert snapshot(folder) == files  # readers change nothing
    tables = [pq.read_table(p) for p in unstamped]
    encodings = [pq.read_metadata(p).row_group(0).to_dict() for p in unstamped]

    result = invoke("migrate", folder)
    assert result.exit_code == 0 and f"{folder}: 4 runs in 4 batches" in printed(result), result.output
    assert_current(folder)
    stamped = batch_files(folder)
    assert [p.name[:8] for p in stamped] == [p.name[:8] for p in unstamped]
    assert not any(p.exists() for p in unstamped)  # new CRC-32s in their names
    for path, table, layout in zip(stamped, tables, encodings, strict=True):
        assert pq.read_table(path).replace_schema_metadata(None).equals(table)
        columns = pq.read_metadata(path).row_group(0).to_dict()["columns"]
        assert [c["encodings"] for c in columns] == [c["encodings"] for c in layout["columns"]]
    assert not ResultStore(folder, create=False).index().damaged
    assert invoke("table", folder).stdout == before


def test_an_interrupted_migration_is_started_again(copy, monkeypatch):
    folder = copy()
    to_version2(folder)
    real, commits = ResultStore.commit_bytes, []

    def fail_second(store, number, data):
        commits.append(number)
        if len(commits) == 2:
            raise OSError(28, "No space left on device")
        return real(store, number, data)

    monkeypatch.setattr(ResultStore, "commit_bytes", fail_second)
    line = one_error_line(invoke("migrate", folder), "cannot migrate it from format version 2")
    assert "No space left on device" in line
    assert ResultStore(folder, create=False).format_version() == 2  # its manifest not yet stamped
    assert [batch_stamp(p) for p in batch_files(folder)] == [b"3", None, None, None]
    monkeypatch.setattr(ResultStore, "commit_bytes", real)
    result = invoke("migrate", folder)
    assert result.exit_code == 0 and "3 runs in 3 batches" in printed(result), result.output
    assert_current(folder)
    assert len(batch_files(folder)) == 4


def test_an_interrupted_move_of_version_1_files_is_started_again(copy, monkeypatch):
    folder = copy()
    before = invoke("table", folder).stdout
    to_version1(folder)
    monkeypatch.setattr(store_format, "MIGRATION_BATCH", 1)
    real, commits = ResultStore.commit, []

    def fail_third(store, *args):
        commits.append(args[0])
        if len(commits) == 3:
            raise OSError(5, "Input/output error")
        return real(store, *args)

    monkeypatch.setattr(ResultStore, "commit", fail_third)
    one_error_line(invoke("migrate", folder), "cannot migrate it from format version 1", "Input/output")
    assert ResultStore(folder, create=False).format_version() == 1 and len(batch_files(folder)) == 2
    monkeypatch.setattr(ResultStore, "commit", real)
    result = invoke("migrate", folder)
    assert result.exit_code == 0 and "4 runs in 4 batches" in printed(result), result.output
    assert_current(folder)
    assert len(batch_files(folder)) == 6  # two runs twice: the later batch of each wins
    assert invoke("table", folder).stdout == before


COMMANDS = {
    "table": lambda folder, config: ["table", folder],
    "check": lambda folder, config: ["check", folder, "--baseline", folder.parent / "ci.csv"],
    "plot": lambda folder, config: ["plot", folder, "--out", folder.parent / "plots"],
    "dry run": lambda folder, config: ["sweep", config, "--out", folder, "--dry-run"],
    "sweep": lambda folder, config: ["sweep", config, "--out", folder, "--workers", "1"],
    "migrate": lambda folder, config: ["migrate", folder],
}


@pytest.mark.parametrize("command", COMMANDS)
def test_a_folder_of_a_newer_version_is_refused_in_one_line(base, copy, command):
    folder = copy()
    (folder / "manifest.json").write_text(json.dumps({**manifest(folder), "format_version": 4}))
    files = snapshot(folder)
    result = invoke(*COMMANDS[command](folder, base[1]))
    one_error_line(result, f"{folder}: a results folder of format version 4", "versions up to 3")
    assert snapshot(folder) == files


@pytest.mark.parametrize("command", ["dry run", "sweep", "plot"])
def test_a_batch_of_a_newer_version_is_refused_in_one_line(base, copy, command):
    folder = copy()
    newer = rewrite_batch(batch_files(folder)[0], {"format_version": "4"})
    files = snapshot(folder)
    result = invoke(*COMMANDS[command](folder, base[1]))
    one_error_line(result, f"{newer}: a batch of format version 4", "versions up to 3")
    assert snapshot(folder) == files  # not moved aside as damaged: only newer


@pytest.mark.parametrize("stamp", ["2", "three", ""])
def test_a_batch_with_a_stamp_no_version_wrote_is_damaged(base, copy, stamp):
    folder = copy()
    garbled = rewrite_batch(batch_files(folder)[0], {"format_version": stamp})
    index = ResultStore(folder, create=False).index()
    reason = f"its format_version is {json.dumps(stamp)}"
    assert len(index) == 3 and index.damaged == [
        f"{garbled}: damaged batch ({reason}); its runs are computed again"
    ]
    result = invoke(*COMMANDS["sweep"](folder, base[1]))
    assert result.exit_code == 0 and "1 computed, 3 reused" in printed(result), result.output
    assert (folder / "damaged" / garbled.name).exists()


json_values = st.recursive(
    st.none() | st.booleans() | st.integers() | st.floats() | st.text(max_size=50),
    lambda inner: st.lists(inner, max_size=4) | st.dictionaries(st.text(max_size=10), inner, max_size=4),
    max_leaves=10,
)


@fuzz_settings(15)
@given(value=json_values)
@example(value=3)
@example(value=4)
@example(value=2)
@example(value=True)
@example(value="3")
@example(value=3.0)
@example(value=10**60)
def test_property_any_format_version_through_table(copy, value):
    folder = copy()
    (folder / "manifest.json").write_text(json.dumps({**manifest(folder), "format_version": value}))
    result = invoke("table", folder)
    whole = type(value) is int  # not a bool, nor a float
    if whole and value == 3:
        assert result.exit_code == 0, result.output
    elif whole and value > 3:
        shown = str(value) if len(str(value)) <= 40 else str(value)[:37]
        one_error_line(result, f"{folder}: a results folder of format version {shown}", "versions up to 3")
    else:
        one_error_line(result, f"{folder / 'manifest.json'}: format_version is ", "from 3 to 3")


def test_a_rows_arrays_are_read_as_numpy_and_a_mistyped_column_as_it_is():
    """batches.row_values gives what to_pylist gave, the `t.` list columns as numpy arrays; a `t.`
    column of another type, or a null list, comes back as its Python value (decode_trajectory
    then calls the row damaged)."""
    import numpy as np
    import pyarrow as pa

    from seater_bench.runs.batches import row_values

    table = pa.table(
        {
            "run_id": ["a"],
            "t.x": pa.array([[1.0, 2.5, -3.0]]),
            "t.k": pa.array([[1, 2]], pa.list_(pa.int64())),
            "t.bad": pa.array([3], pa.int64()),
            "t.none": pa.array([None], pa.list_(pa.float64())),
        }
    )
    values, plain = row_values(table), table.to_pylist()[0]
    assert values.keys() == plain.keys()
    for name in ("t.x", "t.k"):
        assert isinstance(values[name], np.ndarray) and values[name].tolist() == plain[name]
    assert values["run_id"] == "a" and values["t.bad"] == 3 and values["t.none"] is None
