import subprocess
import sys

from typer.testing import CliRunner

from seater_bench.cli import app
from tests.helpers import MINIMAL_YAML, write

runner = CliRunner()


def test_validate_good_and_bad_files(tmp_path):
    good = write(tmp_path, "good.yaml", MINIMAL_YAML)
    result = runner.invoke(app, ["validate", str(good)])
    assert result.exit_code == 0 and "ok:" in result.output
    bad_cases = {
        "unknown.yaml": (MINIMAL_YAML + "colour: red\n", "colour"),
        "negative_dt.yaml": (MINIMAL_YAML.replace("[0.5]", "[-0.5]"), "grid.dt_s[0]"),
        "zero_n.yaml": (MINIMAL_YAML.replace("[10]", "[0]"), "grid.horizon[0]"),
        "covered.yaml": (MINIMAL_YAML + "obstacles: [{x: 0, y: 0, diameter_m: 0.5}]\n", "obstacles[0]"),
    }
    for name, (text, key) in bad_cases.items():
        bad = write(tmp_path, name, text)
        result = runner.invoke(app, ["validate", str(good), str(bad), str(good)])
        assert result.exit_code == 2, name
        lines = [line for line in result.stderr.splitlines() if line.strip()]
        assert len(lines) == 1 and str(bad) in lines[0] and key in lines[0], result.stderr
        assert "Traceback" not in result.output


def test_validate_counts_the_runs_without_building_one(tmp_path, monkeypatch):
    # A million runs (100 dt x 100 N x 100 seeds): counted from the grid (spec.count_runs), no spec
    # built. make test measures the same in a real process within 200 MB (test_hardening).
    import seater_bench.scenario.spec as spec_module

    def no_specs(*args, **kwargs):
        raise AssertionError("validate built run specs")

    for name in ("iter_specs", "iter_planned", "expand"):
        monkeypatch.setattr(spec_module, name, no_specs)
    grid = "grid:\n  dt_s: [" + ", ".join(f"0.{i:03d}1" for i in range(1, 101)) + "]\n"
    grid += "  horizon: [" + ", ".join(str(n) for n in range(1, 101)) + "]\n"
    text = MINIMAL_YAML.replace("grid:\n  dt_s: [0.5]\n  horizon: [10]\n", grid)
    config = write(tmp_path, "million.yaml", text + "stop: {max_time_s: 1.0}\nnoise: {seeds: 100}\n")
    result = runner.invoke(app, ["validate", str(config)])
    assert result.exit_code == 0 and "(1000000 runs)" in result.output, result.output


def test_run_prints_metrics_and_writes_plot(tmp_path):
    config = write(tmp_path, "run.yaml", MINIMAL_YAML)
    plot = tmp_path / "out" / "run.png"
    result = runner.invoke(app, ["run", str(config), "--dt", "0.5", "--horizon", "10", "--plot", str(plot)])
    assert result.exit_code == 0, result.output
    assert "position_error_m" in result.output and "verdict: PASS" in result.output
    assert plot.stat().st_size > 10_000 and plot.read_bytes()[:4] == b"\x89PNG"


def test_run_user_errors_exit_2(tmp_path):
    config = write(tmp_path, "run.yaml", MINIMAL_YAML)
    result = runner.invoke(app, ["run", str(config), "--target", "3"])
    assert result.exit_code == 2 and "target index 3 is out of range" in result.stderr
    result = runner.invoke(app, ["run", str(tmp_path / "missing.yaml")])
    assert result.exit_code == 2 and "cannot read scenario file" in result.stderr


def test_module_entry_point_help():
    # A real process through `python -m`, not only the typer app object.
    for command in ([], ["run"], ["validate"]):
        done = subprocess.run(
            [sys.executable, "-m", "seater_bench", *command, "--help"], capture_output=True, text=True
        )
        assert done.returncode == 0 and "Usage" in done.stdout


def test_sweep_configs_reports_through_callbacks_and_prints_nothing(tmp_path, capsys):
    from concurrent.futures import ThreadPoolExecutor

    from seater_bench.runs.executors import ExecutorFactory
    from seater_bench.runs.runs_csv import load_results
    from seater_bench.runs.study import sweep_configs

    config = write(tmp_path, "two.yaml", MINIMAL_YAML + "noise: {seeds: 2}\n")
    out = tmp_path / "out"
    (planned,) = sweep_configs([config], out=out, dry_run=True)
    assert planned.report is None and planned.preview.pending == 2 and not out.exists()
    events = []
    threads = ExecutorFactory(lambda runs: ThreadPoolExecutor(1), 1, "1 thread")
    (done,) = sweep_configs(
        [config],
        out=out,
        make_executor=threads,
        on_start=lambda sweep, where: events.append(("start", sweep.runs, where)),
        on_record=lambda record, reused: events.append(("record", reused)),
        on_finish=lambda sweep: events.append(("finish", sweep.report.computed)),
    )
    assert events == [("start", 2, "1 thread"), ("record", False), ("record", False), ("finish", 2)]
    assert done.folder == out and len(load_results(out)) == 2
    (again,) = sweep_configs([config], out=out, dry_run=True)
    assert again.preview.pending == 0 and [reused for _, reused in again.preview.first] == [True, True]
    assert capsys.readouterr() == ("", "")  # the library prints nothing


def test_a_user_error_is_its_text_verbatim_off_a_terminal(capsys):
    """print_error off a terminal: the message as it is, no markup or emoji codes read into it
    (on a terminal, rich prints it escaped and with emoji=False)."""
    from seater_bench.cli.app import print_error

    print_error("pip install 'seater-bench[dask]' :warning: a:b:c")
    assert capsys.readouterr().err == "error: pip install 'seater-bench[dask]' :warning: a:b:c\n"
