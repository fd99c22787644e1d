"""The car-like vehicle (docs/vehicles.md): the kinematic bicycle's plant, its
OCP in every transcription, the verdict's turning-radius reason and the vehicle keys' errors.
Unicycle run ids are checked against main's in tests/test_worlds.py
(test_world_free_configs_keep_their_run_ids) and tests/test_obstacle_slots.py
(test_the_paper_scenarios_keep_their_run_ids); unicycle trajectories in tests/test_waypoints.py
(test_kinematic_results_of_committed_sweeps_are_unchanged) and tests/test_regression.py."""

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from typer.testing import CliRunner

from seater_bench import parse_scenario
from seater_bench.cli import app
from seater_bench.control.bicycle import BicycleRun, steer
from seater_bench.control.factory import build_controller
from seater_bench.control.ocp import Structure
from seater_bench.control.protocol import StepProblem
from seater_bench.errors import SeaterBenchError
from seater_bench.scenario.schema import Vehicle
from seater_bench.scenario.spec import expand
from seater_bench.sim.closed_loop import simulate
from seater_bench.sim.plant import BicyclePlant
from seater_bench.sim.turning import TURNING_RADIUS_REASON, inside_turning_circles, steering_angles
from tests.helpers import MINIMAL_YAML, fuzz_settings

runner = CliRunner()
CAR = Vehicle(model="bicycle", wheelbase_m=0.5, max_steering_rad=0.6, max_steering_rate_radps=1.0)
BICYCLE_YAML = MINIMAL_YAML + "vehicle: {model: bicycle, wheelbase_m: 0.5, max_steering_rad: 0.6}\n"


def fitted_radius(points: np.ndarray) -> float:
    """Least-squares circle through points (Kasa fit): x^2 + y^2 = 2 a x + 2 b y + c."""
    x, y = points[:, 0], points[:, 1]
    a, b, c = np.linalg.lstsq(np.column_stack([2 * x, 2 * y, np.ones_like(x)]), x**2 + y**2, rcond=None)[0]
    return math.sqrt(c + a**2 + b**2)


@pytest.mark.parametrize("integrator", ["euler", "rk4"])
def test_the_plant_turns_no_tighter_than_its_minimum_radius(integrator):
    plant = BicyclePlant(integrator, vehicle=CAR)
    plant.reset((0.0, 0.0, 0.0))
    dt, poses = 0.01, []
    for _ in range(2000):  # 0.5 m/s asking for 10 rad/s: far beyond the lock
        poses.append(plant.step(np.array([0.5, 10.0]), dt).true)
    assert plant.steering == pytest.approx(CAR.max_steering_rad)
    lock_after = int(CAR.max_steering_rad / (CAR.max_steering_rate_radps * dt)) + 1
    radius = fitted_radius(np.array(poses[lock_after:]))
    minimum = CAR.wheelbase_m / math.tan(CAR.max_steering_rad)
    assert radius >= minimum * (1 - 1e-3)
    assert radius == pytest.approx(minimum, rel=2e-3)  # at full lock it drives the minimum circle


def test_the_plant_steers_no_faster_than_its_rate_limit():
    plant = BicyclePlant("euler", vehicle=CAR)
    plant.reset((0.0, 0.0, 0.0))
    dt, angles = 0.05, [0.0]
    for k in range(200):  # bang-bang turn commands, sometimes at standstill
        v = 0.0 if k % 17 == 0 else 0.4
        plant.step(np.array([v, 3.0 if (k // 5) % 2 else -3.0]), dt)
        angles.append(plant.steering)
    steps = np.abs(np.diff(angles))
    assert steps.max() <= CAR.max_steering_rate_radps * dt + 1e-12
    assert steps.max() == pytest.approx(CAR.max_steering_rate_radps * dt)  # the limit is reached
    assert np.abs(angles).max() <= CAR.max_steering_rad


def test_standstill_holds_the_steering_angle():
    assert steer(0.3, np.array([0.0, -5.0]), 0.1, CAR) == 0.3
    # omega = v tan(delta) / L inverted, within the limits: the angle a reachable command asks for
    wanted = 0.2
    assert steer(wanted, np.array([0.4, 0.4 * math.tan(wanted) / 0.5]), 0.1, CAR) == pytest.approx(wanted)


CONTROLLERS = {
    "single shooting ipopt": {"transcription": "single_shooting", "solver": "ipopt"},
    "multiple shooting ipopt": {"transcription": "multiple_shooting", "solver": "ipopt"},
    "multiple shooting fatrop": {"transcription": "multiple_shooting", "solver": "fatrop"},
    "single shooting sqp_gn daqp": {"solver": "sqp_gn", "qp_solver": "daqp"},
    "multiple shooting sqp_gn hpipm": {
        "transcription": "multiple_shooting",
        "solver": "sqp_gn",
        "qp_solver": "hpipm",
    },
}


def bicycle_spec(controller: dict, target=(1.5, 0.0, 0.0), dt=0.1, horizon=20):
    text = BICYCLE_YAML.replace("dt_s: [0.5]", f"dt_s: [{dt}]").replace(
        "horizon: [10]", f"horizon: [{horizon}]"
    )
    text = text.replace("  - [1.5, 0.0, 0.0]\n", f"  - [{target[0]}, {target[1]}, {target[2]}]\n")
    options = ", ".join(f"{k}: {v}" for k, v in controller.items())
    return expand(parse_scenario(text + f"controller: {{{options}}}\n"))[0]


@pytest.mark.parametrize("name", sorted(CONTROLLERS))
def test_the_ocp_keeps_steering_and_its_rate_within_bounds(name):
    spec = bicycle_spec(CONTROLLERS[name])
    inner = build_controller(Structure.of(spec))
    run = BicycleRun(inner, spec.vehicle, spec.dt_s)
    run.delta = -0.4  # the plant's wheels turned right: the plan must steer left from there
    target, obstacles = np.array([1.5, 0.8, 0.0]), np.zeros((0, 3))
    params = np.append(obstacles.reshape(-1), run.delta)
    plan = inner.solve(StepProblem(np.zeros(3), target, params, spec.vehicle, None))
    assert plan.success, plan.status
    delta = plan.controls[:, 1]
    step = CAR.max_steering_rate_radps * spec.dt_s
    assert np.abs(delta).max() <= CAR.max_steering_rad + 1e-6
    assert np.abs(np.diff(np.r_[run.delta, delta])).max() <= step + 1e-6
    assert delta[0] > run.delta + 0.5 * step  # it does steer left, as far as it may
    # what the closed loop gets back is (v, omega) with omega = v tan(delta) / L
    commands = run.solve(StepProblem(np.zeros(3), target, obstacles, spec.vehicle, None)).controls
    np.testing.assert_allclose(commands[:, 1], plan.controls[:, 0] * np.tan(delta) / 0.5, atol=1e-6)


@pytest.mark.parametrize("name", sorted(CONTROLLERS))
def test_the_closed_loop_reaches_a_reachable_target(name):
    spec = bicycle_spec(CONTROLLERS[name])
    result = simulate(spec)
    assert result.metrics["passed"], result.metrics["fail_reasons"]
    angles = steering_angles(spec, result.trajectory.applied)
    assert np.abs(np.diff(np.r_[0.0, angles])).max() <= CAR.max_steering_rate_radps * spec.dt_s + 1e-12
    assert result.metrics["min_turning_radius_m"] == pytest.approx(0.5 / math.tan(0.6))


def test_a_target_inside_the_turning_circles_fails_with_its_reason():
    assert inside_turning_circles((0, 0, 0), (0.0, 0.5, 0.0), 0.73)
    assert inside_turning_circles((0, 0, 0), (0.0, 0.0, math.pi), 0.73)  # a turn on the spot
    assert not inside_turning_circles((0, 0, 0), (1.5, 0.0, 0.0), 0.73)
    spec = bicycle_spec({"solver": "sqp_gn", "qp_solver": "daqp"}, target=(0.0, 0.5, 0.0))
    spec = spec.model_copy(update={"stop": spec.stop.model_copy(update={"max_time_s": 3.0})})
    metrics = simulate(spec).metrics
    assert not metrics["passed"]
    assert TURNING_RADIUS_REASON in metrics["fail_reasons"].split(";")
    assert metrics["tight_turn_legs"] == 1


def test_a_unicycle_run_keeps_its_id_and_metrics():
    plain = expand(parse_scenario(MINIMAL_YAML))[0]
    explicit = expand(parse_scenario(MINIMAL_YAML + "vehicle: {model: unicycle}\n"))[0]
    assert explicit.run_id == plain.run_id and explicit.case_id == plain.case_id
    assert bicycle_spec({}).run_id != plain.run_id
    assert "min_turning_radius_m" not in simulate(plain).metrics


@pytest.mark.parametrize(
    "vehicle, expected",
    [
        ("{model: bicycle, max_steering_rad: 1.5708}", "vehicle.max_steering_rad"),
        ("{model: tricycle}", "vehicle.model"),
        ("{model: bicycle, wheelbase_m: 0}", "vehicle.wheelbase_m"),
        ("{model: bicycle, max_steering_rate_radps: -1}", "vehicle.max_steering_rate_radps"),
        ("{wheelbase_m: 0.7}", "wheelbase_m needs model: bicycle"),
        ("{model: bicycle}\nplant: {type: mujoco}", "bicycle needs plant type kinematic"),
    ],
)
def test_a_bad_vehicle_key_is_exit_2_and_one_line(tmp_path, vehicle, expected):
    path = tmp_path / "bad.yaml"
    path.write_text(MINIMAL_YAML + f"vehicle: {vehicle}\n")
    result = runner.invoke(app, ["validate", str(path)])
    assert result.exit_code == 2, result.output
    lines = [line for line in result.output.splitlines() if line.strip()]
    assert len(lines) == 1 and expected in lines[0] and "bad.yaml" in lines[0], result.output


numbers = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True), st.integers(-5, 5), st.booleans(), st.text(max_size=4)
)


@fuzz_settings(150)
@given(
    model=st.one_of(st.sampled_from(["unicycle", "bicycle"]), st.text(max_size=8)),
    wheelbase=numbers,
    steering=numbers,
    rate=numbers,
)
def test_any_vehicle_fields_give_a_vehicle_or_one_line(model, wheelbase, steering, rate):
    fields = {
        "model": model,
        "wheelbase_m": wheelbase,
        "max_steering_rad": steering,
        "max_steering_rate_radps": rate,
    }
    body = ", ".join(f"{k}: {v!r}" if isinstance(v, str) else f"{k}: {v}" for k, v in fields.items())
    try:
        scenario = parse_scenario(MINIMAL_YAML + f"vehicle: {{{body}}}\n", "fuzz.yaml")
    except SeaterBenchError as exc:
        message = str(exc)
        assert message.startswith("fuzz.yaml") and "\n" not in message, message
        return
    vehicle = scenario.vehicle
    # a unicycle takes the bicycle keys only at their defaults (else the same run had two ids)
    assert vehicle.is_bicycle or (vehicle.wheelbase_m, vehicle.max_steering_rad) == (0.5, 0.6)
    assert 0 < vehicle.max_steering_rad < math.pi / 2 and vehicle.wheelbase_m > 0
    assert vehicle.max_steering_rate_radps > 0
    assert math.isfinite(vehicle.min_turning_radius_m) and vehicle.min_turning_radius_m > 0
