"""Exact geometric primitives: distances, orientation, ray entry, solid angle.

Scalar arguments in, scalars out, so that hot loops keep everything in
registers. Every tolerance is relative to the operands, never absolute, so
results do not change when all lengths are scaled.
"""

from __future__ import annotations

import math

import numpy as np

from meshstaple._kernels.jit import entry, kernel

FASTMATH = False

# Shewchuk's machine epsilon (half an ulp of 1) and splitter for doubles.
_EPS = 2.0 ** -53
_SPLITTER = 2.0 ** 27 + 1.0
# Error bound of the floating-point orient3d, from raw coordinates
# (Shewchuk 1997, "Adaptive precision floating-point arithmetic", Sec. 4.3).
_O3D_BOUND = (7.0 + 56.0 * _EPS) * _EPS


@kernel(fastmath=FASTMATH)
def cross(ax, ay, az, bx, by, bz):
    """a x b."""
    return ay * bz - az * by, az * bx - ax * bz, ax * by - ay * bx


@kernel(fastmath=FASTMATH)
def dot(ax, ay, az, bx, by, bz):
    """a . b."""
    return ax * bx + ay * by + az * bz


@entry(fastmath=FASTMATH)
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


@kernel(fastmath=FASTMATH)
def segment_segment_closest_xyz(p0x, p0y, p0z, p1x, p1y, p1z, q0x, q0y, q0z, q1x, q1y, q1z):
    """Closest points of segments [p0, p1] and [q0, q1], from scalar coordinates.

    Returns (s, t, dist2): parameters on each segment in [0, 1] and the squared
    distance. Robust for parallel, collinear and zero-length segments: the
    unconstrained minimiser is only used when the 2x2 system is well
    conditioned; otherwise each end point is projected on the other segment
    and the best of the four candidates is kept, which is exact for parallel
    segments.
    """
    d1x = p1x - p0x
    d1y = p1y - p0y
    d1z = p1z - p0z
    d2x = q1x - q0x
    d2y = q1y - q0y
    d2z = q1z - q0z
    rx = p0x - q0x
    ry = p0y - q0y
    rz = p0z - q0z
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


@entry(fastmath=FASTMATH)
def segment_segment_closest(p0, p1, q0, q1):
    """Closest points of segments [p0, p1] and [q0, q1] given as (3,) arrays.

    See :func:`segment_segment_closest_xyz`.
    """
    return segment_segment_closest_xyz(p0[0], p0[1], p0[2], p1[0], p1[1], p1[2],
                                       q0[0], q0[1], q0[2], q1[0], q1[1], q1[2])


@entry(fastmath=FASTMATH)
def segment_segment_dist2(p0, p1, q0, q1):
    """Squared closest distance between two segments."""
    return segment_segment_closest(p0, p1, q0, q1)[2]


# -- exact orientation ---------------------------------------------------------


@kernel
def _two_sum(a, b):
    x = a + b
    bv = x - a
    av = x - bv
    return x, (a - av) + (b - bv)


@kernel
def _two_diff(a, b):
    x = a - b
    bv = a - x
    av = x + bv
    return x, (a - av) + (bv - b)


@kernel
def _two_prod(a, b):
    x = a * b
    c = _SPLITTER * a
    ahi = c - (c - a)
    alo = a - ahi
    c = _SPLITTER * b
    bhi = c - (c - b)
    blo = b - bhi
    err = x - ahi * bhi
    err -= alo * bhi
    err -= ahi * blo
    return x, alo * blo - err


@kernel
def _grow(h, n, b):
    """Add double b to the nonoverlapping expansion h[:n] in place; new length.

    Shewchuk's GROW-EXPANSION with zero elimination: components stay
    nonoverlapping and in increasing magnitude, so the sign of the sum is the
    sign of the last component.
    """
    q = b
    m = 0
    for i in range(n):
        q, hh = _two_sum(q, h[i])
        if hh != 0.0:
            h[m] = hh
            m += 1
    if q != 0.0 or m == 0:
        h[m] = q
        m += 1
    return m


_PERMS = np.array([[0, 1, 2, 1], [1, 2, 0, 1], [2, 0, 1, 1], [0, 2, 1, -1], [2, 1, 0, -1], [1, 0, 2, -1]])


@kernel
def _orient3d_exact(ax, ay, az, bx, by, bz, cx, cy, cz, dx, dy, dz):
    """Exact sign of det[a - d, b - d, c - d] in expansion arithmetic."""
    hi = np.empty((3, 3))
    lo = np.empty((3, 3))
    rows = ((ax, ay, az), (bx, by, bz), (cx, cy, cz))
    ds = (dx, dy, dz)
    for r in range(3):
        row = rows[r]
        for c in range(3):
            hi[r, c], lo[r, c] = _two_diff(row[c], ds[c])
    h = np.empty(200)
    n = np.int64(0)  # not a literal 0, which would compile _grow once more, for the literal
    for p in range(6):
        c0 = _PERMS[p, 0]
        c1 = _PERMS[p, 1]
        c2 = _PERMS[p, 2]
        sign = float(_PERMS[p, 3])
        for k in range(8):
            x = hi[0, c0] if k & 1 == 0 else lo[0, c0]
            y = hi[1, c1] if k & 2 == 0 else lo[1, c1]
            z = hi[2, c2] if k & 4 == 0 else lo[2, c2]
            if x == 0.0 or y == 0.0 or z == 0.0:
                continue
            xy, xye = _two_prod(x, y)
            t1, t1e = _two_prod(xy, z)
            t2, t2e = _two_prod(xye, z)
            n = _grow(h, n, sign * t1e)
            n = _grow(h, n, sign * t2e)
            n = _grow(h, n, sign * t2)
            n = _grow(h, n, sign * t1)
    last = h[n - 1] if n > 0 else 0.0
    if last > 0.0:
        return 1
    if last < 0.0:
        return -1
    return 0


@kernel(fastmath=FASTMATH)
def orient3d(ax, ay, az, bx, by, bz, cx, cy, cz, dx, dy, dz):
    """Orientation of d against the plane of a, b, c, exact in sign.

    Returns (det, sign): the floating-point value of
    det[a - d, b - d, c - d] (six times the signed tetrahedron volume) and
    its exact sign in {-1, 0, 1}. The sign is that of the determinant of the
    given doubles, decided by Shewchuk's error bound and, when the bound
    cannot decide, by exact expansion arithmetic.
    """
    adx = ax - dx
    bdx = bx - dx
    cdx = cx - dx
    ady = ay - dy
    bdy = by - dy
    cdy = cy - dy
    adz = az - dz
    bdz = bz - dz
    cdz = cz - dz
    bdxcdy = bdx * cdy
    cdxbdy = cdx * bdy
    cdxady = cdx * ady
    adxcdy = adx * cdy
    adxbdy = adx * bdy
    bdxady = bdx * ady
    det = adz * (bdxcdy - cdxbdy) + bdz * (cdxady - adxcdy) + cdz * (adxbdy - bdxady)
    permanent = ((abs(bdxcdy) + abs(cdxbdy)) * abs(adz) + (abs(cdxady) + abs(adxcdy)) * abs(bdz)
                 + (abs(adxbdy) + abs(bdxady)) * abs(cdz))
    bound = _O3D_BOUND * permanent
    if det > bound:
        return det, 1
    if -det > bound:
        return det, -1
    return det, _orient3d_exact(ax, ay, az, bx, by, bz, cx, cy, cz, dx, dy, dz)


@kernel(fastmath=FASTMATH)
def segment_crosses_triangle(px, py, pz, qx, qy, qz, ax, ay, az, bx, by, bz, cx, cy, cz):
    """Does the segment [p, q] cross the closed triangle (a, b, c)? Exact.

    Returns (crosses, tau): the crossing point is p + tau (q - p). The end
    points must lie strictly on opposite sides of the triangle's plane, and
    the line pq must pass through the closed triangle (the three signed
    volumes [p, q, a, b], [p, q, b, c], [p, q, c, a] do not have strictly
    opposite signs). Hence a segment in the triangle's plane, one that only
    touches the plane at an end point, and every degenerate (zero-area)
    triangle never cross. All signs are exact for the given doubles.
    """
    dp, sp = orient3d(ax, ay, az, bx, by, bz, cx, cy, cz, px, py, pz)
    if sp == 0:
        return False, 0.0
    dq, sq = orient3d(ax, ay, az, bx, by, bz, cx, cy, cz, qx, qy, qz)
    if sq == 0 or sq == sp:
        return False, 0.0
    s1 = orient3d(px, py, pz, qx, qy, qz, ax, ay, az, bx, by, bz)[1]
    s2 = orient3d(px, py, pz, qx, qy, qz, bx, by, bz, cx, cy, cz)[1]
    if s1 * s2 < 0:
        return False, 0.0
    s3 = orient3d(px, py, pz, qx, qy, qz, cx, cy, cz, ax, ay, az)[1]
    if s1 * s3 < 0 or s2 * s3 < 0:
        return False, 0.0
    return True, dp / (dp - dq)


# -- triangles ---------------------------------------------------------------


@kernel(fastmath=FASTMATH)
def point_triangle_dist2(px, py, pz, ax, ay, az, bx, by, bz, cx, cy, cz):
    """Squared distance from point p to the closed triangle (a, b, c).

    The foot of the perpendicular is used when it falls inside the triangle;
    otherwise the nearest point is on an edge. Degenerate triangles reduce to
    their edges.
    """
    e1x = bx - ax
    e1y = by - ay
    e1z = bz - az
    e2x = cx - ax
    e2y = cy - ay
    e2z = cz - az
    nx, ny, nz = cross(e1x, e1y, e1z, e2x, e2y, e2z)
    nn = dot(nx, ny, nz, nx, ny, nz)
    best = point_segment_dist2(px, py, pz, ax, ay, az, bx, by, bz)
    best = min(best, point_segment_dist2(px, py, pz, bx, by, bz, cx, cy, cz))
    best = min(best, point_segment_dist2(px, py, pz, cx, cy, cz, ax, ay, az))
    if nn > 0.0:
        wx = px - ax
        wy = py - ay
        wz = pz - az
        h = dot(wx, wy, wz, nx, ny, nz) / nn
        fx = wx - h * nx
        fy = wy - h * ny
        fz = wz - h * nz
        # Barycentric coordinates of the foot f (relative to a), times |n|^2.
        u = dot(*cross(e1x, e1y, e1z, fx, fy, fz), nx, ny, nz)
        v = dot(*cross(fx, fy, fz, e2x, e2y, e2z), nx, ny, nz)
        if u >= 0.0 and v >= 0.0 and u + v <= nn:
            best = min(best, h * h * nn)
    return best


@kernel(fastmath=FASTMATH)
def segment_triangle_dist2(px, py, pz, qx, qy, qz, ax, ay, az, bx, by, bz, cx, cy, cz):
    """Squared distance between segment [p, q] and the closed triangle (a, b, c).

    Zero if they cross; otherwise the nearest pair involves an end point of the
    segment or an edge of the triangle.
    """
    if segment_crosses_triangle(px, py, pz, qx, qy, qz, ax, ay, az, bx, by, bz, cx, cy, cz)[0]:
        return 0.0
    best = point_triangle_dist2(px, py, pz, ax, ay, az, bx, by, bz, cx, cy, cz)
    best = min(best, point_triangle_dist2(qx, qy, qz, ax, ay, az, bx, by, bz, cx, cy, cz))
    best = min(best, segment_segment_closest_xyz(px, py, pz, qx, qy, qz, ax, ay, az, bx, by, bz)[2])
    best = min(best, segment_segment_closest_xyz(px, py, pz, qx, qy, qz, bx, by, bz, cx, cy, cz)[2])
    best = min(best, segment_segment_closest_xyz(px, py, pz, qx, qy, qz, cx, cy, cz, ax, ay, az)[2])
    return best


@kernel(fastmath=FASTMATH)
def triangle_solid_angle(ax, ay, az, bx, by, bz, cx, cy, cz):
    """Signed solid angle of triangle (a, b, c) seen from the origin.

    Van Oosterom and Strackee (1983): tan(Omega / 2) = a . (b x c) /
    (|a||b||c| + (a.b)|c| + (a.c)|b| + (b.c)|a|). Positive when the origin is
    on the back of the triangle (behind its right-hand normal), so that summed
    over a closed outward-wound surface it is 4 pi inside and 0 outside.
    """
    la = math.sqrt(ax * ax + ay * ay + az * az)
    lb = math.sqrt(bx * bx + by * by + bz * bz)
    lc = math.sqrt(cx * cx + cy * cy + cz * cz)
    num = dot(ax, ay, az, *cross(bx, by, bz, cx, cy, cz))
    den = (la * lb * lc + dot(ax, ay, az, bx, by, bz) * lc + dot(ax, ay, az, cx, cy, cz) * lb
           + dot(bx, by, bz, cx, cy, cz) * la)
    return 2.0 * math.atan2(num, den)


@kernel(fastmath=FASTMATH)
def orthonormal_pair(ax, ay, az):
    """Two unit vectors p, q that complete the unit vector a to a right-handed orthonormal basis (q = a x p)."""
    if abs(ax) < 0.9:
        px, py, pz = 0.0, -az, ay
    else:
        px, py, pz = az, 0.0, -ax
    pn = math.sqrt(px * px + py * py + pz * pz)
    px /= pn
    py /= pn
    pz /= pn
    qx, qy, qz = cross(ax, ay, az, px, py, pz)
    return px, py, pz, qx, qy, qz


# -- rays from the origin --------------------------------------------------------


@kernel(fastmath=FASTMATH)
def ray_sphere(ux, uy, uz, cx, cy, cz, r):
    """Interval [lo, hi] of s with |s u - c| <= r, for unit u; (inf, -inf) if empty.

    Roots of s^2 - 2 (u.c) s + |c|^2 - r^2, with the discriminant written as
    r^2 - |u x c|^2 and the small root from the product of roots, so that
    neither cancels.
    """
    b = dot(ux, uy, uz, cx, cy, cz)
    wx, wy, wz = cross(ux, uy, uz, cx, cy, cz)
    disc = r * r - dot(wx, wy, wz, wx, wy, wz)
    if disc < 0.0:
        return np.inf, -np.inf
    sq = math.sqrt(disc)
    c2 = dot(cx, cy, cz, cx, cy, cz) - r * r
    if b > 0.0:
        hi = b + sq
        return c2 / hi, hi
    lo = b - sq
    if lo == 0.0:
        return 0.0, 0.0
    return lo, c2 / lo


@kernel(fastmath=FASTMATH)
def ray_cylinder(ux, uy, uz, cx, cy, cz, ex, ey, ez, r):
    """Interval of s where s u lies in the solid cylinder of radius r on [c, c + e].

    Only the part between the end planes (no caps). The perpendicular
    distance |(s u - c) x e|^2 / |e|^2 <= r^2 is the quadratic
    qa s^2 + 2 qb s + qc <= 0 with g = u x e, h = c x e, qa = |g|^2,
    qb = -g.h, qc = |h|^2 - r^2 |e|^2. Its discriminant is written
    |e|^2 (r^2 |g|^2 - (c.g)^2) (Lagrange's identity; c.g / |g| is the distance
    between the ray's line and the axis), which does not cancel when the ray
    passes far from c at distance close to r. Returns (inf, -inf) if empty or
    if e = 0.
    """
    ee = dot(ex, ey, ez, ex, ey, ez)
    if ee == 0.0:
        return np.inf, -np.inf
    gx, gy, gz = cross(ux, uy, uz, ex, ey, ez)
    hx, hy, hz = cross(cx, cy, cz, ex, ey, ez)
    qa = dot(gx, gy, gz, gx, gy, gz)
    qb = -dot(gx, gy, gz, hx, hy, hz)
    qc = dot(hx, hy, hz, hx, hy, hz) - r * r * ee
    if qa == 0.0:
        if qc > 0.0:
            return np.inf, -np.inf
        lo = -np.inf
        hi = np.inf
    else:
        cg = dot(cx, cy, cz, gx, gy, gz)
        disc = ee * (r * r * qa - cg * cg)
        if disc < 0.0:
            return np.inf, -np.inf
        q = -(qb + math.copysign(math.sqrt(disc), qb))
        if q == 0.0:
            lo = 0.0
            hi = 0.0
        else:
            r1 = q / qa
            r2 = qc / q
            lo = min(r1, r2)
            hi = max(r1, r2)
    ue = dot(ux, uy, uz, ex, ey, ez)
    ce = dot(cx, cy, cz, ex, ey, ez)
    if ue > 0.0:
        lo = max(lo, ce / ue)
        hi = min(hi, (ce + ee) / ue)
    elif ue < 0.0:
        lo = max(lo, (ce + ee) / ue)
        hi = min(hi, ce / ue)
    elif ce > 0.0 or ce + ee < 0.0:
        return np.inf, -np.inf
    if lo > hi:
        return np.inf, -np.inf
    return lo, hi


@kernel(fastmath=FASTMATH)
def clip_slab(lo, hi, ud, a, b):
    """Intersect [lo, hi] with {s : a <= s ud <= b}."""
    if ud > 0.0:
        return max(lo, a / ud), min(hi, b / ud)
    if ud < 0.0:
        return max(lo, b / ud), min(hi, a / ud)
    if a > 0.0 or b < 0.0:
        return np.inf, -np.inf
    return lo, hi
