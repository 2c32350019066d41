# The paper's real particles at their real size, in mm (l = 12.7 mm crown):
# the steel office staple, d^2 = 0.41 x 0.48 mm^2, w = 6.35 mm, theta = 60 (Sec. 2, Fig. 1a).
# Its siblings are in real_sections_*.yaml; each runs the whole model on the mesh engine
# (sampling.backend: auto picks meshes for every non-round section).
particle:
  kind: staple
  crown: 12.7
  leg: 6.35
  angle: 60
  cross_section: {rectangle: [0.41, 0.48]}
model:
  packing_constant: 11.5
  outputs: [v_ex, phi, r_ex, p_v, p_e, p_et, p_t, phi_t]
sampling:
  samples: 200000
  target_rse: 0.05
  seed: 1
  backend: auto
  segments: 32
