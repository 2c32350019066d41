# A barbed staple over six parameters: the paper's closing outlook ("more complex
# three-dimensional designs, for example branched particles with barbs").
# benchmarks/optimize.py runs it in at most 10 minutes on 2 cores.
particle:
  kind: barbed_staple
  crown: 1.0
  diameter: 0.035
model:
  orientation: isotropic
  packing_constant: 11.5
  outputs: [v_ex, phi, p_v, p_e, p_et, p_t, phi_t]
sampling:
  samples: 20000
  seed: 1
optimize:
  objective: phi_t
  space:
    particle.angle: [20, 120]         # theta, degrees
    particle.leg: [0.1, 1.5]          # w/l
    particle.twist: [0, 180]          # beta, degrees
    particle.barb_length: [0.02, 0.4] # of the crown
    particle.barb_angle: [10, 170]    # between barb and leg, degrees
    particle.barb_position: [0.2, 1.0]  # along the leg, from the crown
  constraints: [crossing_legs]
  trials: 1000
  time_budget: 560
  sampler: tpe
  batch: 8
  refine:
    candidates: 4
    target_rse: 0.005
    rounds: 2
    share: 0.2
