# Fig. 9 with the sections the experiment had: d/l swept for square sections (the
# laser-cut acrylic staples) beside round ones of the same d, theta = 60, w/l = 0.5.
# Round designs run on the exact capsule engine, square ones on meshes (backend auto).
particle:
  kind: staple
  crown: 1.0
  leg: 0.5
  angle: 60
model:
  orientation: isotropic
  packing_constant: 11.5
  outputs: [v_ex, phi, r_ex, p_v, p_e, p_et, p_t, phi_t]
sampling:
  samples: 200000
  target_rse: 0.03
  seed: 1
  backend: auto
  segments: 32
sweep:
  grid:
    particle.diameter: {linspace: [0.035, 0.12, 5]}
    particle.cross_section: [round, square]
