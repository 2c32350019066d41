# Best design of `meshstaple optimize` on barbed_staple (results/optimize_benchmark/barbed_staple.optuna.sqlite):
# phi_t = 4.01245 ± 0.01 (trial 1007, 2890000 samples per stage, seed 5318020805095768385).
# `meshstaple run` on this file gives these numbers again; `meshstaple export` prints it.
particle:
  kind: barbed_staple
  leg: 0.48882236714380645
  angle: 45.20557793574763
  twist: 13.228768206178906
  barb_length: 0.02375051486899562
  barb_angle: 163.50428599022726
  barb_position: 0.8539033887901216
model:
  outputs:
  - v_ex
  - phi
  - p_v
  - p_e
  - p_et
  - p_t
  - phi_t
sampling:
  samples: 2890000
  seed: 5318020805095768385
