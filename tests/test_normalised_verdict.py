"""The normalised real-time rule (sim/probe.py): normalisation by the probe's inflation, the
marginal band, and trajectories untouched by the probe."""

import math
from functools import partial

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from seater_bench import parse_scenario
from seater_bench.control.nmpc_policy import NMPC
from seater_bench.control.protocol import Plan
from seater_bench.scenario.spec import iter_specs
from seater_bench.sim import closed_loop
from seater_bench.sim.closed_loop import simulate
from seater_bench.sim.probe import (
    MIN_NOISE,
    QUIET_ENV,
    Probe,
    band_verdict,
    nearest_inflation,
    normalised_metrics,
)
from tests.helpers import MINIMAL_YAML

BASE_CPU_S = 0.4  # reported per solve; the deadline is dt = 0.5 s
SLOWER = 1.5  # the machine after the first SWITCH solves: every computation 1.5x longer
SWITCH = 2  # after the probe that follows the second solve (probes every 0.5 s of solve CPU)


class Machine:
    """A machine that becomes SLOWER x slower after SWITCH solves, seen alike by the solves and
    by the probe (what a neighbour starting halfway does)."""

    def __init__(self):
        self.solves = 0

    @property
    def factor(self) -> float:
        return SLOWER if self.solves >= SWITCH else 1.0

    def probe(self) -> tuple[float, float]:
        return 0.01 * self.factor, 0.0101 * self.factor


class StraightLine:
    """Drives straight at the target; each solve reports BASE_CPU_S x the machine's factor."""

    build_time_s = 0.0

    def __init__(self, machine: Machine):
        self.machine = machine

    def solve(self, problem):
        cpu = BASE_CPU_S * self.machine.factor
        self.machine.solves += 1
        v = float(np.clip(2.0 * (problem.target[0] - problem.measured[0]), -0.6, 0.6))
        return Plan(np.tile([v, 0.0], (3, 1)), 0.0, True, "ok", 1, cpu, cpu_time_s=cpu)


def spec_with(clock: str):
    text = MINIMAL_YAML + f"thresholds: {{real_time_clock: {clock}}}\n"
    return next(iter(iter_specs(parse_scenario(text))))


def test_a_machine_slowed_halfway_keeps_the_normalised_verdict_and_flips_the_cpu_one(monkeypatch):
    machine = Machine()
    monkeypatch.setenv(QUIET_ENV, "0.01")
    monkeypatch.setattr(closed_loop, "Probe", partial(Probe, machine.probe))
    result = simulate(spec_with("normalised"), controller=NMPC(StraightLine(machine)))
    m = result.metrics
    assert m["steps"] > SWITCH + 1 and m["probe_count"] >= 3
    assert m["solve_cpu_time_max_s"] == pytest.approx(BASE_CPU_S * SLOWER)  # 0.6 s > dt: raw fails
    assert m["solve_cpu_time_normalised_max_s"] == pytest.approx(BASE_CPU_S)
    assert m["real_time_margin"] == pytest.approx(0.5 / BASE_CPU_S)
    assert m["real_time_verdict"] == "pass" and "real_time" not in m["fail_reasons"]
    cpu = simulate(spec_with("cpu"), controller=NMPC(StraightLine(Machine())))
    assert "real_time" in cpu.metrics["fail_reasons"]


@pytest.mark.parametrize("noise", [0.0, 0.05, 0.2, 0.5])
def test_the_marginal_band_boundaries(noise):
    w = max(noise, 0.0)
    assert band_verdict(1.0 + w, w) == "pass"
    assert band_verdict(math.nextafter(1.0 + w, 0.0), w) == ("marginal" if w > 0 else "fail")
    assert band_verdict(1.0 / (1.0 + w), w) == ("marginal" if w > 0 else "pass")
    assert band_verdict(math.nextafter(1.0 / (1.0 + w), 0.0), w) == "fail"
    assert band_verdict(math.inf, w) == "pass"


@given(st.floats(0.01, 100.0), st.floats(0.01, 100.0), st.floats(0.0, 2.0))
def test_the_verdict_is_monotone_in_the_margin(a, b, noise):
    rank = {"fail": 0, "marginal": 1, "pass": 2}
    low, high = sorted((a, b))
    assert rank[band_verdict(low, noise)] <= rank[band_verdict(high, noise)]


def test_noise_is_the_probes_spread_not_the_change_of_load():
    probe = Probe(iter([(1.0, 1.1), (2.0, 2.2), (2.0, 2.2)]).__next__)
    for step in (0, 5, 10):
        probe.take(step)
    m = normalised_metrics([0.1] * 10, 0.5, probe, (1.0, "calibrated"))
    assert m["probe_noise_rel"] == pytest.approx(0.1)
    # steps 0-2 nearest the first probe (inflation 1), 3-9 the others (2)
    assert list(nearest_inflation(10, probe.steps, [1.0, 2.0, 2.0])) == [1.0] * 3 + [2.0] * 7
    assert m["solve_cpu_time_normalised_max_s"] == pytest.approx(0.1)
    unprobed = normalised_metrics([0.1], 0.5, None, (math.nan, "none"))
    assert unprobed["probe_noise_rel"] == MIN_NOISE and unprobed["probe_quiet_source"] == "none"


def test_the_probe_leaves_the_trajectory_of_the_papers_controller_untouched():
    """The real probe (the reference OCP) between the steps of the real IPOPT controller."""
    quick = spec_with("normalised")
    plain = simulate(spec_with("cpu"))
    probed = simulate(quick)
    assert probed.metrics["probe_count"] >= 2 and probed.metrics["probe_quiet_source"] == "process_min"
    for name in ("true_states", "measured_states", "commanded", "applied", "iterations"):
        assert np.array_equal(getattr(plain.trajectory, name), getattr(probed.trajectory, name)), name
    assert probed.metrics["position_error_m"] == plain.metrics["position_error_m"]


@given(st.text(max_size=20) | st.floats(allow_nan=True, allow_infinity=True).map(repr))
def test_a_bad_quiet_value_falls_back_to_the_process_minimum(text):
    import os

    from seater_bench.sim import probe

    old = os.environ.get(QUIET_ENV)
    os.environ[QUIET_ENV] = text.replace("\x00", "")
    try:
        value, source = probe.quiet_cpu_s()
    finally:
        if old is None:
            del os.environ[QUIET_ENV]
        else:
            os.environ[QUIET_ENV] = old
    assert (source == "calibrated" and math.isfinite(value) and value > 0) or (
        source == "process_min" and value == probe._process_min
    )
