# A thick staple with a square section, like the paper's laser-cut acrylic staples
# (Sec. 5): theta = 60, d/l = 0.067. Square sections run on the mesh backend.
particle:
  kind: staple
  crown: 1.0
  leg: 0.5
  angle: 60
  diameter: 0.067
  cross_section: square
model:
  outputs: [v_ex, phi, pf, r_ex]
sampling:
  samples: 100000
  seed: 1
  backend: auto
  segments: 32
