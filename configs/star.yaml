# A planar three-armed star; nets between neighbouring arms.
particle:
  kind: star
  arms: 3
  arm: 0.5
  layout: planar
  diameter: 0.035
  reference_length: 1.0
model:
  outputs: [v_ex, phi, p_v, p_e, p_et, p_t, phi_t]
sampling:
  samples: 100000
  seed: 1
