# The paper's long-leg Swingline staples (Sec. 4.2, Fig. 6b): d^2 = 0.74 x 0.59 mm^2,
# w = 9.5 mm and 12.7 mm, l = 12.7 mm; in mm. theta = 90: office staples as made (the paper
# bends only the standard staples to other angles).
particle:
  kind: staple
  crown: 12.7
  leg: 9.5
  angle: 90
  cross_section: {rectangle: [0.74, 0.59]}
model:
  packing_constant: 11.5
  outputs: [v_ex, phi, r_ex, p_v, p_e, p_et, p_t, phi_t]
sampling:
  samples: 200000
  target_rse: 0.05
  seed: 1
  backend: auto
  segments: 32
sweep:
  grid:
    particle.leg: [9.5, 12.7]
