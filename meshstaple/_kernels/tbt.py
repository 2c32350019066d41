"""Throw-bounce-tangle kernels on capsule chains (paper Eqs. 5-7).

All motions are translations of particle 2 along a unit direction u by a
distance s >= 0. For a segment pair (P of particle 1, Q of particle 2) the
set of s where their centrelines are within rho is an interval, because it is
the intersection of the line {-s u} with the convex set
(Q - P) (+) Ball(rho) (a parallelogram thickened by a ball). Likewise the set
of s where a moving segment crosses a fixed triangle is an interval. Every
event of the model (first contact, renewed contact, leaving a net) is the
end point of such intervals, computed in closed form.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from meshstaple._kernels.geometry import segment_segment_closest, segment_segment_dist2
from meshstaple._kernels.sampling import haar_rotation, relative_rotation, uniform, unit_vector

INF = np.inf


@nb.njit(cache=True)
def _dot(a0, a1, a2, b0, b1, b2):
    return a0 * b0 + a1 * b1 + a2 * b2


@nb.njit(cache=True)
def _quadratic_interval(a, b, c):
    """Interval where a s^2 + 2 b s + c <= 0 (a > 0), or (inf, -inf) if empty."""
    disc = b * b - a * c
    if disc < 0.0:
        return INF, -INF
    sq = math.sqrt(disc)
    # numerically stable roots
    q = -(b + math.copysign(sq, b))
    if q == 0.0:
        return -sq / a, sq / a
    r1 = q / a
    r2 = c / q
    return min(r1, r2), max(r1, r2)


@nb.njit(cache=True)
def _line_capsule(dx, dy, dz, ax, ay, az, bx, by, bz, rho):
    """Interval of s with |s d - X| <= rho for some X on segment [a, b] (|d| = 1)."""
    lo = INF
    hi = -INF
    # end balls
    for k in range(2):
        cx = ax if k == 0 else bx
        cy = ay if k == 0 else by
        cz = az if k == 0 else bz
        b = -_dot(dx, dy, dz, cx, cy, cz)
        c = _dot(cx, cy, cz, cx, cy, cz) - rho * rho
        l, h = _quadratic_interval(1.0, b, c)
        if l <= h:
            lo = min(lo, l)
            hi = max(hi, h)
    ex = bx - ax
    ey = by - ay
    ez = bz - az
    ee = _dot(ex, ey, ez, ex, ey, ez)
    if ee <= 0.0:
        return lo, hi
    # cylinder: perpendicular distance to the axis line, projection in [0, 1]
    de = _dot(dx, dy, dz, ex, ey, ez) / ee
    ae = _dot(ax, ay, az, ex, ey, ez) / ee
    px = dx - de * ex
    py = dy - de * ey
    pz = dz - de * ez
    qx = -ax + ae * ex
    qy = -ay + ae * ey
    qz = -az + ae * ez
    a2 = _dot(px, py, pz, px, py, pz)
    b2 = _dot(px, py, pz, qx, qy, qz)
    c2 = _dot(qx, qy, qz, qx, qy, qz) - rho * rho
    if a2 <= 1e-300:
        if c2 > 0.0:
            return lo, hi
        cl, ch = -INF, INF
    else:
        cl, ch = _quadratic_interval(a2, b2, c2)
        if cl > ch:
            return lo, hi
    # projection t(s) = s de - ae in [0, 1]
    if de > 0.0:
        tl, th = ae / de, (1.0 + ae) / de
    elif de < 0.0:
        tl, th = (1.0 + ae) / de, ae / de
    else:
        if ae > 0.0 or ae < -1.0:
            return lo, hi
        tl, th = -INF, INF
    l = max(cl, tl)
    h = min(ch, th)
    if l <= h:
        lo = min(lo, l)
        hi = max(hi, h)
    return lo, hi


@nb.njit(cache=True)
def _clip(lo, hi, k, c):
    """Intersect [lo, hi] with {s: k s + c >= 0}."""
    if k > 0.0:
        lo = max(lo, -c / k)
    elif k < 0.0:
        hi = min(hi, -c / k)
    elif c < 0.0:
        return INF, -INF
    return lo, hi


@nb.njit(cache=True)
def pair_interval(p0, p1, q0, q1, ux, uy, uz, rho):
    """Interval of s >= -inf where dist([p0, p1], [q0, q1] + s u) <= rho.

    Exact: the line {-s u} against the parallelogram M = Q - P thickened by
    rho, as the union of the slab over M and the capsules on its four edges
    (their union is convex, so the hull of the pieces' intervals is exact).
    """
    dx, dy, dz = -ux, -uy, -uz
    vx = q0[0] - p0[0]
    vy = q0[1] - p0[1]
    vz = q0[2] - p0[2]
    ax = q1[0] - q0[0]
    ay = q1[1] - q0[1]
    az = q1[2] - q0[2]
    bx = p0[0] - p1[0]
    by = p0[1] - p1[1]
    bz = p0[2] - p1[2]
    lo = INF
    hi = -INF
    for e in range(4):
        if e == 0:
            sx, sy, sz, tx, ty, tz = vx, vy, vz, vx + ax, vy + ay, vz + az
        elif e == 1:
            sx, sy, sz, tx, ty, tz = vx + ax, vy + ay, vz + az, vx + ax + bx, vy + ay + by, vz + az + bz
        elif e == 2:
            sx, sy, sz, tx, ty, tz = vx + ax + bx, vy + ay + by, vz + az + bz, vx + bx, vy + by, vz + bz
        else:
            sx, sy, sz, tx, ty, tz = vx + bx, vy + by, vz + bz, vx, vy, vz
        l, h = _line_capsule(dx, dy, dz, sx, sy, sz, tx, ty, tz, rho)
        if l <= h:
            lo = min(lo, l)
            hi = max(hi, h)
    nx = ay * bz - az * by
    ny = az * bx - ax * bz
    nz = ax * by - ay * bx
    area = math.sqrt(nx * nx + ny * ny + nz * nz)
    la = math.sqrt(ax * ax + ay * ay + az * az)
    lb = math.sqrt(bx * bx + by * by + bz * bz)
    if area > 1e-12 * la * lb and area > 0.0:
        nx /= area
        ny /= area
        nz /= area
        # slab |n . (s d - v)| <= rho
        nd = _dot(nx, ny, nz, dx, dy, dz)
        nv = _dot(nx, ny, nz, vx, vy, vz)
        l, h = -INF, INF
        l, h = _clip(l, h, -nd, rho + nv)
        l, h = _clip(l, h, nd, rho - nv)
        # inside the parallelogram: dual coordinates alpha, beta in [0, 1]
        # alpha* = (b x n) / ((b x n) . a), beta* = (n x a) / ((n x a) . b)
        cx = by * nz - bz * ny
        cy = bz * nx - bx * nz
        cz = bx * ny - by * nx
        ca = _dot(cx, cy, cz, ax, ay, az)
        fx = ny * az - nz * ay
        fy = nz * ax - nx * az
        fz = nx * ay - ny * ax
        fb = _dot(fx, fy, fz, bx, by, bz)
        al = _dot(cx, cy, cz, dx, dy, dz) / ca
        a0 = -_dot(cx, cy, cz, vx, vy, vz) / ca
        bl = _dot(fx, fy, fz, dx, dy, dz) / fb
        b0 = -_dot(fx, fy, fz, vx, vy, vz) / fb
        l, h = _clip(l, h, al, a0)
        l, h = _clip(l, h, -al, 1.0 - a0)
        l, h = _clip(l, h, bl, b0)
        l, h = _clip(l, h, -bl, 1.0 - b0)
        if l <= h:
            lo = min(lo, l)
            hi = max(hi, h)
    return lo, hi


@nb.njit(cache=True)
def crossing_interval(p0, p1, ux, uy, uz, tri):
    """Interval of s where segment [p0, p1] + s u crosses triangle ``tri`` (3, 3).

    Degenerate triangles and segments parallel to the triangle's plane never
    cross (the coplanar case has measure zero).
    """
    e1x = tri[1, 0] - tri[0, 0]
    e1y = tri[1, 1] - tri[0, 1]
    e1z = tri[1, 2] - tri[0, 2]
    e2x = tri[2, 0] - tri[0, 0]
    e2y = tri[2, 1] - tri[0, 1]
    e2z = tri[2, 2] - tri[0, 2]
    mx = e1y * e2z - e1z * e2y
    my = e1z * e2x - e1x * e2z
    mz = e1x * e2y - e1y * e2x
    mm = _dot(mx, my, mz, mx, my, mz)
    l1 = _dot(e1x, e1y, e1z, e1x, e1y, e1z)
    l2 = _dot(e2x, e2y, e2z, e2x, e2y, e2z)
    if mm <= 1e-24 * l1 * l2 or mm == 0.0:
        return INF, -INF
    ex = p1[0] - p0[0]
    ey = p1[1] - p0[1]
    ez = p1[2] - p0[2]
    me = _dot(mx, my, mz, ex, ey, ez)
    le = _dot(ex, ey, ez, ex, ey, ez)
    if me * me <= 1e-24 * mm * le or me == 0.0:
        return INF, -INF
    mu = _dot(mx, my, mz, ux, uy, uz)
    g = _dot(mx, my, mz, tri[0, 0] - p0[0], tri[0, 1] - p0[1], tri[0, 2] - p0[2])
    # segment parameter on the plane: t(s) = (g - s mu) / me, in [0, 1]
    t0 = g / me
    t1 = -mu / me
    lo, hi = -INF, INF
    lo, hi = _clip(lo, hi, t1, t0)
    lo, hi = _clip(lo, hi, -t1, 1.0 - t0)
    # crossing point y(s) = p0 + t(s) e + s u - c0 = y0 + s y1
    y0x = p0[0] + t0 * ex - tri[0, 0]
    y0y = p0[1] + t0 * ey - tri[0, 1]
    y0z = p0[2] + t0 * ez - tri[0, 2]
    y1x = t1 * ex + ux
    y1y = t1 * ey + uy
    y1z = t1 * ez + uz
    # barycentric duals: f1 = (e2 x m) / ((e2 x m) . e1), f2 = (m x e1) / ((m x e1) . e2)
    f1x = e2y * mz - e2z * my
    f1y = e2z * mx - e2x * mz
    f1z = e2x * my - e2y * mx
    d1 = _dot(f1x, f1y, f1z, e1x, e1y, e1z)
    f2x = my * e1z - mz * e1y
    f2y = mz * e1x - mx * e1z
    f2z = mx * e1y - my * e1x
    d2 = _dot(f2x, f2y, f2z, e2x, e2y, e2z)
    a0 = _dot(f1x, f1y, f1z, y0x, y0y, y0z) / d1
    a1 = _dot(f1x, f1y, f1z, y1x, y1y, y1z) / d1
    b0 = _dot(f2x, f2y, f2z, y0x, y0y, y0z) / d2
    b1 = _dot(f2x, f2y, f2z, y1x, y1y, y1z) / d2
    lo, hi = _clip(lo, hi, a1, a0)
    lo, hi = _clip(lo, hi, b1, b0)
    lo, hi = _clip(lo, hi, -(a1 + b1), 1.0 - a0 - b0)
    return lo, hi


@nb.njit(cache=True)
def crossing_point(p0, p1, tri, out):
    """Point where static segment [p0, p1] meets the plane of ``tri`` (assumes it crosses)."""
    e1x = tri[1, 0] - tri[0, 0]
    e1y = tri[1, 1] - tri[0, 1]
    e1z = tri[1, 2] - tri[0, 2]
    e2x = tri[2, 0] - tri[0, 0]
    e2y = tri[2, 1] - tri[0, 1]
    e2z = tri[2, 2] - tri[0, 2]
    mx = e1y * e2z - e1z * e2y
    my = e1z * e2x - e1x * e2z
    mz = e1x * e2y - e1y * e2x
    ex = p1[0] - p0[0]
    ey = p1[1] - p0[1]
    ez = p1[2] - p0[2]
    t = _dot(mx, my, mz, tri[0, 0] - p0[0], tri[0, 1] - p0[1], tri[0, 2] - p0[2]) / _dot(mx, my, mz, ex, ey, ez)
    out[0] = p0[0] + t * ex
    out[1] = p0[1] + t * ey
    out[2] = p0[2] + t * ez
    return mx, my, mz


BLOCK = 64
COLUMNS = 4  # accepted, hit fraction, engaged fraction, trapped fraction


@nb.njit(cache=True)
def _first_contact(segs1, rot2, x, ux, uy, uz, rho, qa, qb):
    """Distance to first contact along u and the pair that makes it (inf, -1, -1 on a miss)."""
    best = INF
    bk = -1
    bl = -1
    for l in range(rot2.shape[0]):
        for i in range(3):
            qa[i] = rot2[l, 0, i] + x[i]
            qb[i] = rot2[l, 1, i] + x[i]
        for k in range(segs1.shape[0]):
            lo, hi = pair_interval(segs1[k, 0], segs1[k, 1], qa, qb, ux, uy, uz, rho)
            if hi < 0.0 or lo > hi:
                continue
            s = max(lo, 0.0)
            if s < best:
                best = s
                bk = k
                bl = l
    return best, bk, bl


@nb.njit(cache=True)
def _overlaps(segs1, rot2, x, rho, qa, qb):
    rho2 = rho * rho
    for l in range(rot2.shape[0]):
        for i in range(3):
            qa[i] = rot2[l, 0, i] + x[i]
            qb[i] = rot2[l, 1, i] + x[i]
        for k in range(segs1.shape[0]):
            if segment_segment_dist2(segs1[k, 0], segs1[k, 1], qa, qb) <= rho2:
                return True
    return False


@nb.njit(cache=True)
def _translate(src, x, out):
    for a in range(src.shape[0]):
        for b in range(src.shape[1]):
            for i in range(3):
                out[a, b, i] = src[a, b, i] + x[i]


@nb.njit(cache=True)
def _engaged(segs1, tris1, segs2c, tris2c, ux, uy, uz):
    """Reciprocal catch-net test (Sec. 3): (i) a branch of 2 crosses a net of 1
    and (ii) a branch of 1 crosses a net of 2. Returns (engaged, segment of 2,
    triangle of 1) of the first forward crossing."""
    fl = -1
    ft = -1
    for l in range(segs2c.shape[0]):
        for t in range(tris1.shape[0]):
            lo, hi = crossing_interval(segs2c[l, 0], segs2c[l, 1], ux, uy, uz, tris1[t])
            if lo <= 0.0 <= hi:
                fl = l
                ft = t
                break
        if fl >= 0:
            break
    if fl < 0:
        return False, -1, -1
    for k in range(segs1.shape[0]):
        for t in range(tris2c.shape[0]):
            lo, hi = crossing_interval(segs1[k, 0], segs1[k, 1], -ux, -uy, -uz, tris2c[t])
            if lo <= 0.0 <= hi:
                return True, fl, ft
    return False, fl, ft


@nb.njit(cache=True)
def _coverage_end(los, his, count, eps):
    """End of the union of intervals that covers s = 0 (0 if none does)."""
    cur = -INF
    for j in range(count):
        if los[j] <= eps and his[j] >= -eps:
            cur = max(cur, his[j])
    if cur == -INF:
        return 0.0
    changed = True
    while changed:
        changed = False
        for j in range(count):
            if los[j] <= cur + eps and his[j] > cur:
                cur = his[j]
                changed = True
    return cur


@nb.njit(cache=True)
def _blocked(segs1, tris1, segs2c, tris2c, bx, by, bz, rho, eps, qa, qb, los, his):
    """Trap test 'blocked': moving along b, particle 2 meets particle 1 again
    before the reciprocal engagement is lost."""
    recontact = INF
    for l in range(segs2c.shape[0]):
        for k in range(segs1.shape[0]):
            lo, hi = pair_interval(segs1[k, 0], segs1[k, 1], segs2c[l, 0], segs2c[l, 1], bx, by, bz, rho)
            if lo > hi or hi <= eps:
                continue
            recontact = min(recontact, max(lo, 0.0))
    if recontact == INF:
        return False
    count = 0
    for l in range(segs2c.shape[0]):
        for t in range(tris1.shape[0]):
            lo, hi = crossing_interval(segs2c[l, 0], segs2c[l, 1], bx, by, bz, tris1[t])
            if lo <= hi:
                los[count] = lo
                his[count] = hi
                count += 1
    escape = _coverage_end(los, his, count, eps)
    count = 0
    for k in range(segs1.shape[0]):
        for t in range(tris2c.shape[0]):
            lo, hi = crossing_interval(segs1[k, 0], segs1[k, 1], -bx, -by, -bz, tris2c[t])
            if lo <= hi:
                los[count] = lo
                his[count] = hi
                count += 1
    escape = min(escape, _coverage_end(los, his, count, eps))
    return recontact < escape


@nb.njit(cache=True)
def _toward_corner(segs2c, l, tris1, t, tri_net1, corners1, corner_net1, bx, by, bz, point):
    """Trap test 'corner': moving along b, the point where branch l of particle 2
    crosses net triangle t of particle 1 moves toward the nearest enclosed
    corner of that net."""
    mx, my, mz = crossing_point(segs2c[l, 0], segs2c[l, 1], tris1[t], point)
    net = tri_net1[t]
    best = INF
    cx = 0.0
    cy = 0.0
    cz = 0.0
    for c in range(corners1.shape[0]):
        if corner_net1[c] != net:
            continue
        d2 = (corners1[c, 0] - point[0]) ** 2 + (corners1[c, 1] - point[1]) ** 2 + (corners1[c, 2] - point[2]) ** 2
        if d2 < best:
            best = d2
            cx, cy, cz = corners1[c, 0], corners1[c, 1], corners1[c, 2]
    if best == INF:
        return False
    ex = segs2c[l, 1, 0] - segs2c[l, 0, 0]
    ey = segs2c[l, 1, 1] - segs2c[l, 0, 1]
    ez = segs2c[l, 1, 2] - segs2c[l, 0, 2]
    f = _dot(mx, my, mz, bx, by, bz) / _dot(mx, my, mz, ex, ey, ez)
    vx = bx - f * ex
    vy = by - f * ey
    vz = bz - f * ez
    return _dot(vx, vy, vz, cx - point[0], cy - point[1], cz - point[2]) > 0.0


@nb.njit(cache=True)
def _bounce_direction(key, c, nx, ny, nz, ux, uy, uz, bounce_mode, cone_cos):
    """A uniform direction of the bounce sector Omega_b (see docs/model.md)."""
    if bounce_mode == 0:
        bx, by, bz = unit_vector(uniform(key, c), uniform(key, c + np.uint64(1)))
        if _dot(bx, by, bz, nx, ny, nz) < 0.0:
            bx, by, bz = -bx, -by, -bz
        return bx, by, bz
    # cone about the mirror reflection of the throw direction, within the hemisphere
    un = _dot(ux, uy, uz, nx, ny, nz)
    rx = ux - 2.0 * un * nx
    ry = uy - 2.0 * un * ny
    rz = uz - 2.0 * un * nz
    if abs(rx) < 0.9:
        px, py, pz = 0.0, -rz, ry
    else:
        px, py, pz = rz, 0.0, -rx
    pn = math.sqrt(px * px + py * py + pz * pz)
    px /= pn
    py /= pn
    pz /= pn
    qx = ry * pz - rz * py
    qy = rz * px - rx * pz
    qz = rx * py - ry * px
    for attempt in range(64):
        a = uniform(key, c + np.uint64(2 * attempt))
        b = uniform(key, c + np.uint64(2 * attempt + 1))
        ca = 1.0 - a * (1.0 - cone_cos)
        sa = math.sqrt(max(0.0, 1.0 - ca * ca))
        ph = 2.0 * math.pi * b
        bx = ca * rx + sa * (math.cos(ph) * px + math.sin(ph) * qx)
        by = ca * ry + sa * (math.cos(ph) * py + math.sin(ph) * qy)
        bz = ca * rz + sa * (math.cos(ph) * pz + math.sin(ph) * qz)
        if _dot(bx, by, bz, nx, ny, nz) >= 0.0:
            return bx, by, bz
    return rx, ry, rz


@nb.njit(cache=True, parallel=True)
def tbt_samples(segs1, tris1, tri_net1, corners1, corner_net1, segs2, tris2, rho, r_ex, centre, key, n, mode,
                bases, directions, need_engage, need_bounce, bounce_mode, cone_cos, trap_mode, eps):
    """Throw-bounce-tangle samples: one row per placement.

    For each placement: particle 2 at a random orientation, its placement
    centre (``centre`` in its body frame) on the sphere of radius r_ex about
    particle 1's; rejected (row of zeros) if it overlaps.
    Otherwise K = len(directions) throw directions (the rows of ``directions``
    turned by a random rotation; K = 1 gives one uniform direction) are
    followed to first contact. Columns: accepted, fraction of directions that
    hit (Omega_v / 4 pi), that engage (Omega_e / 4 pi), and that engage and
    are trapped by a bounce drawn in Omega_b (Omega_e Omega_t / Omega_b / 4 pi).
    """
    K = directions.shape[0]
    ndim = 8 + K * (2 if bounce_mode == 0 else 128)
    out = np.zeros((n, COLUMNS))
    nblocks = (n + BLOCK - 1) // BLOCK
    m1 = segs1.shape[0]
    m2 = segs2.shape[0]
    for blk in nb.prange(nblocks):
        R = np.empty((3, 3))
        D = np.empty((3, 3))
        t1 = np.empty((3, 3))
        t2 = np.empty((3, 3))
        rot2 = np.empty(segs2.shape)
        rtri2 = np.empty(tris2.shape)
        segs2c = np.empty(segs2.shape)
        tris2c = np.empty(tris2.shape)
        x = np.empty(3)
        xc = np.empty(3)
        qa = np.empty(3)
        qb = np.empty(3)
        point = np.empty(3)
        nint = max(m2 * tris1.shape[0], m1 * tris2.shape[0]) + 1
        los = np.empty(nint)
        his = np.empty(nint)
        for i in range(blk * BLOCK, min(n, (blk + 1) * BLOCK)):
            c = np.uint64(i) * np.uint64(ndim)
            relative_rotation(mode, uniform(key, c), uniform(key, c + np.uint64(1)),
                              uniform(key, c + np.uint64(2)), bases, R, t1, t2)
            px, py, pz = unit_vector(uniform(key, c + np.uint64(3)), uniform(key, c + np.uint64(4)))
            x[0] = r_ex * px
            x[1] = r_ex * py
            x[2] = r_ex * pz
            for j in range(3):
                x[j] += centre[j] - (R[j, 0] * centre[0] + R[j, 1] * centre[1] + R[j, 2] * centre[2])
            for l in range(m2):
                for e in range(2):
                    for j in range(3):
                        rot2[l, e, j] = R[j, 0] * segs2[l, e, 0] + R[j, 1] * segs2[l, e, 1] + R[j, 2] * segs2[l, e, 2]
            if _overlaps(segs1, rot2, x, rho, qa, qb):
                continue
            out[i, 0] = 1.0
            for t in range(tris2.shape[0]):
                for v in range(3):
                    for j in range(3):
                        rtri2[t, v, j] = R[j, 0] * tris2[t, v, 0] + R[j, 1] * tris2[t, v, 1] + R[j, 2] * tris2[t, v, 2]
            if K == 1:
                d0, d1, d2 = unit_vector(uniform(key, c + np.uint64(5)), uniform(key, c + np.uint64(6)))
            else:
                haar_rotation(uniform(key, c + np.uint64(5)), uniform(key, c + np.uint64(6)),
                              uniform(key, c + np.uint64(7)), D)
            hits = 0
            engaged = 0
            trapped = 0
            for j in range(K):
                if K > 1:
                    d0 = D[0, 0] * directions[j, 0] + D[0, 1] * directions[j, 1] + D[0, 2] * directions[j, 2]
                    d1 = D[1, 0] * directions[j, 0] + D[1, 1] * directions[j, 1] + D[1, 2] * directions[j, 2]
                    d2 = D[2, 0] * directions[j, 0] + D[2, 1] * directions[j, 1] + D[2, 2] * directions[j, 2]
                s, bk, bl = _first_contact(segs1, rot2, x, d0, d1, d2, rho, qa, qb)
                if bk < 0:
                    continue
                hits += 1
                if not need_engage:
                    continue
                xc[0] = x[0] + s * d0
                xc[1] = x[1] + s * d1
                xc[2] = x[2] + s * d2
                _translate(rot2, xc, segs2c)
                _translate(rtri2, xc, tris2c)
                ok, fl, ft = _engaged(segs1, tris1, segs2c, tris2c, d0, d1, d2)
                if not ok:
                    continue
                engaged += 1
                if not need_bounce:
                    continue
                sa, sb, _ = segment_segment_closest(segs1[bk, 0], segs1[bk, 1], segs2c[bl, 0], segs2c[bl, 1])
                nx = ny = nz = 0.0
                for j2 in range(3):
                    c1 = segs1[bk, 0, j2] + sa * (segs1[bk, 1, j2] - segs1[bk, 0, j2])
                    c2 = segs2c[bl, 0, j2] + sb * (segs2c[bl, 1, j2] - segs2c[bl, 0, j2])
                    if j2 == 0:
                        nx = c2 - c1
                    elif j2 == 1:
                        ny = c2 - c1
                    else:
                        nz = c2 - c1
                nn = math.sqrt(nx * nx + ny * ny + nz * nz)
                nx /= nn
                ny /= nn
                nz /= nn
                cb = c + np.uint64(8 + j * (2 if bounce_mode == 0 else 128))
                bx, by, bz = _bounce_direction(key, cb, nx, ny, nz, d0, d1, d2, bounce_mode, cone_cos)
                if trap_mode == 0:
                    if _blocked(segs1, tris1, segs2c, tris2c, bx, by, bz, rho, eps, qa, qb, los, his):
                        trapped += 1
                elif _toward_corner(segs2c, fl, tris1, ft, tri_net1, corners1, corner_net1, bx, by, bz, point):
                    trapped += 1
            out[i, 1] = hits / K
            out[i, 2] = engaged / K
            out[i, 3] = trapped / K
    return out


@nb.njit(cache=True)
def throw_distances(segs1, rot2, x, dirs, rho):
    """Distance to first contact along each direction (inf on a miss), (K,) float."""
    out = np.empty(dirs.shape[0])
    qa = np.empty(3)
    qb = np.empty(3)
    for j in range(dirs.shape[0]):
        s, k, _ = _first_contact(segs1, rot2, x, dirs[j, 0], dirs[j, 1], dirs[j, 2], rho, qa, qb)
        out[j] = s if k >= 0 else INF
    return out


@nb.njit(cache=True)
def chains_overlap(segs1, segs2, rho):
    """Whether two posed capsule chains overlap."""
    return _overlaps(segs1, segs2, np.zeros(3), rho, np.empty(3), np.empty(3))


@nb.njit(cache=True)
def engaged_at(segs1, tris1, segs2c, tris2c):
    """Reciprocal engagement of a posed pair (particle 2 already in place)."""
    ok, _, _ = _engaged(segs1, tris1, segs2c, tris2c, 0.0, 0.0, 1.0)
    return ok


@nb.njit(cache=True)
def traps_at(segs1, tris1, tri_net1, corners1, corner_net1, segs2c, tris2c, bounce_dirs, rho, trap_mode, eps):
    """Trap test of each bounce direction from an engaged contact, (B,) bool."""
    out = np.zeros(bounce_dirs.shape[0], dtype=np.bool_)
    qa = np.empty(3)
    qb = np.empty(3)
    point = np.empty(3)
    nint = max(segs2c.shape[0] * tris1.shape[0], segs1.shape[0] * tris2c.shape[0]) + 1
    los = np.empty(nint)
    his = np.empty(nint)
    ok, fl, ft = _engaged(segs1, tris1, segs2c, tris2c, 0.0, 0.0, 1.0)
    if not ok:
        return out
    for j in range(bounce_dirs.shape[0]):
        bx, by, bz = bounce_dirs[j, 0], bounce_dirs[j, 1], bounce_dirs[j, 2]
        if trap_mode == 0:
            out[j] = _blocked(segs1, tris1, segs2c, tris2c, bx, by, bz, rho, eps, qa, qb, los, his)
        else:
            out[j] = _toward_corner(segs2c, fl, tris1, ft, tri_net1, corners1, corner_net1, bx, by, bz, point)
    return out
