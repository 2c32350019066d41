# An arbitrary backbone: a staple whose legs carry inward hooks, given node by node.
particle:
  kind: backbone
  nodes:
    - [-0.5, 0.0, 0.0]
    - [0.5, 0.0, 0.0]
    - [0.5, 0.5, 0.0]
    - [0.35, 0.4, 0.0]
    - [-0.5, 0.5, 0.0]
    - [-0.35, 0.4, 0.0]
  edges: [[0, 1], [1, 2], [2, 3], [0, 4], [4, 5]]
  nets: [[0, 1, 2, 4], [2, 3, 1], [4, 5, 0]]
  diameter: 0.035
  reference_length: 1.0
model:
  outputs: [v_ex, phi, p_v, p_e, p_et, p_t, phi_t]
sampling:
  samples: 100000
  seed: 1
