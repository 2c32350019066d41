r"""Exact volume of a round backbone: the union of its capsules.

Where the only overlaps are at the joints, the union of a capsule chain of
radius r has the closed form

.. math::

    V = \pi r^2 \sum_i L_i + \tfrac{2}{3}\pi r^3 n_f
        + \sum_\text{joints} \tfrac{2}{3} r^3 \left[(\pi - \alpha) - 2\cot(\alpha/2)\right]

with :math:`n_f` free ends (hemispherical caps) and :math:`\alpha` the
interior angle at each joint: a lune of the joint ball of dihedral angle
:math:`\pi - \alpha` is gained on the outside of the bend, and on the inside
each cylinder gives up the wedge beyond the bisecting plane,
:math:`\tfrac{2}{3} r^3 \cot(\alpha/2)`. The form holds when every node joins
at most two edges, each edge is longer than the wedges cut from its two ends
(:math:`r\cot(\alpha/2)` each) and non-adjacent capsules are disjoint.

Every other design (folded legs, sharp hooks, branches, crossings) is
integrated numerically by nearest-segment ownership
(:func:`meshstaple._kernels.volume.union_volume_quadrature`),
refined until two successive Richardson estimates agree to ``rtol``.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np

from meshstaple._kernels.volume import union_volume_quadrature

__all__ = ["round_volume", "analytic_chain_volume", "quadrature_volume"]


def _segment_distance(p0, p1, q0, q1) -> float:
    """Closest distance between two segments (small helper for validity checks)."""
    from meshstaple._kernels.geometry import segment_segment_dist2

    return float(np.sqrt(segment_segment_dist2(p0, p1, q0, q1)))


def analytic_chain_volume(segments: np.ndarray, r: float) -> float | None:
    """Closed-form union volume, or None where its assumptions fail.

    Parameters
    ----------
    segments : (m, 2, 3) float
    r : float
        Capsule radius [length].
    """
    segments = np.asarray(segments, dtype=np.float64)
    m = len(segments)
    if m == 0:
        return None
    lengths = np.linalg.norm(segments[:, 1] - segments[:, 0], axis=1)
    if np.any(lengths <= 0):
        return None
    keys = {}
    ends = np.zeros((m, 2), dtype=np.int64)
    scale = max(float(np.abs(segments).max()), r)
    for i in range(m):
        for k in range(2):
            key = tuple(np.round(segments[i, k] / (1e-12 * scale)).astype(np.int64))
            ends[i, k] = keys.setdefault(key, len(keys))
    incident: dict[int, list[tuple[int, int]]] = {}
    for i in range(m):
        for k in range(2):
            incident.setdefault(int(ends[i, k]), []).append((i, k))
    setback = np.zeros(m)
    joint_terms = 0.0
    n_free = 0
    for node, members in incident.items():
        if len(members) > 2:
            return None
        if len(members) == 1:
            n_free += 1
            continue
        (i, ki), (j, kj) = members
        if i == j:
            return None
        di = segments[i, 1 - ki] - segments[i, ki]
        dj = segments[j, 1 - kj] - segments[j, kj]
        cos_a = float(di @ dj / (lengths[i] * lengths[j]))
        alpha = float(np.arccos(np.clip(cos_a, -1.0, 1.0)))
        if alpha <= 1e-9:
            return None
        cot = 1.0 / np.tan(0.5 * alpha)
        setback[i] += r * max(cot, 0.0)
        setback[j] += r * max(cot, 0.0)
        joint_terms += (2.0 / 3.0) * r**3 * ((np.pi - alpha) - 2.0 * cot)
    if np.any(setback > lengths):
        return None
    shared = [set(ends[i]) for i in range(m)]
    for i in range(m):
        for j in range(i + 1, m):
            if shared[i] & shared[j]:
                continue
            if _segment_distance(*segments[i], *segments[j]) < 2.0 * r:
                return None
    return float(np.pi * r * r * lengths.sum() + (2.0 / 3.0) * np.pi * r**3 * n_free + joint_terms)


def _merge_collinear(segments: np.ndarray, tol: float) -> np.ndarray:
    """Drop zero-length segments and merge collinear overlapping ones.

    Collinear overlaps (a leg folded onto the crown) are the only way two
    distinct segments tie in distance over a volume; merging them leaves the
    union unchanged and makes nearest-segment ownership well defined.
    """
    segs = [s for s in segments if np.linalg.norm(s[1] - s[0]) > tol]
    changed = True
    while changed:
        changed = False
        for i in range(len(segs)):
            for j in range(i + 1, len(segs)):
                merged = _merge_pair(segs[i], segs[j], tol)
                if merged is not None:
                    segs[i] = merged
                    del segs[j]
                    changed = True
                    break
            if changed:
                break
    return np.array(segs).reshape(-1, 2, 3)


def _merge_pair(s1: np.ndarray, s2: np.ndarray, tol: float) -> np.ndarray | None:
    e = s1[1] - s1[0]
    length = np.linalg.norm(e)
    e = e / length
    rel = s2 - s1[0]
    off = rel - np.outer(rel @ e, e)
    if np.linalg.norm(off, axis=1).max() > tol:
        return None
    t = rel @ e
    lo, hi = min(t), max(t)
    if lo > length + tol or hi < -tol:
        return None
    if abs(lo - length) <= tol or abs(hi) <= tol:
        # end-to-end collinear continuation: a straight joint, not an overlap
        return None
    a, b = min(0.0, lo), max(length, hi)
    return np.array([s1[0] + a * e, s1[0] + b * e])


def _node_regions(segs: np.ndarray, tol: float):
    """Nodes and the directions they own (see the quadrature kernel)."""
    points: list[np.ndarray] = []
    incident: list[list[tuple[int, np.ndarray]]] = []
    for i, (a, b) in enumerate(segs):
        d = (b - a) / np.linalg.norm(b - a)
        for p, direction in ((a, d), (b, -d)):
            for k, q in enumerate(points):
                if np.linalg.norm(q - p) <= tol:
                    incident[k].append((i, direction))
                    break
            else:
                points.append(p)
                incident.append([(i, direction)])
    q = len(points)
    axis = np.zeros((q, 3))
    ref = np.zeros((q, 3))
    phi0 = np.zeros(q)
    dphi = np.zeros(q)
    check = np.zeros(q, dtype=np.bool_)
    ptr = np.zeros(q + 1, dtype=np.int64)
    inc_seg, inc_dir = [], []
    from meshstaple.particle.frames import any_perpendicular

    for k, members in enumerate(incident):
        ptr[k + 1] = ptr[k] + len(members)
        inc_seg += [i for i, _ in members]
        inc_dir += [d for _, d in members]
        if len(members) == 1:
            d = members[0][1]
            ref[k] = -d
            axis[k] = any_perpendicular(d)
            phi0[k], dphi[k] = -0.5 * np.pi, np.pi
            continue
        if len(members) == 2:
            d1, d2 = members[0][1], members[1][1]
            normal = np.cross(d1, d2)
            if np.linalg.norm(normal) > 1e-12:
                alpha = float(np.arccos(np.clip(d1 @ d2, -1.0, 1.0)))
                axis[k] = normal / np.linalg.norm(normal)
                ref[k] = -(d1 + d2) / np.linalg.norm(d1 + d2)
                phi0[k], dphi[k] = -0.5 * (np.pi - alpha), np.pi - alpha
                continue
            if d1 @ d2 < 0:
                continue  # straight joint: the node owns no volume
        check[k] = True
        axis[k] = np.array([0.0, 0.0, 1.0])
        ref[k] = np.array([1.0, 0.0, 0.0])
        phi0[k], dphi[k] = 0.0, 2.0 * np.pi
    return (np.array(points), axis, ref, phi0, dphi, check, ptr,
            np.array(inc_seg, dtype=np.int64), np.array(inc_dir).reshape(-1, 3))


def _near_stretches(segs: np.ndarray, r: float) -> tuple[np.ndarray, float]:
    """Stretches of each segment's axis within 2r of another segment.

    Off these stretches the whole disc of radius r about the axis belongs to
    the segment. dist(p(t), seg_j) is convex in t, so each neighbour gives
    one interval, found by bisection on either side of the closest point.

    Returns
    -------
    tasks : (T, 3) float
        Rows (segment, t0, t1), t in length units along the segment.
    free_length : float
        Total axis length outside the stretches.
    """
    from meshstaple._kernels.geometry import point_segment_dist2, segment_segment_closest

    tasks = []
    free = 0.0
    reach = 2.0 * r
    for i, (a, b) in enumerate(segs):
        length = float(np.linalg.norm(b - a))
        e = (b - a) / length
        spans = []
        for j, (c, d) in enumerate(segs):
            if j == i:
                continue
            s_star, _, d2 = segment_segment_closest(a, b, c, d)
            if d2 >= reach * reach:
                continue

            def near(t):
                x = a + t * e
                return point_segment_dist2(x[0], x[1], x[2], c[0], c[1], c[2], d[0], d[1], d[2]) < reach * reach

            t_star = s_star * length
            lo, hi = 0.0, t_star
            if near(0.0):
                lo_end = 0.0
            else:
                for _ in range(60):
                    mid = 0.5 * (lo + hi)
                    lo, hi = (lo, mid) if near(mid) else (mid, hi)
                lo_end = lo
            lo, hi = t_star, length
            if near(length):
                hi_end = length
            else:
                for _ in range(60):
                    mid = 0.5 * (lo + hi)
                    lo, hi = (mid, hi) if near(mid) else (lo, mid)
                hi_end = hi
            spans.append((lo_end, hi_end))
        spans.sort()
        merged = []
        for lo, hi in spans:
            if merged and lo <= merged[-1][1]:
                merged[-1][1] = max(merged[-1][1], hi)
            else:
                merged.append([lo, hi])
        covered = sum(hi - lo for lo, hi in merged)
        free += length - covered
        tasks += [(i, lo, hi) for lo, hi in merged]
    return np.array(tasks, dtype=np.float64).reshape(-1, 3), free


def quadrature_volume(segments: np.ndarray, r: float, rtol: float = 1e-6, max_n: int = 128) -> tuple[float, float]:
    """Union volume by nearest-feature ownership quadrature, Richardson-refined.

    Parameters
    ----------
    segments : (m, 2, 3) float
    r : float
        Capsule radius [length].
    rtol : float
        Stop when two successive Richardson estimates agree to this.
    max_n : int
        Finest resolution tried.

    Returns
    -------
    volume : float
    error : float
        Estimated absolute error of ``volume``: the larger of the change
        between the last two Richardson estimates and the last Richardson
        correction.
    """
    segments = np.ascontiguousarray(segments, dtype=np.float64).reshape(-1, 2, 3)
    return _quadrature_volume(segments.tobytes(), float(r), float(rtol), int(max_n))


@lru_cache(maxsize=64)
def _quadrature_volume(packed: bytes, r: float, rtol: float, max_n: int) -> tuple[float, float]:
    """:func:`quadrature_volume` of the segments packed as float64 bytes (kept: the refinement costs seconds)."""
    segments = np.frombuffer(packed, dtype=np.float64).reshape(-1, 2, 3)
    scale = max(float(np.abs(segments).max()), r)
    tol = 1e-12 * scale
    segs = np.ascontiguousarray(_merge_collinear(segments, tol))
    if len(segs) == 0:
        return float(4.0 / 3.0 * np.pi * r**3), 0.0
    regions = _node_regions(segs, tol)
    tasks, free = _near_stretches(segs, r)
    exact_part = np.pi * r * r * free

    def at(n: int) -> float:
        return exact_part + union_volume_quadrature(segs, r, n, tasks, *regions)

    n = 8
    prev = at(n)
    prev_rich = None
    while True:
        n *= 2
        cur = at(n)
        rich = (4.0 * cur - prev) / 3.0
        if prev_rich is not None:
            err = max(abs(rich - prev_rich), abs(cur - prev) / 3.0)
            if err <= rtol * abs(rich) or n >= max_n:
                return float(rich), float(err)
        prev, prev_rich = cur, rich


def round_volume(segments: np.ndarray, r: float) -> float:
    """Exact volume of the union of capsules of radius ``r`` [length^3].

    A backbone without segments is a single ball.
    """
    segments = np.asarray(segments, dtype=np.float64).reshape(-1, 2, 3)
    if len(segments) == 0:
        return float(4.0 / 3.0 * np.pi * r**3)
    exact = analytic_chain_volume(segments, r)
    if exact is not None:
        return exact
    return quadrature_volume(segments, r)[0]
