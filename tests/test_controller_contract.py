"""seater_bench.testing.ControllerContract on every built-in controller and on the example
plugin, and a deliberately broken controller that fails each of its checks."""

import math
import random
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from seater_bench import expand, parse_scenario
from seater_bench.control.interface import Decision, Observation, timed
from seater_bench.control.nmpc_policy import NMPC
from seater_bench.errors import SeaterBenchError
from seater_bench.sim.closed_loop import simulate
from seater_bench.sim.steering import as_plan
from seater_bench.testing import CONTRACT_SCENARIO, ControllerContract
from tests.helpers import fuzz_settings

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"
FAST = "controller: {solver: sqp_gn, qp_solver: daqp, sqp_max_iter: 1, jit: true, warm_start_duals: true}\n"


class TestNMPCContract(ControllerContract):
    """The paper's NMPC (IPOPT)."""


class TestCompiledRTIContract(ControllerContract):
    def scenario_yaml(self) -> str:
        return CONTRACT_SCENARIO + FAST

    def test_it_is_the_compiled_solver(self):
        assert NMPC().solver_for(self.specs()[0]).__class__.__name__ == "CompiledRTI"


class TestGaussNewtonSQPContract(ControllerContract):
    def scenario_yaml(self) -> str:
        return CONTRACT_SCENARIO + FAST.replace("jit: true", "jit: false")


class TestMPPIContract(ControllerContract):
    def scenario_yaml(self) -> str:
        return CONTRACT_SCENARIO + "controller: {kind: mppi, params: {samples: 200}}\n"


class TestDWAContract(ControllerContract):
    def scenario_yaml(self) -> str:
        return CONTRACT_SCENARIO + "controller: {kind: dwa}\n"


class TestPurePursuitContract(ControllerContract):
    def scenario_yaml(self) -> str:
        return CONTRACT_SCENARIO + "controller: {kind: pure_pursuit}\n"


class TestExamplePluginContract(ControllerContract):
    def make_controller(self):
        sys.path.insert(0, str(EXAMPLES))
        try:
            from go_to_goal_plugin import Factory
        finally:
            sys.path.remove(str(EXAMPLES))
        return Factory({"gain": 0.8})


# --- a broken controller fails each check ------------------------------------------------------


class Proportional:
    """A sound controller; each subclass below breaks one rule of the contract."""

    replayable = True

    def start(self, spec):
        return None

    def compute(self, observation: Observation, state):
        return timed(self.law, observation, state)

    def law(self, obs, state):
        dx, dy = obs.target[0] - obs.measured[0], obs.target[1] - obs.measured[1]
        error = math.remainder(math.atan2(dy, dx) - obs.measured[2], math.tau)
        v = min(0.5 * math.hypot(dx, dy), obs.vehicle.v_max_mps)
        omega = float(np.clip(error, -obs.vehicle.omega_max_radps, obs.vehicle.omega_max_radps))
        return np.array([v, omega]), state, None, 0.0


class TooFast(Proportional):
    def law(self, obs, state):
        command, state, plan, cost = super().law(obs, state)
        return command + [obs.vehicle.v_max_mps, 0.0], state, plan, cost


class Unseeded(Proportional):
    def law(self, obs, state):
        command, state, plan, cost = super().law(obs, state)
        return command * random.uniform(0.9, 1.0), state, plan, cost


class Untimed(Proportional):
    def compute(self, observation, state):
        command, state, plan, cost = self.law(observation, state)
        return Decision(command, state, math.nan)


class SharedState(Proportional):
    """Keeps its last command on the controller, not in the run's state."""

    last = np.zeros(2)

    def law(self, obs, state):
        command, state, plan, cost = super().law(obs, state)
        self.last = 0.5 * self.last + 0.5 * command
        return self.last.copy(), state, plan, cost


class Blocking(Proportional):
    def law(self, obs, state):
        if obs.step == 2:
            time.sleep(3.0)
        return super().law(obs, state)


class ChangesItsState(Proportional):
    """Declares replayable but counts its steps in the state it is given."""

    def start(self, spec):
        return [0]

    def law(self, obs, state):
        command, _, plan, cost = super().law(obs, state)
        state[0] += 1
        return command * (1.0 + 0.01 * state[0]), state, plan, cost


def contract(controller_class, deadline_s=1.0):
    class Check(ControllerContract):
        def make_controller(self):
            return controller_class()

    Check.deadline_s = deadline_s
    return Check()


def test_the_sound_controller_passes_every_check():
    check = contract(Proportional)
    for name in dir(check):
        if name.startswith("test_"):
            getattr(check, name)()


def test_a_command_past_the_limits_fails():
    with pytest.raises(AssertionError, match=r"TooFast at step 0 .*: v .* outside"):
        contract(TooFast).test_commands_finite_within_limits()


def test_a_result_that_depends_on_more_than_the_seed_fails():
    with pytest.raises(AssertionError, match="Unseeded: two runs of target 0, seed 0 gave different"):
        contract(Unseeded).test_same_seed_same_result()


def test_a_controller_that_replays_to_another_command_fails():
    with pytest.raises(AssertionError, match="declares replayable = True, but step"):
        contract(ChangesItsState).test_same_seed_same_result()


def test_missing_timing_fails():
    with pytest.raises(AssertionError, match=r"Untimed at step 0: solve_time_s nan"):
        contract(Untimed).test_timing_reported()


def test_state_kept_on_the_controller_fails():
    with pytest.raises(AssertionError, match="SharedState: target 0, seed 0 gave other commands after"):
        contract(SharedState).test_no_state_shared_between_runs()


def test_a_compute_that_blocks_fails_at_the_deadline():
    started = time.perf_counter()
    with pytest.raises(AssertionError, match=r"Blocking: compute did not return within 0.2 s at step 2"):
        contract(Blocking, deadline_s=0.2).test_no_blocking_past_deadline()
    assert time.perf_counter() - started < 2.5  # it did not wait for the sleep to end


def test_a_solver_of_the_old_interface_is_one_line():
    class OldSolver:
        build_time_s = 0.0

        def solve(self, problem): ...

    spec = contract(Proportional).specs()[0]
    with pytest.raises(SeaterBenchError, match=r"^simulate\(controller=OldSolver\): .*NMPC\(solver\)"):
        simulate(spec, controller=OldSolver())


# --- what the loop makes of any decision a plugin returns ------------------------------------

finite = st.floats(-1e3, 1e3)
anything = st.one_of(finite, st.just(math.nan), st.just(math.inf), st.just(-math.inf))


@fuzz_settings(60)
@given(
    command=st.tuples(anything, anything),
    plan_rows=st.one_of(st.none(), st.integers(0, 4)),
    success=st.one_of(st.none(), st.booleans()),
)
def test_a_decision_is_applied_only_if_its_command_is_finite(command, plan_rows, success):
    plan = None if plan_rows is None else np.full((plan_rows, 2), 0.25)
    recorded = as_plan(Decision(np.array(command), None, 0.001, 0.001, plan, success=success))
    is_finite = all(math.isfinite(c) for c in command)
    assert recorded.success == (is_finite and success is not False)
    assert recorded.controls.shape == (max(1, plan_rows or 0), 2)
    np.testing.assert_array_equal(recorded.controls[0], np.array(command))


@pytest.mark.slow
def test_a_plugin_authors_own_suite_runs_the_contract_without_our_tests_folder(tmp_path):
    import os
    import subprocess

    (tmp_path / "test_mine.py").write_text(
        "from go_to_goal_plugin import Factory\n"
        "from seater_bench.testing import ControllerContract\n\n\n"
        "class TestGoToGoal(ControllerContract):\n"
        "    def make_controller(self):\n"
        "        return Factory({'gain': 0.8})\n"
    )
    env = {**os.environ, "PYTHONPATH": str(EXAMPLES)}
    done = subprocess.run(
        [
            sys.executable,
            "-m",
            "pytest",
            "-q",
            "-p",
            "no:cacheprovider",
            "-c",
            os.devnull,
            "--rootdir",
            str(tmp_path),
        ],
        cwd=tmp_path,
        env=env,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert done.returncode == 0 and "5 passed" in done.stdout, done.stdout + done.stderr


def test_each_kind_gets_its_controller_and_names_its_implementation():
    from seater_bench.control.kinds import controller_for, implementation

    for block, expected in (
        ("", "casadi_nlp/ipopt"),
        ("controller: {kind: dwa}\n", "baseline/dwa"),
        ("controller: {kind: pure_pursuit}\n", "baseline/pure_pursuit"),
    ):
        spec = expand(parse_scenario(CONTRACT_SCENARIO + block))[0]
        controller, _ = controller_for(spec)
        assert implementation(controller, spec) == expected
        assert isinstance(controller, NMPC) == (expected == "casadi_nlp/ipopt")


def test_a_new_goal_carries_the_warm_start_over():
    """What the ROS controller node does on a new goal: the next Steering goes on from the
    controller's state and the plan of the last one."""
    from seater_bench.sim.steering import Steering

    spec = expand(parse_scenario(CONTRACT_SCENARIO))[0]
    old = Steering(spec, NMPC())
    old.solve(np.zeros(3))
    new = Steering(spec.model_copy(update={"target": (0.5, 0.5, 0.0)}), NMPC())
    assert new.state.previous_plan is None
    new.carry_over(old)
    assert new.state is old.state and new.previous_plan is old.previous_plan and new.calls == 1
    plan, controls = new.solve(np.zeros(3))
    assert plan.success and np.isfinite(controls).all()
