# Fig. 9: effect of the backbone thickness d/l at theta = 60 degrees, w/l = 0.5.
particle:
  kind: staple
  crown: 1.0
  leg: 0.5
  angle: 60
model:
  orientation: isotropic
  packing_constant: 11.5
  outputs: [v_ex, phi, r_ex, p_v, p_e, p_et, p_t, phi_t]
sampling:
  samples: 1000000
  seed: 1
sweep:
  grid:
    particle.diameter: {linspace: [0.035, 0.065, 7]}   # d/l, every 0.005
