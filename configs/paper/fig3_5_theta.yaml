# Figs. 3b-c, 4b and 5a-d: standard staples (w/l = 0.5, d/l = 0.035) against
# the crown-leg angle theta. Run: meshstaple sweep configs/paper/fig3_5_theta.yaml
particle:
  kind: staple
  crown: 1.0            # l
  leg: 0.5              # w
  diameter: 0.035       # d
  twist: 0
model:
  orientation: isotropic
  packing_constant: 11.5
  outputs: [v_ex, phi, r_ex, p_v, p_e, p_et, p_t, phi_t]
sampling:
  samples: 1000000      # N = 10^6 realizations, as in the paper
  seed: 1
sweep:
  grid:
    particle.angle: {linspace: [0, 180, 37]}    # every 5 degrees
  skip: [crossing_legs]
