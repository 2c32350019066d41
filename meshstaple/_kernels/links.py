r"""Who hooks whom in a posed bundle: reciprocal engagement and "hangs from" per neighbouring pair.

For a pair (i, j) of posed particles (row-major rotations R, reference
points c), particle j is seen from i's body frame: :math:`r = R_i^T R_j`,
:math:`t = R_i^T (c_j - c_i)`. Then

* **engaged**: the static reciprocal engagement of Sec. 3, a branch of j
  through a net of i and a branch of i through a net of j
  (:func:`~meshstaple._kernels.nets.pose_engagement`);
* **j hangs from i**: translating j straight down relative to i,
  :math:`b = R_i^T (0, 0, -1)`, j runs into i before the engagement is lost,
  :math:`s_c < s_e`: the ``blocked`` trap test of Eq. 7
  (:func:`~meshstaple._kernels.traps.renewed_contact`,
  :func:`~meshstaple._kernels.traps.lost_engagement`) with the bounce direction fixed
  to gravity. Lifting i, j then comes along.

The kernel takes the grouped :class:`~meshstaple._kernels.tbt.Pair`, so it is
``nogil`` and run on ranges by :func:`~meshstaple._kernels.threads.run_ranges`;
each pair's result depends only on that pair.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from meshstaple._kernels.jit import entry
from meshstaple._kernels.nets import pose_engagement
from meshstaple._kernels.overlap import chain_min_dist2
from meshstaple._kernels.traps import lost_engagement, renewed_contact

__all__ = ["links_block"]


@nb.njit(inline="always")
def _relative(ra, ca, rb, cb):
    """(r, t, b) of body b seen from body a: R_a^T R_b, R_a^T (c_b - c_a), R_a^T (0, 0, -1)."""
    r = (ra[0] * rb[0] + ra[3] * rb[3] + ra[6] * rb[6], ra[0] * rb[1] + ra[3] * rb[4] + ra[6] * rb[7],
         ra[0] * rb[2] + ra[3] * rb[5] + ra[6] * rb[8],
         ra[1] * rb[0] + ra[4] * rb[3] + ra[7] * rb[6], ra[1] * rb[1] + ra[4] * rb[4] + ra[7] * rb[7],
         ra[1] * rb[2] + ra[4] * rb[5] + ra[7] * rb[8],
         ra[2] * rb[0] + ra[5] * rb[3] + ra[8] * rb[6], ra[2] * rb[1] + ra[5] * rb[4] + ra[8] * rb[7],
         ra[2] * rb[2] + ra[5] * rb[5] + ra[8] * rb[8])
    dx = cb[0] - ca[0]
    dy = cb[1] - ca[1]
    dz = cb[2] - ca[2]
    t = (ra[0] * dx + ra[3] * dy + ra[6] * dz, ra[1] * dx + ra[4] * dy + ra[7] * dz,
         ra[2] * dx + ra[5] * dy + ra[8] * dz)
    return r, t, (-ra[6], -ra[7], -ra[8])


@entry(nogil=True)
def links_block(pair, rot1, pos1, rot2, pos2, pairs, start, stop, engaged, hangs, gap):
    """Pairs ``start..stop-1`` of ``pairs`` (P, 2): i of set 1 (``pair.one``), j of set 2 (``pair.two``).

    Writes ``engaged[p]`` (reciprocal engagement), ``hangs[p]`` (j hangs
    from i) and ``gap[p]``, the centreline distance less rho (negative:
    the two overlap).
    """
    one = pair.one
    two = pair.two
    n = two.segs.shape[0] * one.tris.shape[0] + two.tris.shape[0] * one.segs.shape[0]
    los = np.empty(max(n, 1))
    his = np.empty(max(n, 1))
    at0 = np.empty(max(n, 1), dtype=np.bool_)
    for p in range(start, stop):
        i = pairs[p, 0]
        j = pairs[p, 1]
        r, t, b = _relative(rot1[i], pos1[i], rot2[j], pos2[j])
        gap[p] = math.sqrt(chain_min_dist2(one.segs, two.segs, r, t[0], t[1], t[2], -1.0)[0]) - pair.rho
        fseg, _, _, back = pose_engagement(one.segs, one.tris, two.segs, two.tris, pair.reach_f, pair.reach_b,
                                           pair.crossing, pair.radius_f, pair.radius_b, r, t[0], t[1], t[2])
        engaged[p] = fseg >= 0 and back
        hangs[p] = False
        if engaged[p]:
            s_c = renewed_contact(pair, r, t[0], t[1], t[2], b[0], b[1], b[2])
            if s_c < np.inf:
                hangs[p] = s_c < lost_engagement(pair, r, t[0], t[1], t[2], b[0], b[1], b[2], los, his, at0)
