"""The report's cost at scale: figures cached by the content hash of their inputs, and a cell's
runs drawn as a few collections, not several artists a run."""

from concurrent.futures import ThreadPoolExecutor

import pytest

from seater_bench.runs.store import ResultStore
from seater_bench.runs.sweep import run_sweep
from tests.helpers import small_specs


@pytest.fixture(scope="module")
def folder(tmp_path_factory):
    specs = small_specs()[:8]  # dt 0.5: N 5 and 10, targets 0 and 1, seeds 0 and 1
    folder = tmp_path_factory.mktemp("swept")
    run_sweep(specs, ResultStore(folder), lambda: ThreadPoolExecutor(2))
    return folder


def _count_drawing(monkeypatch):
    """The plot calls a report makes, counted here: its figures drawn in this process."""
    from seater_bench.report import plots

    monkeypatch.setenv("SEATER_BENCH_FIGURE_WORKERS", "1")
    calls = []
    for name in ("plot_cell_paths", "plot_solve_times"):
        real = getattr(plots, name)
        monkeypatch.setattr(
            plots, name, lambda *a, _real=real, _name=name, **k: calls.append(_name) or _real(*a, **k)
        )
    return calls


def test_a_second_report_of_the_same_folder_draws_nothing_again(folder, monkeypatch, tmp_path):
    from seater_bench.report.html import build_report

    monkeypatch.setenv("SEATER_BENCH_FIGURE_CACHE", str(tmp_path / "cache"))
    calls = _count_drawing(monkeypatch)
    first = build_report([folder])
    assert sorted(calls) == ["plot_cell_paths", "plot_cell_paths", "plot_solve_times"]
    calls.clear()
    assert build_report([folder]).split("Generated")[1][20:] == first.split("Generated")[1][20:]
    assert calls == []  # every figure from the cache
    # Another batch (a rerun computed something): the figures are drawn again.
    store = ResultStore(folder)
    number = store.next_batch_number()
    records = store.batch_records(0)[:1]
    store.commit(number, records, [None])
    build_report([folder])
    assert sorted(calls) == ["plot_cell_paths", "plot_cell_paths", "plot_solve_times"]
    (store.batch_files()[number]).unlink()


def test_a_tables_digest_changes_with_any_value_name_type_or_order_of_its_rows():
    """frame_digest, a figure's key for the runs it draws: equal tables, equal digests; one value,
    one column's name or type, or the rows' order changed, another digest."""
    import pandas as pd

    from seater_bench.report.figure_cache import frame_digest

    table = pd.DataFrame({"run_id": ["a", "b", "c"], "dt_s": [0.5, 0.5, 0.1], "passed": [True, False, True]})
    same = [table.copy(), table.set_index("dt_s", drop=False)]  # the index is not an input
    assert {frame_digest(frame) for frame in [table, *same]} == {frame_digest(table)}
    changed = [
        table.assign(dt_s=[0.5, 0.5, 0.2]),
        table.assign(run_id=["a", "b", "d"]),
        table.rename(columns={"passed": "reached"}),
        table.astype({"dt_s": "float32"}),
        table.iloc[[1, 0, 2]].reset_index(drop=True),
        table.iloc[:2],
    ]
    digests = {frame_digest(frame) for frame in [table, *changed]}
    assert len(digests) == len(changed) + 1


def test_the_cache_can_be_turned_off(folder, monkeypatch):
    from seater_bench.report.html import build_report

    monkeypatch.setenv("SEATER_BENCH_FIGURE_CACHE", "off")
    calls = _count_drawing(monkeypatch)
    build_report([folder])
    build_report([folder])
    assert calls.count("plot_cell_paths") == 4


def test_figures_drawn_in_parallel_are_those_drawn_one_after_the_other(folder, monkeypatch):
    from seater_bench.report import figure_cache
    from seater_bench.report.html import build_report

    monkeypatch.setenv("SEATER_BENCH_FIGURE_CACHE", "off")
    forked = []
    real = figure_cache.ProcessPoolExecutor
    counted = lambda *a, **k: forked.append(a) or real(*a, **k)  # noqa: E731
    monkeypatch.setattr(figure_cache, "ProcessPoolExecutor", counted)
    reports = {}
    for workers in ("1", "2"):
        monkeypatch.setenv("SEATER_BENCH_FIGURE_WORKERS", workers)
        reports[workers] = build_report([folder]).split("Generated")[1][20:]
    assert forked == [(2,)]  # the second report's 3 figures on 2 processes, the first's on none
    assert reports["1"] == reports["2"]  # every PNG byte for byte


def test_a_figure_that_fails_in_a_drawing_process_fails_the_report_and_leaves_none(monkeypatch):
    import os
    import signal

    from seater_bench.report.figure_cache import cached_pngs

    monkeypatch.setenv("SEATER_BENCH_FIGURE_CACHE", "off")
    monkeypatch.setenv("SEATER_BENCH_FIGURE_WORKERS", "2")

    def fails():
        raise ValueError("no such column")

    import multiprocessing
    from concurrent.futures.process import BrokenProcessPool

    with pytest.raises(ValueError, match="no such column"):
        cached_pngs([("a", lambda: b"png"), ("b", fails)])
    assert multiprocessing.active_children() == []  # the drawing processes ended with the error
    with pytest.raises(BrokenProcessPool):  # a process that dies: an error, not a wait for ever
        cached_pngs([("a", lambda: b"png"), ("b", lambda: os.kill(os.getpid(), signal.SIGKILL))])
    assert multiprocessing.active_children() == []


@pytest.mark.parametrize("value", ["0", "two", "-1"])
def test_a_bad_number_of_figure_workers_is_one_line(value, monkeypatch):
    from seater_bench.errors import SeaterBenchError
    from seater_bench.report.figure_cache import cached_pngs

    monkeypatch.setenv("SEATER_BENCH_FIGURE_WORKERS", value)
    with pytest.raises(SeaterBenchError, match=rf"SEATER_BENCH_FIGURE_WORKERS: expected .*got '{value}'"):
        cached_pngs([("a", lambda: b"png")])


def test_a_cell_is_drawn_with_a_few_collections_whatever_its_runs(folder, monkeypatch, tmp_path):
    import matplotlib.pyplot as plt

    from seater_bench.report import plots
    from seater_bench.runs.runs_csv import load_results

    store = ResultStore(folder, create=False)
    runs = plots.with_stored(store, load_results(folder))
    cell = runs[runs["horizon"] == 5]
    counted = {}
    real_save = plots.save_figure

    def save(fig, path):
        ax_path, ax_v, ax_w = fig.axes
        counted.update(paths=len(ax_path.collections), v=len(ax_v.collections), lines=len(ax_v.lines))
        return real_save(fig, path)

    monkeypatch.setattr(plots, "save_figure", save)
    plots.plot_cell_paths(store, cell, tmp_path / "cell.png")
    plt.close("all")
    assert len(cell) == 4
    # Paths and final footprints: one collection each; v: one, and its two bounds as lines.
    assert counted == {"paths": 2, "v": 1, "lines": 2}
