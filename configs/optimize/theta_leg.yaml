# The theta - w/l design space of Fig. 13 (the paper's Sec. 7 map), searched by
# meshstaple optimize instead of a 5750-design grid. benchmarks/optimize.py
# compares its optimum with the map's; docs/optimize.md gives the figures.
particle:
  kind: staple
  crown: 1.0
  diameter: 0.035
  twist: 0
model:
  orientation: isotropic
  packing_constant: 11.5
  outputs: [v_ex, phi, p_v, p_e, p_et, p_t, phi_t]
sampling:
  samples: 20000        # the cheap exploration: phi_t rse ~1.5% near the optimum
  seed: 1
optimize:
  objective: phi_t
  space:
    particle.angle: [20, 120]    # theta, degrees (the map's range)
    particle.leg: [0.02, 1.5]    # w/l (crown = 1)
  constraints: [crossing_legs]
  trials: 400
  sampler: tpe
  batch: 8
  refine:
    candidates: 4
    target_rse: 0.004
    rounds: 2
