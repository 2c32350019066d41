# Beyond the design map: crown-leg angle, leg length, wire thickness and twist
# of a staple at once (theta, w/l, d/l, beta). benchmarks/optimize.py runs it
# in at most 10 minutes on 2 cores; docs/optimize.md gives the result.
particle:
  kind: staple
  crown: 1.0
model:
  orientation: isotropic
  packing_constant: 11.5
  outputs: [v_ex, phi, p_v, p_e, p_et, p_t, phi_t]
sampling:
  samples: 20000        # the cheap exploration
  seed: 1
optimize:
  objective: phi_t
  space:
    particle.angle: [20, 120]      # theta, degrees
    particle.leg: [0.02, 1.5]      # w/l
    particle.diameter: [0.02, 0.08]  # d/l: the thin end is a printing limit (0.25 mm at a 12.7 mm crown)
    particle.twist: [0, 180]       # beta, degrees
  constraints: [crossing_legs]     # untwisted staples whose legs cross
  trials: 1200
  time_budget: 560                 # seconds, exploration and refinement
  sampler: tpe
  batch: 8
  refine:
    candidates: 4
    target_rse: 0.004
    rounds: 2
    share: 0.2
