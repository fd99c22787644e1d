"""The scenario's `store:` section: whose trajectories a sweep keeps (metrics always), and a
rerun with a wider policy computing only the trajectories that are missing."""

from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pytest

from seater_bench import expand, parse_scenario
from seater_bench.errors import SeaterBenchError
from seater_bench.runs.runs_csv import load_results
from seater_bench.runs.store import ResultStore
from seater_bench.runs.sweep import run_sweep
from seater_bench.scenario.store_schema import Retention, StoreSection
from tests.helpers import SMALL

POLICIES = {
    "all": {},
    "failed": {},
    "none": {},
    "sample-share": {"share": 0.5, "seed": 3},
    "sample-first": {"first_seeds": 1},
}


def _retention(name: str) -> Retention:
    section = StoreSection(trajectories=name.split("-")[0], **POLICIES[name])
    return Retention(section, [0, 1])


@pytest.fixture(scope="module")
def specs():
    return expand(parse_scenario(SMALL))[:8]  # dt 0.5: N 5 and 10, targets 0 and 1, seeds 0 and 1


def _sweep(specs, folder, retention):
    return run_sweep(specs, ResultStore(folder), lambda: ThreadPoolExecutor(2), retention=retention)


@pytest.fixture(scope="module")
def swept(specs, tmp_path_factory):
    """Each policy's sweep of the same runs, and the folder it wrote."""
    folders = {}
    for name in POLICIES:
        folder = tmp_path_factory.mktemp(name)
        assert _sweep(specs, folder, _retention(name)).computed == len(specs)
        folders[name] = folder
    return folders


def _expected(name, spec, passed):
    return _retention(name).wants(spec.run_id, spec.seed, passed)


@pytest.mark.parametrize("name", list(POLICIES))
def test_each_policy_round_trips(name, specs, swept):
    store = ResultStore(swept[name], create=False)
    table = load_results(swept[name]).set_index("run_id")
    full = ResultStore(swept["all"], create=False)
    stored = store.index().has_trajectory([s.run_id for s in specs])
    for spec, kept in zip(specs, stored, strict=True):
        passed = bool(table.loc[spec.run_id, "passed"])
        assert table.loc[spec.run_id, "status"] == "ok"  # metrics always kept
        assert store.finished(spec.run_id) is not None
        assert kept == _expected(name, spec, passed), (name, spec.seed, passed)
        if kept:
            arrays, reference = store.load_trajectory(spec.run_id), full.load_trajectory(spec.run_id)
            assert arrays.keys() == reference.keys()
            for key in ("true_states", "measured_states", "commanded", "applied"):  # not timings
                np.testing.assert_array_equal(arrays[key], reference[key])
        else:
            with pytest.raises(FileNotFoundError):
                store.load_trajectory(spec.run_id)
    # The index a reader rebuilds from the batches says the same as the one the sweep saved.
    (swept[name] / ".index.parquet").unlink(missing_ok=True)
    again = ResultStore(swept[name], create=False).index().has_trajectory([s.run_id for s in specs])
    assert list(again) == list(stored)


def test_none_keeps_no_trajectory_column(swept):
    import pyarrow.parquet as pq

    for path in (swept["none"] / "batches").glob("*.parquet"):
        names = pq.read_schema(path).names
        assert not [n for n in names if n.startswith("t.")] and "metrics" in names


def test_a_wider_policy_computes_only_the_missing_trajectories(specs, tmp_path):
    first = _sweep(specs, tmp_path, _retention("sample-first"))
    assert first.computed == len(specs)
    wider = _sweep(specs, tmp_path, _retention("all"))
    seed_1 = sum(spec.seed == 1 for spec in specs)
    assert (wider.computed, wider.reused) == (seed_1, len(specs) - seed_1)
    store = ResultStore(tmp_path, create=False)
    assert store.index().has_trajectory([s.run_id for s in specs]).all()
    assert _sweep(specs, tmp_path, _retention("all")).computed == 0
    # A narrower one keeps what is stored and computes nothing.
    assert _sweep(specs, tmp_path, _retention("none")).computed == 0
    assert ResultStore(tmp_path, create=False).index().has_trajectory([s.run_id for s in specs]).all()
    assert len(load_results(tmp_path)) == len(specs)


def test_the_store_section_is_not_part_of_a_run():
    plain = expand(parse_scenario(SMALL))
    kept = expand(parse_scenario(SMALL + "store: {trajectories: sample, first_seeds: 1}\n"))
    assert [s.run_id for s in plain] == [s.run_id for s in kept]
    assert "store" not in plain[0].model_dump()


@pytest.mark.parametrize(
    "section, fragment",
    [
        ("{trajectories: sample}", "exactly one of share or first_seeds"),
        ("{trajectories: sample, share: 0.5, first_seeds: 2}", "exactly one of share or first_seeds"),
        ("{trajectories: none, share: 0.5}", "share is for trajectories: sample"),
        ("{trajectories: some}", "trajectories"),
        ("{trajectories: sample, share: 1.5}", "share"),
    ],
)
def test_a_bad_store_section_is_one_error(section, fragment):
    with pytest.raises(SeaterBenchError, match=fragment):
        parse_scenario(SMALL + f"store: {section}\n")


def test_a_seeded_share_is_about_its_share_and_the_same_each_time():
    section = StoreSection(trajectories="sample", share=0.25, seed=7)
    ids = [f"{i:016x}" for i in range(4000)]
    drawn = [section.drawn(run_id) for run_id in ids]
    assert 0.22 < np.mean(drawn) < 0.28
    assert drawn == [section.drawn(run_id) for run_id in ids]
    other = StoreSection(trajectories="sample", share=0.25, seed=8)
    assert drawn != [other.drawn(run_id) for run_id in ids]


@pytest.fixture(scope="module")
def partial(tmp_path_factory):
    """A sweep of SMALL's dt 0.5 runs that keeps the trajectories of seed 0 only, with its manifest."""
    from seater_bench.runs.manifest import sweep_manifest

    scenario = parse_scenario(SMALL + "store: {trajectories: sample, first_seeds: 1}\n")
    specs = expand(scenario)[:8]
    folder = tmp_path_factory.mktemp("partial")
    retention = Retention(scenario.store, scenario.noise.seed_list())
    run_sweep(
        specs,
        ResultStore(folder),
        lambda: ThreadPoolExecutor(2),
        manifest=sweep_manifest(scenario, "small.yaml"),
        retention=retention,
    )
    return folder


def test_the_report_names_the_runs_without_a_trajectory(partial):
    from seater_bench.report.html import build_report

    page = build_report([partial])
    assert "4 of 8 finished runs have no trajectory (store.trajectories: sample)" in page
    assert "0.5/5 (2 of 4), 0.5/10 (2 of 4)" in page  # each cell's count


def test_plot_draws_only_the_runs_with_a_trajectory_and_says_so(partial, tmp_path, monkeypatch):
    from seater_bench.report import plots

    drawn = []
    real = plots.load_runs

    def spy(store, run_ids):
        run_ids = list(run_ids)
        drawn.append(run_ids)
        return real(store, run_ids)

    monkeypatch.setattr(plots, "load_runs", spy)
    notes: list[str] = []
    written = plots.plot_sweep(partial, tmp_path, notes)
    assert written and len(notes) == 1 and "4 of 8 finished runs have no trajectory" in notes[0]
    stored = ResultStore(partial, create=False).index()
    asked = [run_id for ids in drawn for run_id in ids]
    assert asked and stored.has_trajectory(asked).all()  # never asks for a run it cannot draw


def test_plot_and_compare_on_the_command_line_say_so(partial):
    from typer.testing import CliRunner

    from seater_bench.cli import app

    plotted = CliRunner().invoke(app, ["plot", str(partial), "--out", str(partial / "pngs")])
    assert plotted.exit_code == 0, plotted.output
    assert "note: 4 of 8 finished runs have no trajectory" in plotted.output
    compared = CliRunner().invoke(app, ["compare", str(partial), str(partial)])
    assert compared.exit_code == 0, compared.output
    assert "without a stored trajectory: 4 in A, 4 in B" in " ".join(compared.output.split())
