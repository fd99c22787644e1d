# Random discs at three densities (0.1, 0.25 and 0.5 discs per m², cycled through the world
# indices: worlds 0, 3, 6, ... are the sparsest), worlds of 20 x 20 m, start and goal drawn
# per world at least 10 m apart (docs/worlds.md). IPOPT is slow in clutter: 2 worlds here
# (the variant fast sweeps 50). Its variants (`configs/worlds-random.yaml:NAME`,
# docs/scenarios.md#variants): the fast controller, without guidance, the baselines, and recommend.
extends: [base/vehicle.yaml, base/paper-controller.yaml, base/noise.yaml, base/thresholds.yaml]
name: worlds-random
description: >
  Random discs (radius 0.1-0.4 m, 0.1 m apart, 1 m clear around start and goal) at 0.1, 0.25 and
  0.5 discs/m² on 20 x 20 m; 2 worlds (the first two densities); start and goal drawn per world.
controller:                # the paper's: single shooting on IPOPT
  max_obstacles: 8         # the 8 discs nearest the predicted path (docs/obstacle-selection.md)
safety_margin_m: 0.05
noise:
  seeds: 1
world:
  generator: random_discs
  seed: 0
  size_m: [20.0, 20.0]
  density_per_m2: [0.1, 0.25, 0.5]
  radius_m: [0.1, 0.4]
  min_gap_m: 0.1
  clear_radius_m: 1.0
  endpoints: {mode: random, min_distance_m: 10.0}
grid:
  dt_s: [0.2, 0.5]
  horizon: [10, 20]
  world: 2
stop:
  max_time_s: 80.0
variants:
  # The fast controller (compiled RTI on DAQP, as table1.yaml:fast) on 50 worlds, a Table-1-like
  # dt x N grid.
  fast:
    extends: base/fast-controller.yaml
    name: worlds-random-fast
    description: >
      Random discs (radius 0.1-0.4 m, 0.1 m apart, 1 m clear around start and goal) at 0.1, 0.25 and
      0.5 discs/m² on 20 x 20 m; 50 worlds over the three densities; start and goal drawn per world.
    grid: {world: 50}
  # Without guidance (world.guidance: none: what the horizon alone can do).
  fast-none:
    extends: base/fast-controller.yaml
    name: worlds-random-fast-none
    description: >
      Random discs (radius 0.1-0.4 m, 0.1 m apart, 1 m clear around start and goal) at 0.1, 0.25 and
      0.5 discs/m² on 20 x 20 m; 50 worlds over the three densities; start and goal drawn per world.
    grid: {world: 50}
    world:
      guidance: none          # the goal alone, no global path (docs/worlds.md#guidance)
  # The baselines on the task of the fast variant, on 10 of its worlds (the fast NMPC's own
  # runs: results/worlds-random-fast): one study with a controller axis, as
  # table1.yaml:baselines. Part of the baselines study: results/baselines.md.
  baselines:
    extends: base/baseline-controllers.yaml
    remove: controller
    name: baselines-worlds-random
    description: >
      Random discs (radius 0.1-0.4 m, 0.1 m apart, 1 m clear around start and goal) at 0.1, 0.25 and
      0.5 discs/m² on 20 x 20 m; 50 worlds over the three densities; start and goal drawn per world.
    controllers:        # the 8 discs nearest the predicted path, as the NMPC's
      mppi: {max_obstacles: 8}
      dwa: {max_obstacles: 8}
      pure-pursuit: {max_obstacles: 8}
    grid:
      controller: [mppi, dwa, pure-pursuit]
      dt_s: [0.2]
      horizon: [20]
      world: 10
  # Five controllers ranked on the 50 worlds of the fast variant at one cell (dt 0.2 s, N 20):
  # the fast NMPC, the paper's NMPC (IPOPT), MPPI, DWA and pure pursuit, each seeing the 8 discs
  # nearest its predicted path. `seater-bench leaderboard results/leaderboard-worlds-random`.
  leaderboard:
    extends: base/baseline-controllers.yaml
    remove: controller
    name: leaderboard-worlds-random
    description: >
      Five controllers on 50 random-disc worlds (0.1, 0.25 and 0.5 discs/m² on 20 x 20 m, start and
      goal drawn per world), dt 0.2 s, N 20: fast NMPC, IPOPT NMPC, MPPI, DWA, pure pursuit.
    controllers:
      nmpc-fast: {max_obstacles: 8}
      nmpc-ipopt:             # the paper's controller (base/paper-controller.yaml), K = 8
        transcription: single_shooting
        Q: [1.0, 5.0, 0.1]
        R: [0.5, 0.05]
        solver: ipopt
        warm_start: true
        max_obstacles: 8
      mppi: {max_obstacles: 8}
      dwa: {max_obstacles: 8}
      pure-pursuit: {max_obstacles: 8}
    grid:
      controller: [nmpc-fast, nmpc-ipopt, mppi, dwa, pure-pursuit]
      dt_s: [0.2]
      horizon: [20]
      world: 50
  # The new question of docs/recommend.md: the best (dt, N, Q, R) for these worlds with the fast
  # controller at a pass rate >= 0.95 on the lower 95 % Wilson bound, the real-time rule
  # included. `seater-bench recommend configs/worlds-random.yaml:recommend-fast`.
  recommend-fast:
    extends: base/fast-controller.yaml
    name: recommend-worlds-random-fast
    description: >
      Random discs (radius 0.1-0.4 m, 0.1 m apart, 1 m clear around start and goal) at 0.1, 0.25 and
      0.5 discs/m² on 20 x 20 m; 50 worlds over the three densities; start and goal drawn per world.
    grid: {world: 50}
    search:
      dt_s: [0.2, 0.5]
      horizon: [10, 20, 30]
      Q: [[1.0, 5.0, 0.1], [1.0, 1.0, 0.1]]
      R: [[0.5, 0.05], [0.1, 0.05]]
      min_pass_rate: 0.95
      minimise: [time_to_goal_s, position_error_m]
      # A seed is one run on each of the 50 worlds; 100/100 passed is the least that reaches 0.95.
      max_seeds: 2
      trials: 24
      max_runs: 1200
