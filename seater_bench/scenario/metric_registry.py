"""What each run metric is: name, unit, meaning, which way is better, the regression gate's
default tolerance, and the paper's column it is reported under.

Data only, at the bottom of the import graph, so the schema (the gate's default tolerances), the
gate itself, the tables and the docs all read this one list. How each metric is computed lives in
metrics.py; its formula is in that function's docstring and in docs/metrics.md.
"""

from __future__ import annotations

from dataclasses import dataclass

SMALLER_IS_BETTER, NEITHER, LARGER_IS_BETTER = -1, 0, +1


@dataclass(frozen=True)
class Metric:
    name: str
    unit: str
    meaning: str
    direction: int = NEITHER
    # (abs, rel): the regression gate's default; a metric without one is not compared by value.
    tolerance: tuple[float, float] | None = None
    # Compared exactly by the gate (booleans: True is better).
    exact: bool = False
    # The paper's column label and the column of the shipped paper_data CSV, where it has one.
    paper_column: str | None = None
    paper_key: str | None = None
    # Depends on measured (wall-clock or CPU) time: varies between identical runs; gated by value
    # only where it is a ratio to a reference timed in the same job (solve_time_ratio).
    timing: bool = False


METRICS: tuple[Metric, ...] = (
    Metric(
        "position_error_m",
        "m",
        "distance of the true final position to the target",
        SMALLER_IS_BETTER,
        (1e-3, 1e-3),
        paper_column="Euclidean Position Error (m)",
        paper_key="position_error_m",
    ),
    Metric(
        "rotation_error_rad",
        "rad",
        "wrapped heading error of the true final pose",
        SMALLER_IS_BETTER,
        (1e-3, 1e-3),
        paper_column="Rotation Error (rad)",
        paper_key="rotation_error_rad",
    ),
    Metric("reached", "", "the goal tolerances were met before max_time_s", LARGER_IS_BETTER, exact=True),
    Metric("steps", "", "control steps taken (solver calls)", SMALLER_IS_BETTER, (2, 0)),
    Metric("sim_time_s", "s", "simulated time: steps x dt"),
    Metric("time_to_goal_s", "s", "simulated time until the goal was reached (NaN if never)"),
    # --- bag-metrics of a bag from elsewhere, scored whole (docs/ros.md) ---
    Metric(
        "first_reach_position_error_m",
        "m",
        "foreign bags: position error at the first pose within the goal tolerances (NaN if none)",
        SMALLER_IS_BETTER,
    ),
    Metric(
        "first_reach_rotation_error_rad",
        "rad",
        "foreign bags: heading error at the first pose within the goal tolerances (NaN if none)",
        SMALLER_IS_BETTER,
    ),
    Metric("solver_failures", "", "steps whose solve did not succeed", SMALLER_IS_BETTER, (1, 0)),
    Metric("solver_iterations_total", "", "solver iterations summed over the run"),
    Metric(
        "min_clearance_m",
        "m",
        "least body clearance to any obstacle along the continuous path (< 0: collision)",
        LARGER_IS_BETTER,
        (1e-3, 0),
    ),
    Metric(
        "min_obstacle_distance_m",
        "m",
        "least centre-to-centre distance to any obstacle along the path",
        LARGER_IS_BETTER,
        (1e-3, 0),
        paper_column="Minimum Euclidean Obstacle (m)",
        paper_key="min_obstacle_distance_m",
    ),
    Metric(
        "wall_time_s",
        "s",
        "wall-clock time of the whole closed loop",
        paper_column="Total Time Iteration (s)",
        paper_key="total_time_s",
        timing=True,
    ),
    Metric("solve_time_total_s", "s", "solve times summed over the run", timing=True),
    Metric(
        "solve_time_max_s",
        "s",
        "slowest solve (wall clock)",
        paper_column="Max Time Iteration (s)",
        paper_key="max_time_s",
        timing=True,
    ),
    Metric("solve_time_median_s", "s", "median solve time (wall clock)", timing=True),
    Metric("solve_time_p95_s", "s", "95th percentile of the solve times (wall clock)", timing=True),
    Metric("solver_build_time_s", "s", "time to build the solver, if this run built it", timing=True),
    # --- timing (docs/timing.md) ---
    Metric("solve_cpu_time_max_s", "s", "slowest solve (this thread's CPU time)", timing=True),
    Metric("solve_cpu_time_median_s", "s", "median solve time (thread CPU time)", timing=True),
    Metric("solve_cpu_time_p95_s", "s", "95th percentile of the solve times (thread CPU time)", timing=True),
    Metric(
        "solve_time_replay_max_s",
        "s",
        "slowest solve with the K slowest steps' times replaced by their replayed minimum",
        timing=True,
    ),
    Metric("real_time_max_s", "s", "the max solve time the real-time rule tested", timing=True),
    Metric("real_time_clock", "", "the clock the real-time rule used: wall, cpu, replay or normalised"),
    Metric("deadline_misses_wall", "", "steps whose wall solve time was >= fraction * dt", timing=True),
    Metric("deadline_misses_cpu", "", "steps whose CPU solve time was >= fraction * dt", timing=True),
    Metric("sqp_linearise_time_total_s", "s", "sqp_gn: wall time in linearisation (QP data)", timing=True),
    Metric("sqp_qp_time_total_s", "s", "sqp_gn: wall time in the QP solves", timing=True),
    Metric("sqp_python_time_total_s", "s", "sqp_gn: wall time in Python around them in solve()", timing=True),
    Metric(
        "solve_time_ratio",
        "",
        "solve_cpu_time_median_s / reference_cpu_time_s; gated per cell on its median: a 2x slower "
        "controller doubles it, a slower machine does not",
        SMALLER_IS_BETTER,
        (0.0, 0.6),
        timing=True,
    ),
    Metric(
        "reference_cpu_time_s",
        "s",
        "the median thread-CPU time of the fixed reference NLP, timed in the run's worker (docs/timing.md)",
        timing=True,
    ),
    Metric(
        "max_trajectory_error_m",
        "m",
        "largest distance of a true sample to the planned path (waypoint runs)",
        SMALLER_IS_BETTER,
        paper_column="Maximum Trajectory Error (m)",
        paper_key="max_trajectory_error_m",
    ),
    Metric(
        "avg_trajectory_error_m",
        "m",
        "mean distance of the true samples to the planned path (waypoint runs)",
        SMALLER_IS_BETTER,
        paper_column="Average Trajectory Error (m)",
        paper_key="avg_trajectory_error_m",
    ),
    Metric("waypoints_reached", "", "waypoints passed, plus the goal if reached (waypoint runs)"),
    Metric("odometry_drift_final_m", "m", "odometry-to-true position distance at the end (physics plants)"),
    Metric("odometry_drift_max_m", "m", "largest odometry position drift over the run (physics plants)"),
    Metric("odometry_heading_drift_rad", "rad", "odometry heading drift at the end (physics plants)"),
    Metric("passed", "", "every enabled threshold holds (metrics.verdict)", LARGER_IS_BETTER, exact=True),
    Metric("fail_reasons", "", "the thresholds that failed, ';'-separated"),
    Metric("warnings_count", "", "warnings and output lines of the run (runs/capture.py), not printed"),
    Metric("first_warning", "", "the first of them"),
    # --- navigation: the peer benchmarks' measures (sim/navigation.py) ---
    Metric("path_length_m", "m", "length of the driven path (true positions)", SMALLER_IS_BETTER),
    Metric(
        "shortest_path_m",
        "m",
        "L*: the exact shortest path among the obstacles grown by robot radius + safety margin (NaN: none)",
    ),
    Metric("shortest_path_reason", "", "why there is no shortest path (empty when there is one)"),
    Metric("path_length_ratio", "", "driven path length / L*", SMALLER_IS_BETTER),
    Metric("spl", "", "success x L* / max(driven length, L*) (SPL)", LARGER_IS_BETTER),
    Metric("integrated_linear_jerk", "m^2/s^5", "integral of the squared jerk of v", SMALLER_IS_BETTER),
    Metric("integrated_angular_jerk", "rad^2/s^5", "the same of omega", SMALLER_IS_BETTER),
    Metric("mean_curvature_radpm", "rad/m", "heading turned per metre driven", SMALLER_IS_BETTER),
    Metric("control_effort", "", "integral of v^2 + omega^2 over the run", SMALLER_IS_BETTER),
    Metric(
        "safety_time_share",
        "",
        "share of samples closer than the safety margin to an obstacle (MRPB)",
        SMALLER_IS_BETTER,
    ),
    Metric("collision_count", "", "contacts with obstacles along the continuous path", SMALLER_IS_BETTER),
    Metric(
        "collision_geometry",
        "",
        "what judged clearance and collisions: discs, or map_cells (a map world's occupied cells)",
    ),
    Metric(
        "barn_score",
        "",
        "BARN's run.py: success x t* / clip(time to goal, 2 t*, 8 t*), t* = path length / 2 m/s",
        LARGER_IS_BETTER,
    ),
    Metric(
        "barn_reference",
        "",
        "the path barn_score's t* is measured on: shortest_path (our L*) or barn_path_file (BARN's own)",
    ),
    Metric(
        "time_efficiency",
        "",
        "(L* / v_max) / time to goal, not clipped (NaN if not reached)",
        LARGER_IS_BETTER,
    ),
    # --- worlds: generated and imported maps (docs/worlds.md) ---
    # A world's numbers, recorded in the run's spec (RunSpec.world); NaN-free, deterministic for
    # a world, not gated (the world is part of the task). docs/metrics.md#world-difficulty.
    Metric("world_shortest_path_m", "m", "worlds: length of the shortest collision-free path start to goal"),
    Metric("world_redraws", "", "worlds: unsolvable draws redrawn before this world"),
    Metric(
        "world_closest_obstacle_m",
        "m",
        "worlds: mean distance from the shortest path to the nearest obstacle",
    ),
    Metric("world_average_visibility_m", "m", "worlds: mean free ray length from the shortest path (BARN)"),
    Metric("world_dispersion", "", "worlds: mean free/occupied changes along rays from the path (BARN)"),
    Metric(
        "world_characteristic_dimension_m",
        "m",
        "worlds: mean narrowest axis through the shortest path's points (BARN)",
    ),
    Metric("world_tortuosity", "", "worlds: shortest path length / straight-line start-goal distance"),
    # A word, not a number: what the controller was told of the path (world.guidance).
    Metric("world_guidance", "", "worlds: the guidance the controller had: none, waypoints or path"),
    # A word too: what of the world the controller saw (world.sensing, docs/sensing.md).
    Metric("world_sensing", "", "worlds: what the controller saw: perfect, range R m or lidar (settings)"),
    # --- moving obstacles: only in runs with a moving obstacle (docs/moving-obstacles.md) ---
    Metric(
        "spacetime_clearance_min_m",
        "m",
        "moving: least body clearance over space-time, exact within each step (< 0: collision)",
        LARGER_IS_BETTER,
    ),
    Metric("spacetime_collisions", "", "moving: contacts, checked in continuous time", SMALLER_IS_BETTER),
    Metric(
        "time_to_collision_min_s",
        "s",
        "moving: least time to contact at constant relative velocity over the samples (inf: never)",
        LARGER_IS_BETTER,
    ),
    Metric(
        "safety_time_s", "s", "moving: time closer than the safety margin to an obstacle", SMALLER_IS_BETTER
    ),
    Metric("obstacle_speed_max_mps", "m/s", "moving: the fastest obstacle's (mean) speed"),
    Metric("obstacle_prediction", "", "moving: the controller's obstacle prediction mode"),
    # --- provenance: what computed the run (docs/results-store.md) ---
    Metric(
        "controller_impl",
        "",
        "the implementation that computed the run: compiled_rti (+c_loop where the C loop ran), "
        "casadi_sqp_gn/<qp solver>, casadi_nlp/<solver>, baseline/<kind>, plugin/<factory> <version>",
    ),
    Metric("casadi_version", "", "the CasADi version installed where the run was computed"),
    # --- the loop: section (docs/delay.md); overruns and the largest delay in every run ---
    Metric(
        "overruns",
        "",
        "solves whose compute delay exceeded dt (the next sample was skipped)",
        SMALLER_IS_BETTER,
        timing=True,
    ),
    Metric("compute_delay_max_s", "s", "largest compute delay tau_k of the run", timing=True),
    Metric("loop_compute_delay", "", "loop.compute_delay: none, fixed or scaled"),
    Metric("loop_delay_s", "s", "loop.delay_s: the fixed compute delay"),
    Metric("loop_slowdown", "", "loop.slowdown: s of the scaled compute delay"),
    Metric("loop_actuation_delay_s", "s", "loop.actuation_delay_s"),
    Metric("loop_odometry_rate_hz", "Hz", "loop.odometry_rate_hz (NaN: the pose at each step's instant)"),
    Metric("loop_judge_deadline", "", "loop.judge_deadline: the real-time rule is part of the verdict"),
    Metric("loop_wheel_radius_scale", "", "loop.wheel_radius_scale (robot / model)"),
    Metric("loop_track_width_scale", "", "loop.track_width_scale (robot / model)"),
    Metric("loop_velocity_limit_scale", "", "loop.velocity_limit_scale (robot / model)"),
    Metric("loop_friction_scale", "", "loop.friction_scale (MuJoCo wheel friction factor)"),
    Metric(
        "loop_deterministic", "", "false under compute_delay scaled: the trajectory depends on measured time"
    ),
    # --- the bicycle (docs/vehicles.md); only in runs with vehicle.model bicycle ---
    Metric("min_turning_radius_m", "m", "bicycle: L / tan(max_steering), the tightest turn it can drive"),
    Metric("steering_abs_max_rad", "rad", "bicycle: largest |steering angle| of the plant over the run"),
    Metric(
        "steering_saturation_share",
        "",
        "bicycle: share of steps with the steering at its lock",
        SMALLER_IS_BETTER,
    ),
    Metric("tight_turn_legs", "", "bicycle: legs whose end lies inside the start's minimum-turning circles"),
    # --- Nav2's tracking metrics (sim/tracking_metrics.py; its MPPI latency benchmark) ---
    Metric(
        "cross_track_error_rms_m",
        "m",
        "RMS distance of the true samples to the reference path (start -> waypoints or target)",
        SMALLER_IS_BETTER,
    ),
    Metric(
        "cross_track_error_max_m",
        "m",
        "largest distance of a true sample to the reference path",
        SMALLER_IS_BETTER,
    ),
    Metric(
        "goal_overshoot_rad",
        "rad",
        "how far the final rotation went past the goal heading, near the goal (Nav2)",
        SMALLER_IS_BETTER,
    ),
    Metric(
        "prediction_error_m",
        "m",
        "mean distance of the true position to the plan's prediction 20 steps (<= N) earlier; "
        "runs with an actuator or loop delays",
        SMALLER_IS_BETTER,
    ),
    Metric("command_jitter_v_mps", "m/s", "RMS of the second difference of the applied v", SMALLER_IS_BETTER),
    Metric(
        "command_jitter_omega_radps",
        "rad/s",
        "RMS of the second difference of the applied omega",
        SMALLER_IS_BETTER,
    ),
    Metric(
        "accel_limit_violations",
        "",
        "commands beyond the actuator's acceleration limits from the previous one (runs with plant.actuator)",
        SMALLER_IS_BETTER,
    ),
    Metric("time_to_speed_s", "s", "first time the driven speed reached 90 % of v_max (NaN if never)"),
    Metric("command_hash", "", "SHA-256 (16 hex) of every applied command: equal means bit-identical"),
    # --- the normalised real-time rule (thresholds.real_time_clock: normalised; sim/probe.py) ---
    Metric(
        "solve_cpu_time_normalised_max_s",
        "s",
        "slowest solve's CPU time over the inflation the probe measured nearest to it (K slowest re-solved)",
        timing=True,
    ),
    Metric("probe_count", "", "probes timed during the run (normalised rule)", timing=True),
    Metric("probe_inflation_median", "", "median of the probes' time / the probe's quiet value", timing=True),
    Metric(
        "probe_noise_rel",
        "",
        "the band's half-width w: median probe spread (max / min of its repeats - 1), >= 0.05",
        timing=True,
    ),
    Metric("probe_quiet_cpu_s", "s", "the probe's quiet CPU time the inflations divide by", timing=True),
    Metric("probe_quiet_source", "", "calibrated ($SEATER_BENCH_PROBE_QUIET_S), process_min or none"),
    Metric(
        "real_time_margin",
        "",
        "deadline / normalised max: > 1 is headroom (normalised rule)",
        LARGER_IS_BETTER,
        timing=True,
    ),
    Metric("real_time_verdict", "", "pass, marginal or fail: the normalised rule with its band", timing=True),
)

BY_NAME: dict[str, Metric] = {metric.name: metric for metric in METRICS}
# Metrics that depend on wall-clock time; everything else is deterministic for a spec.
TIMING_METRICS: tuple[str, ...] = tuple(m.name for m in METRICS if m.timing)
# Compared by value in the regression gate, with a default tolerance each.
GATED_METRICS: tuple[Metric, ...] = tuple(m for m in METRICS if m.tolerance is not None)
EXACT_METRICS: tuple[str, ...] = tuple(m.name for m in METRICS if m.exact)
