# The paper's thick staples (Sec. 5, Fig. 8): the theta = 60 steel staple's contour
# (l = 12.7 mm, w = 6.35 mm) laser-cut from 0.85 mm and 1.5 mm acrylic sheet, square sections; in mm.
particle:
  kind: staple
  crown: 12.7
  leg: 6.35
  angle: 60
  cross_section: square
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
    particle.diameter: [0.85, 1.5]
