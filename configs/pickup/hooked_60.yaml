# The virtual pick-up test of the theta = 60 deg staple (paper, Fig. 2b: picked-up fraction > 0.8).
particle:
  kind: staple
  crown: 1.0
  leg: 0.5
  angle: 60
  diameter: 0.035
pickup:
  particles: 1000
  bundles: 3
  seed: 1
