"""The density phi of a poured bundle: particles per l^3 (the paper's Eq. 3 and Fig. 3c).

Two readings, both reported:

* ``phi_height``: the paper's own measurement (Sec. 3, "the height of the
  bundle was used to compute its volume"): N over the container's section
  times the bundle's height H. H is the median, over square columns of side
  l/2 whose centres lie at least l/2 inside the wall, of the highest
  material point in the column (a ruler laid on the surface).
* ``phi_core``: reference points per l^3 in the settled region away from the
  walls: radius R - l about the axis, heights from l/2 above the floor to l
  below H (``None`` when that region is empty, a bundle less than 1.5 l deep).
"""

from __future__ import annotations

import math

import numpy as np

from meshstaple.bundle.pour import Bundle

__all__ = ["bundle_height", "densities"]


def bundle_height(bundle: Bundle) -> float:
    """H: median over columns of side l/2 of the highest material point [length]."""
    l = bundle.particle.reference_length
    r = 0.5 * bundle.particle.cross_section.a
    pts = bundle.segments().reshape(-1, 3)
    side = 0.5 * l
    ij = np.floor(pts[:, :2] / side).astype(np.int64)
    tops: dict[tuple, float] = {}
    for (i, j), z in zip(map(tuple, ij), pts[:, 2] + r):
        if z > tops.get((i, j), -math.inf):
            tops[(i, j)] = z
    inner = [z for (i, j), z in tops.items()
             if math.hypot((i + 0.5) * side, (j + 0.5) * side) <= bundle.radius - 0.5 * l]
    return float(np.median(inner)) if inner else float(pts[:, 2].max() + r)


def densities(bundle: Bundle) -> dict:
    """phi_height, phi_core (particles per l^3), H and the core's particle count."""
    l = bundle.particle.reference_length
    height = bundle_height(bundle)
    section = math.pi * bundle.radius**2
    out = {"height": height / l, "phi_height": bundle.n * l**3 / (section * height), "phi_core": None, "core_count": 0}
    rc = bundle.radius - l
    lo, hi = 0.5 * l, height - l
    if rc > 0 and hi > lo:
        p = bundle.positions
        inside = (np.hypot(p[:, 0], p[:, 1]) < rc) & (p[:, 2] >= lo) & (p[:, 2] < hi)
        out["core_count"] = int(inside.sum())
        out["phi_core"] = float(inside.sum() * l**3 / (math.pi * rc * rc * (hi - lo)))
    return out
