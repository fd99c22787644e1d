"""The C loop's allow-list (control/rti/coverage.py): every RunSpec field classified, anything
else refused, and on the specs it covers the C loop gives the Python loop's trajectory bit for bit."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from seater_bench import load_scenario, run_spec
from seater_bench.control import rti
from seater_bench.control.rti import coverage
from seater_bench.scenario.schema import Obstacle
from seater_bench.sim.closed_loop import simulate
from seater_bench.sim.trajectory import TIMING_ARRAYS

CONFIGS = Path(__file__).resolve().parent.parent / "configs"


@pytest.fixture(autouse=True)
def _cache(tmp_path_factory, monkeypatch):
    monkeypatch.setenv("SEATER_BENCH_CACHE_DIR", str(tmp_path_factory.getbasetemp() / "rti-cache"))
    monkeypatch.setenv(rti.CFLAGS_ENV, f"-Wall -Wextra -Werror {os.environ.get(rti.CFLAGS_ENV, '')}".strip())


def fast_spec(**update):
    """A table1-fast run (the compiled RTI, whole loop in C) at dt 0.1, N 10, with K = 3 slots so
    that any number of obstacles keeps one build."""
    spec = run_spec(load_scenario(f"{CONFIGS}/table1.yaml:fast"), 0.1, 10, 1, 0)
    controller = spec.controller.model_copy(update={"max_obstacles": 3})
    return spec.model_copy(update={"controller": controller, **update})


def test_every_runspec_field_is_classified_and_every_entry_is_a_field():
    assert coverage.unclassified_fields() == ()
    paths = set(coverage.field_paths())
    for entry in [*coverage.IMPLEMENTED, *coverage.UNUSED]:
        assert any(p == entry or p.startswith(entry + ".") for p in paths), f"{entry} is no RunSpec field"
    assert not set(coverage.IMPLEMENTED) & set(coverage.UNUSED)


def test_a_field_nobody_classified_refuses_the_c_loop(monkeypatch):
    spec = fast_spec()
    assert coverage.refusal(spec) is None
    monkeypatch.setattr(coverage, "unclassified_fields", lambda: ("sensing",))
    assert coverage.refusal(spec) == "RunSpec field sensing is not classified for the C loop"
    result = simulate(spec)
    assert result.metrics["controller_impl"] == "compiled_rti"  # the Python loop, per-step C solves


@pytest.mark.parametrize(
    ("update", "field"),
    [
        ({"waypoints": ((0.5, 0.0, 0.0), (1.5, 0.0, 0.0))}, "waypoints"),
        ({"loop": {"actuation_delay_s": 0.1}}, "loop.actuation_delay_s"),
        ({"loop": {"friction_scale": 0.5}}, "loop.friction_scale"),
        ({"thresholds": {"real_time_clock": "normalised"}}, "thresholds.real_time_clock"),
        ({"plant": {"localisation": "odometry"}}, "plant.localisation"),
    ],
)
def test_each_rule_names_the_field_it_refuses(update, field):
    spec = fast_spec()
    changes = {
        name: getattr(spec, name).model_validate({**getattr(spec, name).model_dump(), **value})
        if isinstance(value, dict)
        else value
        for name, value in update.items()
    }
    assert (
        coverage.refusal(spec.model_copy(update=changes))
        == f"{field} is not implemented by the C loop for this run"
    )


def test_a_covered_run_says_it_ran_in_c_and_on_which_casadi():
    metrics = simulate(fast_spec()).metrics
    assert metrics["controller_impl"] == "compiled_rti+c_loop"
    assert metrics["casadi_version"] == rti.casadi_version()
    assert simulate(fast_spec(), accelerate=False).metrics["controller_impl"] == "compiled_rti"


def assert_same_trajectory(spec):
    compiled, python = simulate(spec), simulate(spec, accelerate=False)
    assert compiled.metrics["controller_impl"].endswith("+c_loop")
    assert not python.metrics["controller_impl"].endswith("+c_loop")
    for name, array in compiled.trajectory.as_arrays().items():
        other = python.trajectory.as_arrays()[name]
        if name in TIMING_ARRAYS:
            assert array.shape == other.shape, name
        else:
            np.testing.assert_array_equal(array, other, err_msg=name)
    assert compiled.metrics["reached"] == python.metrics["reached"]


discs = st.lists(
    st.tuples(st.floats(-0.5, 2.5), st.floats(-1.0, 1.0), st.floats(0.05, 0.3)), min_size=0, max_size=6
)


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(
    seed=st.integers(0, 2**31),
    target=st.tuples(st.floats(0.5, 2.0), st.floats(-1.5, 1.5), st.floats(-3.0, 3.0)),
    control_noise=st.floats(0.0, 0.3),
    sigma=st.floats(0.0, 0.05),
    integrator=st.sampled_from(["euler", "rk4"]),
    obstacles=discs,
    max_time=st.floats(0.5, 4.0),
)
def test_the_c_loop_is_the_python_loop_on_random_covered_specs(
    seed, target, control_noise, sigma, integrator, obstacles, max_time
):
    spec = fast_spec()
    # Keep the start and the target outside every disc, as a scenario's validation would.
    kept = [
        Obstacle(x=x, y=y, diameter_m=d)
        for x, y, d in obstacles
        if np.hypot(x, y) > d / 2 + 0.4 and np.hypot(x - target[0], y - target[1]) > d / 2 + 0.4
    ]
    spec = spec.model_copy(
        update={
            "seed": seed,
            "target": target,
            "control_noise_rel": control_noise,
            "localisation_sigma_m": sigma,
            "obstacles": tuple(kept),
            "plant": spec.plant.model_copy(update={"integrator": integrator}),
            "stop": spec.stop.model_copy(update={"max_time_s": max_time}),
        }
    )
    assert coverage.refusal(spec) is None
    assert_same_trajectory(spec)


def test_the_c_loop_is_the_python_loop_on_a_paper_cell():
    assert_same_trajectory(fast_spec(seed=3))
