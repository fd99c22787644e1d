import math

import casadi as ca
import numpy as np
from hypothesis import given
from hypothesis import strategies as st

from seater_bench.control.model import euler_step, rate_casadi, rk4_step, wrap_angle, wrap_angle_casadi

finite = st.floats(-10, 10, allow_nan=False)


def test_euler_step_by_hand():
    # x = 1 + 0.5 * 0.4 * cos(pi/2) = 1; y = 2 + 0.5 * 0.4 * sin(pi/2) = 2.2; theta = pi/2 + 0.5 * 0.2
    new = euler_step(np.array([1.0, 2.0, math.pi / 2]), np.array([0.4, 0.2]), 0.5)
    np.testing.assert_allclose(new, [1.0, 2.2, math.pi / 2 + 0.1], atol=1e-12)


def test_casadi_and_numpy_euler_agree():
    state, control = np.array([0.3, -0.2, 0.7]), np.array([0.5, -0.3])
    symbolic = euler_step(ca.DM(state), ca.DM(control), 0.1, rate=rate_casadi)
    np.testing.assert_allclose(np.asarray(symbolic).ravel(), euler_step(state, control, 0.1), atol=1e-14)


def test_rk4_follows_the_exact_arc():
    # Constant (v, omega) drives a circle of radius v / omega: after time T the exact pose is known.
    v, omega, T = 0.5, 0.5, 2.0
    state = np.zeros(3)
    for _ in range(20):
        state = rk4_step(state, np.array([v, omega]), T / 20)
    exact = [v / omega * math.sin(omega * T), v / omega * (1 - math.cos(omega * T)), omega * T]
    np.testing.assert_allclose(state, exact, atol=1e-7)


def test_wrap_angle_by_hand():
    assert wrap_angle(math.pi) == math.pi
    assert wrap_angle(-math.pi) == math.pi
    assert math.isclose(wrap_angle(3 * math.pi / 2), -math.pi / 2)
    assert math.isclose(wrap_angle(-7.0), -7.0 + 2 * math.pi)
    assert wrap_angle(0.25) == 0.25


@given(finite, finite, finite)
def test_zero_control_euler_is_identity(x, y, theta):
    state = np.array([x, y, theta])
    np.testing.assert_array_equal(euler_step(state, np.zeros(2), 0.1), state)


@given(st.floats(-100, 100, allow_nan=False))
def test_wrap_is_in_range_and_same_angle(angle):
    wrapped = wrap_angle(angle)
    assert -math.pi < wrapped <= math.pi
    assert math.isclose(math.cos(wrapped), math.cos(angle), abs_tol=1e-9)
    assert math.isclose(math.sin(wrapped), math.sin(angle), abs_tol=1e-9)
    symbolic = float(wrap_angle_casadi(ca.DM(angle)))
    assert math.isclose(math.cos(symbolic), math.cos(angle), abs_tol=1e-9)
