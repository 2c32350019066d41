"""Union (Karp-Luby-Madras) scores of V_ex at scrambled Sobol points, several points per rotation.

The randomised quasi-Monte Carlo estimator of
:mod:`meshstaple.model.excluded_volume` runs R independently scrambled Sobol
sequences (:mod:`~meshstaple._kernels.sobol`) of ``DIMS`` = 8 dimensions,
one point per rotation. Coordinates 0-2 give the relative rotation
(Shoemake's map for isotropic orientations). Coordinates 3-7 digitally
shift a fixed net of P points (the first P unscrambled Sobol points in five
dimensions): point j of the rotation has digits ``x[3:] XOR net[j]``, so the
P points of every rotation are a shifted net over (piece, then the four
in-piece uniforms of :func:`~meshstaple._kernels.vex.piece_point`). Pieces,
their cumulative volumes and bounding spheres are set up once per rotation
and shared by its P points.

The kernel runs on one thread and releases the GIL; the driver
(:func:`~meshstaple.model.montecarlo.run_scrambles`) runs groups of
scrambles on parallel threads, which compiles much faster than a numba
parallel loop.
"""

from __future__ import annotations

import math

import numpy as np

from meshstaple._kernels.geometry import segment_segment_closest_xyz
from meshstaple._kernels.jit import entry, kernel
from meshstaple._kernels.sampling import relative_rotation
from meshstaple._kernels.sobol import sobol_digits, to_unit
from meshstaple._kernels.vex import piece_point, piece_volume

ROTATION_DIMS = 3
POINT_DIMS = 5
DIMS = ROTATION_DIMS + POINT_DIMS


@entry(nogil=True)
def union_scores(segs1, segs2, rho, columns, shifts, start, count, net, mode, bases, mean_total):
    """Per-rotation union score at points start..start+count-1 of each scramble.

    Parameters
    ----------
    segs1, segs2 : (m1, 2, 3), (m2, 2, 3) float
        Body segments of particles 1 and 2.
    rho : float
        Sum of the two capsule radii.
    columns, shifts : (R, 8, DIGITS), (R, 8) int64
        Scrambled generator columns and digital shifts of the R sequences.
    start, count : int
        Range of point indices (rotations) in every sequence.
    net : (P, 5) int64
        The in-rotation net, as DIGITS-bit integers.
    mode, bases
        Orientation mode and rests (:func:`~meshstaple._kernels.sampling.relative_rotation`).
    mean_total : float
        E[W] over rotations when known (> 0), else -1.

    Returns
    -------
    (R, count) float
        For rotation R with pieces A_kl of Steiner volumes |A_kl| and total
        W = sum |A_kl|, point j picks a piece with probability |A_kl| / W,
        lies uniformly in it, and scores 1 / c_j, c_j the number of pieces
        holding it. The value is W mean_j(1/c_j), or, when ``mean_total`` > 0,
        the control-variate form E[W] - W (1 - mean_j(1/c_j)).
    """
    nseq = columns.shape[0]
    out = np.empty((nseq, count))
    m2 = segs2.shape[0]
    npc = segs1.shape[0] * m2
    R = np.empty((3, 3))
    tmp = np.empty((3, 3))
    sh = np.empty(POINT_DIMS, dtype=np.int64)
    rot2 = np.empty((m2, 2, 3))
    geo = np.empty((npc, 9))
    cum = np.empty(npc)
    sph = np.empty((npc, 4))
    for r in range(nseq):
        cols = columns[r]
        shift = shifts[r]
        for i in range(count):
            idx = np.int64(start + i)
            relative_rotation(mode, to_unit(sobol_digits(cols, shift, idx, 0)),
                              to_unit(sobol_digits(cols, shift, idx, 1)), to_unit(sobol_digits(cols, shift, idx, 2)),
                              bases, R, tmp)
            for d in range(POINT_DIMS):
                sh[d] = sobol_digits(cols, shift, idx, ROTATION_DIMS + d)
            out[r, i] = _rotation_score(segs1, segs2, rho, R, sh, net, mean_total, rot2, geo, cum, sph)
    return out


@kernel
def _rotation_score(segs1, segs2, rho, R, sh, net, mean_total, rot2, geo, cum, sph):
    """The union score of one rotation R from its P points (scratch arrays rot2, geo, cum, sph)."""
    m1 = segs1.shape[0]
    m2 = segs2.shape[0]
    npc = m1 * m2
    npts = net.shape[0]
    rho2 = rho * rho
    for l in range(m2):
        for e in range(2):
            for k in range(3):
                rot2[l, e, k] = R[k, 0] * segs2[l, e, 0] + R[k, 1] * segs2[l, e, 1] + R[k, 2] * segs2[l, e, 2]
    # piece p = (k, l): v0 + [0,1] a + [0,1] b (columns 6-8, 0-2, 3-5), its cumulative
    # volume and its bounding sphere (centre, squared radius)
    total = 0.0
    for k in range(m1):
        for l in range(m2):
            p = k * m2 + l
            for j in range(3):
                geo[p, j] = segs1[k, 1, j] - segs1[k, 0, j]
                geo[p, 3 + j] = rot2[l, 0, j] - rot2[l, 1, j]
                geo[p, 6 + j] = segs1[k, 0, j] - rot2[l, 0, j]
            ax, ay, az = geo[p, 0], geo[p, 1], geo[p, 2]
            bx, by, bz = geo[p, 3], geo[p, 4], geo[p, 5]
            cx = ay * bz - az * by
            cy = az * bx - ax * bz
            cz = ax * by - ay * bx
            la = math.sqrt(ax * ax + ay * ay + az * az)
            lb = math.sqrt(bx * bx + by * by + bz * bz)
            total += piece_volume(la, lb, math.sqrt(cx * cx + cy * cy + cz * cz), rho)
            cum[p] = total
            half = 0.5 * max(math.sqrt((ax + bx) ** 2 + (ay + by) ** 2 + (az + bz) ** 2),
                             math.sqrt((ax - bx) ** 2 + (ay - by) ** 2 + (az - bz) ** 2))
            sph[p, 0] = geo[p, 6] + 0.5 * (ax + bx)
            sph[p, 1] = geo[p, 7] + 0.5 * (ay + by)
            sph[p, 2] = geo[p, 8] + 0.5 * (az + bz)
            sph[p, 3] = (half + rho) * (half + rho) * (1.0 + 1e-9)
    inv = 0.0
    for j in range(npts):
        target = to_unit(sh[0] ^ net[j, 0]) * total
        pick = npc - 1
        for p in range(npc):
            if target < cum[p]:
                pick = p
                break
        x, y, z = piece_point(geo[pick, 6:9], geo[pick, 0:3], geo[pick, 3:6], rho,
                              to_unit(sh[1] ^ net[j, 1]), to_unit(sh[2] ^ net[j, 2]),
                              to_unit(sh[3] ^ net[j, 3]), to_unit(sh[4] ^ net[j, 4]))
        holding = 1
        for p in range(npc):
            if p == pick:
                continue
            dx = x - sph[p, 0]
            dy = y - sph[p, 1]
            dz = z - sph[p, 2]
            if dx * dx + dy * dy + dz * dz > sph[p, 3]:
                continue
            k = p // m2
            l = p % m2
            d2 = segment_segment_closest_xyz(
                segs1[k, 0, 0], segs1[k, 0, 1], segs1[k, 0, 2], segs1[k, 1, 0], segs1[k, 1, 1], segs1[k, 1, 2],
                rot2[l, 0, 0] + x, rot2[l, 0, 1] + y, rot2[l, 0, 2] + z,
                rot2[l, 1, 0] + x, rot2[l, 1, 1] + y, rot2[l, 1, 2] + z)[2]
            if d2 <= rho2:
                holding += 1
        inv += 1.0 / holding
    inv /= npts
    if mean_total > 0.0:
        return mean_total - total * (1.0 - inv)
    return total * inv
