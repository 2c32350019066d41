"""Quadrature of the volume of a union of capsules of equal radius."""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from meshstaple._kernels.geometry import point_segment_dist2
from meshstaple._kernels.jit import entry, kernel


@kernel
def _equidistant(x0, y0, z0, ux, uy, uz, a, b):
    """Least rho >= 0 at which x0 + rho u is as near segment [a, b] as rho; inf if none.

    Each piece of the segment's distance gives a closed form: against an
    end point w = x0 - a, |w + rho u|^2 = rho^2 is linear in rho; against
    the interior it is the quadratic C + B rho + A rho^2 = 0 with A <= 0 <= C
    (one root of each sign). A root counts where its piece is the nearest
    (the projection's parameter in its range).
    """
    ex = b[0] - a[0]
    ey = b[1] - a[1]
    ez = b[2] - a[2]
    ee = ex * ex + ey * ey + ez * ez
    wx = x0 - a[0]
    wy = y0 - a[1]
    wz = z0 - a[2]
    we = wx * ex + wy * ey + wz * ez
    ue = ux * ex + uy * ey + uz * ez
    best = np.inf
    for end in range(2):
        cx = wx if end == 0 else x0 - b[0]
        cy = wy if end == 0 else y0 - b[1]
        cz = wz if end == 0 else z0 - b[2]
        cu = cx * ux + cy * uy + cz * uz
        if cu < 0.0:
            rho = -(cx * cx + cy * cy + cz * cz) / (2.0 * cu)
            t = (we + rho * ue) / ee if ee > 0.0 else 0.0
            if (end == 0 and t <= 0.0) or (end == 1 and t >= 1.0) or ee == 0.0:
                best = min(best, rho)
    if ee > 0.0:
        big_a = -ue * ue / ee
        big_b = 2.0 * (wx * ux + wy * uy + wz * uz - we * ue / ee)
        big_c = max(wx * wx + wy * wy + wz * wz - we * we / ee, 0.0)
        if big_a == 0.0:
            rho = -big_c / big_b if big_b < 0.0 else np.inf
        else:
            root = math.sqrt(big_b * big_b - 4.0 * big_a * big_c)
            rho = (-0.5 * (big_b + root)) / big_a if big_b >= 0.0 else big_c / (0.5 * (root - big_b))
        t = (we + rho * ue) / ee
        if 0.0 <= t <= 1.0:
            best = min(best, rho)
    return best


@kernel
def _owned_radius(segs, skip, x0, y0, z0, ux, uy, uz, r):
    """Largest rho <= r such that x0 + rho u is no closer to any competing segment.

    Along the ray, dist(x, seg_j) - rho is non-increasing (distance is
    1-Lipschitz), so the owned part of the ray is an interval [0, rho*].
    Its end against each segment is :func:`_equidistant`'s closed form,
    kept where the sign change is confirmed within 1e-12 of it; otherwise
    (rounding at a piece's edge) it is found by bisection.
    ``skip`` (m,) bool marks the segments that do not compete.
    """
    best = r
    for j in range(segs.shape[0]):
        if skip[j]:
            continue
        a = segs[j, 0]
        b = segs[j, 1]
        hx = x0 + best * ux
        hy = y0 + best * uy
        hz = z0 + best * uz
        if math.sqrt(point_segment_dist2(hx, hy, hz, a[0], a[1], a[2], b[0], b[1], b[2])) > best:
            continue
        if point_segment_dist2(x0, y0, z0, a[0], a[1], a[2], b[0], b[1], b[2]) <= 0.0:
            return 0.0
        rho = min(_equidistant(x0, y0, z0, ux, uy, uz, a, b), best)
        below = rho * (1.0 - 1e-12) - 1e-15 * r
        above = min(rho * (1.0 + 1e-12) + 1e-15 * r, best)
        if (below <= 0.0 or math.sqrt(point_segment_dist2(x0 + below * ux, y0 + below * uy, z0 + below * uz,
                                                          a[0], a[1], a[2], b[0], b[1], b[2])) > below) and \
                math.sqrt(point_segment_dist2(x0 + above * ux, y0 + above * uy, z0 + above * uz,
                                              a[0], a[1], a[2], b[0], b[1], b[2])) <= above:
            best = rho
            continue
        lo = 0.0
        hi = best
        for _ in range(56):
            mid = 0.5 * (lo + hi)
            gx = x0 + mid * ux
            gy = y0 + mid * uy
            gz = z0 + mid * uz
            if math.sqrt(point_segment_dist2(gx, gy, gz, a[0], a[1], a[2], b[0], b[1], b[2])) > mid:
                lo = mid
            else:
                hi = mid
        best = 0.5 * (lo + hi)
    return best


@kernel
def _perpendicular(ex, ey, ez):
    if abs(ex) < 0.9:
        fx, fy, fz = 1.0 - ex * ex, -ey * ex, -ez * ex
    else:
        fx, fy, fz = -ex * ey, 1.0 - ey * ey, -ez * ey
    n = math.sqrt(fx * fx + fy * fy + fz * fz)
    return fx / n, fy / n, fz / n


@entry(parallel=True)
def union_volume_quadrature(segs, r, n, tasks, node_pos, node_axis, node_ref, node_phi0, node_dphi,
                            node_check, inc_ptr, inc_seg, inc_dir):
    """Volume of the union of capsules of radius r, by nearest-feature ownership.

    Space is split among *features*: the open cylinder of each segment (points
    whose nearest backbone point is interior to it) and the ball of each node
    (points whose nearest backbone point is the node, i.e. directions u with
    u . d <= 0 for every incident edge direction d). Each feature integrates
    along rays from its axis or node up to the owned radius rho*:

        V = sum_seg int_0^L int_0^2pi min(r, rho*)^2 / 2 dpsi dt
          + sum_node int_region min(r, rho*)^3 / 3 dOmega,

    by the midpoint rule. A node's direction region is given in spherical
    coordinates about ``node_axis`` as the azimuth range
    [phi0, phi0 + dphi] from ``node_ref``; that range is exact for free ends
    and two-edge joints (the region's edges are then meridians). Where
    ``node_check`` is set (nodes of three or more edges), the region is
    tested pointwise instead. Segments must not overlap collinearly.

    Only the cylinder stretches listed in ``tasks`` (rows: segment, t0, t1)
    are integrated; elsewhere no other segment comes near and the caller
    adds pi r^2 per unit length exactly.
    """
    q = node_pos.shape[0]
    ntask = tasks.shape[0]
    cyl = np.zeros(ntask)
    balls = np.zeros(q)
    npsi = 4 * n
    dpsi = 2.0 * math.pi / npsi
    for task in nb.prange(ntask):
        i = int(tasks[task, 0])
        a = segs[i, 0]
        b = segs[i, 1]
        ex = b[0] - a[0]
        ey = b[1] - a[1]
        ez = b[2] - a[2]
        length = math.sqrt(ex * ex + ey * ey + ez * ez)
        ex /= length
        ey /= length
        ez /= length
        fx, fy, fz = _perpendicular(ex, ey, ez)
        gx = ey * fz - ez * fy
        gy = ez * fx - ex * fz
        gz = ex * fy - ey * fx
        skip = np.zeros(segs.shape[0], dtype=np.bool_)
        skip[i] = True
        t0 = tasks[task, 1]
        span = tasks[task, 2] - t0
        nt = min(max(n, int(math.ceil(n * span / r))), 256 * n)
        dt = span / nt
        acc = 0.0
        for it in range(nt):
            t = t0 + (it + 0.5) * dt
            x0 = a[0] + t * ex
            y0 = a[1] + t * ey
            z0 = a[2] + t * ez
            for ip in range(npsi):
                psi = (ip + 0.5) * dpsi
                c = math.cos(psi)
                s = math.sin(psi)
                rho = _owned_radius(segs, skip, x0, y0, z0, c * fx + s * gx, c * fy + s * gy, c * fz + s * gz, r)
                acc += 0.5 * rho * rho
        cyl[task] = acc * dpsi * dt
    for k in nb.prange(q):
        if node_dphi[k] <= 0.0:
            continue
        p = node_pos[k]
        nx, ny, nz = node_axis[k, 0], node_axis[k, 1], node_axis[k, 2]
        fx, fy, fz = node_ref[k, 0], node_ref[k, 1], node_ref[k, 2]
        gx = ny * fz - nz * fy
        gy = nz * fx - nx * fz
        gz = nx * fy - ny * fx
        lo = inc_ptr[k]
        hi = inc_ptr[k + 1]
        skip = np.zeros(segs.shape[0], dtype=np.bool_)
        for e in range(lo, hi):
            skip[inc_seg[e]] = True
        nphi = max(4, int(math.ceil(npsi * node_dphi[k] / (2.0 * math.pi))))
        dphi = node_dphi[k] / nphi
        nmu = 2 * n
        dmu = 2.0 / nmu
        acc = 0.0
        for im in range(nmu):
            mu = -1.0 + (im + 0.5) * dmu
            sm = math.sqrt(1.0 - mu * mu)
            for ip in range(nphi):
                phi = node_phi0[k] + (ip + 0.5) * dphi
                c = math.cos(phi) * sm
                s = math.sin(phi) * sm
                ux = mu * nx + c * fx + s * gx
                uy = mu * ny + c * fy + s * gy
                uz = mu * nz + c * fz + s * gz
                if node_check[k]:
                    inside = True
                    for e in range(lo, hi):
                        if ux * inc_dir[e, 0] + uy * inc_dir[e, 1] + uz * inc_dir[e, 2] > 0.0:
                            inside = False
                    if not inside:
                        continue
                rho = _owned_radius(segs, skip, p[0], p[1], p[2], ux, uy, uz, r)
                acc += rho * rho * rho / 3.0
        balls[k] = acc * dmu * dphi
    return cyl.sum() + balls.sum()
