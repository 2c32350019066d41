# Fig. 7: effect of the leg length w/l at theta = 90 degrees, d/l = 0.035.
particle:
  kind: staple
  crown: 1.0
  angle: 90
  diameter: 0.035
model:
  orientation: isotropic
  packing_constant: 11.5
  outputs: [v_ex, phi, r_ex, p_v, p_e, p_et, p_t, phi_t]
sampling:
  samples: 1000000
  seed: 1
sweep:
  grid:
    particle.leg: {linspace: [0.05, 1.5, 30]}   # w/l, every 0.05
