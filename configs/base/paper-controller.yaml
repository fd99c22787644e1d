# The paper's controller: single shooting on IPOPT, with its weights (docs/controller.md).
controller:
  transcription: single_shooting
  Q: [1.0, 5.0, 0.1]
  R: [0.5, 0.05]
  solver: ipopt
  warm_start: true
