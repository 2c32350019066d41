"""Excluded-volume kernels for round backbones (Eq. 1 and its union estimator).

Particle 1 is fixed in its body frame; particle 2 is rotated by R and its
reference point placed at x. Two capsule chains of radii r1, r2 overlap iff
some segment pair is closer than rho = r1 + r2, i.e. iff

    x in U(R) = union_kl A_kl,   A_kl = s_k (+) (-R s_l) (+) Ball(rho),

a union of thickened parallelograms. V_ex = E_R |U(R)|.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from meshstaple._kernels.geometry import segment_segment_dist2
from meshstaple._kernels.jit import entry, kernel
from meshstaple._kernels.overlap import near_chain, pairs_overlap, segment_spheres
from meshstaple._kernels.sampling import relative_rotation, uniform, unit_vector

PLAIN_DIMS = 6
UNION_DIMS = 9  # uniforms per union sample: rotation 3, piece 1, in-piece 4, and one unused (kept: streams unchanged)


@nb.njit(inline="always")
def _rotate_segments(segs, R, out):
    for l in range(segs.shape[0]):
        for e in range(2):
            for i in range(3):
                out[l, e, i] = R[i, 0] * segs[l, e, 0] + R[i, 1] * segs[l, e, 1] + R[i, 2] * segs[l, e, 2]


BLOCK = 512


@entry(parallel=True)
def plain_hits(segs1, segs2, rho, radius, key, n, mode, bases):
    """Eq. (1): overlap indicator of n placements uniform in a ball of ``radius``.

    Placements whose reference point is farther from chain 1 than chain 2's
    reach are decided before their rotation is built
    (:func:`~meshstaple._kernels.overlap.near_chain`). Returns (n,)
    uint8 hits, so that the caller sums them in a fixed order.
    """
    hits = np.zeros(n, dtype=np.uint8)
    sph1 = segment_spheres(segs1)
    sph2 = segment_spheres(segs2)
    nblocks = (n + BLOCK - 1) // BLOCK
    for blk in nb.prange(nblocks):
        R = np.empty((3, 3))
        tmp = np.empty((3, 3))
        for i in range(blk * BLOCK, min(n, (blk + 1) * BLOCK)):
            c = np.uint64(i) * np.uint64(PLAIN_DIMS)
            ux, uy, uz = unit_vector(uniform(key, c + np.uint64(3)), uniform(key, c + np.uint64(4)))
            r = radius * uniform(key, c + np.uint64(5)) ** (1.0 / 3.0)
            tx, ty, tz = r * ux, r * uy, r * uz
            if not near_chain(segs1, sph2, tx, ty, tz, rho):
                continue
            relative_rotation(mode, uniform(key, c), uniform(key, c + np.uint64(1)),
                              uniform(key, c + np.uint64(2)), bases, R, tmp)
            rot = (R[0, 0], R[0, 1], R[0, 2], R[1, 0], R[1, 1], R[1, 2], R[2, 0], R[2, 1], R[2, 2])
            if pairs_overlap(segs1, sph1, segs2, sph2, rot, tx, ty, tz, rho):
                hits[i] = 1
    return hits


@nb.njit(inline="always")
def _cross(a, b, out):
    out[0] = a[1] * b[2] - a[2] * b[1]
    out[1] = a[2] * b[0] - a[0] * b[2]
    out[2] = a[0] * b[1] - a[1] * b[0]


@nb.njit(inline="always")
def _norm(a):
    return math.sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2])


@nb.njit(inline="always")
def _cross3(ax, ay, az, bx, by, bz):
    return ay * bz - az * by, az * bx - ax * bz, ax * by - ay * bx


@nb.njit(inline="always")
def piece_volume(la, lb, area, rho):
    """Steiner volume of a parallelogram of sides la, lb and area thickened by rho."""
    return 4.0 / 3.0 * math.pi * rho**3 + math.pi * rho * rho * (la + lb) + 2.0 * rho * area


@nb.njit(inline="always")
def _perp(ax, ay, az):
    """A unit vector perpendicular to a (any, if a is zero)."""
    if abs(ax) < 0.9 * (math.sqrt(ax * ax + ay * ay + az * az) + 1e-300):
        ox, oy, oz = 0.0, -az, ay
    else:
        ox, oy, oz = az, 0.0, -ax
    n = math.sqrt(ox * ox + oy * oy + oz * oz)
    if n == 0.0:
        return 1.0, 0.0, 0.0
    return ox / n, oy / n, oz / n


@kernel
def _capsule_point(px, py, pz, dx, dy, dz, length, rho, u1, u2, u3, u4):
    """Uniform point in the capsule of axis p + t d (unit d), t in [0, length].

    The ball part is a uniform point of a ball whose half pointing along d is
    moved to the far end.
    """
    vcyl = math.pi * rho * rho * length
    vball = 4.0 / 3.0 * math.pi * rho**3
    if u1 * (vcyl + vball) < vcyl:
        e1x, e1y, e1z = _perp(dx, dy, dz)
        e2x, e2y, e2z = _cross3(dx, dy, dz, e1x, e1y, e1z)
        t = length * u1 * (vcyl + vball) / vcyl
        rr = rho * math.sqrt(u2)
        ph = 2.0 * math.pi * u3
        c = math.cos(ph)
        s = math.sin(ph)
        return (px + t * dx + rr * (c * e1x + s * e2x), py + t * dy + rr * (c * e1y + s * e2y),
                pz + t * dz + rr * (c * e1z + s * e2z))
    ux, uy, uz = unit_vector(u2, u3)
    rr = rho * u4 ** (1.0 / 3.0)
    end = length if ux * dx + uy * dy + uz * dz >= 0.0 else 0.0
    return px + end * dx + rr * ux, py + end * dy + rr * uy, pz + end * dz + rr * uz


@kernel
def piece_point(v0, a, b, rho, u1, u2, u3, u4):
    """Uniform point (x, y, z) in (parallelogram v0 + [0,1] a + [0,1] b) (+) Ball(rho).

    Steiner decomposition: the slab over the parallelogram, an outer
    half-cylinder on each edge, and a ball wedge at each vertex spanning its
    exterior angle. ``u1`` picks the part in proportion to its volume and,
    rescaled, gives the point's first coordinate in the slab or along the
    edges; ``u2, u3`` (and ``u4`` in a vertex wedge or the ball of a
    degenerate piece) give the others. A parallelogram with parallel or
    zero-length sides is the capsule over its longest diagonal.
    """
    ax, ay, az = a[0], a[1], a[2]
    bx, by, bz = b[0], b[1], b[2]
    nx, ny, nz = _cross3(ax, ay, az, bx, by, bz)
    area = math.sqrt(nx * nx + ny * ny + nz * nz)
    la = math.sqrt(ax * ax + ay * ay + az * az)
    lb = math.sqrt(bx * bx + by * by + bz * bz)
    if area <= 1e-12 * (la * lb + 1e-300):
        # parallel or zero-length sides: the parallelogram is a segment between its farthest corners
        best = -1.0
        c1b = 0
        c2b = 0
        for s1 in range(4):
            for s2 in range(s1 + 1, 4):
                d2 = 0.0
                for i in range(3):
                    c1 = v0[i] + (s1 & 1) * a[i] + (s1 >> 1) * b[i]
                    c2 = v0[i] + (s2 & 1) * a[i] + (s2 >> 1) * b[i]
                    d2 += (c2 - c1) ** 2
                if d2 > best:
                    best = d2
                    c1b = s1
                    c2b = s2
        pax = v0[0] + (c1b & 1) * a[0] + (c1b >> 1) * b[0]
        pay = v0[1] + (c1b & 1) * a[1] + (c1b >> 1) * b[1]
        paz = v0[2] + (c1b & 1) * a[2] + (c1b >> 1) * b[2]
        length = math.sqrt(best)
        if length > 0.0:
            dx = (v0[0] + (c2b & 1) * a[0] + (c2b >> 1) * b[0] - pax) / length
            dy = (v0[1] + (c2b & 1) * a[1] + (c2b >> 1) * b[1] - pay) / length
            dz = (v0[2] + (c2b & 1) * a[2] + (c2b >> 1) * b[2] - paz) / length
        else:
            dx, dy, dz = 1.0, 0.0, 0.0
        return _capsule_point(pax, pay, paz, dx, dy, dz, length, rho, u1, u2, u3, u4)
    nx /= area
    ny /= area
    nz /= area
    vslab = 2.0 * rho * area
    vedge = math.pi * rho * rho * (la + lb)
    vvert = 4.0 / 3.0 * math.pi * rho**3
    total = vslab + vedge + vvert
    pick = u1 * total
    if pick < vslab:
        s = pick / vslab
        w = (2.0 * u3 - 1.0) * rho
        return (v0[0] + s * ax + u2 * bx + w * nx, v0[1] + s * ay + u2 * by + w * ny,
                v0[2] + s * az + u2 * bz + w * nz)
    if pick < vslab + vedge:
        # four half-cylinders, of volume pi rho^2 / 2 per unit length; edge k runs from
        # vertex k to k+1 (vertices v0, v0+a, v0+a+b, v0+b: counter-clockwise about n)
        target = (pick - vslab) / vedge * (la + lb)
        lens = (la, lb, la, lb)
        acc = 0.0
        k = 3
        for kk in range(4):
            if target < acc + 0.5 * lens[kk]:
                k = kk
                break
            acc += 0.5 * lens[kk]
        t = min(max((target - acc) / (0.5 * lens[k]), 0.0), 1.0)
        rr = rho * math.sqrt(u2)
        ph = math.pi * (u3 - 0.5)
        px, py, pz, ex, ey, ez = _edge(v0, ax, ay, az, bx, by, bz, k)
        ox, oy, oz = _outward(ex, ey, ez, nx, ny, nz)
        c = math.cos(ph)
        sn = math.sin(ph)
        return (px + t * ex + rr * (c * ox + sn * nx), py + t * ey + rr * (c * oy + sn * ny),
                pz + t * ez + rr * (c * oz + sn * nz))
    # vertex wedges: vertex k lies between edge k-1 (outward normal w0) and edge k
    cosg = (a[0] * b[0] + a[1] * b[1] + a[2] * b[2]) / (la * lb)
    gamma = math.acos(min(1.0, max(-1.0, cosg)))
    ext = (math.pi - gamma, gamma, math.pi - gamma, gamma)
    target = u2 * 2.0 * math.pi
    acc = 0.0
    k = 3
    for kk in range(4):
        if target < acc + ext[kk]:
            k = kk
            break
        acc += ext[kk]
    phi = min(max(target - acc, 0.0), ext[k])
    px, py, pz, ex, ey, ez = _edge(v0, ax, ay, az, bx, by, bz, k)
    _, _, _, fx, fy, fz = _edge(v0, ax, ay, az, bx, by, bz, (k + 3) % 4)
    w0x, w0y, w0z = _outward(fx, fy, fz, nx, ny, nz)
    w1x, w1y, w1z = _cross3(nx, ny, nz, w0x, w0y, w0z)
    mu = 2.0 * u3 - 1.0
    sm = math.sqrt(max(0.0, 1.0 - mu * mu))
    rr = rho * u4 ** (1.0 / 3.0)
    c = math.cos(phi)
    sn = math.sin(phi)
    return (px + rr * (mu * nx + sm * (c * w0x + sn * w1x)), py + rr * (mu * ny + sm * (c * w0y + sn * w1y)),
            pz + rr * (mu * nz + sm * (c * w0z + sn * w1z)))


@nb.njit(inline="always")
def _edge(v0, ax, ay, az, bx, by, bz, k):
    """Start vertex and vector of edge k of the parallelogram v0, v0+a, v0+a+b, v0+b."""
    if k == 0:
        return v0[0], v0[1], v0[2], ax, ay, az
    if k == 1:
        return v0[0] + ax, v0[1] + ay, v0[2] + az, bx, by, bz
    if k == 2:
        return v0[0] + ax + bx, v0[1] + ay + by, v0[2] + az + bz, -ax, -ay, -az
    return v0[0] + bx, v0[1] + by, v0[2] + bz, -bx, -by, -bz


@nb.njit(inline="always")
def _outward(ex, ey, ez, nx, ny, nz):
    """Unit in-plane outward normal e x n of an edge of a counter-clockwise polygon."""
    ox, oy, oz = _cross3(ex, ey, ez, nx, ny, nz)
    ln = math.sqrt(ox * ox + oy * oy + oz * oz)
    return ox / ln, oy / ln, oz / ln


@entry(parallel=True)
def union_samples(segs1, segs2, rho, key, n, mode, bases, mean_total):
    """Union (Karp-Luby-Madras) estimator of |U(R)|, one value per sample.

    For a rotation R, pick a piece A_kl with probability |A_kl| / W(R),
    W = sum |A_kl|, draw x uniformly in it and return W / c(x), where c(x)
    is the number of pieces holding x: an unbiased estimate of |U(R)|.
    When ``mean_total`` > 0 (isotropic orientations, E[W] known in closed
    form), return the control-variate form E[W] - W (1 - 1/c), which has
    the same mean and far smaller variance.
    """
    m1 = segs1.shape[0]
    m2 = segs2.shape[0]
    out = np.empty(n)
    rho2 = rho * rho
    for i in nb.prange(n):
        c = np.uint64(i) * np.uint64(UNION_DIMS)
        R = np.empty((3, 3))
        tmp = np.empty((3, 3))
        relative_rotation(mode, uniform(key, c), uniform(key, c + np.uint64(1)), uniform(key, c + np.uint64(2)),
                          bases, R, tmp)
        rot2 = np.empty(segs2.shape)
        _rotate_segments(segs2, R, rot2)
        vols = np.empty(m1 * m2)
        cross = np.empty(3)
        a = np.empty(3)
        b = np.empty(3)
        total = 0.0
        for k in range(m1):
            for l in range(m2):
                for j in range(3):
                    a[j] = segs1[k, 1, j] - segs1[k, 0, j]
                    b[j] = rot2[l, 0, j] - rot2[l, 1, j]
                _cross(a, b, cross)
                v = piece_volume(_norm(a), _norm(b), _norm(cross), rho)
                vols[k * m2 + l] = v
                total += v
        target = uniform(key, c + np.uint64(3)) * total
        pick = m1 * m2 - 1
        acc = 0.0
        for p in range(m1 * m2):
            acc += vols[p]
            if target < acc:
                pick = p
                break
        k = pick // m2
        l = pick % m2
        v0 = np.empty(3)
        for j in range(3):
            a[j] = segs1[k, 1, j] - segs1[k, 0, j]
            b[j] = rot2[l, 0, j] - rot2[l, 1, j]
            v0[j] = segs1[k, 0, j] - rot2[l, 0, j]
        x = np.empty(3)
        x[0], x[1], x[2] = piece_point(v0, a, b, rho, uniform(key, c + np.uint64(4)), uniform(key, c + np.uint64(5)),
                                       uniform(key, c + np.uint64(6)), uniform(key, c + np.uint64(7)))
        count = 1
        qa = np.empty(3)
        qb = np.empty(3)
        for kk in range(m1):
            for ll in range(m2):
                if kk == k and ll == l:
                    continue
                for j in range(3):
                    qa[j] = rot2[ll, 0, j] + x[j]
                    qb[j] = rot2[ll, 1, j] + x[j]
                if segment_segment_dist2(segs1[kk, 0], segs1[kk, 1], qa, qb) <= rho2:
                    count += 1
        if mean_total > 0.0:
            out[i] = mean_total - total * (1.0 - 1.0 / count)
        else:
            out[i] = total / count
    return out
