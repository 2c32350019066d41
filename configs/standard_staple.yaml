# The standard office staple of the paper (Fig. 1a, Sec. 3): w/l = 0.5, d/l = 0.035.
particle:
  kind: staple
  crown: 1.0            # l
  leg: 0.5              # w
  angle: 90             # theta, degrees
  twist: 0              # beta, degrees
  diameter: 0.035       # d
  cross_section: round
model:
  orientation: isotropic
  packing_constant: 11.5      # C of Eq. 3 (paper's fit; Gravish et al.: 8.75)
  outputs: [v_ex, phi, r_ex, p_v, p_e, p_et, p_t, phi_t]
sampling:
  samples: 200000
  seed: 1
  backend: auto
