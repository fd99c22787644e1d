"""plant.actuator (docs/actuator.md): each effect against its closed form, the sweep axes, the
refusals, and Nav2's tracking metrics (sim/tracking_metrics.py)."""

import math
import subprocess
import sys

import numpy as np
import pytest

from seater_bench import expand, parse_scenario
from seater_bench.control.nmpc_policy import NMPC
from seater_bench.control.rti.coverage import IMPLEMENTED
from seater_bench.errors import SeaterBenchError
from seater_bench.scenario.actuator_schema import Actuator
from seater_bench.scenario.schema import Vehicle
from seater_bench.sim.actuator import ActuatedPlant, actuator_generator
from seater_bench.sim.closed_loop import simulate
from seater_bench.sim.plant import BicyclePlant, KinematicPlant
from seater_bench.sim.steering import noise_generators
from seater_bench.sim.tracking_metrics import command_hash, command_jitter
from tests.helpers import RampController, scenario_text


def drive(actuator: dict, command=(0.5, 0.0), steps=10, h=0.1, plant=None):
    """(x, v) after each of `steps` plant steps of h with `command` held."""
    robot = ActuatedPlant(plant or KinematicPlant(), Actuator(**actuator), None)
    robot.reset((0.0, 0.0, 0.0))
    out = []
    for _ in range(steps):
        sample = robot.step(np.array(command), h)
        out.append((sample.true[0], robot.velocity()[0]))
    return np.array(out)


def test_the_lag_follows_its_step_response_exactly():
    u, tau, h = 0.5, 0.3, 0.1
    t = h * np.arange(1, 11)
    got = drive({"tau_s": tau}, (u, 0.0))
    np.testing.assert_allclose(got[:, 1], u * (1 - np.exp(-t / tau)), rtol=0, atol=1e-12)
    np.testing.assert_allclose(got[:, 0], u * (t - tau * (1 - np.exp(-t / tau))), rtol=0, atol=1e-12)


def test_a_deadband_is_a_dead_zone_and_the_gain_scales_past_it():
    assert np.all(drive({"deadband": 0.1}, (0.09, 0.0))[:, 0] == 0.0)
    past = drive({"deadband": 0.1, "gain": 0.8}, (0.2, 0.0), steps=1)
    assert past[0, 0] == pytest.approx(0.8 * 0.2 * 0.1, abs=1e-15)


def test_a_rate_limit_ramps_at_its_acceleration_and_brakes_at_its_deceleration():
    a, u, h = 1.0, 0.5, 0.1
    got = drive({"accel_max_per_s2": a}, (u, 0.0))
    t = h * np.arange(1, 11)
    np.testing.assert_allclose(got[:, 1], np.minimum(a * t, u), atol=1e-12)
    # the ramp's distance: a t^2 / 2 while it ramps (the trapezoid of a ramp is exact)
    np.testing.assert_allclose(got[:4, 0], a * t[:4] ** 2 / 2, atol=1e-12)
    robot = ActuatedPlant(KinematicPlant(), Actuator(accel_max_per_s2=a, decel_max_per_s2=2.0), None)
    robot.reset((0.0, 0.0, 0.0))
    for _ in range(10):
        robot.step(np.array([u, 0.0]), h)
    robot.step(np.zeros(2), h)
    assert robot.velocity()[0] == pytest.approx(u - 2.0 * h)


def test_a_transport_delay_shifts_the_command_by_its_delay():
    # d = 0.25 s inside a step of 0.1: the command acts from t = 0.25, split within the third step
    got = drive({"delay_s": 0.25}, (0.5, 0.0), steps=5)
    np.testing.assert_allclose(got[:, 0], 0.5 * np.maximum(0.0, 0.1 * np.arange(1, 6) - 0.25), atol=1e-12)


def test_the_actuator_drives_the_bicycle_too():
    vehicle = Vehicle(model="bicycle")
    got = drive({"tau_s": 0.2}, (0.3, 0.0), plant=BicyclePlant(vehicle=vehicle))
    assert got[-1, 1] == pytest.approx(0.3 * (1 - math.exp(-1.0 / 0.2)))


def test_axes_shared_and_per_axis_sweep_as_a_product():
    text = scenario_text(
        extra="plant:\n  actuator: {delay_s: [0.0, 0.1], tau_s: [0.0, 0.2], omega: {gain: 0.8}}\n"
    )
    specs = expand(parse_scenario(text))
    assert len(specs) == 4
    assert {(s.plant.actuator.axes()[1].delay_s, s.plant.actuator.axes()[1].tau_s) for s in specs} == {
        (0.0, 0.0),
        (0.0, 0.2),
        (0.1, 0.0),
        (0.1, 0.2),
    }
    assert all(
        s.plant.actuator.axes()[1].gain == 0.8 and s.plant.actuator.axes()[0].gain == 1.0 for s in specs
    )
    joined = scenario_text(extra="plant:\n  actuator: [{delay_s: [0.0, 0.1]}, {delay_s: 0.3, tau_s: 0.3}]\n")
    assert len(expand(parse_scenario(joined))) == 3


@pytest.mark.parametrize(
    "actuator, says",
    [
        ("{tau_s: -0.1}", "tau_s"),
        ("{v: {deadband: 0.6}}", "deadband"),
        ("{omega: {deadband: 1.0}}", "deadband"),
        ("{accel_max_per_s2: 0}", "accel_max_per_s2"),
        ("{delay_s: 0.1, v: {delay_s: 0.2}}", "delay_s"),
    ],
)
def test_bad_actuators_are_refused_with_one_line_and_exit_2(tmp_path, actuator, says):
    with pytest.raises(SeaterBenchError, match=says):
        parse_scenario(scenario_text(extra=f"plant:\n  actuator: {actuator}\n"))
    path = tmp_path / "bad.yaml"
    path.write_text(scenario_text(extra=f"plant:\n  actuator: {actuator}\n"))
    done = subprocess.run(
        [sys.executable, "-m", "seater_bench", "validate", str(path)],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert done.returncode == 2, done.stderr
    assert len(done.stderr.strip().splitlines()) == 1 and "Traceback" not in done.stderr


def test_the_mujoco_plant_refuses_an_actuator():
    with pytest.raises(SeaterBenchError, match="kinematic"):
        parse_scenario(scenario_text(extra="plant:\n  type: mujoco\n  actuator: {tau_s: 0.1}\n"))


def test_an_ideal_actuator_keeps_the_trajectory_and_the_c_loop_refuses_any():
    bare = expand(parse_scenario(scenario_text()))[0]
    ideal = expand(parse_scenario(scenario_text(extra="plant:\n  actuator: {gain: 1.0}\n")))[0]
    np.testing.assert_array_equal(
        simulate(bare, controller=NMPC(RampController())).trajectory.true_states,
        simulate(ideal, controller=NMPC(RampController())).trajectory.true_states,
    )
    rule = IMPLEMENTED["plant.actuator"]  # the C loop has no actuator: any refuses it
    assert rule(bare) and not rule(ideal)


def test_the_actuator_noise_has_its_own_stream():
    spec = expand(parse_scenario(scenario_text(extra="plant:\n  actuator: {noise_sigma: 0.05}\n")))[0]
    localisation, control = noise_generators(spec)
    draws = {tuple(g.standard_normal(4)) for g in (localisation, control, actuator_generator(spec))}
    assert len(draws) == 3
    one, two = (simulate(spec, controller=NMPC(RampController())).trajectory.true_states for _ in range(2))
    np.testing.assert_array_equal(one, two)
    quiet = expand(parse_scenario(scenario_text()))[0]
    assert not np.array_equal(one, simulate(quiet, controller=NMPC(RampController())).trajectory.true_states)


def test_a_delay_model_predicts_the_pose_the_command_acts_from():
    extra = "plant:\n  actuator: {delay_s: 0.3}\ncontroller:\n  model_actuator: {delay_s: 0.3}\n"
    spec = expand(parse_scenario(scenario_text(extra=extra)))[0]
    result = simulate(spec, controller=NMPC(RampController()))
    assert not IMPLEMENTED["controller.model_actuator"](spec)
    assert math.isfinite(result.metrics["prediction_error_m"])
    assert result.metrics["accel_limit_violations"] == 0


def test_the_command_hash_is_stable_across_processes_and_sees_one_command():
    commands = np.array([[0.1, 0.0], [0.2, -0.1], [0.3, 0.05]])
    code = (
        "import numpy as np; from seater_bench.sim.tracking_metrics import command_hash; "
        "print(command_hash(np.array([[0.1, 0.0], [0.2, -0.1], [0.3, 0.05]])))"
    )
    other = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, timeout=120, check=True
    )
    assert other.stdout.strip() == command_hash(commands)
    changed = commands.copy()
    changed[1, 1] = np.nextafter(changed[1, 1], 0.0)
    assert command_hash(changed) != command_hash(commands)


def test_jitter_is_the_rms_second_difference():
    u = np.array([[0.0, 0.0], [0.1, 0.0], [0.3, 0.1], [0.4, 0.0]])
    # second differences: v (0.1, -0.1), omega (0.1, -0.2)
    got = command_jitter(u)
    assert got["command_jitter_v_mps"] == pytest.approx(0.1)
    assert got["command_jitter_omega_radps"] == pytest.approx(math.sqrt((0.01 + 0.04) / 2))


def test_every_run_records_the_tracking_metrics():
    metrics = simulate(expand(parse_scenario(scenario_text()))[0], controller=NMPC(RampController())).metrics
    for name in ("cross_track_error_rms_m", "cross_track_error_max_m", "goal_overshoot_rad", "command_hash"):
        assert name in metrics
    assert metrics["cross_track_error_max_m"] == pytest.approx(0.0)  # straight along the line


@pytest.mark.parametrize("dt", [0.1, 0.05, 0.5])
def test_the_float_path_in_front_of_the_kinematic_plant_drives_the_same_bits(dt):
    # ActuatedPlant integrates the Euler kinematic plant's pieces in floats (its speed-up): every
    # pose must be bit for bit what the numpy plant's own step gives, every effect on, noise too.
    every = Actuator(
        deadband=0.01, gain=0.9, delay_s=0.25, tau_s=0.3, accel_max_per_s2=1.0,
        decel_max_per_s2=2.0, noise_sigma=0.02,
    )  # fmt: skip
    fast = ActuatedPlant(KinematicPlant(), every, np.random.default_rng(3))
    numpy_path = ActuatedPlant(KinematicPlant(), every, np.random.default_rng(3))
    numpy_path.scalar = False
    assert fast.scalar
    commands = np.random.default_rng(4).uniform(-0.8, 0.8, (300, 2))
    start = (0.3, -0.2, 3.1)  # near pi: the wrap is exercised
    poses = []
    for robot in (fast, numpy_path):
        robot.reset(start)
        poses.append(np.array([robot.step(command, dt).true for command in commands]))
    assert poses[0].tobytes() == poses[1].tobytes()


def test_the_noise_is_one_standard_normal_pair_per_plant_step_in_order():
    # The draws are taken from the generator in blocks: the robot must still drive u + sigma z_k
    # with z_k the first of the k-th standard_normal(2), as one call per step gives, past a block.
    u, sigma, h, steps = 0.4, 0.05, 0.1, 300
    robot = ActuatedPlant(KinematicPlant(), Actuator(v={"noise_sigma": sigma}), np.random.default_rng(7))
    robot.reset((0.0, 0.0, 0.0))
    xs = [robot.step(np.array((u, 0.0)), h).true[0] for _ in range(steps)]
    reference = np.random.default_rng(7)
    pairs = np.array([reference.standard_normal(2) for _ in range(steps)])
    np.testing.assert_allclose(np.diff(xs, prepend=0.0), h * (u + sigma * pairs[:, 0]), rtol=0, atol=1e-12)
