import numpy as np
import pytest

from seater_bench import expand, parse_scenario
from seater_bench.sim.closed_loop import simulate
from seater_bench.sim.trajectory import TIMING_ARRAYS
from tests.helpers import MINIMAL_YAML, PAPER_OBSTACLES


def noise_free(dt, horizon, target, obstacles=(), extra=""):
    text = MINIMAL_YAML.replace("[0.5]", f"[{dt}]").replace("[10]", f"[{horizon}]")
    text = text.replace("[1.5, 0.0, 0.0]", str(list(target)))
    if obstacles:
        text += "safety_margin_m: 0.05\nobstacles:\n" + "".join(
            f"  - {{x: {o['x']}, y: {o['y']}, diameter_m: {o['diameter_m']}}}\n" for o in obstacles
        )
    return expand(parse_scenario(text + extra))[0]


def test_noise_free_run_reaches_goal():
    result = simulate(noise_free(0.1, 20, (1.5, 0.0, 0.0)))
    m = result.metrics
    assert m["reached"] and m["sim_time_s"] < 10.0
    assert m["position_error_m"] <= 0.05 and m["rotation_error_rad"] <= 0.05
    assert m["solver_failures"] == 0 and m["passed"]
    assert result.trajectory.true_states.shape == (m["steps"] + 1, 3)


def test_same_spec_and_seed_gives_identical_trajectories():
    spec = noise_free(
        0.1, 10, (1.5, 1.5, 0.0), extra="noise: {control_rel: 0.1, localisation_sigma_m: 0.02}\n"
    )
    first, second = simulate(spec), simulate(spec)
    for name, array in first.trajectory.as_arrays().items():
        if name not in TIMING_ARRAYS:
            np.testing.assert_array_equal(array, second.trajectory.as_arrays()[name], err_msg=name)
    other_seed = simulate(spec.model_copy(update={"seed": 1}))
    assert not np.array_equal(first.trajectory.true_states[:5], other_seed.trajectory.true_states[:5])


@pytest.mark.slow
def test_noise_free_run_past_the_paper_obstacles_keeps_the_margin():
    # Target (1.5, 1.5) passes beside the (0.8, 0.3) obstacle; (1.5, 0) sits behind all three.
    for target in ((1.5, 1.5, 0.0), (1.5, -1.5, 0.0), (1.5, 0.0, 0.0)):
        spec = noise_free(0.5, 20, target, PAPER_OBSTACLES)
        positions = simulate(spec).trajectory.true_states[:, :2]
        for obstacle, keep_out in zip(spec.obstacles, spec.keep_out_radii_m):
            distances = np.hypot(positions[:, 0] - obstacle.x, positions[:, 1] - obstacle.y)
            # Samples 1..K are constrained (x_0 is the measured start); tolerance of IPOPT's tol.
            assert distances[1:].min() >= keep_out - 1e-6, (target, obstacle)
