"""What a run writes (Python warnings, NumPy's and CasADi's, lines on sys.stdout/stderr, and what
native code writes to file descriptors 1 and 2) is counted into its record, never printed: in a
sweep's worker and in `run` (runs/capture.py)."""

import ctypes
import os
import sys
import textwrap
import warnings

import numpy as np
import pandas as pd
import pytest

from seater_bench.runs.capture import captured_output
from tests.helpers import MINIMAL_YAML, PLACES, TEMPLATE, measured_command

# A plugin whose compute says something each of five ways (5 lines a step).
NOISY = """\
import warnings
warnings.warn('plugin says hi')
np.float64(1e300) * np.float64(1e300)
print('to stdout')
print('to stderr', file=sys.stderr)
os.write(2, b'native line\\n')"""


def noisy_plugin(folder) -> str:
    flags = {f"at_{place}": place == "compute" for place in PLACES}
    (folder / "noisy.py").write_text(TEMPLATE.format(action=textwrap.indent(NOISY, "    "), **flags))
    config = (
        MINIMAL_YAML
        + "stop: {max_time_s: 2.0}\ncontroller:\n  kind: plugin\n  params: {factory: 'noisy:Factory'}\n"
    )
    (folder / "noisy.yaml").write_text(config)
    return "noisy.yaml"


def test_native_and_python_output_is_counted_and_the_descriptors_restored(capfd):
    libc = ctypes.CDLL(None)
    with captured_output() as said, np.errstate(over="warn"):
        warnings.warn("first of all", RuntimeWarning, stacklevel=1)
        np.float64(1e300) * np.float64(1e300)
        print("python stdout")
        print("python stderr", file=sys.stderr)
        os.write(1, b"fd one\n")
        os.write(2, b"fd two\nand a second line\n")
        libc.printf(b"printf, buffered by C\n")
    assert said.count == 8 and said.first == "RuntimeWarning: first of all", said
    os.write(2, b"after\n")
    out, err = capfd.readouterr()
    assert "fd" not in out + err and "printf" not in out and err == "after\n", (out, err)


def test_a_block_that_raises_restores_the_descriptors(capfd):
    with pytest.raises(ValueError), captured_output() as said:
        os.write(2, b"inside\n")
        raise ValueError("boom")
    os.write(2, b"outside\n")
    assert said.count == 1 and capfd.readouterr().err == "outside\n"


@pytest.mark.slow
def test_run_counts_the_warnings_beside_the_metrics_and_prints_none(tmp_path):
    result = measured_command(tmp_path, "run", noisy_plugin(tmp_path))
    assert result.returncode == 0 and result.stderr == "", result.stderr
    rows = {
        line.split("│")[1].strip(): line.split("│")[2].strip()
        for line in result.stdout.splitlines()
        if line.count("│") == 3
    }
    assert int(rows["warnings_count"]) == 5 * 4 and rows["first_warning"] == "UserWarning: plugin says hi"


@pytest.mark.slow
def test_a_sweep_keeps_the_warnings_in_the_record_and_prints_none(tmp_path):
    result = measured_command(tmp_path, "sweep", noisy_plugin(tmp_path), "--out", "res", "--workers", "1")
    assert result.returncode == 0, result.stderr
    assert not [line for line in result.stderr.splitlines() if line.strip()], result.stderr
    run = pd.read_parquet(tmp_path / "res" / "runs.parquet").iloc[0]
    assert run["warnings_count"] == 5 * 4 and run["first_warning"] == "UserWarning: plugin says hi"
