import math

import numpy as np
import pytest

from seater_bench import SeaterBenchError, parse_scenario
from seater_bench.control.model import euler_step, rk4_step
from seater_bench.scenario.schema import MujocoParams, Vehicle
from seater_bench.sim.plant import KinematicPlant, MujocoPlant
from tests.helpers import MINIMAL_YAML

W_MAX = math.pi / 4


def test_kinematic_plant_steps_eq_3():
    plant = KinematicPlant("euler")
    start = plant.reset((1.0, 2.0, 0.5))
    np.testing.assert_array_equal(start.true, [1.0, 2.0, 0.5])
    sample = plant.step(np.array([0.4, 0.2]), 0.5)
    expected = euler_step(np.array([1.0, 2.0, 0.5]), np.array([0.4, 0.2]), 0.5)
    np.testing.assert_allclose(sample.true, expected, atol=1e-15)  # heading wrapped: one ulp
    np.testing.assert_array_equal(sample.odometry, sample.true)  # no slip: odometry is the truth


def drive(controls, dt=0.5, **params):
    """Hold each (v, omega) for dt on the MuJoCo plant and on the exact unicycle (RK4 at dt is
    within 1e-6 m of the arc here); return the final samples of both."""
    plant = MujocoPlant(MujocoParams(**params), Vehicle())
    plant.reset((0.0, 0.0, 0.0))
    exact = np.zeros(3)
    for control in controls:
        sample = plant.step(np.array(control), dt)
        for _ in range(10):
            exact = rk4_step(exact, np.array(control), dt / 10)
    return sample, exact, plant


def departure(sample, exact):
    return math.hypot(*(sample.true[:2] - exact[:2])), abs(sample.true[2] - exact[2])


@pytest.mark.mujoco
def test_wheel_speed_targets_by_hand():
    plant = MujocoPlant(MujocoParams(wheel_radius_m=0.05, track_m=0.25), Vehicle())
    # v = 0.5, omega = 0.4: wheels at (0.5 -/+ 0.4 * 0.125) / 0.05 = 9 and 11 rad/s.
    np.testing.assert_allclose(plant.wheel_targets(np.array([0.5, 0.4])), [9.0, 11.0])


@pytest.mark.mujoco
def test_low_speed_response_is_close_to_the_kinematic_model():
    sample, exact, _ = drive([(0.1, 0.1)] * 10)  # 5 s on an arc of radius 1 m
    position, heading = departure(sample, exact)
    assert position < 0.005 and heading < 0.01, (position, heading)
    assert math.hypot(*(sample.odometry[:2] - sample.true[:2])) < 0.001


@pytest.mark.mujoco
def test_at_the_limits_the_plant_lags_the_kinematic_model():
    sample, exact, plant = drive([(0.6, W_MAX)] * 10)
    position, heading = departure(sample, exact)
    # Torque-limited wheels take ~0.2 s to reach full speed and yaw rate: the arc falls behind.
    assert position > 0.05 and heading > 0.05, (position, heading)
    np.testing.assert_allclose(plant.body_velocity(), [0.6, W_MAX], rtol=0.02)  # steady state holds
    # The speed ramps up over a few physics steps, not at once.
    fresh = MujocoPlant(MujocoParams(), Vehicle())
    fresh.reset((0.0, 0.0, 0.0))
    fresh.step(np.array([0.6, 0.0]), 0.05)
    assert 0.05 < fresh.body_velocity()[0] < 0.6 * 0.8


@pytest.mark.mujoco
def test_wheels_slip_at_the_friction_limit_and_odometry_drifts():
    nominal, _, _ = drive([(0.6, W_MAX), (-0.6, -W_MAX)] * 3)
    slippery, exact, _ = drive([(0.6, W_MAX), (-0.6, -W_MAX)] * 3, wheel_friction=0.2)
    drift = math.hypot(*(slippery.odometry[:2] - slippery.true[:2]))
    assert drift > 0.1, drift  # encoders count wheel turns that did not move the vehicle
    assert math.hypot(*(nominal.odometry[:2] - nominal.true[:2])) < 0.01


@pytest.mark.mujoco
def test_the_plant_is_deterministic_and_keeps_no_state_between_runs():
    controls = [(0.5, 0.3), (-0.2, -0.5), (0.6, W_MAX)]
    first, _, _ = drive(controls)
    drive([(0.1, 0.0)] * 4)  # another run in between, in the same process
    again, _, _ = drive(controls)
    np.testing.assert_array_equal(first.true, again.true)
    np.testing.assert_array_equal(first.odometry, again.odometry)
    plant = MujocoPlant(MujocoParams(), Vehicle())  # reset() of a used plant starts afresh too
    for _ in range(2):
        plant.reset((0.0, 0.0, 0.0))
        for control in controls:
            sample = plant.step(np.array(control), 0.5)
        np.testing.assert_array_equal(sample.true, first.true)


@pytest.mark.mujoco
def test_mujoco_plant_options_are_checked():
    mujoco = MINIMAL_YAML.replace("[0.5]", "[0.005]") + "plant: {type: mujoco}\n"
    with pytest.raises(SeaterBenchError, match=r"x.yaml:\d+: plant.mujoco.timestep_s: .* does not divide"):
        parse_scenario(mujoco, "x.yaml")
    wide = MINIMAL_YAML + "plant: {type: mujoco, mujoco: {track_m: 0.4}}\n"
    with pytest.raises(SeaterBenchError, match=r"plant.mujoco.track_m: the wheels .* stick out"):
        parse_scenario(wide, "x.yaml")
    with pytest.raises(SeaterBenchError, match=r"plant.type: Input should be 'kinematic' or 'mujoco'"):
        parse_scenario(MINIMAL_YAML + "plant: {type: gazebo}\n", "x.yaml")
