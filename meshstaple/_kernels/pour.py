r"""Pouring a bundle: drops that settle one by one, then a sedimentation Monte Carlo annealed to rest.

N copies of one capsule chain (body segments ``segs``, radius r) fill a
cylinder of radius R standing on the floor z = 0, around fixed capsules
(the pick-up tool). World coordinates throughout: particle i is
:math:`x = R_i x_\mathrm{body} + c_i` (``rot[i]`` a row-major 9-vector).

1. **Drops.** One particle after the other gets a Haar-random orientation
   and a point uniform in the disc of radius R - bounding (redrawn if it
   would overlap the tool), is placed above the pile and falls straight down
   to its first contact (exact time of impact along -z). It then makes
   ``settle`` downward moves of its own (below), sliding into the pile as
   far as it can before the next one falls.
2. **Sedimentation.** ``sweeps`` sweeps of N moves of random particles. A
   translation draws a direction and a length up to ``step`` (uniform in the
   ball) and moves the particle up to the first contact on its way (exact,
   :func:`~meshstaple._kernels.intervals.pair_interval`, so no wire passes
   through another); a rotation turns it about its reference point by at
   most ``rot_step`` and is refused on any overlap (``rot_step`` keeps every
   point's displacement below half the contact distance rho, so a wire
   cannot jump through another either). Moves are accepted with the
   Metropolis rule for the gravitational energy :math:`\sum_i z_i` (weight
   1, lengths in l) at a temperature annealed linearly from ``temperature``
   to 0 over the first half of the sweeps, 0 after: the second half only
   lets the particles settle.

Neighbours come from a cell list of cubes of side 2 bounding + step. The
random numbers are counter-based (:func:`~meshstaple._kernels.sampling.uniform`)
and the loop is serial, so a seed gives one bundle on any machine.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from meshstaple._kernels.geometry import segment_segment_closest_xyz
from meshstaple._kernels.intervals import pair_interval, prism_threshold
from meshstaple._kernels.jit import entry, kernel
from meshstaple._kernels.rotations import quat_to_matrix, uniform_rotation
from meshstaple._kernels.sampling import uniform

__all__ = ["pour", "chain_gaps"]

# uniforms per drop draw and per move (counter layout), draws of a drop point
_DROP = 5
_TRIES = 64
_MOVE = 6
# a truncated move stops this far (in units of rho) before the contact
_BACKOFF = 1e-7
# error codes
OK = 0
GRID_FULL = 1
NO_ROOM = 2
TOO_HIGH = 3


@nb.njit(inline="always")
def _pose(segs, r, cx, cy, cz, out):
    for j in range(segs.shape[0]):
        for e in range(2):
            x = segs[j, e, 0]
            y = segs[j, e, 1]
            z = segs[j, e, 2]
            out[j, e, 0] = r[0] * x + r[1] * y + r[2] * z + cx
            out[j, e, 1] = r[3] * x + r[4] * y + r[5] * z + cy
            out[j, e, 2] = r[6] * x + r[7] * y + r[8] * z + cz


@kernel
def _inside(w, radius, wall):
    """Are all end points at least ``radius`` above the floor and inside the wall (capsules are convex)?"""
    lim = wall - radius
    for j in range(w.shape[0]):
        for e in range(2):
            if w[j, e, 2] < radius or w[j, e, 0] ** 2 + w[j, e, 1] ** 2 > lim * lim:
                return False
    return True


@kernel
def _wall_limit(w, radius, wall, ux, uy, uz, best):
    """Largest s <= best for which every end point moved by s u stays above the floor and inside the wall."""
    lim = wall - radius
    a = ux * ux + uy * uy
    for j in range(w.shape[0]):
        for e in range(2):
            px = w[j, e, 0]
            py = w[j, e, 1]
            pz = w[j, e, 2]
            if uz < 0.0:
                best = min(best, max(0.0, (pz - radius) / -uz))
            if a > 0.0:
                b = px * ux + py * uy
                c = px * px + py * py - lim * lim
                disc = b * b - a * c
                s = (-b + math.sqrt(max(disc, 0.0))) / a
                best = min(best, max(0.0, s))
    return best


@nb.njit(inline="always")
def _apart(a, b, gap):
    """Are segments a, b (2, 3) farther than ``gap`` apart, judged by their bounding spheres?"""
    dx = 0.5 * (a[0, 0] + a[1, 0] - b[0, 0] - b[1, 0])
    dy = 0.5 * (a[0, 1] + a[1, 1] - b[0, 1] - b[1, 1])
    dz = 0.5 * (a[0, 2] + a[1, 2] - b[0, 2] - b[1, 2])
    ha = 0.5 * math.sqrt((a[1, 0] - a[0, 0]) ** 2 + (a[1, 1] - a[0, 1]) ** 2 + (a[1, 2] - a[0, 2]) ** 2)
    hb = 0.5 * math.sqrt((b[1, 0] - b[0, 0]) ** 2 + (b[1, 1] - b[0, 1]) ** 2 + (b[1, 2] - b[0, 2]) ** 2)
    g = ha + hb + gap
    return dx * dx + dy * dy + dz * dz >= g * g


@kernel
def _chain_impact(wa, wb, ux, uy, uz, rho, tau2, best, eps):
    """First s in [0, best) at which chain b moved by s u touches chain a; ``best`` if none.

    Pairs already touching that move apart (the interval ends before
    ``eps``) are no contact, as in the trap tests' renewed contact.
    """
    for j in range(wb.shape[0]):
        b = wb[j]
        for i in range(wa.shape[0]):
            a = wa[i]
            if _apart(a, b, rho + best):
                continue
            lo, hi = pair_interval(a[0, 0], a[0, 1], a[0, 2], a[1, 0], a[1, 1], a[1, 2], b[0, 0], b[0, 1], b[0, 2],
                                   b[1, 0], b[1, 1], b[1, 2], ux, uy, uz, rho, tau2[i, j])
            if lo > hi or hi <= eps:
                continue
            s = max(lo, 0.0)
            if s < best:
                best = s
    return best


@kernel
def _chains_overlap(wa, wb, rho):
    """Is some segment pair of the two world chains closer than rho?"""
    rho2 = rho * rho
    for j in range(wb.shape[0]):
        b = wb[j]
        for i in range(wa.shape[0]):
            a = wa[i]
            if _apart(a, b, rho):
                continue
            d2 = segment_segment_closest_xyz(a[0, 0], a[0, 1], a[0, 2], a[1, 0], a[1, 1], a[1, 2], b[0, 0], b[0, 1],
                                             b[0, 2], b[1, 0], b[1, 1], b[1, 2])[2]
            if d2 < rho2:
                return True
    return False


@kernel
def _fixed_impact(fixed, fixed_r, fixed_tau2, wb, radius, ux, uy, uz, best, eps):
    """First contact along u of chain b with any fixed capsule (radii ``fixed_r``)."""
    for k in range(fixed.shape[0]):
        a = fixed[k]
        rho = fixed_r[k] + radius
        for j in range(wb.shape[0]):
            b = wb[j]
            lo, hi = pair_interval(a[0, 0], a[0, 1], a[0, 2], a[1, 0], a[1, 1], a[1, 2], b[0, 0], b[0, 1], b[0, 2],
                                   b[1, 0], b[1, 1], b[1, 2], ux, uy, uz, rho, fixed_tau2[k, j])
            if lo > hi or hi <= eps:
                continue
            best = min(best, max(lo, 0.0))
    return best


@kernel
def _fixed_overlap(fixed, fixed_r, wb, radius):
    for k in range(fixed.shape[0]):
        a = fixed[k]
        rho = fixed_r[k] + radius
        for j in range(wb.shape[0]):
            b = wb[j]
            d2 = segment_segment_closest_xyz(a[0, 0], a[0, 1], a[0, 2], a[1, 0], a[1, 1], a[1, 2], b[0, 0], b[0, 1],
                                             b[0, 2], b[1, 0], b[1, 1], b[1, 2])[2]
            if d2 < rho * rho:
                return True
    return False


@nb.njit(inline="always")
def _cell(x, y, z, lo, h, nx, ny, nz):
    ix = min(max(int((x - lo) / h), 0), nx - 1)
    iy = min(max(int((y - lo) / h), 0), ny - 1)
    iz = min(max(int(z / h), 0), nz - 1)
    return (iz * ny + iy) * nx + ix


@kernel
def _insert(cells, count, where, c, i):
    k = count[c]
    if k >= cells.shape[1]:
        return False
    cells[c, k] = i
    count[c] = k + 1
    where[i] = c
    return True


@kernel
def _remove(cells, count, where, i):
    c = where[i]
    k = count[c] - 1
    for s in range(count[c]):
        if cells[c, s] == i:
            cells[c, s] = cells[c, k]
            break
    count[c] = k


@kernel
def _neighbours(i, pos, cells, count, grid, cx, cy, cz, radius, out):
    """Particles other than i whose reference points lie within ``radius`` of c, into ``out``; their count.

    The cells searched are the 27 about c's cell; ``radius`` must not exceed the cell side.
    """
    lo, h, nx, ny, nz = grid
    ix = min(max(int((cx - lo) / h), 0), nx - 1)
    iy = min(max(int((cy - lo) / h), 0), ny - 1)
    iz = min(max(int(cz / h), 0), nz - 1)
    k = 0
    for kz in range(max(iz - 1, 0), min(iz + 2, nz)):
        for ky in range(max(iy - 1, 0), min(iy + 2, ny)):
            for kx in range(max(ix - 1, 0), min(ix + 2, nx)):
                c = (kz * ny + ky) * nx + kx
                for s in range(count[c]):
                    j = cells[c, s]
                    if j != i and (pos[j, 0] - cx) ** 2 + (pos[j, 1] - cy) ** 2 + (pos[j, 2] - cz) ** 2 < radius**2:
                        out[k] = j
                        k += 1
    return k


@kernel
def _blocked_along(i, world, pos, cells, count, grid, reach, wb, ux, uy, uz, length, rho, tau2, eps, near):
    """First contact of particle i (world chain ``wb``) moving by s u, s < length, with the other particles."""
    best = length
    for k in range(_neighbours(i, pos, cells, count, grid, pos[i, 0], pos[i, 1], pos[i, 2], reach + length, near)):
        best = _chain_impact(world[near[k]], wb, ux, uy, uz, rho, tau2, best, eps)
    return best


@kernel
def _overlaps_any(i, world, pos, cells, count, grid, reach, wb, cx, cy, cz, rho, near):
    """Does the chain ``wb`` of particle i, its reference point at c, overlap another particle?"""
    for k in range(_neighbours(i, pos, cells, count, grid, cx, cy, cz, reach, near)):
        if _chains_overlap(world[near[k]], wb, rho):
            return True
    return False


@kernel
def _matmul9(a, b):
    out = np.empty(9)
    for r in range(3):
        for c in range(3):
            out[3 * r + c] = a[3 * r] * b[c] + a[3 * r + 1] * b[3 + c] + a[3 * r + 2] * b[6 + c]
    return out


@kernel
def _move(i, u, temp, down, segs, radius, wall, zmax, fixed, fixed_r, fixed_tau2, world, rot, pos, cells, count,
          where, grid, reach, rho, tau2, eps, step, rot_step, wb, near):
    """One Monte Carlo move of particle i from the uniforms u[0..4]; returns (accepted, status).

    u[0] < 1/2: a translation along a uniform direction (the lower
    hemisphere if ``down``) by up to step u[1]^(1/3), stopped just before the
    first contact, Metropolis on its height change at ``temp`` (u[4]);
    otherwise a rotation by at most ``rot_step`` about that direction,
    refused on any overlap.
    """
    lo, h, nx, ny, nz = grid
    m = segs.shape[0]
    cost = 2.0 * u[2] - 1.0
    if down:
        cost = -abs(cost)
    sint = math.sqrt(max(0.0, 1.0 - cost * cost))
    phi = 2.0 * math.pi * u[3]
    ux = sint * math.cos(phi)
    uy = sint * math.sin(phi)
    uz = cost
    if u[0] < 0.5:
        length = step * u[1] ** (1.0 / 3.0)
        s = _wall_limit(world[i], radius, wall, ux, uy, uz, length)
        if uz > 0.0:
            s = min(s, max(0.0, (zmax - h - pos[i, 2]) / uz))
        s = _fixed_impact(fixed, fixed_r, fixed_tau2, world[i], radius, ux, uy, uz, s, eps)
        s = _blocked_along(i, world, pos, cells, count, grid, reach, world[i], ux, uy, uz, s, rho, tau2, eps, near)
        if s < length:
            s = max(s - _BACKOFF * rho, 0.0)
        if s <= 0.0:
            return False, OK
        dz = s * uz
        if dz > 0.0 and (temp <= 0.0 or u[4] >= math.exp(-dz / temp)):
            return False, OK
        _remove(cells, count, where, i)
        pos[i, 0] += s * ux
        pos[i, 1] += s * uy
        pos[i, 2] += s * uz
        for j in range(m):
            for e in range(2):
                world[i, j, e, 0] += s * ux
                world[i, j, e, 1] += s * uy
                world[i, j, e, 2] += s * uz
        if not _insert(cells, count, where, _cell(pos[i, 0], pos[i, 1], pos[i, 2], lo, h, nx, ny, nz), i):
            return True, GRID_FULL
        return True, OK
    half_angle = 0.5 * rot_step * (2.0 * u[1] - 1.0)
    sa = math.sin(half_angle)
    nr = _matmul9(np.array(quat_to_matrix(math.cos(half_angle), sa * ux, sa * uy, sa * uz)), rot[i])
    _pose(segs, nr, pos[i, 0], pos[i, 1], pos[i, 2], wb)
    if not _inside(wb, radius, wall) or _fixed_overlap(fixed, fixed_r, wb, radius):
        return False, OK
    if _overlaps_any(i, world, pos, cells, count, grid, reach, wb, pos[i, 0], pos[i, 1], pos[i, 2], rho, near):
        return False, OK
    for d in range(9):
        rot[i, d] = nr[d]
    world[i] = wb
    return True, OK


@kernel
def _uniforms(key, c0, k, out):
    for d in range(k):
        out[d] = uniform(key, c0 + np.uint64(d))
    return out


@entry
def pour(segs, radius, bounding, core, fixed, fixed_r, n, wall, start, settle, key_drop, key_moves, sweeps,
         temperature, step, zmax, cap):
    """Pour n copies of the chain ``segs`` (body frame, radius ``radius``) into the cylinder of radius ``wall``.

    Parameters
    ----------
    segs : (m, 2, 3) float
        Body segments; ``bounding`` the solid's bounding radius, ``core`` the
        largest |body end point| [length].
    fixed : (k, 2, 3) float
        Fixed capsules in world coordinates, radii ``fixed_r`` (k,).
    start : float
        Height above which drops start at the least (the top of the tool's
        staples) [length].
    settle : int
        Downward moves of each particle right after it lands.
    key_drop, key_moves : uint64
        Keys of the drops' and the sweeps' random streams.
    sweeps : int
        Monte Carlo sweeps of n moves after the last particle has landed.
    temperature : float
        Starting temperature of the annealing [weight x l].
    step : float
        Largest translation of one move [length].
    zmax : float
        Height of the cell grid; no reference point may rise above it.
    cap : int
        Particles one cell holds.

    Returns
    -------
    rot : (n, 9) float, pos : (n, 3) float
        Row-major rotations and reference points.
    heights : (sweeps + 1,) float
        Mean reference-point height after the drops and after each sweep.
    accepted : (sweeps,) float
        Share of accepted moves per sweep.
    status : int
        0, or :data:`GRID_FULL` when a cell overflowed, :data:`TOO_HIGH` when
        the pile outgrew the grid, :data:`NO_ROOM` when no drop point
        cleared the tool.
    """
    m = segs.shape[0]
    rho = 2.0 * radius
    reach = 2.0 * bounding
    eps = 1e-9 * bounding
    h = reach + step
    lo = -wall
    nx = max(1, int(math.ceil(2.0 * wall / h)))
    ny = nx
    nz = max(1, int(math.ceil(zmax / h)))
    grid = (lo, h, nx, ny, nz)
    cells = np.empty((nx * ny * nz, cap), dtype=np.int64)
    count = np.zeros(nx * ny * nz, dtype=np.int64)
    where = np.empty(n, dtype=np.int64)
    rot = np.zeros((n, 9))
    pos = np.zeros((n, 3))
    world = np.empty((n, m, 2, 3))
    heights = np.zeros(sweeps + 1)
    accepted = np.zeros(sweeps)
    tau2 = np.empty((m, m))
    for i in range(m):
        li = math.sqrt(((segs[i, 1] - segs[i, 0]) ** 2).sum())
        for j in range(m):
            lj = math.sqrt(((segs[j, 1] - segs[j, 0]) ** 2).sum())
            tau2[i, j] = prism_threshold(rho, li + lj)
    fixed_tau2 = np.empty((fixed.shape[0], m))
    for k in range(fixed.shape[0]):
        lk = math.sqrt(((fixed[k, 1] - fixed[k, 0]) ** 2).sum())
        for j in range(m):
            lj = math.sqrt(((segs[j, 1] - segs[j, 0]) ** 2).sum())
            fixed_tau2[k, j] = prism_threshold(fixed_r[k] + radius, lk + lj)
    rot_step = min(0.5 * rho / max(core, 1e-300), math.pi)
    wb = np.empty((m, 2, 3))
    near = np.empty(n, dtype=np.int64)
    u = np.empty(_MOVE)
    disc = max(wall - bounding, 0.0)
    top = start
    # -- 1. drops, each followed by downward moves of the new particle ----------
    for i in range(n):
        cz = top + bounding
        placed = False
        for attempt in range(_TRIES):
            c0 = (np.uint64(i) * np.uint64(_TRIES) + np.uint64(attempt)) * np.uint64(_DROP)
            _uniforms(key_drop, c0, _DROP, u)
            r = uniform_rotation(u[0], u[1], u[2])
            rad = disc * math.sqrt(u[3])
            cx = rad * math.cos(2.0 * math.pi * u[4])
            cy = rad * math.sin(2.0 * math.pi * u[4])
            _pose(segs, r, cx, cy, cz, wb)
            if not _fixed_overlap(fixed, fixed_r, wb, radius):
                placed = True
                break
        if not placed:
            return rot, pos, heights, accepted, NO_ROOM
        if cz + h >= zmax:
            return rot, pos, heights, accepted, TOO_HIGH
        fall = _wall_limit(wb, radius, wall, 0.0, 0.0, -1.0, np.inf)
        fall = _fixed_impact(fixed, fixed_r, fixed_tau2, wb, radius, 0.0, 0.0, -1.0, fall, eps)
        for j in range(i):
            if (pos[j, 0] - cx) ** 2 + (pos[j, 1] - cy) ** 2 < reach * reach:
                fall = _chain_impact(world[j], wb, 0.0, 0.0, -1.0, rho, tau2, fall, eps)
        cz -= max(fall - _BACKOFF * rho, 0.0)
        for d in range(9):
            rot[i, d] = r[d]
        pos[i, 0] = cx
        pos[i, 1] = cy
        pos[i, 2] = cz
        _pose(segs, r, cx, cy, cz, world[i])
        if not _insert(cells, count, where, _cell(cx, cy, cz, lo, h, nx, ny, nz), i):
            return rot, pos, heights, accepted, GRID_FULL
        for k in range(settle):
            c0 = (np.uint64(i) * np.uint64(settle) + np.uint64(k)) * np.uint64(_MOVE)
            _uniforms(key_moves, c0, _MOVE, u)
            status = _move(i, u, 0.0, True, segs, radius, wall, zmax, fixed, fixed_r, fixed_tau2, world, rot, pos,
                           cells, count, where, grid, reach, rho, tau2, eps, step, rot_step, wb, near)[1]
            if status != OK:
                return rot, pos, heights, accepted, status
        for j in range(m):
            top = max(top, world[i, j, 0, 2] + radius, world[i, j, 1, 2] + radius)
    heights[0] = pos[:, 2].mean()
    # -- 2. sedimentation of the whole bundle, annealed ---------------------------
    half = max(sweeps // 2, 1)
    base = np.uint64(n) * np.uint64(settle) * np.uint64(_MOVE)
    for sweep in range(sweeps):
        temp = temperature * max(0.0, 1.0 - sweep / half)
        ok = 0
        for attempt in range(n):
            c0 = base + (np.uint64(sweep) * np.uint64(n) + np.uint64(attempt)) * np.uint64(_MOVE)
            _uniforms(key_moves, c0, _MOVE, u)
            i = min(int(u[5] * n), n - 1)
            done, status = _move(i, u, temp, False, segs, radius, wall, zmax, fixed, fixed_r, fixed_tau2, world, rot,
                                 pos, cells, count, where, grid, reach, rho, tau2, eps, step, rot_step, wb, near)
            if status != OK:
                return rot, pos, heights, accepted, status
            ok += done
        accepted[sweep] = ok / n
        heights[sweep + 1] = pos[:, 2].mean()
    return rot, pos, heights, accepted, OK


@kernel
def chain_gaps(segs, radius, rot, pos, pairs):
    """(P,) centreline distance minus rho = 2 radius of each pair (i, j) of posed copies of ``segs``.

    Negative means the two capsule chains overlap.
    """
    m = segs.shape[0]
    out = np.empty(pairs.shape[0])
    wa = np.empty((m, 2, 3))
    wb = np.empty((m, 2, 3))
    for p in range(pairs.shape[0]):
        i = pairs[p, 0]
        j = pairs[p, 1]
        _pose(segs, rot[i], pos[i, 0], pos[i, 1], pos[i, 2], wa)
        _pose(segs, rot[j], pos[j, 0], pos[j, 1], pos[j, 2], wb)
        best = np.inf
        for a in range(m):
            for b in range(m):
                d2 = segment_segment_closest_xyz(wa[a, 0, 0], wa[a, 0, 1], wa[a, 0, 2], wa[a, 1, 0], wa[a, 1, 1],
                                                 wa[a, 1, 2], wb[b, 0, 0], wb[b, 0, 1], wb[b, 0, 2], wb[b, 1, 0],
                                                 wb[b, 1, 1], wb[b, 1, 2])[2]
                best = min(best, d2)
        out[p] = math.sqrt(best) - 2.0 * radius
    return out
