# Best design of `meshstaple optimize` on theta_leg (results/optimize_benchmark/theta_leg.optuna.sqlite):
# phi_t = 5.44986 ± 0.0109 (trial 448, 2640000 samples per stage, seed 8592534911192987601).
# `meshstaple run` on this file gives these numbers again; `meshstaple export` prints it.
particle:
  kind: staple
  leg: 0.5638354727586162
  angle: 51.56253325300283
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
  samples: 2640000
  seed: 8592534911192987601
