# Best design of `meshstaple optimize` on staple_4d (results/optimize_benchmark/staple_4d.optuna.sqlite):
# phi_t = 13.9242 ± 0.0278 (trial 1207, 1640000 samples per stage, seed 3040364489127440530).
# `meshstaple run` on this file gives these numbers again; `meshstaple export` prints it.
particle:
  kind: staple
  leg: 0.5739833551423426
  angle: 41.45910578717823
  twist: 21.050520670229393
  diameter: 0.0200308072490804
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
  samples: 1640000
  seed: 3040364489127440530
