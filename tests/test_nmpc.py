import numpy as np
import pytest

from seater_bench import SeaterBenchError, parse_scenario
from seater_bench.control import solver_options
from seater_bench.control.controller import NMPCController
from seater_bench.control.factory import build_controller
from seater_bench.control.ocp import Structure, _labels_to_shift
from seater_bench.control.protocol import StepProblem
from seater_bench.control.solver_options import RUNNABLE
from seater_bench.sim.closed_loop import simulate
from seater_bench.sim.trajectory import TIMING_ARRAYS
from tests.helpers import MINIMAL_YAML, MS, SQP_CONVERGED, spec_with


def first_plan(spec):
    controller = build_controller(Structure.of(spec))
    obstacles = np.array([(o.x, o.y, r) for o, r in zip(spec.obstacles, spec.keep_out_radii_m)]).reshape(
        -1, 3
    )
    start = np.array([0.2, -0.1, 0.3])  # not the start pose, so no constraint is trivially slack
    return controller.solve(StepProblem(start, np.array(spec.target), obstacles, spec.vehicle, None))


@pytest.mark.parametrize(
    "variant",
    [MS, {**MS, "solver": "fatrop"}, SQP_CONVERGED, {**MS, **SQP_CONVERGED, "qp_solver": "hpipm"}],
    ids=["ms-ipopt", "ms-fatrop", "ss-gn-sqp", "ms-gn-sqp-hpipm"],
)
def test_transcriptions_and_solvers_agree_on_the_optimal_plan(variant):
    # Straight target (1.5, 0): the plan must bend around the three obstacles, constraints active.
    reference = first_plan(spec_with({}, obstacles=True, target=(1.5, 0.0, 0.0)))
    plan = first_plan(spec_with(variant, obstacles=True, target=(1.5, 0.0, 0.0)))
    assert reference.success and plan.success, plan.status
    np.testing.assert_allclose(plan.controls, reference.controls, atol=2e-4)
    assert plan.cost == pytest.approx(reference.cost, rel=1e-5, abs=1e-7)


REACHING = {
    "ms-ipopt": MS,
    "ms-fatrop": {**MS, "solver": "fatrop"},
    "ss-rti-daqp": {"solver": "sqp_gn", "qp_solver": "daqp"},
    "ss-rti-qpoases": {"solver": "sqp_gn", "qp_solver": "qpoases"},
    "ss-rti-osqp": {"solver": "sqp_gn", "qp_solver": "osqp"},
    "ss-rti-piqp": {"solver": "sqp_gn", "qp_solver": "piqp"},
    "ms-rti-hpipm": {**MS, "solver": "sqp_gn", "qp_solver": "hpipm"},
    "ms-rti-daqp": {**MS, "solver": "sqp_gn", "qp_solver": "daqp"},
    "ms-rti-piqp-duals": {**MS, "solver": "sqp_gn", "qp_solver": "piqp", "warm_start_duals": True},
    "ss-ipopt-duals": {"warm_start_duals": True},
}


@pytest.mark.parametrize("variant", REACHING.values(), ids=REACHING.keys())
def test_each_solver_variant_reaches_the_goal_noise_free(variant):
    metrics = simulate(spec_with(variant)).metrics
    assert metrics["reached"] and metrics["solver_failures"] == 0 and metrics["passed"]
    assert metrics["position_error_m"] <= 0.05 and metrics["rotation_error_rad"] <= 0.05


def test_rti_keeps_the_margin_past_the_paper_obstacles():
    spec = spec_with({"solver": "sqp_gn", "qp_solver": "daqp"}, obstacles=True, extra="")
    spec = spec.model_copy(update={"horizon": 20})
    positions = simulate(spec).trajectory.true_states[:, :2]
    for obstacle, keep_out in zip(spec.obstacles, spec.keep_out_radii_m):
        distances = np.hypot(positions[:, 0] - obstacle.x, positions[:, 1] - obstacle.y)
        assert distances[1:].min() >= keep_out - 1e-6


def test_shared_solver_cache_leaks_no_warm_start_between_runs():
    # Dual and primal warm start are per run: the same spec gives the same trajectory whatever
    # the cached solver answered before.
    noise = "noise: {control_rel: 0.1, localisation_sigma_m: 0.02}\n"
    variant = {**MS, "solver": "sqp_gn", "qp_solver": "piqp", "warm_start_duals": True}
    first = simulate(spec_with(variant, obstacles=True, extra=noise))
    simulate(spec_with(variant, obstacles=True, target=(1.5, -1.5, 0.0), extra=noise))
    again = simulate(spec_with(variant, obstacles=True, extra=noise))
    for name, array in first.trajectory.as_arrays().items():
        if name not in TIMING_ARRAYS:
            np.testing.assert_array_equal(array, again.trajectory.as_arrays()[name], err_msg=name)


@pytest.mark.slow
def test_jit_compiles_once_and_reuses_the_cached_library(tmp_path, monkeypatch):
    monkeypatch.setenv("SEATER_BENCH_CACHE_DIR", str(tmp_path / "cache"))
    (tmp_path / "work").mkdir()
    monkeypatch.chdir(tmp_path / "work")  # nothing may be written here
    spec = spec_with({"solver": "sqp_gn", "qp_solver": "daqp", "jit": True}).model_copy(update={"horizon": 3})
    first = build_controller(Structure.of(spec))
    second = build_controller(Structure.of(spec))  # a new build, as in another process
    assert first.compiled_now and not second.compiled_now
    assert len(list((tmp_path / "cache").rglob("*.so"))) == 1
    assert not list((tmp_path / "work").iterdir()) and isinstance(second, NMPCController)
    plain = spec.model_copy(update={"controller": spec.controller.model_copy(update={"jit": False})})
    compiled, interpreted = simulate(spec), simulate(plain)
    assert compiled.metrics["solver_failures"] == 0
    np.testing.assert_allclose(compiled.trajectory.true_states, interpreted.trajectory.true_states, atol=1e-9)


def test_dual_shift_maps_each_stage_to_the_next():
    labels = [("x0", 0, 0), ("obs", 1, 0), ("obs", 1, 1), ("obs", 2, 0), ("obs", 2, 1)]
    assert list(_labels_to_shift(labels)) == [0, 3, 4, 3, 4]


@pytest.mark.parametrize(
    "controller, message",
    [
        ("{solver: fatrop}", "solver fatrop needs transcription: multiple_shooting"),
        ("{solver: sqp_gn}", "solver sqp_gn needs a qp_solver"),
        ("{solver: sqp_gn, qp_solver: hpipm}", "qp_solver hpipm needs transcription: multiple_shooting"),
        ("{qp_solver: daqp}", "qp_solver is only used by solver sqp_gn"),
        ("{solver: sqp_gn, qp_solver: gurobi}", "controller.qp_solver"),
        ("{transcription: direct_collocation}", "controller.transcription"),
    ],
)
def test_impossible_controller_combinations_name_the_key(controller, message):
    with pytest.raises(SeaterBenchError, match=r"bad.yaml:\d+: controller") as error:
        parse_scenario(MINIMAL_YAML + f"controller: {controller}\n", "bad.yaml")
    assert message in str(error.value)


def test_a_missing_qp_plugin_is_a_clear_error(monkeypatch):
    monkeypatch.setattr(solver_options, "has_plugin", lambda kind, name: name != "daqp")
    with pytest.raises(SeaterBenchError, match="qp_solver daqp: this CasADi build has no such QP plugin"):
        parse_scenario(MINIMAL_YAML + "controller: {solver: sqp_gn, qp_solver: daqp}\n", "bad.yaml", RUNNABLE)
