r"""Intervals along a line: where a translated segment meets a segment or a triangle.

Particle 2 translates by :math:`s u` (u a unit vector, s any real). Each
relation below holds on a set of s that is an interval, because it is the
line :math:`\{s u\}` against a convex set; each is computed in closed form.
Every event of the throw-bounce-tangle model (first contact, renewed contact,
a branch leaving a net) is an end of such an interval, so no stepping can
jump over a grazing or thin feature.

:func:`pair_interval`
    :math:`\operatorname{dist}(A, B + s u) \le \rho`: the line against the
    parallelogram :math:`P = A \ominus B` thickened by :math:`\rho`, the
    union of four balls (end point - end point), four cylinders (end point -
    interior) and the prism over P (interior - interior).
:func:`crossing_interval`
    The centreline :math:`[p, q] + s u` crosses a triangle. Every sign of the
    exact test :func:`~meshstaple._kernels.geometry.segment_crosses_triangle`
    is linear in s, so the set is the intersection of five half-lines.
:func:`surface_interval`
    :math:`\operatorname{dist}([p, q] + s u, T) \le r`: the line against
    :math:`(T \ominus [p, q]) \oplus B(r)`, the hull of the pair intervals of
    the segment against T's edges, the thickened face against the segment's
    end points and the crossing interval.

All return ``(lo, hi)``, ``(inf, -inf)`` when empty. The end points are
floating-point; whether s = 0 belongs to a set is decided at the pose itself
by the exact static tests, which the callers use (see ``_kernels/traps.py``).
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from meshstaple._kernels.geometry import clip_slab, cross, dot, ray_cylinder, ray_sphere
from meshstaple._kernels.jit import kernel

_EPS = 2.0 ** -52


@nb.njit(inline="always")
def prism_threshold(rho, length):
    r"""Squared sine below which a segment pair counts as parallel, :math:`\tau^2`.

    With :math:`\tau^3 = 8\rho\epsilon/L` (L the two segments' lengths, epsilon
    machine precision) the prism left out for :math:`\sin\gamma \le \tau` is
    thinner than the rounding of its normal (see :mod:`meshstaple._kernels.toi`).
    """
    if length <= 0.0:
        return np.inf
    return (8.0 * rho * _EPS / length) ** (2.0 / 3.0)


@nb.njit(inline="always")
def triangle_edge(k, ax, ay, az, bx, by, bz, cx, cy, cz):
    """End points (v, w) of edge k of the triangle (a, b, c): a -> b, b -> c, c -> a."""
    if k == 0:
        return ax, ay, az, bx, by, bz
    if k == 1:
        return bx, by, bz, cx, cy, cz
    return cx, cy, cz, ax, ay, az


@kernel
def _hull(lo, hi, l, h):
    """Hull of [lo, hi] and a piece [l, h] (skipped when empty)."""
    if l <= h:
        return min(lo, l), max(hi, h)
    return lo, hi


@nb.njit(inline="always")
def _edge_clip(lo, hi, ux, uy, uz, nx, ny, nz, vx, vy, vz, wx, wy, wz, gx, gy, gz, grow):
    """Keep the s whose s u lies on the side of the edge line v -> w (in the plane of normal n) that holds g.

    ``grow`` widens the half-plane by that length (0: exact).
    """
    mx, my, mz = cross(nx, ny, nz, wx - vx, wy - vy, wz - vz)
    if dot(mx, my, mz, gx - vx, gy - vy, gz - vz) < 0.0:
        mx = -mx
        my = -my
        mz = -mz
    ml = math.sqrt(dot(mx, my, mz, mx, my, mz))
    return clip_slab(lo, hi, dot(ux, uy, uz, mx, my, mz), dot(mx, my, mz, vx, vy, vz) - grow * ml, np.inf)


@kernel
def polygon_interval(ux, uy, uz, ax, ay, az, bx, by, bz, cx, cy, cz, dx, dy, dz, nx, ny, nz, half, grow):
    r"""Interval of s where s u lies in the prism of half-height ``half`` over a convex planar polygon.

    The polygon is the triangle (a, b, c) when d = c, else the quadrilateral
    (a, b, c, d) in cyclic order; n is its unit normal. Every prism and flat
    piece of this module is this set: the slab :math:`|n\cdot x - n\cdot a| \le`
    ``half`` cut by the half-planes of the edges (widened by ``grow``).
    """
    h = dot(nx, ny, nz, ax, ay, az)
    lo, hi = clip_slab(-np.inf, np.inf, dot(ux, uy, uz, nx, ny, nz), h - half, h + half)
    quad = dx != cx or dy != cy or dz != cz
    if quad:
        gx = 0.25 * (ax + bx + cx + dx)
        gy = 0.25 * (ay + by + cy + dy)
        gz = 0.25 * (az + bz + cz + dz)
    else:
        gx = (ax + bx + cx) / 3.0
        gy = (ay + by + cy) / 3.0
        gz = (az + bz + cz) / 3.0
    lo, hi = _edge_clip(lo, hi, ux, uy, uz, nx, ny, nz, ax, ay, az, bx, by, bz, gx, gy, gz, grow)
    lo, hi = _edge_clip(lo, hi, ux, uy, uz, nx, ny, nz, bx, by, bz, cx, cy, cz, gx, gy, gz, grow)
    if quad:
        lo, hi = _edge_clip(lo, hi, ux, uy, uz, nx, ny, nz, cx, cy, cz, dx, dy, dz, gx, gy, gz, grow)
        lo, hi = _edge_clip(lo, hi, ux, uy, uz, nx, ny, nz, dx, dy, dz, ax, ay, az, gx, gy, gz, grow)
    else:
        lo, hi = _edge_clip(lo, hi, ux, uy, uz, nx, ny, nz, cx, cy, cz, ax, ay, az, gx, gy, gz, grow)
    if lo > hi:
        return np.inf, -np.inf
    return lo, hi


@kernel
def pair_interval(a0x, a0y, a0z, a1x, a1y, a1z, b0x, b0y, b0z, b1x, b1y, b1z, ux, uy, uz, rho, tau2):
    r"""Interval of s with :math:`\operatorname{dist}([a_0, a_1], [b_0, b_1] + s u) \le \rho`.

    A is fixed, B translates along unit u. The pieces of :math:`P \oplus
    B_\rho`, :math:`P = \{a - b\}`, are the balls about P's vertices, the
    cylinders about its edges and, unless :math:`\sin^2\gamma \le` ``tau2``
    (:func:`prism_threshold`), the prism over its interior; their union is
    convex, so the hull of their intervals is exact.
    """
    eax = a1x - a0x
    eay = a1y - a0y
    eaz = a1z - a0z
    ebx = b1x - b0x
    eby = b1y - b0y
    ebz = b1z - b0z
    v00x = a0x - b0x
    v00y = a0y - b0y
    v00z = a0z - b0z
    v11x = a1x - b1x
    v11y = a1y - b1y
    v11z = a1z - b1z
    v10x = v00x + eax
    v10y = v00y + eay
    v10z = v00z + eaz
    v01x = v00x - ebx
    v01y = v00y - eby
    v01z = v00z - ebz
    lo = np.inf
    hi = -np.inf
    # End point - end point: balls about the vertices of P.
    l, h = ray_sphere(ux, uy, uz, v00x, v00y, v00z, rho)
    lo, hi = _hull(lo, hi, l, h)
    l, h = ray_sphere(ux, uy, uz, v10x, v10y, v10z, rho)
    lo, hi = _hull(lo, hi, l, h)
    l, h = ray_sphere(ux, uy, uz, v01x, v01y, v01z, rho)
    lo, hi = _hull(lo, hi, l, h)
    l, h = ray_sphere(ux, uy, uz, v11x, v11y, v11z, rho)
    lo, hi = _hull(lo, hi, l, h)
    # End point - interior: cylinders about the edges of P.
    l, h = ray_cylinder(ux, uy, uz, v00x, v00y, v00z, eax, eay, eaz, rho)
    lo, hi = _hull(lo, hi, l, h)
    l, h = ray_cylinder(ux, uy, uz, v01x, v01y, v01z, eax, eay, eaz, rho)
    lo, hi = _hull(lo, hi, l, h)
    l, h = ray_cylinder(ux, uy, uz, v00x, v00y, v00z, -ebx, -eby, -ebz, rho)
    lo, hi = _hull(lo, hi, l, h)
    l, h = ray_cylinder(ux, uy, uz, v10x, v10y, v10z, -ebx, -eby, -ebz, rho)
    lo, hi = _hull(lo, hi, l, h)
    # Interior - interior: the prism over P, unless A and B are nearly parallel.
    nx, ny, nz = cross(eax, eay, eaz, ebx, eby, ebz)
    nn = dot(nx, ny, nz, nx, ny, nz)
    if nn > tau2 * dot(eax, eay, eaz, eax, eay, eaz) * dot(ebx, eby, ebz, ebx, eby, ebz):
        nl = math.sqrt(nn)
        nx /= nl
        ny /= nl
        nz /= nl
        # P is the parallelogram v00, v10, v11, v01 (in cyclic order).
        l, g = polygon_interval(ux, uy, uz, v00x, v00y, v00z, v10x, v10y, v10z, v11x, v11y, v11z, v01x, v01y, v01z,
                                nx, ny, nz, rho, 0.0)
        lo, hi = _hull(lo, hi, l, g)
    return lo, hi


@kernel
def crossing_interval(px, py, pz, qx, qy, qz, ux, uy, uz, ax, ay, az, bx, by, bz, cx, cy, cz):
    r"""Interval of s where the segment :math:`[p, q] + s u` crosses the triangle (a, b, c).

    The exact test (:func:`~meshstaple._kernels.geometry.segment_crosses_triangle`)
    asks that p and q lie strictly on opposite sides of the plane,
    :math:`d_p d_q < 0` with :math:`d_x = n\cdot(a - x)`, and that the three
    volumes :math:`s_k = [p, q, v_k, v_{k+1}]` do not have strictly opposite
    signs. Under the translation every one of them is linear in s:

    .. math:: d_x(s) = d_x - s\,(u\cdot n), \qquad
              s_k(s) = s_k + s\, u\cdot\big((q - p)\times(v_k - v_{k+1})\big),

    and :math:`\sum_k s_k = d_q - d_p` does not depend on s, so the set is
    :math:`d_p(s) d_q(s) < 0` and :math:`\sigma s_k(s) \ge 0` with
    :math:`\sigma = \operatorname{sign}(d_q - d_p)`: an interval. A segment
    parallel to the plane never crosses (measure zero), nor does a
    degenerate triangle. Float end points; the exact test decides s = 0.
    """
    nx, ny, nz = cross(bx - ax, by - ay, bz - az, cx - ax, cy - ay, cz - az)
    un = dot(ux, uy, uz, nx, ny, nz)
    dp = dot(nx, ny, nz, ax - px, ay - py, az - pz)
    dq = dot(nx, ny, nz, ax - qx, ay - qy, az - qz)
    sigma = dq - dp
    if sigma == 0.0:
        return np.inf, -np.inf
    lo = -np.inf
    hi = np.inf
    if un == 0.0:
        if dp * dq >= 0.0:
            return np.inf, -np.inf
    else:
        r1 = dp / un
        r2 = dq / un
        lo = min(r1, r2)
        hi = max(r1, r2)
    sg = 1.0 if sigma > 0.0 else -1.0
    ex = qx - px
    ey = qy - py
    ez = qz - pz
    for k in range(3):
        vx, vy, vz, wx, wy, wz = triangle_edge(k, ax, ay, az, bx, by, bz, cx, cy, cz)
        # s_k = det[p - w, q - w, v - w] = (p - w) . ((q - w) x (v - w))
        gx, gy, gz = cross(qx - wx, qy - wy, qz - wz, vx - wx, vy - wy, vz - wz)
        s0 = dot(px - wx, py - wy, pz - wz, gx, gy, gz)
        gx, gy, gz = cross(ex, ey, ez, vx - wx, vy - wy, vz - wz)
        slope = dot(ux, uy, uz, gx, gy, gz)
        lo, hi = clip_slab(lo, hi, sg * slope, -sg * s0, np.inf)
    if lo > hi:
        return np.inf, -np.inf
    return lo, hi


@kernel
def _face_interval(xx, xy, xz, ux, uy, uz, ax, ay, az, bx, by, bz, cx, cy, cz, r):
    """Interval of s where the point x + s u lies in the triangle's prism of half-height r."""
    nx, ny, nz = cross(bx - ax, by - ay, bz - az, cx - ax, cy - ay, cz - az)
    nl = math.sqrt(dot(nx, ny, nz, nx, ny, nz))
    if nl == 0.0:
        return np.inf, -np.inf
    return polygon_interval(ux, uy, uz, ax - xx, ay - xy, az - xz, bx - xx, by - xy, bz - xz, cx - xx, cy - xy,
                            cz - xz, cx - xx, cy - xy, cz - xz, nx / nl, ny / nl, nz / nl, r, 0.0)


@kernel
def surface_interval(px, py, pz, qx, qy, qz, ux, uy, uz, ax, ay, az, bx, by, bz, cx, cy, cz, r):
    r"""Interval of s where :math:`\operatorname{dist}([p, q] + s u, T) \le r`, T = (a, b, c).

    The wire of radius r about the moving segment touches or pierces the
    triangle. The set :math:`(T \ominus [p, q]) \oplus B(r)` is convex; the
    nearest pair of a segment and a triangle is an end point against the
    face, the segment against an edge, or a crossing, so its pieces are the
    thickened face against p and q (:func:`_face_interval`), the pair
    intervals of the segment against the three edges (:func:`pair_interval`)
    and :func:`crossing_interval`, and the hull of their intervals is exact.
    """
    lo, hi = crossing_interval(px, py, pz, qx, qy, qz, ux, uy, uz, ax, ay, az, bx, by, bz, cx, cy, cz)
    l, h = _face_interval(px, py, pz, ux, uy, uz, ax, ay, az, bx, by, bz, cx, cy, cz, r)
    lo, hi = _hull(lo, hi, l, h)
    l, h = _face_interval(qx, qy, qz, ux, uy, uz, ax, ay, az, bx, by, bz, cx, cy, cz, r)
    lo, hi = _hull(lo, hi, l, h)
    lseg = math.sqrt(dot(qx - px, qy - py, qz - pz, qx - px, qy - py, qz - pz))
    for k in range(3):
        vx, vy, vz, wx, wy, wz = triangle_edge(k, ax, ay, az, bx, by, bz, cx, cy, cz)
        ledge = math.sqrt(dot(wx - vx, wy - vy, wz - vz, wx - vx, wy - vy, wz - vz))
        l, h = pair_interval(vx, vy, vz, wx, wy, wz, px, py, pz, qx, qy, qz, ux, uy, uz, r,
                             prism_threshold(r, lseg + ledge))
        lo, hi = _hull(lo, hi, l, h)
    return lo, hi


@kernel
def coverage_end(los, his, start, count, eps):
    """End of the union of intervals that grows from those holding s = 0 (0 if none does).

    The first ``count`` intervals [los, his]; ``start`` marks those that hold
    s = 0 by an exact static test; intervals closer than ``eps`` join.
    """
    cur = -np.inf
    for j in range(count):
        if start[j]:
            cur = max(cur, his[j])
    if cur == -np.inf:
        return 0.0
    changed = True
    while changed:
        changed = False
        for j in range(count):
            if los[j] <= cur + eps and his[j] > cur:
                cur = his[j]
                changed = True
    return cur


@nb.njit(inline="always")
def keep_interval(los, his, start, count, lo, hi, at_zero):
    """Append [lo, hi] to the lists (one that holds s = 0 by the exact test is widened to hold it); new count."""
    if at_zero:
        los[count] = min(lo, 0.0)
        his[count] = max(hi, 0.0)
        start[count] = True
        return count + 1
    if lo <= hi:
        los[count] = lo
        his[count] = hi
        start[count] = False
        return count + 1
    return count
