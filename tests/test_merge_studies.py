"""runs/merge.py: sweeps once run one folder per controller, merged into one study folder."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys

import pandas as pd
import pytest

from seater_bench import load_scenario
from seater_bench.errors import SeaterBenchError
from seater_bench.runs.merge import merge_studies
from seater_bench.runs.runs_csv import load_results
from tests.helpers import CONFIGS, ROOT

STUDY = ROOT / "results" / "baselines-table3"
CONFIG = f"{CONFIGS}/waypoints.yaml:baselines"


def _per_controller(tmp_path):
    """The committed study split back into one folder per controller, as sweeps of one
    controller each wrote them: no controller_name, the old scenario label."""
    runs = pd.read_csv(STUDY / "runs.csv", dtype=str, keep_default_na=False)
    manifest = json.loads((STUDY / "manifest.json").read_text())
    folders = []
    for name, part in runs.groupby("controller_name", sort=False):
        folder = tmp_path / f"baselines-table3-{name}"
        folder.mkdir()
        part = part.drop(columns="controller_name").assign(scenario=folder.name)
        part.to_csv(folder / "runs.csv", index=False, lineterminator="\n")
        own = {**manifest, "scenario": folder.name, "runs": {"total": len(part)}}
        (folder / "manifest.json").write_text(json.dumps(own))
        folders.append(folder)
    return folders


def test_merging_the_per_controller_folders_gives_the_committed_study_byte_for_byte(tmp_path):
    folders = _per_controller(tmp_path)
    scenario = load_scenario(CONFIG)
    assert merge_studies(scenario, str(CONFIG), folders[::-1], tmp_path / "study") == 9
    assert (tmp_path / "study" / "runs.csv").read_bytes() == (STUDY / "runs.csv").read_bytes()
    manifest = json.loads((tmp_path / "study" / "manifest.json").read_text())
    assert manifest["scenario"] == "baselines-table3" and manifest["runs"]["total"] == 9
    assert [m["scenario"] for m in manifest["merged_from"]] == [f.name for f in folders[::-1]]
    assert (
        list(load_results(tmp_path / "study")["controller_name"])
        == ["mppi"] * 3 + ["dwa"] * 3 + ["pure-pursuit"] * 3
    )


def test_a_merge_refuses_foreign_twice_given_and_missing_runs(tmp_path):
    folders = _per_controller(tmp_path)
    scenario = load_scenario(CONFIG)
    other = ROOT / "results" / "baselines-table4"
    with pytest.raises(SeaterBenchError, match="is not a run of"):
        merge_studies(scenario, str(CONFIG), [*folders, other], tmp_path / "out")
    with pytest.raises(SeaterBenchError, match="is also in"):
        merge_studies(scenario, str(CONFIG), [*folders, folders[0]], tmp_path / "out")
    with pytest.raises(SeaterBenchError, match="3 of its runs are in none of the folders"):
        merge_studies(scenario, str(CONFIG), folders[:2], tmp_path / "out")
    assert not (tmp_path / "out" / "runs.csv").exists()


def test_the_merge_script_is_one_line_and_exit_2_on_a_bad_folder(tmp_path):
    folders = _per_controller(tmp_path)
    shutil.rmtree(folders[1])
    script = [sys.executable, str(ROOT / "benchmarks" / "merge_studies.py"), str(CONFIG)]
    done = subprocess.run(
        [*script, *map(str, folders), "--out", str(tmp_path / "o")], capture_output=True, text=True
    )
    assert done.returncode == 2 and done.stderr.count("\n") == 1 and done.stderr.startswith("error:"), (
        done.stderr
    )
