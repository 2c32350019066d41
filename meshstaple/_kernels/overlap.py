r"""Overlap kernels for capsule chains, posed inside the kernel.

Particle 1 is fixed at the identity of its body frame; particle 2 is posed by
a rotation ``r`` (row-major 9-tuple or (3, 3) array) and a translation
``t``: :math:`x = R x_\mathrm{body} + t`. Two capsule chains of radii r1, r2
overlap iff their centrelines are closer than :math:`\rho = r_1 + r_2`:

.. math:: \min_{i, j} \operatorname{dist}(A_i, R B_j + t) < \rho .

``reach`` is the sum of the two bounding radii of the solids (about each
reference point): beyond :math:`|t| \ge` ``reach`` nothing can overlap,
which is the first early-out. The second needs no rotation: chain 2 lies
within :math:`\max |x_2|` of t, so t must come within
:math:`\max|x_2| + \rho` of chain 1 (:func:`near_chain`). Last, each
segment pair is skipped when its bounding spheres are ``rho`` apart.

Also the two mesh helpers of the fcl backend: winding numbers (is a point
inside a closed surface?) and the clearance between a backbone and its mesh.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from meshstaple._kernels.geometry import (
    dot,
    point_segment_dist2,
    segment_segment_closest_xyz,
    segment_triangle_dist2,
    triangle_solid_angle,
)
from meshstaple._kernels.jit import entry, kernel
from meshstaple._kernels.rotations import ball_point, uniform_rotation
from meshstaple._kernels.sampling import uniform


@kernel
def pose_point(r, tx, ty, tz, x, y, z):
    """R (x, y, z) + t for a row-major 9-tuple R."""
    return (r[0] * x + r[1] * y + r[2] * z + tx,
            r[3] * x + r[4] * y + r[5] * z + ty,
            r[6] * x + r[7] * y + r[8] * z + tz)


@kernel
def pose_segment(r, tx, ty, tz, seg):
    """End points of segment ``seg`` (2, 3) posed by (r, t), as a 6-tuple."""
    q0x, q0y, q0z = pose_point(r, tx, ty, tz, seg[0, 0], seg[0, 1], seg[0, 2])
    q1x, q1y, q1z = pose_point(r, tx, ty, tz, seg[1, 0], seg[1, 1], seg[1, 2])
    return q0x, q0y, q0z, q1x, q1y, q1z


@kernel
def matrix9(rot):
    """(3, 3) array -> row-major 9-tuple."""
    return (rot[0, 0], rot[0, 1], rot[0, 2], rot[1, 0], rot[1, 1], rot[1, 2], rot[2, 0], rot[2, 1], rot[2, 2])


@kernel
def chain_min_dist2(segs1, segs2, r, tx, ty, tz, stop2):
    """Smallest squared centreline distance between chain 1 and posed chain 2.

    Parameters: ``segs1`` (m1, 2, 3) and ``segs2`` (m2, 2, 3) body segments,
    ``r`` row-major 9-tuple, ``t`` = (tx, ty, tz). Stops at the first pair
    closer than ``stop2`` (pass -1.0 for the exact minimum). Returns
    (dist2, i, j), the pair (-1, -1) if a chain is empty.
    """
    best = np.inf
    bi = -1
    bj = -1
    for j in range(segs2.shape[0]):
        q0x, q0y, q0z, q1x, q1y, q1z = pose_segment(r, tx, ty, tz, segs2[j])
        for i in range(segs1.shape[0]):
            a = segs1[i]
            d2 = segment_segment_closest_xyz(a[0, 0], a[0, 1], a[0, 2], a[1, 0], a[1, 1], a[1, 2],
                                             q0x, q0y, q0z, q1x, q1y, q1z)[2]
            if d2 < best:
                best = d2
                bi = i
                bj = j
                if best < stop2:
                    return best, bi, bj
    return best, bi, bj


@entry
def segment_spheres(segs):
    """(m, 5) per segment of (m, 2, 3): midpoint, half-length, and the larger |end point|."""
    m = segs.shape[0]
    out = np.empty((m, 5))
    for i in range(m):
        ex = segs[i, 1, 0] - segs[i, 0, 0]
        ey = segs[i, 1, 1] - segs[i, 0, 1]
        ez = segs[i, 1, 2] - segs[i, 0, 2]
        for c in range(3):
            out[i, c] = 0.5 * (segs[i, 0, c] + segs[i, 1, c])
        out[i, 3] = 0.5 * math.sqrt(ex * ex + ey * ey + ez * ez)
        a = segs[i, 0]
        b = segs[i, 1]
        out[i, 4] = math.sqrt(max(dot(a[0], a[1], a[2], a[0], a[1], a[2]), dot(b[0], b[1], b[2], b[0], b[1], b[2])))
    return out


@kernel
def near_chain(segs1, sph2, tx, ty, tz, rho):
    """Can chain 2 with its reference point at t come closer than rho to chain 1?

    Chain 2 lies in the ball of radius max|x| (``sph2[:, 4]``) about t, for any
    rotation, so this is dist(t, chain 1) < max|x| + rho: a test before the
    rotation is even built.
    """
    bound = rho
    for j in range(sph2.shape[0]):
        bound = max(bound, sph2[j, 4] + rho)
    bound *= bound
    for i in range(segs1.shape[0]):
        a = segs1[i]
        if point_segment_dist2(tx, ty, tz, a[0, 0], a[0, 1], a[0, 2], a[1, 0], a[1, 1], a[1, 2]) < bound:
            return True
    return False


@kernel
def pairs_overlap(segs1, sph1, segs2, sph2, r, tx, ty, tz, rho):
    """Is some segment pair closer than rho? Pairs whose bounding spheres are rho apart are skipped."""
    rho2 = rho * rho
    for j in range(segs2.shape[0]):
        q0x, q0y, q0z, q1x, q1y, q1z = pose_segment(r, tx, ty, tz, segs2[j])
        mx = 0.5 * (q0x + q1x)
        my = 0.5 * (q0y + q1y)
        mz = 0.5 * (q0z + q1z)
        for i in range(segs1.shape[0]):
            dx = sph1[i, 0] - mx
            dy = sph1[i, 1] - my
            dz = sph1[i, 2] - mz
            gap = sph1[i, 3] + sph2[j, 3] + rho
            if dx * dx + dy * dy + dz * dz >= gap * gap:
                continue
            a = segs1[i]
            d2 = segment_segment_closest_xyz(a[0, 0], a[0, 1], a[0, 2], a[1, 0], a[1, 1], a[1, 2],
                                             q0x, q0y, q0z, q1x, q1y, q1z)[2]
            if d2 < rho2:
                return True
    return False


@kernel
def chains_overlap(segs1, sph1, segs2, sph2, r, tx, ty, tz, rho, reach):
    """Do the capsule chains overlap (centreline distance < rho)?

    ``sph1``, ``sph2`` are :func:`segment_spheres` of the body segments;
    ``reach`` the sum of the solids' bounding radii. Early-outs: bounding
    spheres, :func:`near_chain`, then per segment pair.
    """
    if tx * tx + ty * ty + tz * tz >= reach * reach:
        return False
    if not near_chain(segs1, sph2, tx, ty, tz, rho):
        return False
    return pairs_overlap(segs1, sph1, segs2, sph2, r, tx, ty, tz, rho)


@entry(parallel=True)
def capsule_distances(segs1, segs2, rotations, translations):
    """(k,) centreline distances for poses (k, 3, 3), (k, 3) [length]."""
    k = rotations.shape[0]
    out = np.empty(k)
    for p in nb.prange(k):
        t = translations[p]
        out[p] = math.sqrt(chain_min_dist2(segs1, segs2, matrix9(rotations[p]), t[0], t[1], t[2], -1.0)[0])
    return out


@entry(parallel=True)
def capsule_overlap_distances(segs1, segs2, rho, rotations, translations):
    """(k,) bool overlap and (k,) centreline distance [length] for poses (k, 3, 3), (k, 3).

    Overlap is the predicate of :func:`pairs_overlap` (and so of
    :func:`chains_overlap`, the throw-bounce-tangle placement test): some
    squared segment-pair distance below rho^2, from the same minimum.
    """
    k = rotations.shape[0]
    overlap = np.empty(k, dtype=np.bool_)
    dist = np.empty(k)
    rho2 = rho * rho
    for p in nb.prange(k):
        t = translations[p]
        d2 = chain_min_dist2(segs1, segs2, matrix9(rotations[p]), t[0], t[1], t[2], -1.0)[0]
        overlap[p] = d2 < rho2
        dist[p] = math.sqrt(d2)
    return overlap, dist


@kernel
def uniform_pose_overlap(segs1, sph1, segs2, sph2, rho, reach, radius, u0, u1, u2, u3, u4, u5):
    """Overlap of the pose built from six uniforms: Haar rotation from u0..u2
    (:func:`~meshstaple._kernels.rotations.uniform_rotation`), translation
    uniform in the ball of ``radius`` from u3..u5
    (:func:`~meshstaple._kernels.rotations.ball_point`)."""
    tx, ty, tz = ball_point(u3, u4, u5, radius)
    if tx * tx + ty * ty + tz * tz >= reach * reach or not near_chain(segs1, sph2, tx, ty, tz, rho):
        return False
    return pairs_overlap(segs1, sph1, segs2, sph2, uniform_rotation(u0, u1, u2), tx, ty, tz, rho)


@kernel(parallel=True)
def capsule_overlaps_keyed(segs1, segs2, rho, reach, radius, key, n):
    """(n,) bool: overlap of n random poses whose uniforms are drawn in the kernel.

    Uniform d of pose i is ``sampling.uniform(key, 6 i + d)`` (counter-based,
    so independent of threads), mapped by :func:`uniform_pose_overlap`; this
    equals :func:`uniform_pose_overlap` on the rows of ``sampling.uniforms(key, n, 6)``.
    """
    out = np.empty(n, dtype=np.bool_)
    sph1 = segment_spheres(segs1)
    sph2 = segment_spheres(segs2)
    for p in nb.prange(n):
        c = np.uint64(p) * np.uint64(6)
        out[p] = uniform_pose_overlap(segs1, sph1, segs2, sph2, rho, reach, radius, uniform(key, c),
                                      uniform(key, c + np.uint64(1)), uniform(key, c + np.uint64(2)),
                                      uniform(key, c + np.uint64(3)), uniform(key, c + np.uint64(4)),
                                      uniform(key, c + np.uint64(5)))
    return out


# -- mesh helpers ----------------------------------------------------------------


@entry(parallel=True)
def winding_numbers(points, tris):
    """(k,) generalised winding numbers of points (k, 3) about the surface tris (t, 3, 3).

    1 inside and 0 outside a closed outward-wound surface (sum of
    :func:`triangle_solid_angle` / 4 pi); robust away from the surface.
    """
    k = points.shape[0]
    out = np.empty(k)
    for p in nb.prange(k):
        x = points[p, 0]
        y = points[p, 1]
        z = points[p, 2]
        acc = 0.0
        for f in range(tris.shape[0]):
            t = tris[f]
            acc += triangle_solid_angle(t[0, 0] - x, t[0, 1] - y, t[0, 2] - z, t[1, 0] - x, t[1, 1] - y,
                                        t[1, 2] - z, t[2, 0] - x, t[2, 1] - y, t[2, 2] - z)
        out[p] = acc / (4.0 * math.pi)
    return out


@entry(parallel=True)
def chain_mesh_clearance(segs, tris):
    """Smallest distance between segments (m, 2, 3) and triangles (t, 3, 3) [length]."""
    nt = tris.shape[0]
    best = np.full(nt, np.inf)
    for f in nb.prange(nt):
        t = tris[f]
        for i in range(segs.shape[0]):
            s = segs[i]
            d2 = segment_triangle_dist2(s[0, 0], s[0, 1], s[0, 2], s[1, 0], s[1, 1], s[1, 2],
                                        t[0, 0], t[0, 1], t[0, 2], t[1, 0], t[1, 1], t[1, 2],
                                        t[2, 0], t[2, 1], t[2, 2])
            best[f] = min(best[f], d2)
    return math.sqrt(best.min()) if nt else np.inf
