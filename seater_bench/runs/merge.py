"""Several sweeps' tables as one study folder: the runs of each folder, every one a run of one
scenario (matched by run id to its expansion), in its expansion order, labelled with the
scenario's name and its named axes (`controller_name`, ...).

For studies once run one folder per controller (a config each) and now one config with a
controller axis: a block's run ids are those of its old config (named_axes.py), so the runs
already computed stand, with the cells of runs.csv copied as they are written, not recomputed.
The manifest is the scenario's, and keeps each source folder's own (when, where, what code)
under `merged_from`. A folder with batches keeps them; the merged folder has runs.csv only, as a
committed results folder does (docs/results-store.md).
"""

from __future__ import annotations

import csv
import io
import json
from collections.abc import Sequence
from pathlib import Path

from ..errors import SeaterBenchError
from ..files import atomic_write
from ..scenario.schema import Scenario
from ..scenario.spec import iter_planned, run_labels
from .runs_csv import check_results_folder, read_runs_csv
from .store import ResultStore

# What of each source's manifest the merged one keeps (the rest is the scenario's, or counts).
_SOURCE_FIELDS = ("scenario", "config_path", "code_hash", "started", "finished", "machine", "reference_solve")


def merge_studies(
    scenario: Scenario, config_path: str, sources: Sequence[str | Path], out: str | Path
) -> int:
    """Write `out`/runs.csv and manifest.json: the runs of `sources` as the study `scenario`
    (from `config_path`); return how many runs. SeaterBenchError, naming the folder and run, for
    a run the scenario does not have, a run in two sources, or a run of the scenario no source has."""
    import pandas as pd

    place = {planned.run_id: index for index, planned in enumerate(iter_planned(scenario))}
    labels = run_labels(scenario)
    frames, manifests = [], []
    found: dict[str, Path] = {}
    for source in map(Path, sources):
        check_results_folder(source)
        frame = read_runs_csv(source / "runs.csv", "runs.csv")
        text = pd.read_csv(source / "runs.csv", dtype=str, keep_default_na=False)  # cells as written
        for run_id in frame["run_id"]:
            if run_id not in place:
                raise SeaterBenchError(f"{source}: run {run_id} is not a run of {config_path}")
            if run_id in found:
                raise SeaterBenchError(f"{source}: run {run_id} is also in {found[run_id]}")
            found[run_id] = source
        frames.append(text)
        manifests.append(ResultStore(source, create=False).manifest())
    missing = [run_id for run_id in place if run_id not in found]
    if missing:
        raise SeaterBenchError(
            f"{config_path}: {len(missing)} of its runs are in none of the folders (the first: {missing[0]})"
        )
    table = pd.concat(frames, ignore_index=True).fillna("")
    order = table["run_id"].map(place)
    table = table.assign(scenario=scenario.name).iloc[order.argsort(kind="stable")].reset_index(drop=True)
    if labels is not None:
        positions = table["run_id"].map(place).to_numpy()
        for column in labels.columns:
            table[column] = labels.values(column, positions)
    folder = Path(out)
    folder.mkdir(parents=True, exist_ok=True)
    buffer = io.StringIO()
    table.to_csv(buffer, index=False, lineterminator="\n", quoting=csv.QUOTE_MINIMAL)
    atomic_write(folder / "runs.csv", lambda handle: handle.write(buffer.getvalue().encode()))
    manifest = _merged_manifest(scenario, config_path, manifests, len(table))
    atomic_write(
        folder / "manifest.json", lambda handle: handle.write(json.dumps(manifest, indent=2).encode())
    )
    return len(table)


def _merged_manifest(scenario: Scenario, config_path: str, sources: list[dict], runs: int) -> dict:
    first = sources[0]
    counts = {key: sum(int(m.get("runs", {}).get(key, 0)) for m in sources) for key in ("computed", "failed")}
    return {
        **{
            key: first[key]
            for key in ("format_version", "seater_bench_version", "casadi_version", "software")
            if key in first
        },
        "scenario": scenario.name,
        "config_path": config_path,
        "config": scenario.model_dump(mode="json"),
        "interrupted": any(m.get("interrupted", False) for m in sources),
        "runs": {"total": runs, **counts},
        "machine": first.get("machine", {}),
        "merged_from": [{key: m[key] for key in _SOURCE_FIELDS if key in m} for m in sources],
    }
