# The controllers of the baselines study (docs/baselines.md), by the names runs.csv gives them
# (controller_name); a scenario picks them with grid.controller. nmpc-fast is the block that
# base/fast-controller.yaml and base/paper-controller.yaml make, written out as one named block
# (the compiled RTI on DAQP, configs/table1-fast.yaml's controller); the others at their defaults.
# A piece, not a scenario (docs/scenarios.md#controllers-and-vehicles-as-axes).
controllers:
  nmpc-fast:
    transcription: single_shooting
    Q: [1.0, 5.0, 0.1]
    R: [0.5, 0.05]
    solver: sqp_gn
    qp_solver: daqp
    sqp_max_iter: 1
    warm_start: true
    jit: true
    warm_start_duals: true
  mppi: {kind: mppi}                   # 1000 samples, rollout horizon N, model dt = dt
  dwa: {kind: dwa}                     # 20 x 20 velocity samples, 1 s rollouts
  pure-pursuit: {kind: pure_pursuit}   # regulated, lookahead 0.4 m
