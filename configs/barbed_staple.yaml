# A staple with a harpoon barb at each leg tip; each barb adds its own catch net.
particle:
  kind: barbed_staple
  crown: 1.0
  leg: 0.5
  angle: 90
  diameter: 0.035
  barb_length: 0.15
  barb_angle: 30
  barb_position: 1.0
model:
  outputs: [v_ex, phi, p_v, p_e, p_et, p_t, phi_t]
sampling:
  samples: 100000
  seed: 1
