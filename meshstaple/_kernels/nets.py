r"""Net crossings: which backbone segments pass through which catch nets.

Engagement (paper, Sec. 3) needs (i) a branch of particle 2 through a net of
particle 1 (*forward*) and (ii) a branch of particle 1 through a net of
particle 2 (*backward*). Both are tested in particle 1's body frame: particle
2's segments and net triangles are posed by (R, t). Each segment-triangle
test is the crossing rule's (:mod:`meshstaple._kernels.crossings`): for
centrelines :func:`~meshstaple._kernels.geometry.segment_crosses_triangle`,
exact in sign for the posed doubles. Callers pass only non-degenerate net
triangles (zero-area ones never cross, and posing must not turn them into
slivers that would).

``reach_f`` bounds forward crossings: the largest |x| over particle 2's
segment end points plus that over particle 1's net vertices (body frames);
``reach_b`` the same with the roles swapped. Beyond them nothing can cross.
"""

from __future__ import annotations

import numba as nb
import numpy as np

from meshstaple._kernels.crossings import branch_meets
from meshstaple._kernels.jit import entry, kernel
from meshstaple._kernels.overlap import matrix9, pose_point, pose_segment


@nb.njit(inline="always")
def _tally(n, limit, seg, tri, tau, fs, ft, fa, out_seg, out_tri, out_tau):
    """Count a crossing (seg, tri, tau) after n others: the first if n is 0, stored while n < ``limit``.

    (fs, ft, fa) is the first crossing so far. Returns (n + 1, fs, ft, fa).
    """
    if n == 0:
        fs, ft, fa = seg, tri, tau
    if n < limit:
        out_seg[n] = seg
        out_tri[n] = tri
        out_tau[n] = tau
    return n + 1, fs, ft, fa


@kernel
def _forward(segs2, tris1, r, tx, ty, tz, crossing, radius, out_seg, out_tri, out_tau, limit):
    """Posed segments of 2 against fixed triangles of 1.

    Returns (count, segment, triangle, tau) of the first crossing, (0, -1, -1,
    0) if none; stores up to ``limit`` crossings; with ``limit == 0`` it stops
    at the first, with -1 it only counts.
    """
    n = 0
    fs = -1
    ft = -1
    fa = 0.0
    for j in range(segs2.shape[0]):
        p0x, p0y, p0z, p1x, p1y, p1z = pose_segment(r, tx, ty, tz, segs2[j])
        for f in range(tris1.shape[0]):
            c = tris1[f]
            hit, tau = branch_meets(crossing, p0x, p0y, p0z, p1x, p1y, p1z, c[0, 0], c[0, 1], c[0, 2],
                                    c[1, 0], c[1, 1], c[1, 2], c[2, 0], c[2, 1], c[2, 2], radius)
            if hit:
                n, fs, ft, fa = _tally(n, limit, j, f, tau, fs, ft, fa, out_seg, out_tri, out_tau)
                if limit == 0:
                    return n, fs, ft, fa
    return n, fs, ft, fa


@kernel
def _backward(segs1, tris2, r, tx, ty, tz, crossing, radius, out_seg, out_tri, out_tau, limit):
    """Fixed segments of 1 against posed triangles of 2; as :func:`_forward`."""
    n = 0
    fs = -1
    ft = -1
    fa = 0.0
    for f in range(tris2.shape[0]):
        c = tris2[f]
        ax, ay, az = pose_point(r, tx, ty, tz, c[0, 0], c[0, 1], c[0, 2])
        bx, by, bz = pose_point(r, tx, ty, tz, c[1, 0], c[1, 1], c[1, 2])
        cx, cy, cz = pose_point(r, tx, ty, tz, c[2, 0], c[2, 1], c[2, 2])
        for i in range(segs1.shape[0]):
            a = segs1[i]
            hit, tau = branch_meets(crossing, a[0, 0], a[0, 1], a[0, 2], a[1, 0], a[1, 1], a[1, 2],
                                    ax, ay, az, bx, by, bz, cx, cy, cz, radius)
            if hit:
                n, fs, ft, fa = _tally(n, limit, i, f, tau, fs, ft, fa, out_seg, out_tri, out_tau)
                if limit == 0:
                    return n, fs, ft, fa
    return n, fs, ft, fa


@kernel
def pose_engagement(segs1, tris1, segs2, tris2, reach_f, reach_b, crossing, radius_f, radius_b, r, tx, ty, tz):
    """Reciprocal engagement of one pose (row-major 9-tuple r and t).

    Returns (segment, triangle, tau, backward): the first forward crossing (a
    segment of 2 through a triangle of 1; segment -1 if none) and whether a
    segment of 1 crosses a net of 2. The backward test runs only when some
    forward crossing exists. ``crossing``: a rule of
    :data:`~meshstaple._kernels.crossings.CROSSINGS`; ``radius_f``,
    ``radius_b``: the radii of the branches of 2 and of 1 (read by the
    ``surface`` rule).
    """
    none_i = np.empty(0, dtype=np.int64)
    none_f = np.empty(0)
    d2 = tx * tx + ty * ty + tz * tz
    if not d2 < reach_f * reach_f:
        return -1, -1, 0.0, False
    n, fs, ft, fa = _forward(segs2, tris1, r, tx, ty, tz, crossing, radius_f, none_i, none_i, none_f, 0)
    if n == 0 or not d2 < reach_b * reach_b:
        return fs, ft, fa, False
    return fs, ft, fa, _backward(segs1, tris2, r, tx, ty, tz, crossing, radius_b, none_i, none_i, none_f, 0)[0] > 0


@kernel
def pose_crossings(segs1, tris1, segs2, tris2, reach_f, reach_b, crossing, radius_f, radius_b, r, tx, ty, tz):
    """(forward, backward) for one pose given as a row-major 9-tuple r and t."""
    d2 = tx * tx + ty * ty + tz * tz
    none_i = np.empty(0, dtype=np.int64)
    none_f = np.empty(0)
    fwd = False
    bwd = False
    if d2 < reach_f * reach_f:
        fwd = _forward(segs2, tris1, r, tx, ty, tz, crossing, radius_f, none_i, none_i, none_f, 0)[0] > 0
    if d2 < reach_b * reach_b:
        bwd = _backward(segs1, tris2, r, tx, ty, tz, crossing, radius_b, none_i, none_i, none_f, 0)[0] > 0
    return fwd, bwd


@entry(parallel=True)
def net_crossing_flags(segs1, tris1, segs2, tris2, reach_f, reach_b, crossing, radius_f, radius_b, rotations,
                       translations):
    """(k,) forward and (k,) backward bools for poses (k, 3, 3), (k, 3)."""
    k = rotations.shape[0]
    fwd = np.empty(k, dtype=np.bool_)
    bwd = np.empty(k, dtype=np.bool_)
    for p in nb.prange(k):
        t = translations[p]
        fwd[p], bwd[p] = pose_crossings(segs1, tris1, segs2, tris2, reach_f, reach_b, crossing, radius_f, radius_b,
                                        matrix9(rotations[p]), t[0], t[1], t[2])
    return fwd, bwd


@kernel
def _crossing_table(segs_fixed, tris_fixed, segs_moving, tris_moving, forward, crossing, radius, rotations,
                    translations):
    """Every crossing of every pose, in pose order: (pose, segment, triangle, tau)."""
    k = rotations.shape[0]
    counts = np.zeros(k, dtype=np.int64)
    none_i = np.empty(0, dtype=np.int64)
    none_f = np.empty(0)
    for p in range(k):
        r = matrix9(rotations[p])
        t = translations[p]
        if forward:
            counts[p] = _forward(segs_moving, tris_fixed, r, t[0], t[1], t[2], crossing, radius, none_i, none_i,
                                 none_f, -1)[0]
        else:
            counts[p] = _backward(segs_fixed, tris_moving, r, t[0], t[1], t[2], crossing, radius, none_i, none_i,
                                  none_f, -1)[0]
    n = counts.sum()
    pose = np.empty(n, dtype=np.int64)
    seg = np.empty(n, dtype=np.int64)
    tri = np.empty(n, dtype=np.int64)
    tau = np.empty(n)
    at = 0
    for p in range(k):
        c = counts[p]
        if c == 0:
            continue
        r = matrix9(rotations[p])
        t = translations[p]
        pose[at:at + c] = p
        if forward:
            _forward(segs_moving, tris_fixed, r, t[0], t[1], t[2], crossing, radius, seg[at:at + c], tri[at:at + c],
                     tau[at:at + c], c)
        else:
            _backward(segs_fixed, tris_moving, r, t[0], t[1], t[2], crossing, radius, seg[at:at + c], tri[at:at + c],
                      tau[at:at + c], c)
        at += c
    return pose, seg, tri, tau


@entry
def net_crossing_table(segs1, tris1, segs2, tris2, crossing, radius_f, radius_b, rotations, translations):
    """All crossings, for detail queries (small k).

    Returns (fpose, fseg, ftri, ftau, bpose, bseg, btri, btau): for forward
    crossings the pose, the segment of 2 and the triangle of 1, and the
    crossing's parameter along the segment; for backward ones the segment of
    1 and the triangle of 2.
    """
    fp, fs, ft, fa = _crossing_table(segs1, tris1, segs2, tris2, True, crossing, radius_f, rotations, translations)
    bp, bs, bt, ba = _crossing_table(segs1, tris1, segs2, tris2, False, crossing, radius_b, rotations, translations)
    return fp, fs, ft, fa, bp, bs, bt, ba
