# The pick-up test over the crown-leg angle (paper, Fig. 2b) as a resumable sweep:
#   meshstaple sweep configs/pickup/theta_sweep.yaml
# 5 designs x 3 bundles of 1000 staples: about 15 bundles x 4-5 min on a busy 2-core machine.
particle:
  kind: staple
  crown: 1.0
  leg: 0.5
  diameter: 0.035
model:
  outputs: [pickup_fraction, pickup_phi, pickup_degree, pickup_cluster]
pickup:
  particles: 1000
  bundles: 3
  seed: 1
sweep:
  grid:
    particle.angle: [20, 45, 60, 90, 120]
