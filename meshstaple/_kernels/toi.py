r"""Exact time of impact of translating capsule chains.

Particle 1 is fixed; particle 2 (posed by R, t) translates by :math:`s u`,
:math:`s \ge 0`, along a unit direction u. For one segment pair A, B the
centreline distance is

.. math:: D(s) = \min_{a \in A, b \in B} |a - b - s u| = \operatorname{dist}(s u, P),
          \qquad P = A \ominus B = \{a - b\},

the distance from the ray :math:`s u` to the parallelogram P, which is
convex in s. The pair first touches at the smallest s with
:math:`D(s) \le \rho = r_1 + r_2`: where the ray enters :math:`P \oplus
B_\rho`. That set is the union of

* four balls of radius rho about the vertices of P (end point - end point),
* four cylinders about its edges (end point - segment interior),
* the prism :math:`P \times [-\rho, \rho]\,\hat n` over its interior
  (interior - interior), :math:`\hat n \propto (a_1 - a_0) \times (b_1 - b_0)`,

and the entry into a union of convex sets is the least entry into any of
them: each is a closed-form quadratic (balls, cylinders) or a slab clip
(prism), so the result is exact up to rounding, with no stepping that could
jump over a grazing contact. The interval itself (entry and exit) is
:func:`~meshstaple._kernels.intervals.pair_interval`, shared with the trap
tests of the throw-bounce-tangle model. The time of impact of the chains is
the least over pairs.

When A and B are nearly parallel (:math:`\sin\theta \le \tau`) the prism's
normal is ill-conditioned; it is then left out: what the cylinders do not
cover of it is thinner than :math:`L^2\tau^2/(8\rho)`. With
:math:`\tau^3 = 8\rho\epsilon/L` (L the two lengths' sum, epsilon machine
precision) both that and the normal's rounding are about
:math:`L\epsilon/\tau \approx 10^{-10} L` for the standard staple.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from meshstaple._kernels.geometry import ray_sphere, segment_segment_closest_xyz
from meshstaple._kernels.intervals import pair_interval, prism_threshold
from meshstaple._kernels.jit import entry, kernel
from meshstaple._kernels.overlap import chain_min_dist2, matrix9, pose_segment, segment_spheres

@nb.njit(inline="always")
def _entry(lo, hi):
    """First s >= 0 of the interval [lo, hi], inf if it has none."""
    if hi < 0.0 or lo > hi:
        return np.inf
    return max(lo, 0.0)


@entry
def pair_thresholds(segs1, segs2, rho):
    """(m1, m2) squared prism thresholds tau^2 = (8 rho eps / L)^(2/3) per segment pair."""
    sph1 = segment_spheres(segs1)
    sph2 = segment_spheres(segs2)
    out = np.empty((segs1.shape[0], segs2.shape[0]))
    for i in range(segs1.shape[0]):
        for j in range(segs2.shape[0]):
            out[i, j] = prism_threshold(rho, 2.0 * (sph1[i, 3] + sph2[j, 3]))
    return out


@kernel
def impact_setup(segs1, segs2, rho):
    """(sph1, sph2, tau2): the per-design arrays :func:`chain_impact` takes."""
    return segment_spheres(segs1), segment_spheres(segs2), pair_thresholds(segs1, segs2, rho)


@nb.njit(inline="always")
def pair_ball(a0x, a0y, a0z, a1x, a1y, a1z, b0x, b0y, b0z, b1x, b1y, b1z, ux, uy, uz, half_a, half_b, rho):
    r"""Interval of s where s u lies in the ball that holds :math:`P \oplus B_\rho`; ``(inf, -inf)`` if empty.

    :math:`P = A \ominus B`. The ball is about the difference of the
    midpoints of A and B, of radius ``half_a + half_b + rho``: the early-out
    of a least entry over segment pairs, since a line that misses it, or
    enters it no earlier than the best entry so far, cannot change that.
    """
    return ray_sphere(ux, uy, uz, 0.5 * (a0x + a1x - b0x - b1x), 0.5 * (a0y + a1y - b0y - b1y),
                      0.5 * (a0z + a1z - b0z - b1z), half_a + half_b + rho)


@kernel
def pair_impact(a0x, a0y, a0z, a1x, a1y, a1z, b0x, b0y, b0z, b1x, b1y, b1z,
                ux, uy, uz, rho, half_a, half_b, tau2, best):
    """First s >= 0 with dist(A, B + s u) <= rho; inf if none before ``best``.

    A = [a0, a1] fixed, B = [b0, b1] at s = 0, u unit; ``half_a``, ``half_b``
    the half-lengths, ``tau2`` the prism threshold (:func:`pair_thresholds`).
    The entry of :func:`~meshstaple._kernels.intervals.pair_interval`, after
    an early-out on :func:`pair_ball`.
    """
    lo, hi = pair_ball(a0x, a0y, a0z, a1x, a1y, a1z, b0x, b0y, b0z, b1x, b1y, b1z, ux, uy, uz, half_a, half_b, rho)
    if _entry(lo, hi) >= best:
        return np.inf
    lo, hi = pair_interval(a0x, a0y, a0z, a1x, a1y, a1z, b0x, b0y, b0z, b1x, b1y, b1z, ux, uy, uz, rho, tau2)
    s = _entry(lo, hi)
    return s if s < best else np.inf


@kernel
def chain_impact(segs1, sph1, segs2, sph2, tau2, r, tx, ty, tz, ux, uy, uz, rho, reach):
    """Time of impact of posed chain 2 moving along u onto chain 1.

    Returns (s, i, j): the translation to first contact (0 if the chains
    already touch or overlap, inf if they never meet) and the segment pair
    that touches (-1, -1 on a miss). ``sph1``, ``sph2`` are
    :func:`~meshstaple._kernels.overlap.segment_spheres`, ``tau2``
    :func:`pair_thresholds`, ``reach`` the sum of the solids' bounding radii.
    """
    lo, hi = ray_sphere(ux, uy, uz, -tx, -ty, -tz, reach)
    if _entry(lo, hi) == np.inf:
        return np.inf, -1, -1
    if lo <= 0.0:
        d2, i, j = chain_min_dist2(segs1, segs2, r, tx, ty, tz, rho * rho)
        if d2 <= rho * rho:
            return 0.0, i, j
    return apart_impact(segs1, sph1, segs2, sph2, tau2, r, tx, ty, tz, ux, uy, uz, rho)


@kernel
def apart_impact(segs1, sph1, segs2, sph2, tau2, r, tx, ty, tz, ux, uy, uz, rho):
    """:func:`chain_impact` of chains known to be apart at s = 0 (no contact test at the start pose).

    The throw-bounce-tangle kernels call it on placements that passed the
    overlap test, which has just computed that distance.
    """
    best = np.inf
    bi = -1
    bj = -1
    for j in range(segs2.shape[0]):
        q0x, q0y, q0z, q1x, q1y, q1z = pose_segment(r, tx, ty, tz, segs2[j])
        for i in range(segs1.shape[0]):
            a = segs1[i]
            s = pair_impact(a[0, 0], a[0, 1], a[0, 2], a[1, 0], a[1, 1], a[1, 2], q0x, q0y, q0z, q1x, q1y, q1z,
                            ux, uy, uz, rho, sph1[i, 3], sph2[j, 3], tau2[i, j], best)
            if s < best:
                best = s
                bi = i
                bj = j
    return best, bi, bj


@kernel
def impact_contact(segs1, segs2, r, tx, ty, tz, ux, uy, uz, s, i, j, r1):
    """Contact point on particle 1's surface and unit normal (1 -> 2) at translation s.

    From the closest points of segment i of chain 1 and segment j of chain 2
    posed at t + s u. Where the centrelines meet (deep overlap) the normal is
    -u, the way back.
    """
    a = segs1[i]
    q0x, q0y, q0z, q1x, q1y, q1z = pose_segment(r, tx + s * ux, ty + s * uy, tz + s * uz, segs2[j])
    fa, fb, _ = segment_segment_closest_xyz(a[0, 0], a[0, 1], a[0, 2], a[1, 0], a[1, 1], a[1, 2],
                                            q0x, q0y, q0z, q1x, q1y, q1z)
    px = a[0, 0] + fa * (a[1, 0] - a[0, 0])
    py = a[0, 1] + fa * (a[1, 1] - a[0, 1])
    pz = a[0, 2] + fa * (a[1, 2] - a[0, 2])
    nx = q0x + fb * (q1x - q0x) - px
    ny = q0y + fb * (q1y - q0y) - py
    nz = q0z + fb * (q1z - q0z) - pz
    nl = math.sqrt(nx * nx + ny * ny + nz * nz)
    if nl > 0.0:
        nx /= nl
        ny /= nl
        nz /= nl
    else:
        nx = -ux
        ny = -uy
        nz = -uz
    return px + r1 * nx, py + r1 * ny, pz + r1 * nz, nx, ny, nz


@entry(parallel=True)
def capsule_impacts(segs1, segs2, r1, r2, reach, rotations, translations, directions):
    """Time of impact, contact point and normal for k poses and directions.

    Parameters: body segments (m1, 2, 3), (m2, 2, 3); radii r1, r2; ``reach``
    the sum of the solids' bounding radii; rotations (k, 3, 3), translations
    (k, 3), unit directions (k, 3). Returns distance (k,) (inf on a miss),
    point (k, 3) on particle 1's surface and normal (k, 3) from 1 to 2 (NaN
    on a miss).
    """
    k = rotations.shape[0]
    rho = r1 + r2
    sph1, sph2, tau2 = impact_setup(segs1, segs2, rho)
    dist = np.empty(k)
    point = np.full((k, 3), np.nan)
    normal = np.full((k, 3), np.nan)
    for p in nb.prange(k):
        r = matrix9(rotations[p])
        t = translations[p]
        u = directions[p]
        s, i, j = chain_impact(segs1, sph1, segs2, sph2, tau2, r, t[0], t[1], t[2], u[0], u[1], u[2], rho, reach)
        dist[p] = s
        if i >= 0:
            c = impact_contact(segs1, segs2, r, t[0], t[1], t[2], u[0], u[1], u[2], s, i, j, r1)
            for d in range(3):
                point[p, d] = c[d]
                normal[p, d] = c[3 + d]
    return dist, point, normal


@entry(parallel=True)
def capsule_impact_distances(segs1, segs2, rho, reach, rotations, translations, directions):
    """(k,) times of impact only (inf on a miss); arguments as :func:`capsule_impacts`."""
    k = rotations.shape[0]
    sph1, sph2, tau2 = impact_setup(segs1, segs2, rho)
    dist = np.empty(k)
    for p in nb.prange(k):
        t = translations[p]
        u = directions[p]
        dist[p] = chain_impact(segs1, sph1, segs2, sph2, tau2, matrix9(rotations[p]), t[0], t[1], t[2],
                               u[0], u[1], u[2], rho, reach)[0]
    return dist
