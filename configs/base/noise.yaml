# The noise of the paper's Python runs (Tables 1-2): 10 % relative control noise and 0.02 m of
# localisation noise. The seeds are each study's own (`noise: {seeds: ...}` in the scenario file).
noise:
  control_rel: 0.10
  localisation_sigma_m: 0.02
