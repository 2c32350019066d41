"""Quadrature of the volume of a union of capsules (equal radius)."""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from meshstaple.engine._kernels.geometry import point_segment_dist2


@nb.njit(cache=True)
def _owned_radius(segs, i, x0, y0, z0, ux, uy, uz, r, tie):
    """Largest rho <= r such that x0 + rho u is no closer to any other segment.

    Along the ray, dist(x, seg_j) - rho is non-increasing (distance is
    1-Lipschitz), so the owned part is an interval [0, rho*] found by
    bisection. Exact ties (a folded leg lying on the crown, two caps sharing a
    joint) go to the lower segment index, with tolerance ``tie``.
    """
    best = r
    m = segs.shape[0]
    for j in range(m):
        if j == i:
            continue
        bias = tie if j > i else -tie
        a = segs[j, 0]
        b = segs[j, 1]
        hx = x0 + best * ux
        hy = y0 + best * uy
        hz = z0 + best * uz
        g = math.sqrt(point_segment_dist2(hx, hy, hz, a[0], a[1], a[2], b[0], b[1], b[2])) - best + bias
        if g > 0.0:
            continue
        g0 = math.sqrt(point_segment_dist2(x0, y0, z0, a[0], a[1], a[2], b[0], b[1], b[2])) + bias
        if g0 <= 0.0:
            return 0.0
        lo = 0.0
        hi = best
        for _ in range(60):
            mid = 0.5 * (lo + hi)
            gx = x0 + mid * ux
            gy = y0 + mid * uy
            gz = z0 + mid * uz
            gm = math.sqrt(point_segment_dist2(gx, gy, gz, a[0], a[1], a[2], b[0], b[1], b[2])) - mid + bias
            if gm > 0.0:
                lo = mid
            else:
                hi = mid
        best = 0.5 * (lo + hi)
    return best


@nb.njit(cache=True, parallel=True)
def union_volume_quadrature(segs, r, n):
    """Volume of the union of capsules of radius r about ``segs`` (m, 2, 3).

    Space is split among the segments by nearest-segment ownership. Segment i
    owns rays leaving its axis perpendicularly (cylinder part) and rays leaving
    its end points into the outward hemispheres (cap parts) up to the owned
    radius rho*; the volume is the sum over segments of
    int int min(r, rho*)^2 / 2 dpsi dt  +  int min(r, rho*)^3 / 3 dOmega,
    by the midpoint rule with n cells per unit of each angle/length parameter.
    """
    m = segs.shape[0]
    tie = 1e-10 * r
    total = np.zeros(m)
    for i in nb.prange(m):
        a = segs[i, 0]
        b = segs[i, 1]
        ex = b[0] - a[0]
        ey = b[1] - a[1]
        ez = b[2] - a[2]
        length = math.sqrt(ex * ex + ey * ey + ez * ez)
        if length > 0.0:
            ex /= length
            ey /= length
            ez /= length
        else:
            ex = 1.0
            ey = 0.0
            ez = 0.0
        # f, g: orthonormal basis perpendicular to e
        if abs(ex) < 0.9:
            fx, fy, fz = 0.0 - ex * ex, 0.0 - ey * ex, 0.0 - ez * ex
            fx += 1.0
        else:
            fx, fy, fz = 0.0 - ex * ey, 1.0 - ey * ey, 0.0 - ez * ey
        fn = math.sqrt(fx * fx + fy * fy + fz * fz)
        fx /= fn
        fy /= fn
        fz /= fn
        gx = ey * fz - ez * fy
        gy = ez * fx - ex * fz
        gz = ex * fy - ey * fx
        acc = 0.0
        npsi = 4 * n
        dpsi = 2.0 * math.pi / npsi
        if length > 0.0:
            nt = max(n, int(math.ceil(n * length / r / 4.0)))
            nt = min(nt, 64 * n)
            dt = length / nt
            for it in range(nt):
                t = (it + 0.5) * dt
                x0 = a[0] + t * ex
                y0 = a[1] + t * ey
                z0 = a[2] + t * ez
                for ip in range(npsi):
                    psi = (ip + 0.5) * dpsi
                    c = math.cos(psi)
                    s = math.sin(psi)
                    ux = c * fx + s * gx
                    uy = c * fy + s * gy
                    uz = c * fz + s * gz
                    rho = _owned_radius(segs, i, x0, y0, z0, ux, uy, uz, r, tie)
                    acc += 0.5 * rho * rho * dpsi * dt
        nmu = n
        dmu = 1.0 / nmu
        for end in range(2):
            sign = -1.0 if end == 0 else 1.0
            p = a if end == 0 else b
            for im in range(nmu):
                mu = (im + 0.5) * dmu
                sm = math.sqrt(1.0 - mu * mu)
                for ip in range(npsi):
                    psi = (ip + 0.5) * dpsi
                    c = math.cos(psi) * sm
                    s = math.sin(psi) * sm
                    ux = sign * mu * ex + c * fx + s * gx
                    uy = sign * mu * ey + c * fy + s * gy
                    uz = sign * mu * ez + c * fz + s * gz
                    rho = _owned_radius(segs, i, p[0], p[1], p[2], ux, uy, uz, r, tie)
                    acc += rho * rho * rho / 3.0 * dmu * dpsi
        total[i] = acc
    return total.sum()
