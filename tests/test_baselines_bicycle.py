"""The baselines on a car-like vehicle: every command keeps |omega| <= |v| tan(max_steering) /
wheelbase (vehicle.model, wheelbase_m, max_steering_rad; docs/vehicles.md)."""

import math
from types import SimpleNamespace

import numpy as np
from hypothesis import given
from hypothesis import strategies as st

from seater_bench import expand, parse_scenario
from seater_bench.control.baselines.common import curvature_limit
from seater_bench.control.baselines.dwa import DWA, DwaState
from seater_bench.control.baselines.mppi import MPPI
from seater_bench.control.baselines.pure_pursuit import pursuit_command
from seater_bench.control.interface import Observation
from seater_bench.scenario.controller_kinds import DwaParams, MppiParams, PurePursuitParams
from seater_bench.scenario.schema import Vehicle
from tests.helpers import MINIMAL_YAML, fuzz_settings

UNICYCLE = Vehicle()


def car(wheelbase: float = 0.3, steering: float = 0.4) -> Vehicle:
    return Vehicle(
        model="bicycle", wheelbase_m=wheelbase, max_steering_rad=steering, max_steering_rate_radps=1.0
    )


def within_turning_radius(v: float, omega: float, vehicle: Vehicle) -> bool:
    return abs(omega) <= abs(v) * math.tan(vehicle.max_steering_rad) / vehicle.wheelbase_m + 1e-9


def test_the_curvature_limit_is_the_bicycles_and_none_for_a_unicycle():
    assert curvature_limit(UNICYCLE) is None
    assert curvature_limit(SimpleNamespace(model="unicycle")) is None
    assert math.isclose(curvature_limit(car(0.5, 0.3)), math.tan(0.3) / 0.5)


poses = st.tuples(st.floats(-2, 2), st.floats(-2, 2), st.floats(-4, 4))
targets = st.tuples(st.floats(-2, 2), st.floats(-2, 2), st.floats(-3, 3))
cars = st.builds(car, st.floats(0.1, 1.0), st.floats(0.05, 1.2))


@fuzz_settings(100)
@given(
    v0=st.floats(UNICYCLE.v_min_mps, UNICYCLE.v_max_mps),
    w0=st.floats(-UNICYCLE.omega_max_radps, UNICYCLE.omega_max_radps),
    dt=st.floats(0.01, 1.0),
    pose=poses,
    target=targets,
    vehicle=cars,
)
def test_dwa_on_a_bicycle_samples_and_picks_only_arcs_it_can_steer(v0, w0, dt, pose, target, vehicle):
    dwa = DWA(DwaParams(v_samples=7, omega_samples=5))
    observation = Observation(np.array(pose), np.array(target), np.empty((0, 3)), vehicle, dt, 0)
    state = DwaState(np.array([v0, w0]))
    assert all(within_turning_radius(v, w, vehicle) for v, w in dwa.samples(observation, state))
    v, w = dwa.compute(observation, state).command
    assert within_turning_radius(v, w, vehicle)
    # v stays inside the dynamic window; omega too wherever the window holds a feasible omega.
    assert max(vehicle.v_min_mps, v0 - dt) - 1e-12 <= v <= min(vehicle.v_max_mps, v0 + dt) + 1e-12
    bound = abs(v) * math.tan(vehicle.max_steering_rad) / vehicle.wheelbase_m
    low, high = max(-vehicle.omega_max_radps, w0 - 3 * dt), min(vehicle.omega_max_radps, w0 + 3 * dt)
    if low <= bound and high >= -bound:
        assert low - 1e-12 <= w <= high + 1e-12


@fuzz_settings(100)
@given(pose=poses, target=targets, vehicle=cars)
def test_pure_pursuit_on_a_bicycle_never_turns_tighter_than_it_can_steer(pose, target, vehicle):
    path = np.array([[0.0, 0.0], target[:2]])
    params = PurePursuitParams()
    v, w = pursuit_command(np.array(pose), path, np.array(target), params, vehicle)
    assert within_turning_radius(v, w, vehicle)
    v_uni, w_uni = pursuit_command(np.array(pose), path, np.array(target), params, UNICYCLE)
    if v_uni == 0.0 and w_uni != 0.0:  # the unicycle rotates in place; the car drives an arc
        assert v != 0.0 or w == 0.0


def test_pure_pursuit_on_a_bicycle_reaches_a_point_behind_it_on_arcs():
    """The goal 1 m behind the car: a unicycle would turn on the spot; the car drives around
    on arcs no tighter than its turning radius, and arrives."""
    vehicle, dt = car(0.3, 0.4), 0.05
    goal = np.array([-1.0, 0.0, math.pi])
    path = np.array([[0.0, 0.0], goal[:2]])
    pose = np.zeros(3)
    for _ in range(2000):
        v, w = pursuit_command(pose, path, goal, PurePursuitParams(), vehicle)
        assert within_turning_radius(v, w, vehicle)
        if v == 0.0 and w == 0.0:
            break
        pose = pose + dt * np.array([v * math.cos(pose[2]), v * math.sin(pose[2]), w])
    assert math.hypot(*(pose[:2] - goal[:2])) < PurePursuitParams().goal_radius_m


def test_mppi_on_a_bicycle_samples_and_commands_only_arcs_it_can_steer():
    spec = expand(parse_scenario(MINIMAL_YAML.replace("[0.5]", "[0.1]").replace("[10]", "[20]")))[0]
    vehicle = car(0.4, 0.3)
    mppi = MPPI(MppiParams(samples=300))
    state = mppi.start(spec)
    target = np.array([0.0, 1.0, math.pi / 2])  # to the left: a unicycle would turn on the spot
    pose = np.zeros(3)
    for step in range(20):
        decision = mppi.compute(Observation(pose, target, np.empty((0, 3)), vehicle, 0.1, step), state)
        state = decision.state
        u = state.workspace.u
        assert (np.abs(u[1]) <= np.abs(u[0]) * math.tan(0.3) / 0.4 + 1e-6).all()  # every sample
        assert all(within_turning_radius(v, w, vehicle) for v, w in decision.plan)
        v, w = decision.command
        pose = pose + 0.1 * np.array([v * math.cos(pose[2]), v * math.sin(pose[2]), w])
    assert pose[1] > 0.05  # it did steer towards the target
