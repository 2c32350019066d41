# Fig. 11: effect of the twist beta for theta = 60 and 90 degrees, isotropic
# orientations (w/l = 0.5, d/l = 0.035).
particle:
  kind: staple
  crown: 1.0
  leg: 0.5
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
    particle.angle: [60, 90]
    particle.twist: {linspace: [0, 180, 19]}    # every 10 degrees
