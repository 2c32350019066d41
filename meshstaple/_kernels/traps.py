r"""Trap tests :math:`\Omega_t` of Eq. 7: does a bounce take particle 2 "further toward the corner of the net"?

Every rule sees the engaged contact pose (particle 2 at rotation ``r``, a
row-major 9-tuple, and translation t, in particle 1's body frame), the bounce
direction b and the first forward crossing (segment ``fseg`` of 2 through net
triangle ``ftri`` of 1, at parameter ``ftau`` along the segment). Moving
along b by s >= 0, the events are ends of intervals
(:mod:`meshstaple._kernels.intervals`), so every rule is exact up to rounding:

* renewed contact :math:`s_c`: the least entry of the pair intervals whose
  exit lies beyond ``eps`` (the touching pair itself moves apart);
* loss of engagement :math:`s_e`: where the union of the crossing intervals
  that contain s = 0 ends, the smaller of the two directions (a branch of 2
  through a net of 1, a branch of 1 through a net of 2). Which intervals
  contain s = 0 is decided by the exact static test at the contact pose, the
  same one that found the pair engaged, so the two never disagree.

``blocked``
    :math:`s_c < s_e`: particle 2 runs into particle 1 again before the
    engagement is lost.
``corner``
    The crossing point x(s) of branch ``fseg`` in the plane of ``ftri``
    moves toward the nearest enclosed corner c of that net:
    :math:`x'(0)\cdot(c - x(0)) > 0`.
``wedged``
    ``blocked``, and a segment of 1 that makes the renewed contact is a
    backbone edge bounding c (for a staple: the crown or the leg at that
    corner).
``sector``
    ``blocked``, and x(s) stays in the Voronoi cell of c among the net's
    enclosed corners for all s in :math:`[0, s_c]`. x(s) is linear in s and
    the cell convex, so this is the test at :math:`s_c`.

Enclosed corners, their nets and their edges are the arrays of the
particle (``corners``, ``corner_net``, ``corner_edges``; see
:func:`meshstaple.model.tbt.net_corners`).
"""

from __future__ import annotations

from typing import NamedTuple

import numba as nb
import numpy as np

from meshstaple._kernels.geometry import cross, dot
from meshstaple._kernels.engines import edge_recontact, pair_contact, pair_escape
from meshstaple._kernels.jit import kernel
from meshstaple._kernels.overlap import pose_segment
from meshstaple._kernels.rules import Family

__all__ = ["TRAPS", "Blocked", "Corner", "Wedged", "Sector", "trap_holds", "renewed_contact", "lost_engagement"]


def trap_holds(rule, pair, r, tx, ty, tz, bx, by, bz, fseg, ftri, ftau, los, his, start):
    """Dispatcher (compiled code only): does the bounce b trap the engaged pair under ``rule``?"""
    raise NotImplementedError("trap_holds is called from compiled kernels")


TRAPS = Family("model.trap", trap_holds)


@nb.njit(inline="always")
def renewed_contact(pair, r, tx, ty, tz, bx, by, bz):
    """s_c: the first renewed contact along b, from the pair's engine."""
    return pair_contact(pair.engine, pair, r, tx, ty, tz, bx, by, bz, pair.eps, False)[0]


@nb.njit(inline="always")
def lost_engagement(pair, r, tx, ty, tz, bx, by, bz, los, his, start):
    """s_e: the translation along b at which the engagement is lost, from the pair's engine."""
    return pair_escape(pair.engine, pair, r, tx, ty, tz, bx, by, bz, los, his, start)


# -- the crossing point of the first forward crossing ------------------------------


@kernel
def crossing_motion(pair, r, tx, ty, tz, bx, by, bz, fseg, ftri, ftau):
    """Crossing point x(0) of branch ``fseg`` in the plane of net triangle ``ftri`` and its velocity x'(s).

    Returns (x0, y0, z0, vx, vy, vz, ok); ``ok`` is False when the branch is
    parallel to the plane (no crossing point).
    """
    p0x, p0y, p0z, p1x, p1y, p1z = pose_segment(r, tx, ty, tz, pair.two.segs[fseg])
    ex = p1x - p0x
    ey = p1y - p0y
    ez = p1z - p0z
    t = pair.one.tris[ftri]
    mx, my, mz = cross(t[1, 0] - t[0, 0], t[1, 1] - t[0, 1], t[1, 2] - t[0, 2],
                       t[2, 0] - t[0, 0], t[2, 1] - t[0, 1], t[2, 2] - t[0, 2])
    me = dot(mx, my, mz, ex, ey, ez)
    if me == 0.0 or ftau != ftau:
        return 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, False
    # translating by s b, the segment parameter on the plane moves by -(m.b / m.e) s
    f = dot(mx, my, mz, bx, by, bz) / me
    return p0x + ftau * ex, p0y + ftau * ey, p0z + ftau * ez, bx - f * ex, by - f * ey, bz - f * ez, True


@kernel
def nearest_corner(one, net, x, y, z):
    """Index of the enclosed corner of ``net`` nearest to (x, y, z); -1 if the net has none."""
    best = np.inf
    bc = -1
    for c in range(one.corners.shape[0]):
        if one.corner_net[c] != net:
            continue
        d2 = (one.corners[c, 0] - x) ** 2 + (one.corners[c, 1] - y) ** 2 + (one.corners[c, 2] - z) ** 2
        if d2 < best:
            best = d2
            bc = c
    return bc


# -- the rules ---------------------------------------------------------------------


class Blocked(NamedTuple):
    """Renewed contact before the engagement is lost."""


class Corner(NamedTuple):
    """The crossing point moves toward the nearest enclosed corner of its net."""


class Wedged(NamedTuple):
    """Blocked, and the renewed contact is on a backbone edge of the nearest corner."""


class Sector(NamedTuple):
    """Blocked, and the crossing point stays in the nearest corner's Voronoi cell up to the renewed contact."""


@TRAPS.rule("blocked", Blocked)
@kernel
def blocked(rule, pair, r, tx, ty, tz, bx, by, bz, fseg, ftri, ftau, los, his, start):
    """s_c < s_e."""
    s_c = renewed_contact(pair, r, tx, ty, tz, bx, by, bz)
    if s_c == np.inf:
        return False
    return s_c < lost_engagement(pair, r, tx, ty, tz, bx, by, bz, los, his, start)


@TRAPS.rule("corner", Corner)
@kernel
def corner(rule, pair, r, tx, ty, tz, bx, by, bz, fseg, ftri, ftau, los, his, start):
    """x'(0) . (c - x(0)) > 0 for the nearest enclosed corner c."""
    x, y, z, vx, vy, vz, ok = crossing_motion(pair, r, tx, ty, tz, bx, by, bz, fseg, ftri, ftau)
    if not ok:
        return False
    c = nearest_corner(pair.one, pair.one.tri_net[ftri], x, y, z)
    if c < 0:
        return False
    k = pair.one.corners[c]
    return dot(vx, vy, vz, k[0] - x, k[1] - y, k[2] - z) > 0.0


@kernel
def _blocked_near_corner(pair, r, tx, ty, tz, bx, by, bz, fseg, ftri, ftau, los, his, start):
    """The common part of ``wedged`` and ``sector``: (s_c, x(0), x'(s), c) if blocked with a nearest corner c.

    c = -1 when the bounce is not blocked, the branch is parallel to the
    net's plane or the net has no corner.
    """
    s_c = renewed_contact(pair, r, tx, ty, tz, bx, by, bz)
    if s_c == np.inf or not s_c < lost_engagement(pair, r, tx, ty, tz, bx, by, bz, los, his, start):
        return s_c, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, -1
    x, y, z, vx, vy, vz, ok = crossing_motion(pair, r, tx, ty, tz, bx, by, bz, fseg, ftri, ftau)
    if not ok:
        return s_c, x, y, z, vx, vy, vz, -1
    return s_c, x, y, z, vx, vy, vz, nearest_corner(pair.one, pair.one.tri_net[ftri], x, y, z)


@TRAPS.rule("wedged", Wedged)
@kernel
def wedged(rule, pair, r, tx, ty, tz, bx, by, bz, fseg, ftri, ftau, los, his, start):
    """s_c < s_e, and a pair that first touches again at s_c has its segment of 1 on the nearest corner."""
    s_c, x, y, z, vx, vy, vz, c = _blocked_near_corner(pair, r, tx, ty, tz, bx, by, bz, fseg, ftri, ftau, los, his,
                                                       start)
    if c < 0:
        return False
    return edge_recontact(pair.engine, pair, r, tx, ty, tz, bx, by, bz, pair.one.corner_edges[c], s_c)


@TRAPS.rule("sector", Sector)
@kernel
def sector(rule, pair, r, tx, ty, tz, bx, by, bz, fseg, ftri, ftau, los, his, start):
    """s_c < s_e, and x(s_c) lies in the Voronoi cell of the nearest corner among the net's corners."""
    s_c, x, y, z, vx, vy, vz, c = _blocked_near_corner(pair, r, tx, ty, tz, bx, by, bz, fseg, ftri, ftau, los, his,
                                                       start)
    if c < 0:
        return False
    one = pair.one
    net = one.tri_net[ftri]
    x += s_c * vx
    y += s_c * vy
    z += s_c * vz
    k = one.corners[c]
    dk = (k[0] - x) ** 2 + (k[1] - y) ** 2 + (k[2] - z) ** 2
    for o in range(one.corners.shape[0]):
        if o == c or one.corner_net[o] != net:
            continue
        if (one.corners[o, 0] - x) ** 2 + (one.corners[o, 1] - y) ** 2 + (one.corners[o, 2] - z) ** 2 < dk:
            return False
    return True
