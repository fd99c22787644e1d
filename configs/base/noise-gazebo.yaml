# The noise of the paper's Gazebo runs (Tables 3-4): 15 % relative control noise and 0.04 m of
# localisation noise. The seeds are each study's own (the paper's 3 trials: seeds [0, 1, 2]).
noise:
  control_rel: 0.15
  localisation_sigma_m: 0.04
