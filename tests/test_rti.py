"""The compiled real-time iteration (seater_bench/control/rti: sqp_gn + daqp + jit)."""

import ctypes
import os
import warnings
from pathlib import Path

import numpy as np
import pytest

from seater_bench import SeaterBenchError, load_scenario, run_spec, solver_stack
from seater_bench.control import codegen, rti
from seater_bench.control.factory import build_controller
from seater_bench.control.guesses import shifted
from seater_bench.control.model import euler_step
from seater_bench.control.ocp import Structure, transcribe
from seater_bench.control.protocol import StepProblem
from seater_bench.control.rti import CompiledRTI
from seater_bench.control.sqp import GaussNewtonSQP
from seater_bench.sim.closed_loop import RunTimeout, simulate
from tests.helpers import cluttered, spec_with

CONFIGS = Path(__file__).resolve().parent.parent / "configs"
COMPILED = {"solver": "sqp_gn", "qp_solver": "daqp", "jit": True}
PLUGIN = {"solver": "sqp_gn", "qp_solver": "daqp"}  # the same method through CasADi's daqp plugin


@pytest.fixture(autouse=True)
def _cache(tmp_path_factory, monkeypatch):
    monkeypatch.setenv("SEATER_BENCH_CACHE_DIR", str(tmp_path_factory.getbasetemp() / "rti-cache"))
    # Every warning of the C sources is an error here (make test-sanitize adds its flags).
    monkeypatch.setenv(rti.CFLAGS_ENV, f"-Wall -Wextra -Werror {os.environ.get(rti.CFLAGS_ENV, '')}".strip())


def _obstacles(spec):
    return np.array([(o.x, o.y, r) for o, r in zip(spec.obstacles, spec.keep_out_radii_m)]).reshape(-1, 3)


def _plans(fields: dict, guess=None, duals=None, start=(0.2, -0.1, 0.3), obstacles=True):
    specs = [
        spec_with({**base, **fields}, obstacles=obstacles, target=(1.5, 0.0, 0.0))
        for base in (PLUGIN, COMPILED)
    ]
    specs = [s.model_copy(update={"horizon": 20}) for s in specs]
    plugin, compiled = (build_controller(Structure.of(s)) for s in specs)
    assert isinstance(compiled, CompiledRTI) and isinstance(plugin, GaussNewtonSQP)
    args = (np.array(start), np.array(specs[0].target), _obstacles(specs[0]), specs[0].vehicle, guess, duals)
    return plugin.solve(StepProblem(*args)), compiled.solve(StepProblem(*args)), compiled


@pytest.mark.parametrize(
    "fields, from_other_controls",
    [
        pytest.param({}, False, id="rti"),
        pytest.param({}, True, id="rti-from-other-controls", marks=pytest.mark.slow),
        pytest.param({"terminal_Q": [5.0, 5.0, 1.0]}, True, id="terminal-weight", marks=pytest.mark.slow),
        pytest.param({"sqp_max_iter": 50, "sqp_tol": 1e-10}, False, id="converged"),
    ],
)
def test_same_qp_gives_the_same_plan_as_the_daqp_plugin(fields, from_other_controls):
    # From controls away from zero too (that cross the keep-outs' linearisation): at u = 0 the
    # Euler step's Jacobian in x is the identity, which would hide a wrongly chained sensitivity.
    guess = np.random.default_rng(0).uniform(-0.3, 0.3, (20, 2)) if from_other_controls else None
    reference, plan, _ = _plans(fields, guess=guess)
    assert reference.success and plan.success
    assert plan.iterations == reference.iterations
    np.testing.assert_allclose(plan.controls, reference.controls, rtol=0, atol=1e-9)
    assert plan.cost == pytest.approx(reference.cost, rel=1e-9)
    for mine, theirs in zip(plan.duals, reference.duals):  # CasADi's sign convention, same layout
        np.testing.assert_allclose(mine, theirs, rtol=0, atol=1e-7)


def test_active_set_warm_start_saves_qp_iterations_and_changes_nothing_else():
    # The next step of a closed loop: the pose after u_0, the plan and its duals shifted one stage.
    # (Obstacle-free: with the paper's obstacles the shifted working set is often a poor start,
    # see results/rti-history.md.)
    fields, start = {"warm_start_duals": True}, np.array([0.2, -0.1, 0.3])
    _, first, _ = _plans(fields, start=start, obstacles=False)
    following, guess = euler_step(start, first.controls[0], 0.5), shifted(first.controls)
    _, cold, controller = _plans(fields, guess=guess, start=following, obstacles=False)
    cold_iterations = controller.last_qp_iterations
    warm_reference, warm, controller = _plans(
        fields, guess=guess, duals=first.duals, start=following, obstacles=False
    )
    assert controller.last_qp_iterations < cold_iterations
    np.testing.assert_allclose(warm.controls, cold.controls, rtol=0, atol=1e-9)
    np.testing.assert_allclose(warm.controls, warm_reference.controls, rtol=0, atol=1e-9)
    lin, qp = controller.last_phase_times
    assert 0 < lin < warm.solve_time_s and 0 < qp < warm.solve_time_s


def test_the_second_guess_is_taken_where_the_plan_switches_sides_and_changes_nothing_else():
    # The stalled cell of make bench: in front of the obstacles the plan switches sides from step
    # to step, so the previous working set is often a poor start and the one of two steps back a
    # good one. Each step is solved again from its recorded warm start, with and without it.
    spec = run_spec(load_scenario(CONFIGS / "obstacles.yaml"), 0.5, 20, 0, 0)
    spec = spec.model_copy(
        update={"controller": spec.controller.model_copy(update={**COMPILED, "warm_start_duals": True})}
    )
    controller = build_controller(Structure.of(spec))
    loop = controller.run_closed_loop(spec, None)
    args = (np.array(spec.target), _obstacles(spec), spec.vehicle)
    fewer = 0
    for k in range(loop.steps):
        plan, duals = loop.warm_start(k)
        if duals is None or duals.earlier is None:
            continue
        guess = shifted(plan)  # the "shifted" initial guess, as the loop's
        both = controller.solve(StepProblem(loop.measured_states[k], *args, guess, duals))
        with_both = controller.last_qp_iterations
        first_only = controller.solve(StepProblem(loop.measured_states[k], *args, guess, tuple(duals)))
        fewer += with_both < controller.last_qp_iterations
        assert with_both <= controller.last_qp_iterations + 3  # a poor second guess costs no iterations
        np.testing.assert_allclose(both.controls, first_only.controls, rtol=0, atol=1e-9)
        np.testing.assert_array_equal(both.controls[0], loop.commanded[k])  # the replay is the step
    assert fewer >= 2


def test_a_solve_does_not_depend_on_what_the_controller_solved_before():
    spec = spec_with({**COMPILED, "warm_start_duals": True}, obstacles=True).model_copy(
        update={"horizon": 15}
    )
    controller = build_controller(Structure.of(spec))
    args = (np.array(spec.target), _obstacles(spec), spec.vehicle, None)
    first = controller.solve(StepProblem(np.array([0.2, -0.1, 0.3]), *args))
    controller.solve(StepProblem(np.array([0.6, 0.2, -1.0]), *args))
    again = controller.solve(StepProblem(np.array([0.2, -0.1, 0.3]), *args))
    np.testing.assert_array_equal(first.controls, again.controls)
    for a, b in zip(first.duals, again.duals):
        np.testing.assert_array_equal(a, b)


# Two cells of `make bench` (seed 0). Not every cell and seed is this close: where the robot
# stalls in front of the obstacles its final position moves by centimetres with any change of
# the solver, and a run that reaches the goal stops anywhere inside the 5 cm goal tolerance
# (docs/rti.md).
@pytest.mark.slow
@pytest.mark.parametrize(
    "config, dt, horizon, target_index, seed",
    [("obstacles.yaml", 0.5, 20, 0, 0), ("no obstacles", 0.1, 25, 0, 0)],
)
def test_closed_loop_matches_paper_style_ipopt_within_a_centimetre(config, dt, horizon, target_index, seed):
    scenario = load_scenario(CONFIGS / "obstacles.yaml")
    if config == "no obstacles":
        scenario = scenario.model_copy(update={"obstacles": []})
    paper = run_spec(scenario, dt, horizon, target_index, seed)
    fast = paper.model_copy(
        update={"controller": paper.controller.model_copy(update={**COMPILED, "warm_start_duals": True})}
    )
    reference, result = simulate(paper).metrics, simulate(fast).metrics
    assert result["solver_failures"] == 0
    assert abs(result["position_error_m"] - reference["position_error_m"]) <= 0.01
    assert (result["reached"], result["passed"]) == (reference["reached"], reference["passed"])
    again = simulate(fast).trajectory
    np.testing.assert_array_equal(simulate(fast).trajectory.true_states, again.true_states)


def test_without_a_c_compiler_the_build_is_one_clear_error(tmp_path, monkeypatch):
    monkeypatch.setenv("SEATER_BENCH_CACHE_DIR", str(tmp_path / "empty-cache"))
    monkeypatch.delenv("CC", raising=False)
    monkeypatch.setattr(codegen.shutil, "which", lambda name: None)
    spec = spec_with(COMPILED).model_copy(update={"horizon": 4})
    with pytest.raises(SeaterBenchError, match="no C compiler found"):
        build_controller(Structure.of(spec))


@pytest.mark.parametrize(
    "config, dt, horizon, target_index",
    [
        pytest.param("table1.yaml", 0.1, 10, 0, marks=pytest.mark.slow),
        pytest.param("obstacles.yaml", 0.1, 15, 0, marks=pytest.mark.slow),
        pytest.param("table1.yaml", 0.5, 5, 2, marks=pytest.mark.slow),
        ("obstacles.yaml", 0.5, 20, 0),  # stalled: the second guess is taken (test above)
    ],
)
def test_the_closed_loop_in_c_gives_the_python_loops_trajectory(
    config, dt, horizon, target_index, monkeypatch
):
    spec = run_spec(load_scenario(CONFIGS / config), dt, horizon, target_index, 2)
    controller = spec.controller.model_copy(update={**COMPILED, "warm_start_duals": True})
    spec = spec.model_copy(update={"controller": controller})
    compiled = simulate(spec)
    assert compiled.metrics["steps"] > 5
    python = simulate(spec, accelerate=False)  # closed_loop.py's Python loop
    timings = {"solve_times", "cpu_solve_times", "phase_times", "replay_steps", "replay_times"}
    for name, array in compiled.trajectory.as_arrays().items():
        if name not in timings:
            np.testing.assert_array_equal(array, python.trajectory.as_arrays()[name], err_msg=name)
        else:
            assert array.shape == python.trajectory.as_arrays()[name].shape, name
    assert compiled.metrics["passed"] == python.metrics["passed"]


@pytest.mark.parametrize(  # fewer than the discs, and more (parked slots)
    "max_obstacles", [3, pytest.param(8, marks=pytest.mark.slow), pytest.param(80, marks=pytest.mark.slow)]
)
def test_the_closed_loop_in_c_chooses_the_python_loops_obstacles(max_obstacles, monkeypatch):
    spec = cluttered({**COMPILED, "warm_start_duals": True, "max_obstacles": max_obstacles}, seed=3)
    compiled = simulate(spec)
    assert compiled.metrics["steps"] > 5
    python = simulate(spec, accelerate=False)
    for name, array in compiled.trajectory.as_arrays().items():
        if "time" not in name and "replay" not in name:
            np.testing.assert_array_equal(array, python.trajectory.as_arrays()[name], err_msg=name)


def test_the_closed_loop_in_c_keeps_the_wall_clock_limit():
    spec = run_spec(load_scenario(CONFIGS / "table1.yaml"), 0.1, 10, 0, 0)
    spec = spec.model_copy(update={"controller": spec.controller.model_copy(update=COMPILED)})
    with pytest.raises(RunTimeout, match=r"step 0\)"):
        simulate(spec, timeout_s=0.0)


def test_a_cached_build_knows_the_layout_of_the_transcribed_ocp():
    spec = spec_with({**COMPILED, "warm_start_duals": True}, obstacles=True).model_copy(update={"horizon": 7})
    controller = build_controller(Structure.of(spec))  # compiled or cached: no symbols either way
    layout, ocp = controller.ocp, transcribe(Structure.of(spec))
    for name in ("control_index", "shift_w", "shift_g", "lbg", "ubg"):
        np.testing.assert_array_equal(getattr(layout, name), getattr(ocp, name), err_msg=name)
    assert layout.w.shape == ocp.w.shape  # the symbols, transcribed on first use


def test_a_casadi_without_daqp_is_one_clear_error(monkeypatch, tmp_path):
    from types import SimpleNamespace

    fake = SimpleNamespace(__file__=str(tmp_path / "casadi" / "__init__.py"), __version__="0.0")
    monkeypatch.setattr(rti.toolchain, "ca", fake)
    with pytest.raises(SeaterBenchError, match="ships no DAQP headers/library"):
        rti.daqp_flags()


def test_an_unverified_casadi_falls_back_to_the_daqp_plugin_with_one_line(monkeypatch):
    monkeypatch.setattr(solver_stack, "casadi_version", lambda: "9.9.9")
    monkeypatch.setattr(rti.toolchain, "_FALLBACK_WARNINGS", set())
    spec = spec_with(COMPILED).model_copy(update={"horizon": 4})
    with pytest.warns(rti.UnverifiedDAQPWarning) as caught:
        controller = build_controller(Structure.of(spec))
    assert type(controller) is GaussNewtonSQP and controller.structure.controller.qp_solver == "daqp"
    assert len(caught) == 1
    line = warnings.formatwarning(caught[0].message, caught[0].category, caught[0].filename, caught[0].lineno)
    assert line.count("\n") == 1 and "CasADi 9.9.9" in line and "daqp plugin" in line
    with warnings.catch_warnings(record=True) as again:
        warnings.simplefilter("always")
        build_controller(Structure.of(spec.model_copy(update={"horizon": 5})))
    assert not again  # once per process
    with pytest.raises(SeaterBenchError, match="CasADi 9.9.9's bundled DAQP is not verified"):
        CompiledRTI(Structure.of(spec))  # never built on an unverified DAQP, even when asked


def test_daqp_headers_other_than_the_verified_ones_fall_back_too(monkeypatch):
    monkeypatch.setitem(rti.VERIFIED_DAQP, rti.casadi_version(), "0" * 64)
    monkeypatch.setattr(rti.toolchain, "_FALLBACK_WARNINGS", set())
    spec = spec_with(COMPILED).model_copy(update={"horizon": 4})
    with pytest.warns(rti.UnverifiedDAQPWarning, match="DAQP headers under .* differ"):
        assert type(build_controller(Structure.of(spec))) is GaussNewtonSQP


def test_the_daqp_of_the_locked_casadi_is_verified():
    assert rti.unverified_daqp() is None


def test_a_ctypes_mirror_that_differs_from_the_c_struct_is_an_error(monkeypatch):
    class Shorter(ctypes.Structure):  # SolveInputs without its last field
        _fields_ = rti.SolveInputs._fields_[:-1]

    class Call(ctypes.Structure):
        _fields_ = [("inputs", Shorter), ("outputs", rti.SolveOutputs)]

    monkeypatch.setattr(rti, "SolveCall", Call)
    spec = spec_with(COMPILED).model_copy(update={"horizon": 4})
    with pytest.raises(RuntimeError, match="C layout of Call .* differs from its ctypes mirror"):
        build_controller(Structure.of(spec))


def _moving_spec(config: str, prediction: str, fields: dict | None = None):
    from seater_bench.scenario.spec import expand

    specs = expand(load_scenario(CONFIGS / config))
    spec = next(s for s in specs if s.controller.obstacle_prediction == prediction and s.horizon == 20)
    return spec.model_copy(
        update={"controller": spec.controller.model_copy(update={**COMPILED, **(fields or {})})}
    )


@pytest.mark.parametrize("from_other_controls", [pytest.param(False, marks=pytest.mark.slow), True])
def test_per_stage_obstacle_centres_give_the_daqp_plugins_plan(from_other_controls):
    from seater_bench.control.prediction import ObstaclePredictor

    spec = _moving_spec("moving.yaml", "oracle")
    plugin_spec = spec.model_copy(update={"controller": spec.controller.model_copy(update={"jit": False})})
    compiled, plugin = (build_controller(Structure.of(s)) for s in (spec, plugin_spec))
    assert isinstance(compiled, CompiledRTI) and isinstance(plugin, GaussNewtonSQP)
    predictor = ObstaclePredictor(spec)
    for _ in range(8):  # the disc 3.2 m/s further on: its predictions cross the straight line
        rows = predictor.parameters()
    rows[:, 3:] += np.tile([0.0, 1.0], spec.horizon)
    assert np.ptp(rows[0, 4::2]) > 0.5  # each stage its own centre
    guess = np.random.default_rng(1).uniform(-0.3, 0.3, (spec.horizon, 2)) if from_other_controls else None
    args = (np.array([0.8, -0.05, 0.1]), np.array(spec.target), rows, spec.vehicle, guess, None)
    reference, plan = plugin.solve(StepProblem(*args)), compiled.solve(StepProblem(*args))
    assert reference.success and plan.success
    np.testing.assert_allclose(plan.controls, reference.controls, rtol=0, atol=1e-9)
    assert plan.cost == pytest.approx(reference.cost, rel=1e-9)
    # The stages' own centres decide: held at the centre now, the plan is another one.
    held = rows.copy()
    held[:, 3:] = np.tile(rows[:, :2], spec.horizon)
    assert (
        np.abs(compiled.solve(StepProblem(args[0], args[1], held, *args[3:])).controls - plan.controls).max()
        > 1e-3
    )


@pytest.mark.parametrize(
    "config, prediction",
    [
        ("moving.yaml", "constant_velocity"),
        pytest.param("moving.yaml:overtaking", "oracle", marks=pytest.mark.slow),
    ],
)
def test_the_closed_loop_in_c_with_moving_obstacles_gives_the_python_loops_trajectory(
    config, prediction, monkeypatch
):
    spec = _moving_spec(config, prediction)  # the overtaking corridor: max_obstacles 5 of its discs
    compiled = simulate(spec)
    assert compiled.metrics["steps"] > 5
    python = simulate(spec, accelerate=False)  # closed_loop.py's Python loop
    for name, array in compiled.trajectory.as_arrays().items():
        if "time" not in name and "replay" not in name:
            np.testing.assert_array_equal(array, python.trajectory.as_arrays()[name], err_msg=name)
    assert compiled.metrics["passed"] == python.metrics["passed"]
