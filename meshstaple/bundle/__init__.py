"""The virtual pick-up test (paper, Sec. 2): pour a bundle, find who hooks whom, lift it with a tool.

* :mod:`~meshstaple.bundle.tool`: the tool of three staples in a handle;
* :mod:`~meshstaple.bundle.pour`: N particles poured into a cylinder around it
  (ballistic deposition and a sedimentation Monte Carlo annealed to rest);
* :mod:`~meshstaple.bundle.network`: reciprocal engagement and "hangs from"
  links per neighbouring pair, degrees, clusters, the lifted set;
* :mod:`~meshstaple.bundle.density`: the bundle's density phi (Eq. 3's check);
* :mod:`~meshstaple.bundle.run`: the whole test over several bundles, with errors;
* :mod:`~meshstaple.bundle.scene`: the bundle as a PLY scene.

The bundle layer sits above the config (it reads the ``pickup:`` section)
and below the sweep. docs/pickup.md states every choice.
"""
