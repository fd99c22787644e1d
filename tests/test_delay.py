"""The loop: section (docs/delay.md): compute delay with its zero-order hold and overruns,
actuation delay, odometry rate, plant mismatch; `none` is today's loop bit for bit."""

import math
from collections import deque

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from seater_bench import expand, parse_scenario
from seater_bench.control.nmpc_policy import NMPC
from seater_bench.errors import SeaterBenchError
from seater_bench.scenario.loop_schema import SLOWDOWN_LIMIT, LoopSection
from seater_bench.sim.closed_loop import simulate
from seater_bench.sim.hold import Arrival, hold_pieces, overrun_steps
from seater_bench.sim.trajectory import TIMING_ARRAYS
from tests.helpers import RampController, scenario_text


def one_spec(**kwargs):
    return expand(parse_scenario(scenario_text(**kwargs)))[0]


def final_x(spec, controller):
    return simulate(spec, controller=NMPC(controller)).trajectory.true_states[-1, 0]


def test_fixed_delay_lands_where_the_delayed_kinematics_put_it():
    # tau < dt: in step k the robot drives v_{k-1} for tau, then v_k (v_{-1} = 0).
    dt, tau, steps = 0.1, 0.04, 10
    spec = one_spec(dt=dt, loop=f"{{compute_delay: fixed, delay_s: {tau}}}")
    v = [0.1 * (k + 1) for k in range(steps)]
    expected = sum(tau * (v[k - 1] if k else 0.0) + (dt - tau) * v[k] for k in range(steps))
    assert final_x(spec, RampController()) == pytest.approx(expected, abs=1e-12)


def test_fixed_delay_longer_than_dt_overruns_and_skips_samples():
    # tau = 0.15 > dt = 0.1: solves at t = 0, 0.2, ..., 0.8 (the first sample after each
    # delivery); solve n's v = 0.1 (n + 1) acts on [0.15 + 0.2 n, 0.35 + 0.2 n), cut at 1 s.
    spec = one_spec(dt=0.1, loop="{compute_delay: fixed, delay_s: 0.15}")
    result = simulate(spec, controller=NMPC(RampController()))
    expected = 0.02 + 0.04 + 0.06 + 0.08 + 0.5 * 0.05
    assert result.trajectory.true_states[-1, 0] == pytest.approx(expected, abs=1e-12)
    assert result.metrics["overruns"] == 5
    np.testing.assert_array_equal(overrun_steps(spec, result.trajectory), [0, 2, 4, 6, 8])


def test_actuation_delay_adds_to_the_compute_delay_without_holding_up_solves():
    dt, steps = 0.1, 10
    spec = one_spec(dt=dt, loop="{compute_delay: fixed, delay_s: 0.01, actuation_delay_s: 0.03}")
    result = simulate(spec, controller=NMPC(RampController()))
    v = [0.1 * (k + 1) for k in range(steps)]
    expected = sum(0.04 * (v[k - 1] if k else 0.0) + 0.06 * v[k] for k in range(steps))
    assert result.trajectory.true_states[-1, 0] == pytest.approx(expected, abs=1e-12)
    assert result.metrics["overruns"] == 0


def test_zero_order_hold_switches_at_the_arrival():
    old, new = np.array([0.1, 0.0]), np.array([0.5, 0.2])
    pending = deque([Arrival(3, 0.04, new)])
    before, held = hold_pieces(2, 0.1, old, pending)
    assert [(d, list(u)) for d, u, _ in before] == [(0.1, list(old))] and held is old
    pieces, held = hold_pieces(3, 0.1, old, pending)
    assert [d for d, _, _ in pieces] == pytest.approx([0.04, 0.06])
    assert pieces[0][1] is old and pieces[1][1] is new and held is new and not pending


def test_overruns_are_counted_on_a_controller_that_sleeps():
    # 25 ms of sleep at dt 20 ms: on the wall clock every solve overruns; on the CPU clock
    # (sleep is not CPU time) none does.
    wall = one_spec(
        dt=0.02, max_time=0.2, loop="{compute_delay: scaled}", extra="thresholds: {real_time_clock: wall}\n"
    )
    result = simulate(wall, controller=NMPC(RampController(cpu_s=1e-4, sleep_s=0.025)))
    solved = np.flatnonzero(result.trajectory.solve_times > 0)
    assert result.metrics["overruns"] == len(solved) >= 2
    assert np.all(np.diff(solved) >= 2)  # the sample after each solve was skipped
    assert "real_time" in result.metrics["fail_reasons"]
    cpu = one_spec(dt=0.02, max_time=0.2, loop="{compute_delay: scaled}")
    assert simulate(cpu, controller=NMPC(RampController(cpu_s=1e-4, sleep_s=0.025))).metrics["overruns"] == 0


def test_scaled_delay_and_recorded_times_are_slowed():
    spec = one_spec(dt=0.1, loop="{compute_delay: scaled, slowdown: 8}")
    result = simulate(spec, controller=NMPC(RampController(cpu_s=0.02)))
    assert result.metrics["compute_delay_max_s"] == pytest.approx(0.16)
    assert result.metrics["solve_cpu_time_max_s"] == pytest.approx(0.16)
    assert result.metrics["loop_deterministic"] is False and "real_time" in result.metrics["fail_reasons"]
    judged_by_loop = one_spec(dt=0.1, loop="{compute_delay: scaled, slowdown: 8, judge_deadline: false}")
    assert (
        "real_time"
        not in simulate(judged_by_loop, controller=NMPC(RampController(cpu_s=0.02))).metrics["fail_reasons"]
    )


def test_compute_delay_none_is_todays_loop_bit_for_bit():
    text = scenario_text(
        dt=0.1, max_time=4.0, extra="noise: {control_rel: 0.1, localisation_sigma_m: 0.02}\n"
    )
    text = text.replace("[100.0, 0.0, 0.0]", "[1.5, 1.5, 0.0]").replace("[10]", "[10]")
    today = expand(parse_scenario(text))[0]
    explicit = expand(parse_scenario(text + "loop: {compute_delay: none}\n"))[0]
    zero = expand(parse_scenario(text + "loop: {compute_delay: fixed, delay_s: 0.0}\n"))[0]
    assert explicit.run_id == today.run_id  # the default keeps every run id
    first, second = simulate(today), simulate(zero)  # zero: through the delayed loop
    for name, array in first.trajectory.as_arrays().items():
        if name not in TIMING_ARRAYS:
            np.testing.assert_array_equal(array, second.trajectory.as_arrays()[name], err_msg=name)


def test_odometry_rate_shows_the_latest_sample():
    # 4 Hz at dt 0.1: the controller at t = 0.1 still sees the pose of t = 0 (the robot at 0).
    class Recorder(RampController):
        def solve(self, problem):
            self.seen = [*getattr(self, "seen", []), problem.measured[0]]
            return super().solve(problem)

    spec = one_spec(dt=0.1, loop="{odometry_rate_hz: 4.0}")
    recorder = Recorder()
    states = simulate(spec, controller=NMPC(recorder)).trajectory.true_states
    # samples at 0, 0.25, 0.5, 0.75: step k sees the state at floor(k / 2.5) * 0.25 s
    exact = [0.0, 0.0, 0.0, None, None, None, None, None, None, None]
    assert recorder.seen[:3] == exact[:3]
    assert recorder.seen[3] == pytest.approx(states[2, 0] + 0.05 * 0.3)  # 0.25 s: half of step 2
    assert recorder.seen[5] == pytest.approx(states[5, 0])  # 0.5 s is a sample


def test_plant_mismatch_scales_the_driven_motion_and_odometry_drifts():
    spec = one_spec(dt=0.1, loop="{wheel_radius_scale: 0.5}", extra="plant: {localisation: odometry}\n")
    result = simulate(spec, controller=NMPC(RampController()))
    v = [0.1 * (k + 1) for k in range(10)]
    assert result.trajectory.true_states[-1, 0] == pytest.approx(0.5 * 0.1 * sum(v))
    assert result.trajectory.odometry_states[-1, 0] == pytest.approx(0.1 * sum(v))
    assert result.metrics["odometry_drift_final_m"] == pytest.approx(0.5 * 0.1 * sum(v))
    limited = one_spec(dt=0.1, loop="{velocity_limit_scale: 0.5}")
    assert simulate(limited, controller=NMPC(RampController())).trajectory.true_states[
        -1, 0
    ] == pytest.approx(0.1 * sum(min(x, 0.3) for x in v))


def test_a_loop_axis_multiplies_the_runs():
    scenario = parse_scenario(scenario_text(loop="{compute_delay: fixed, delay_s: [0.0, 0.05, 0.1]}"))
    specs = expand(scenario)
    assert [s.loop.delay_s for s in specs] == [0.0, 0.05, 0.1] and len({s.run_id for s in specs}) == 3


@pytest.mark.parametrize(
    "loop, key",
    [
        ("{delay_s: 0.1}", "delay_s"),
        ("{compute_delay: scaled, slowdown: 200}", "slowdown"),
        ("{compute_delay: late}", "compute_delay"),
        ("{friction_scale: 0.5}", "friction_scale"),
        ("{compute_delay: fixed, delay_s: [0.1, 0.1]}", "delay_s"),
    ],
)
def test_bad_loop_input_is_one_line_naming_the_key(loop, key):
    with pytest.raises(SeaterBenchError) as error:
        parse_scenario(scenario_text(loop=loop))
    message = str(error.value)
    assert "\n" not in message and key in message


_number = st.one_of(
    st.floats(-1, 300), st.sampled_from([math.nan, math.inf]), st.integers(-2, 300), st.text(max_size=3)
)
_value = st.one_of(_number, st.lists(_number, max_size=3), st.booleans(), st.none())


@settings(max_examples=150, deadline=None, derandomize=True)
@given(
    st.dictionaries(
        st.sampled_from(list(LoopSection.model_fields) + ["other"]),
        st.one_of(_value, st.sampled_from(["none", "fixed", "scaled"])),
        max_size=5,
    )
)
def test_any_loop_section_parses_or_fails_in_one_line(section):
    import yaml

    text = scenario_text() + yaml.safe_dump({"loop": section})
    try:
        scenario = parse_scenario(text)
    except SeaterBenchError as error:
        assert "\n" not in str(error) and "loop" in str(error)
        return
    variants = list(scenario.loop.variants())
    assert len(expand(scenario)) == len(variants) >= 1
    assert all(math.isfinite(v.delay_s) and 1 <= v.slowdown <= SLOWDOWN_LIMIT for v in variants)


def test_friction_scale_makes_the_mujoco_wheels_slip():
    pytest.importorskip("mujoco")
    from seater_bench.sim.plant import make_plant

    text = scenario_text(extra="plant: {type: mujoco}\n")
    plain = make_plant(expand(parse_scenario(text))[0])
    slippery = make_plant(expand(parse_scenario(text + "loop: {friction_scale: 0.25}\n"))[0])
    assert slippery.params.wheel_friction == pytest.approx(0.25 * plain.params.wheel_friction)
    assert plain.params == expand(parse_scenario(text))[0].plant.mujoco  # scale 1: the plant as given
