"""Exact point and segment distance primitives."""

from __future__ import annotations

import numba as nb
import numpy as np

FASTMATH = False


@nb.njit(cache=True, fastmath=FASTMATH)
def point_segment_dist2(px, py, pz, ax, ay, az, bx, by, bz):
    """Squared distance from point p to segment [a, b]; robust for a == b."""
    ex = bx - ax
    ey = by - ay
    ez = bz - az
    wx = px - ax
    wy = py - ay
    wz = pz - az
    ee = ex * ex + ey * ey + ez * ez
    t = 0.0
    if ee > 0.0:
        t = (wx * ex + wy * ey + wz * ez) / ee
        if t < 0.0:
            t = 0.0
        elif t > 1.0:
            t = 1.0
    dx = wx - t * ex
    dy = wy - t * ey
    dz = wz - t * ez
    return dx * dx + dy * dy + dz * dz


@nb.njit(cache=True, fastmath=FASTMATH)
def segment_segment_closest(p0, p1, q0, q1):
    """Closest points of segments [p0, p1] and [q0, q1].

    Returns (s, t, dist2): parameters on each segment in [0, 1] and the squared
    distance. Robust for parallel, collinear and zero-length segments: the
    unconstrained minimiser is only used when the 2x2 system is well
    conditioned; otherwise each end point is projected on the other segment
    and the best of the four candidates is kept, which is exact for parallel
    segments.
    """
    d1x = p1[0] - p0[0]
    d1y = p1[1] - p0[1]
    d1z = p1[2] - p0[2]
    d2x = q1[0] - q0[0]
    d2y = q1[1] - q0[1]
    d2z = q1[2] - q0[2]
    rx = p0[0] - q0[0]
    ry = p0[1] - q0[1]
    rz = p0[2] - q0[2]
    a = d1x * d1x + d1y * d1y + d1z * d1z
    e = d2x * d2x + d2y * d2y + d2z * d2z
    b = d1x * d2x + d1y * d2y + d1z * d2z
    c = d1x * rx + d1y * ry + d1z * rz
    f = d2x * rx + d2y * ry + d2z * rz
    denom = a * e - b * b
    best = np.inf
    bs = 0.0
    bt = 0.0
    if denom > 1e-14 * a * e:
        s = (b * f - c * e) / denom
        t = (a * f - b * c) / denom
        if 0.0 <= s <= 1.0 and 0.0 <= t <= 1.0:
            dx = rx + s * d1x - t * d2x
            dy = ry + s * d1y - t * d2y
            dz = rz + s * d1z - t * d2z
            return s, t, dx * dx + dy * dy + dz * dz
    # The minimum lies on the boundary of the parameter square: one end point
    # projected on the other segment (exact for parallel segments too).
    for k in range(4):
        if k < 2:
            s = float(k)
            if e > 0.0:
                t = (b * s + f) / e
                t = min(max(t, 0.0), 1.0)
            else:
                t = 0.0
        else:
            t = float(k - 2)
            if a > 0.0:
                s = (b * t - c) / a
                s = min(max(s, 0.0), 1.0)
            else:
                s = 0.0
        dx = rx + s * d1x - t * d2x
        dy = ry + s * d1y - t * d2y
        dz = rz + s * d1z - t * d2z
        d2 = dx * dx + dy * dy + dz * dz
        if d2 < best:
            best = d2
            bs = s
            bt = t
    return bs, bt, best


@nb.njit(cache=True, fastmath=FASTMATH)
def segment_segment_dist2(p0, p1, q0, q1):
    """Squared closest distance between two segments."""
    return segment_segment_closest(p0, p1, q0, q1)[2]
