# The paper's vehicle (SEATER, Tables 1-4): a differential drive 0.3 m across. Its speed limits are
# not in the paper: they are the CasADi MPC tutorial's (docs/controller.md#vehicle-limits).
# A piece, not a scenario: scenario files name it in `extends:` (docs/scenarios.md#pieces-extends).
vehicle:
  diameter_m: 0.3
  v_min_mps: -0.6          # not in the paper: CasADi MPC tutorial limits
  v_max_mps: 0.6
  omega_max_radps: 0.7853981633974483   # pi/4
