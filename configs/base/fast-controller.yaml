# The fast controller: the paper's cost and model, solved by real-time iteration (one Gauss-Newton
# QP per step, DAQP) instead of IPOPT. Not the paper's setup; it gives the same PASS/FAIL verdict
# in every cell of Tables 1 and 2 (see results/bench.md) about 15x faster.
extends: paper-controller.yaml
controller:
  solver: sqp_gn
  qp_solver: daqp
  sqp_max_iter: 1
  # The compiled real-time iteration (seater_bench/control/rti/): generated QP data + DAQP's C API,
  # the whole closed loop in one C call; the working set starts from the shifted solution's.
  # Same verdict as the paper's controller in all 20 cells of Table 1 and 8 of Table 2 (docs/rti.md).
  jit: true
  warm_start_duals: true
