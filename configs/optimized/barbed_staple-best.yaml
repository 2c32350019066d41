# Best design of `meshstaple optimize` on barbed_staple (results/optimize_benchmark/barbed_staple.optuna.sqlite):
# phi_t = 5.39532 ± 0.0134 (trial 1005, 1720000 samples per stage, seed 585209579533085471).
# `meshstaple run` on this file gives these numbers again; `meshstaple export` prints it.
particle:
  kind: barbed_staple
  leg: 0.568438190247852
  angle: 51.000623189652764
  twist: 25.78652650040862
  barb_length: 0.021265663059096107
  barb_angle: 10.219233817688677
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
  samples: 1720000
  seed: 585209579533085471
