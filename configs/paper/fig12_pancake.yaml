# Fig. 12c-d: effect of the twist beta on "pancaked" staples (crowns in the
# horizontal plane, Sec. 6) for theta = 90 and 60 degrees. Plot it together
# with fig11_twist's store to draw the isotropic case for reference.
particle:
  kind: staple
  crown: 1.0
  leg: 0.5
  diameter: 0.035
model:
  orientation: pancake
  pancake_rule: symmetric
  packing_constant: 11.5
  outputs: [v_ex, phi, r_ex, p_v, p_e, p_et, p_t, phi_t]
sampling:
  samples: 1000000
  seed: 1
sweep:
  grid:
    particle.angle: [60, 90]
    particle.twist: {linspace: [0, 180, 19]}
