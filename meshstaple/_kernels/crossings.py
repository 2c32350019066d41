r"""Crossing rules of the engagement test (Sec. 3): does a branch meet a catch net?

"(i) Any branch of staple 2 intersects with a net from staple 1, and (ii) any
branch of staple 1 intersects with a net from staple 2." Each rule gives the
test at a pose (:func:`branch_meets`) and its interval along a line
(:func:`branch_interval`), the two operations of the registry
:data:`CROSSINGS`; a run compiles only the rule it uses.

``centreline``
    The branch's centreline crosses the net triangle: the exact
    :func:`~meshstaple._kernels.geometry.segment_crosses_triangle`, and
    :func:`~meshstaple._kernels.intervals.crossing_interval`.
``surface``
    The branch as a solid wire of radius r (d/2) touches or pierces the
    triangle: segment-triangle distance < r, and
    :func:`~meshstaple._kernels.intervals.surface_interval`.

Both return, with the verdict, tau: the parameter along the segment where its
line meets the triangle's plane (the crossing point; NaN for a wire parallel
to the plane).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from meshstaple._kernels.geometry import cross, dot, segment_crosses_triangle, segment_triangle_dist2
from meshstaple._kernels.intervals import crossing_interval, surface_interval
from meshstaple._kernels.jit import kernel
from meshstaple._kernels.rules import Family

__all__ = ["CROSSINGS", "Centreline", "Surface", "branch_meets", "branch_interval"]


def branch_meets(rule, px, py, pz, qx, qy, qz, ax, ay, az, bx, by, bz, cx, cy, cz, radius):
    """Dispatcher (compiled code only): (meets, tau) of the branch [p, q] and the triangle (a, b, c)."""
    raise NotImplementedError("branch_meets is called from compiled kernels")


def branch_interval(rule, px, py, pz, qx, qy, qz, ux, uy, uz, ax, ay, az, bx, by, bz, cx, cy, cz, radius):
    """Dispatcher (compiled code only): interval of s where [p, q] + s u meets the triangle."""
    raise NotImplementedError("branch_interval is called from compiled kernels")


CROSSINGS = Family("model.crossing", branch_meets, branch_interval)


class Centreline(NamedTuple):
    """The centreline crosses the net (the radius is ignored)."""


class Surface(NamedTuple):
    """The solid wire of the given radius touches or pierces the net."""


@CROSSINGS.rule("centreline", Centreline)
@kernel
def centreline_meets(rule, px, py, pz, qx, qy, qz, ax, ay, az, bx, by, bz, cx, cy, cz, radius):
    """Exact centreline crossing; tau its parameter along the segment."""
    return segment_crosses_triangle(px, py, pz, qx, qy, qz, ax, ay, az, bx, by, bz, cx, cy, cz)


@CROSSINGS.rule("centreline", Centreline, operation=branch_interval)
@kernel
def centreline_interval(rule, px, py, pz, qx, qy, qz, ux, uy, uz, ax, ay, az, bx, by, bz, cx, cy, cz, radius):
    return crossing_interval(px, py, pz, qx, qy, qz, ux, uy, uz, ax, ay, az, bx, by, bz, cx, cy, cz)


@CROSSINGS.rule("surface", Surface)
@kernel
def surface_meets(rule, px, py, pz, qx, qy, qz, ax, ay, az, bx, by, bz, cx, cy, cz, radius):
    """Segment-triangle distance below the radius; tau where the segment's line meets the plane."""
    d2 = segment_triangle_dist2(px, py, pz, qx, qy, qz, ax, ay, az, bx, by, bz, cx, cy, cz)
    if not d2 < radius * radius:
        return False, 0.0
    nx, ny, nz = cross(bx - ax, by - ay, bz - az, cx - ax, cy - ay, cz - az)
    ne = dot(nx, ny, nz, qx - px, qy - py, qz - pz)
    if ne == 0.0:
        return True, np.nan
    return True, dot(nx, ny, nz, ax - px, ay - py, az - pz) / ne


@CROSSINGS.rule("surface", Surface, operation=branch_interval)
@kernel
def surface_crossing_interval(rule, px, py, pz, qx, qy, qz, ux, uy, uz, ax, ay, az, bx, by, bz, cx, cy, cz, radius):
    return surface_interval(px, py, pz, qx, qy, qz, ux, uy, uz, ax, ay, az, bx, by, bz, cx, cy, cz, radius)
