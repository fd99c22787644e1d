"""The results store's format versions (runs/store_format.py): what a sweep stamps, and a folder
or a batch of a newer version refused in one line, by every command."""

import io
import json
import shutil
from pathlib import Path

import pyarrow.parquet as pq
import pytest
from hypothesis import example, given
from hypothesis import strategies as st
from typer.testing import CliRunner

from seater_bench.cli import app
from seater_bench.runs.batches import FORMAT_VERSION, crc32
from seater_bench.runs.store import ResultStore
from tests.helpers import batch_stamp, fuzz_settings, one_error_line, tiny_sweep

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


COMMANDS = {
    "table": lambda folder, config: ["table", folder],
    "check": lambda folder, config: ["check", folder, "--baseline", folder.parent / "ci.csv"],
    "plot": lambda folder, config: ["plot", folder, "--out", folder.parent / "plots"],
    "dry run": lambda folder, config: ["sweep", config, "--out", folder, "--dry-run"],
    "sweep": lambda folder, config: ["sweep", config, "--out", folder, "--workers", "1"],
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
