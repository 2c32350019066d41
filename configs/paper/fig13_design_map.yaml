# Fig. 13: the theta - w/l design map (Sec. 7): 20 <= theta <= 120 degrees,
# 0 < w/l <= 1.5, designs whose legs cross (2 (w/l) cos(theta) > 1) left out.
# 101 x 75 = 7575 grid points, 5750 designs after the skip.
# meshstaple sweep configs/paper/fig13_design_map.yaml prints the optimum of
# phi_t with its uncertainty; benchmarks/design_map.py times it.
particle:
  kind: staple
  crown: 1.0
  diameter: 0.035
  twist: 0
model:
  orientation: isotropic
  packing_constant: 11.5
  outputs: [v_ex, phi, p_v, p_e, p_et, p_t, phi_t]
sampling:
  samples: 60000        # phi_t rse ~1.5% near the optimum; ~15 min on 2 cores
  seed: 1
sweep:
  grid:
    particle.angle: {linspace: [20, 120, 101]}  # theta, every degree
    particle.leg: {linspace: [0.02, 1.5, 75]}   # w/l (crown = 1), every 0.02
  skip: [crossing_legs]
