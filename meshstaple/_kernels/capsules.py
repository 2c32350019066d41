r"""The capsule engine's answers to the pair questions of :mod:`meshstaple._kernels.engines`.

A round particle is the union of capsules of radius d/2 about its backbone
segments; every answer is exact up to rounding:

* overlap: :func:`~meshstaple._kernels.overlap.chains_overlap`;
* first contact along u: :func:`~meshstaple._kernels.toi.chain_impact` (i, j:
  the touching segments of 1 and 2), and its point and normal
  :func:`~meshstaple._kernels.toi.impact_contact`;
* renewed contact along b (:func:`recontact`): the least entry of the pair
  intervals whose exit lies beyond ``eps`` (the touching pair itself moves
  apart);
* engagement: :func:`~meshstaple._kernels.nets.pose_engagement`;
* loss of engagement (:func:`escape`): where the union of the crossing
  intervals that contain s = 0 ends, the smaller of the two directions (a
  branch of 2 through a net of 1, a branch of 1 through a net of 2). Which
  intervals contain s = 0 is decided by the exact static test at the contact
  pose, the same one that found the pair engaged, so the two never disagree.
"""

from __future__ import annotations

import numba as nb
import numpy as np

from meshstaple._kernels.crossings import branch_interval, branch_meets
from meshstaple._kernels.engines import (
    ENGINES,
    Capsules,
    contact_frame,
    edge_recontact,
    pair_contact,
    pair_engagement,
    pair_escape,
    pair_overlaps,
    pair_work,
)
from meshstaple._kernels.intervals import coverage_end, keep_interval, pair_interval
from meshstaple._kernels.jit import kernel
from meshstaple._kernels.nets import pose_engagement
from meshstaple._kernels.overlap import chains_overlap, pose_point, pose_segment
from meshstaple._kernels.toi import apart_impact, chain_impact, impact_contact, pair_ball

__all__ = ["recontact", "crossing_escape", "crossing_work", "backbone_engagement"]


@kernel
def recontact(pair, r, tx, ty, tz, bx, by, bz):
    """First renewed contact along b: (s_c, segment of 1, segment of 2); (inf, -1, -1) if none.

    A pair is skipped when the line misses, or enters no earlier than the
    best so far, the ball that holds its thickened parallelogram
    (:func:`~meshstaple._kernels.toi.pair_ball`, as in
    :func:`~meshstaple._kernels.toi.pair_impact`): its interval could not
    change the answer.
    """
    one = pair.one.segs
    two = pair.two.segs
    best = np.inf
    bi = -1
    bj = -1
    for j in range(two.shape[0]):
        q0x, q0y, q0z, q1x, q1y, q1z = pose_segment(r, tx, ty, tz, two[j])
        for i in range(one.shape[0]):
            a = one[i]
            lo, hi = pair_ball(a[0, 0], a[0, 1], a[0, 2], a[1, 0], a[1, 1], a[1, 2], q0x, q0y, q0z, q1x, q1y, q1z,
                               bx, by, bz, pair.one.spheres[i, 3], pair.two.spheres[j, 3], pair.rho)
            if lo > hi or max(lo, 0.0) >= best:
                continue
            lo, hi = pair_interval(a[0, 0], a[0, 1], a[0, 2], a[1, 0], a[1, 1], a[1, 2], q0x, q0y, q0z, q1x, q1y, q1z,
                                   bx, by, bz, pair.rho, pair.tau2[i, j])
            if lo > hi or hi <= pair.eps:
                continue
            s = max(lo, 0.0)
            if s < best:
                best = s
                bi = i
                bj = j
    return best, bi, bj


@kernel
def crossing_escape(pair, r, tx, ty, tz, bx, by, bz, los, his, start):
    """Translation along b at which the branch-net engagement of the backbones is lost, s_e (0 if not engaged)."""
    one = pair.one
    two = pair.two
    rule = pair.crossing
    rf = pair.radius_f
    rb = pair.radius_b
    count = np.int64(0)  # not a literal 0, which would compile coverage_end once more, for the literal
    for j in range(two.segs.shape[0]):
        p0x, p0y, p0z, p1x, p1y, p1z = pose_segment(r, tx, ty, tz, two.segs[j])
        for f in range(one.tris.shape[0]):
            c = one.tris[f]
            lo, hi = branch_interval(rule, p0x, p0y, p0z, p1x, p1y, p1z, bx, by, bz, c[0, 0], c[0, 1], c[0, 2],
                                     c[1, 0], c[1, 1], c[1, 2], c[2, 0], c[2, 1], c[2, 2], rf)
            hit = branch_meets(rule, p0x, p0y, p0z, p1x, p1y, p1z, c[0, 0], c[0, 1], c[0, 2], c[1, 0], c[1, 1],
                               c[1, 2], c[2, 0], c[2, 1], c[2, 2], rf)[0]
            count = keep_interval(los, his, start, count, lo, hi, hit)
    s_e = coverage_end(los, his, start, count, pair.eps)
    count = np.int64(0)
    for f in range(two.tris.shape[0]):
        c = two.tris[f]
        ax, ay, az = pose_point(r, tx, ty, tz, c[0, 0], c[0, 1], c[0, 2])
        bbx, bby, bbz = pose_point(r, tx, ty, tz, c[1, 0], c[1, 1], c[1, 2])
        cx, cy, cz = pose_point(r, tx, ty, tz, c[2, 0], c[2, 1], c[2, 2])
        for i in range(one.segs.shape[0]):
            a = one.segs[i]
            # the net of 2 moves along b: the segment of 1 moves along -b against it
            lo, hi = branch_interval(rule, a[0, 0], a[0, 1], a[0, 2], a[1, 0], a[1, 1], a[1, 2], -bx, -by, -bz,
                                     ax, ay, az, bbx, bby, bbz, cx, cy, cz, rb)
            hit = branch_meets(rule, a[0, 0], a[0, 1], a[0, 2], a[1, 0], a[1, 1], a[1, 2], ax, ay, az, bbx, bby,
                               bbz, cx, cy, cz, rb)[0]
            count = keep_interval(los, his, start, count, lo, hi, hit)
    return min(s_e, coverage_end(los, his, start, count, pair.eps))


@nb.njit(inline="always")
def crossing_work(pair):
    """The interval lists of :func:`crossing_escape`, one slot per segment-triangle pair."""
    m = max(pair.two.segs.shape[0] * pair.one.tris.shape[0], pair.one.segs.shape[0] * pair.two.tris.shape[0]) + 1
    return np.empty(m), np.empty(m), np.empty(m, dtype=np.bool_)


@nb.njit(inline="always")
def backbone_engagement(pair, r, tx, ty, tz):
    """(segment, triangle, tau, engaged) of the backbones' branches through the nets."""
    fs, ft, fa, backward = pose_engagement(pair.one.segs, pair.one.tris, pair.two.segs, pair.two.tris,
                                           pair.reach_f, pair.reach_b, pair.crossing, pair.radius_f,
                                           pair.radius_b, r, tx, ty, tz)
    return fs, ft, fa, fs >= 0 and backward


# -- the registry entries ------------------------------------------------------------


@ENGINES.rule("capsule", Capsules, operation=pair_overlaps)
@kernel
def capsule_overlaps(engine, pair, r, tx, ty, tz):
    return chains_overlap(pair.one.segs, pair.one.spheres, pair.two.segs, pair.two.spheres, r, tx, ty, tz,
                          pair.rho, pair.reach)


@ENGINES.rule("capsule", Capsules, operation=pair_contact)
@kernel
def capsule_contact(engine, pair, r, tx, ty, tz, ux, uy, uz, floor, apart):
    if floor == -np.inf and apart:
        return apart_impact(pair.one.segs, pair.one.spheres, pair.two.segs, pair.two.spheres, pair.tau2, r,
                            tx, ty, tz, ux, uy, uz, pair.rho)
    if floor == -np.inf:
        return chain_impact(pair.one.segs, pair.one.spheres, pair.two.segs, pair.two.spheres, pair.tau2, r,
                            tx, ty, tz, ux, uy, uz, pair.rho, pair.reach)
    return recontact(pair, r, tx, ty, tz, ux, uy, uz)


@ENGINES.rule("capsule", Capsules, operation=contact_frame)
@kernel
def capsule_contact_frame(engine, pair, r, tx, ty, tz, ux, uy, uz, s, i, j):
    return impact_contact(pair.one.segs, pair.two.segs, r, tx, ty, tz, ux, uy, uz, s, i, j, pair.one.radius)


@ENGINES.rule("capsule", Capsules, operation=pair_engagement)
@kernel
def capsule_engagement(engine, pair, r, tx, ty, tz):
    return backbone_engagement(pair, r, tx, ty, tz)


@ENGINES.rule("capsule", Capsules, operation=pair_escape)
@kernel
def capsule_escape(engine, pair, r, tx, ty, tz, bx, by, bz, los, his, start):
    return crossing_escape(pair, r, tx, ty, tz, bx, by, bz, los, his, start)


@ENGINES.rule("capsule", Capsules, operation=pair_work)
@kernel
def capsule_work(engine, pair):
    return crossing_work(pair)


@ENGINES.rule("capsule", Capsules, operation=edge_recontact)
@kernel
def capsule_edge_recontact(engine, pair, r, tx, ty, tz, bx, by, bz, edges, s_c):
    """A pair of segment e of 1 (e in ``edges``) and any segment of 2 first touches again by s_c."""
    one = pair.one.segs
    two = pair.two.segs
    for j in range(two.shape[0]):
        q0x, q0y, q0z, q1x, q1y, q1z = pose_segment(r, tx, ty, tz, two[j])
        for e in range(edges.shape[0]):
            i = edges[e]
            if i < 0:
                continue
            a = one[i]
            lo, hi = pair_interval(a[0, 0], a[0, 1], a[0, 2], a[1, 0], a[1, 1], a[1, 2], q0x, q0y, q0z, q1x, q1y, q1z,
                                   bx, by, bz, pair.rho, pair.tau2[i, j])
            if lo <= hi and hi > pair.eps and max(lo, 0.0) <= s_c + pair.eps:
                return True
    return False
