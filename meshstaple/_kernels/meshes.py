r"""The mesh engine's answers to the pair questions of :mod:`meshstaple._kernels.engines`: exact intervals of triangle soups.

Two closed triangle meshes touch when some triangle of one meets some
triangle of the other (two copies of one particle have equal volumes, so
neither lies wholly inside the other). Particle 2 translates by s u; a
triangle pair (A fixed, B moving) meets on the interval of s where the line
:math:`\{s u\}` runs through the convex polytope :math:`D = A \ominus B =
\{a - b\}`. D's boundary lies in 15 flat pieces: the triangles
:math:`a_i - B` (a vertex of A against B's face), :math:`A - b_j` and the
parallelograms :math:`e_A \ominus e_B` of the nine edge pairs, so the
interval is the hull of the line's crossings of those pieces
(:func:`triangle_pair_interval`, one
:func:`~meshstaple._kernels.intervals.polygon_interval` each). Every event of
the model (first contact, renewed contact, the solid leaving a net) is an end
of such an interval: nothing is stepped, so no thin feature is jumped over.
The pieces' edges are widened by :data:`GROW` of the particle's bounding
radius, so that a line through a seam between two pieces is never lost to
rounding; that is the engine's only tolerance (far below the mesh's own
error :math:`r(1 - \cos(\pi/n))`).

Pruning
    Each mesh carries a bounding-volume tree (:func:`build_tree`: median
    splits, leaves of at most :data:`LEAF` triangles) with a box and a ball
    per node. Fixed nodes are boxes, moving nodes balls (rotation does not
    change a ball), so a node pair can only meet where the line crosses the
    box widened by the ball: one slab test. Pairs are visited nearest first
    and dropped once their entry lies beyond the best contact found.
Capsule proxies (particles with a backbone)
    The mesh contains the capsule chain of radius :math:`r_\mathrm{in}` and
    lies in that of radius :math:`r_\mathrm{out}` (see
    :mod:`meshstaple.engine.fcl`): chains closer than :math:`2 r_\mathrm{in}`
    overlap and farther than :math:`2 r_\mathrm{out}` do not, the outer
    chains' miss is a miss and the inner chains' first contact bounds the
    meshes' from above (the search starts with it as its best).

The contact of a throw is the piece the line entered by: its normal is the
face normal (vertex against face) or the cross product of the two edges,
turned against u, so that bouncing into the half-space it bounds leaves D.
On a round design's mesh (``wire_normals``) the contact point and normal
are instead the round wire's that the mesh is inscribed in: the capsule
frame of the two backbone segments the touching triangles belong to, at
the mesh's contact. A facet's normal is up to pi/n off the wire's (a first
order error, which flips the trapped outcome of about 1/n of the engaged
throws); the wire's frame at the mesh's contact is off only by the contact's
O(1/n^2) delay.

Engagement
    ``solid`` false (designs with a backbone, ``model.crossing:
    centreline``): the backbones' branches through the nets, as on the
    capsule engine. ``solid`` true: the branch is the particle's solid: its
    surface meets a net triangle of the other (closed triangles, touching
    counts), and the solid leaves the net where the union of those
    intervals that hold s = 0 ends. A net triangle wholly inside the other
    solid without meeting its surface does not count.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numba as nb
import numpy as np

from meshstaple._kernels.capsules import backbone_engagement, crossing_escape, crossing_work
from meshstaple._kernels.engines import (
    ENGINES,
    contact_frame,
    edge_recontact,
    pair_contact,
    pair_engagement,
    pair_escape,
    pair_overlaps,
    pair_work,
)
from meshstaple._kernels.geometry import cross, dot, orthonormal_pair, ray_sphere, segment_segment_closest_xyz
from meshstaple._kernels.intervals import coverage_end, keep_interval, pair_interval, polygon_interval
from meshstaple._kernels.jit import entry, kernel
from meshstaple._kernels.overlap import chains_overlap, matrix9, pose_point
from meshstaple._kernels.toi import chain_impact, impact_contact

__all__ = ["Meshes", "Tree", "build_tree", "subdivide", "triangle_pair_interval", "first_meeting", "soups_meet", "soup_intervals",
           "solid_net_flags", "LEAF", "GROW"]

LEAF = 4
GROW = 1e-12
STACK = 512
# The tree's node columns: box lo (3), box hi (3), half the box's diagonal.
_LO, _HI, _R = 0, 3, 6


class Tree(NamedTuple):
    """A bounding-volume tree of a triangle soup.

    A forest: one tree per piece (the triangles of one backbone segment,
    or all of them). tris : (f, 3, 3) float, the triangles in tree order;
    nodes : (n, 7) float, box lo, box hi and half the box's diagonal per
    node; kids : (n, 2) int, children (-1 for a leaf); span : (n, 2) int,
    first triangle and count of a leaf; order : (f,) int, the input index
    of each triangle; roots : (p,) int, the root node of each piece; piece :
    (p,) int, its segment (-1: no backbone).
    """

    tris: np.ndarray
    nodes: np.ndarray
    kids: np.ndarray
    span: np.ndarray
    order: np.ndarray
    roots: np.ndarray
    piece: np.ndarray


class Meshes(NamedTuple):
    """The mesh engine's arrays of a pair of copies of one particle.

    tree : :class:`Tree` of the particle's mesh (body frame); tri_segment :
    (f,) int, the backbone segment nearest each tree triangle (-1 without
    backbone); net_tree : :class:`Tree` of the particle's net triangles (tree
    order is not used: ``order`` maps back); solid : the branch is the solid
    (see the module docstring); r_in, r_out : capsule proxy radii (0 without
    backbone); tau_in, tau_out : their prism thresholds; grow : the pieces'
    widening [length]; wire_normals : a contact's normal is the round
    wire's that the mesh stands for (``sampling.mesh_normals: wire``, round
    designs only: see :func:`mesh_contact_frame`), not the piece's.
    """

    tree: Tree
    tri_segment: np.ndarray
    net_tree: Tree
    solid: bool
    r_in: float
    r_out: float
    tau_in: np.ndarray
    tau_out: np.ndarray
    grow: float
    wire_normals: bool


def subdivide(tris: np.ndarray, longest: float, segment: np.ndarray | None = None):
    """Split triangles at the midpoint of their longest edge until no edge is longer than ``longest``.

    The union of the pieces is the triangle, so the soup's surface is
    unchanged (T-junctions do not matter to the soup's intervals); short
    pieces keep the bounding-volume tree local. Returns (tris, segment),
    ``segment`` copied to each piece.
    """
    tris = np.ascontiguousarray(tris, dtype=np.float64).reshape(-1, 3, 3)
    segment = np.full(len(tris), -1, dtype=np.int64) if segment is None else np.asarray(segment, dtype=np.int64)
    done_t, done_s = [], []
    while len(tris):
        edges = np.linalg.norm(tris[:, [1, 2, 0]] - tris, axis=2)  # edge k: vertex k -> k + 1
        k = edges.argmax(axis=1)
        long = edges[np.arange(len(tris)), k] > longest
        done_t.append(tris[~long])
        done_s.append(segment[~long])
        tris, segment, k = tris[long], segment[long], k[long]
        if not len(tris):
            break
        rows = np.arange(len(tris))
        a = tris[rows, k]
        b = tris[rows, (k + 1) % 3]
        c = tris[rows, (k + 2) % 3]
        m = 0.5 * (a + b)
        tris = np.concatenate([np.stack([a, m, c], axis=1), np.stack([m, b, c], axis=1)])
        segment = np.concatenate([segment, segment])
    return np.ascontiguousarray(np.concatenate(done_t)), np.concatenate(done_s)


def build_tree(tris: np.ndarray, segment: np.ndarray | None = None, progress=None) -> Tree:
    """The bounding-volume forest of triangles (f, 3, 3): one tree per ``segment`` value (all in one without).

    Each tree splits its triangles at the median of their centroids along
    the longest axis, down to leaves of at most :data:`LEAF`. ``progress``, if
    given, is called as ``progress(done, f)`` with the triangles placed in
    leaves so far, every 1/100 of them and at the end.
    """
    tris = np.ascontiguousarray(tris, dtype=np.float64).reshape(-1, 3, 3)
    segment = np.full(len(tris), -1, dtype=np.int64) if segment is None else np.asarray(segment, dtype=np.int64)
    cent = tris.mean(axis=1)
    pieces = np.unique(segment) if len(tris) else np.array([-1], dtype=np.int64)
    order = np.concatenate([np.flatnonzero(segment == q) for q in pieces]) if len(tris) else np.zeros(0, np.int64)
    # the splits first (each node holds the triangles order[a:b], and later splits only permute inside
    # that range), the boxes after them, leaves at once and then each level from the deepest up
    kids, span, depth, roots = [], [], [], []
    at = placed = told = 0
    step = max(len(tris) // 100, 1)
    for q in pieces:
        count = int((segment == q).sum())
        todo = [(at, at + count, -1, 0, 0)]
        roots.append(len(span))
        at += count
        while todo:
            a, b, parent, side, level = todo.pop()
            me = len(span)
            kids.append([-1, -1])
            span.append([a, b - a])
            depth.append(level)
            if parent >= 0:
                kids[parent][side] = me
            if b - a > LEAF:
                idx = order[a:b]
                axis = int(np.argmax(np.ptp(cent[idx], axis=0)))
                mid = (b - a) // 2
                order[a:b] = idx[np.argpartition(cent[idx, axis], mid)]
                todo.append((a + mid, b, me, 1, level + 1))
                todo.append((a, a + mid, me, 0, level + 1))
            elif progress is not None:
                placed += b - a
                if placed - told >= step:
                    progress(placed, len(tris))
                    told = placed
    if progress is not None and told < len(tris):
        progress(len(tris), len(tris))
    kids = np.array(kids, dtype=np.int64).reshape(-1, 2)
    span = np.array(span, dtype=np.int64).reshape(-1, 2)
    depth = np.array(depth, dtype=np.int64)
    ordered = tris[order]
    lo = np.zeros((len(span), 3))
    hi = np.zeros((len(span), 3))
    leaf = np.flatnonzero((kids[:, 0] < 0) & (span[:, 1] > 0))
    if len(leaf):
        first = np.argsort(span[leaf, 0])
        leaf = leaf[first]
        lo[leaf] = np.minimum.reduceat(ordered.min(axis=1), span[leaf, 0])
        hi[leaf] = np.maximum.reduceat(ordered.max(axis=1), span[leaf, 0])
    inner = kids[:, 0] >= 0
    for level in range(int(depth.max(initial=0)), -1, -1):
        at_level = np.flatnonzero(inner & (depth == level))
        lo[at_level] = np.minimum(lo[kids[at_level, 0]], lo[kids[at_level, 1]])
        hi[at_level] = np.maximum(hi[kids[at_level, 0]], hi[kids[at_level, 1]])
    radius = 0.5 * np.sqrt(((hi - lo) ** 2).sum(axis=1))
    return Tree(np.ascontiguousarray(ordered), np.ascontiguousarray(np.column_stack([lo, hi, radius])),
                np.ascontiguousarray(kids), np.ascontiguousarray(span), order, np.array(roots, dtype=np.int64),
                np.ascontiguousarray(pieces, dtype=np.int64))


# -- one triangle pair --------------------------------------------------------------


@nb.njit(inline="always")
def _vertex(t, k):
    return t[3 * k], t[3 * k + 1], t[3 * k + 2]


@nb.njit(inline="always")
def _unit_normal(ax, ay, az, bx, by, bz, cx, cy, cz):
    nx, ny, nz = cross(bx - ax, by - ay, bz - az, cx - ax, cy - ay, cz - az)
    nl = math.sqrt(dot(nx, ny, nz, nx, ny, nz))
    if nl == 0.0:
        return 0.0, 0.0, 0.0, False
    return nx / nl, ny / nl, nz / nl, True


@nb.njit(inline="always")
def _lowest_piece(lo, hi, piece, l, h, k):
    """Hull of [lo, hi] and piece k's interval [l, h] (skipped when empty), and the piece of its lower end.

    The lower end stays with the earlier piece on a tie. Returns (lo, hi, piece).
    """
    if l <= h:
        if l < lo:
            lo = l
            piece = k
        hi = max(hi, h)
    return lo, hi, piece


@nb.njit(inline="always")
def _corner(vertex_of_a, vx, vy, vz, fx, fy, fz):
    """A corner of a vertex-face piece of D = A - B: v - f for a vertex v of A, f - v for a vertex v of B."""
    if vertex_of_a:
        return vx - fx, vy - fy, vz - fz
    return fx - vx, fy - vy, fz - vz


@nb.njit(inline="always")
def _vertex_face_pieces(lo, hi, piece, first, verts, face, vertex_of_a, ux, uy, uz, grow):
    """Hull of [lo, hi] and the line's crossings of the three pieces of D: each vertex of ``verts`` against ``face``.

    ``verts``, ``face``: 9-tuples of vertex coordinates, ``verts`` of A when
    ``vertex_of_a`` (pieces a_k - B), else of B (pieces A - b_k); piece
    numbers ``first`` + k (see :func:`triangle_pair_interval`). A face
    without a unit normal (zero area) adds nothing. Returns (lo, hi,
    piece) as :func:`_lowest_piece`.
    """
    f0x, f0y, f0z = _vertex(face, 0)
    f1x, f1y, f1z = _vertex(face, 1)
    f2x, f2y, f2z = _vertex(face, 2)
    nx, ny, nz, ok = _unit_normal(f0x, f0y, f0z, f1x, f1y, f1z, f2x, f2y, f2z)
    if not ok:
        return lo, hi, piece
    for k in range(3):
        vx, vy, vz = _vertex(verts, k)
        c0x, c0y, c0z = _corner(vertex_of_a, vx, vy, vz, f0x, f0y, f0z)
        c1x, c1y, c1z = _corner(vertex_of_a, vx, vy, vz, f1x, f1y, f1z)
        c2x, c2y, c2z = _corner(vertex_of_a, vx, vy, vz, f2x, f2y, f2z)
        l, h = polygon_interval(ux, uy, uz, c0x, c0y, c0z, c1x, c1y, c1z, c2x, c2y, c2z, c2x, c2y, c2z,
                                nx, ny, nz, 0.0, grow)
        lo, hi, piece = _lowest_piece(lo, hi, piece, l, h, first + k)
    return lo, hi, piece


@kernel
def triangle_pair_interval(a, b, ux, uy, uz, grow):
    r"""Interval of s where the triangle b + s u meets the triangle a, and the piece that bounds it below.

    ``a``, ``b``: 9-tuples of vertex coordinates. Returns (lo, hi, piece),
    (inf, -inf, -1) if empty; piece 0-2: vertex ``piece`` of a against b's
    face, 3-5: a's face against vertex ``piece - 3`` of b, 6-14: edge
    ``(piece - 6) // 3`` of a against edge ``(piece - 6) % 3`` of b (edge k
    runs from vertex k to vertex k + 1).
    """
    lo, hi, piece = _vertex_face_pieces(np.inf, -np.inf, -1, 0, a, b, True, ux, uy, uz, grow)
    lo, hi, piece = _vertex_face_pieces(lo, hi, piece, 3, b, a, False, ux, uy, uz, grow)
    for i in range(3):
        px, py, pz = _vertex(a, i)
        qx, qy, qz = _vertex(a, (i + 1) % 3)
        for j in range(3):
            vx, vy, vz = _vertex(b, j)
            wx, wy, wz = _vertex(b, (j + 1) % 3)
            ex, ey, ez = qx - px, qy - py, qz - pz
            fx, fy, fz = wx - vx, wy - vy, wz - vz
            nx, ny, nz = cross(ex, ey, ez, fx, fy, fz)
            nn = dot(nx, ny, nz, nx, ny, nz)
            if not nn > 1e-24 * dot(ex, ey, ez, ex, ey, ez) * dot(fx, fy, fz, fx, fy, fz):
                continue  # parallel edges: a degenerate piece, covered by the others
            nl = math.sqrt(nn)
            l, h = polygon_interval(ux, uy, uz, px - vx, py - vy, pz - vz, qx - vx, qy - vy, qz - vz,
                                    qx - wx, qy - wy, qz - wz, px - wx, py - wy, pz - wz, nx / nl, ny / nl, nz / nl,
                                    0.0, grow)
            lo, hi, piece = _lowest_piece(lo, hi, piece, l, h, 6 + 3 * i + j)
    return lo, hi, piece


@nb.njit(inline="always")
def _triangle(tris, f):
    t = tris[f]
    return (t[0, 0], t[0, 1], t[0, 2], t[1, 0], t[1, 1], t[1, 2], t[2, 0], t[2, 1], t[2, 2])


@nb.njit(inline="always")
def _posed_triangle(tris, f, r, tx, ty, tz):
    t = tris[f]
    ax, ay, az = pose_point(r, tx, ty, tz, t[0, 0], t[0, 1], t[0, 2])
    bx, by, bz = pose_point(r, tx, ty, tz, t[1, 0], t[1, 1], t[1, 2])
    cx, cy, cz = pose_point(r, tx, ty, tz, t[2, 0], t[2, 1], t[2, 2])
    return (ax, ay, az, bx, by, bz, cx, cy, cz)


# -- node pairs ------------------------------------------------------------------------


@nb.njit(inline="always")
def _node_line(nodes1, i, nodes2, j, r, tx, ty, tz, ux, uy, uz):
    """Interval of s where the line s u crosses box i of tree 1 less the posed box j of tree 2 (its world box)."""
    n2 = nodes2[j]
    hx = 0.5 * (n2[_HI] - n2[_LO])
    hy = 0.5 * (n2[_HI + 1] - n2[_LO + 1])
    hz = 0.5 * (n2[_HI + 2] - n2[_LO + 2])
    cx, cy, cz = pose_point(r, tx, ty, tz, n2[_LO] + hx, n2[_LO + 1] + hy, n2[_LO + 2] + hz)
    c = (cx, cy, cz)
    e = (abs(r[0]) * hx + abs(r[1]) * hy + abs(r[2]) * hz,
         abs(r[3]) * hx + abs(r[4]) * hy + abs(r[5]) * hz,
         abs(r[6]) * hx + abs(r[7]) * hy + abs(r[8]) * hz)
    n1 = nodes1[i]
    lo = -np.inf
    hi = np.inf
    u = (ux, uy, uz)
    for k in range(3):
        a = n1[_LO + k] - c[k] - e[k]
        b = n1[_HI + k] - c[k] + e[k]
        if u[k] > 0.0:
            lo = max(lo, a / u[k])
            hi = min(hi, b / u[k])
        elif u[k] < 0.0:
            lo = max(lo, b / u[k])
            hi = min(hi, a / u[k])
        elif a > 0.0 or b < 0.0:
            return np.inf, -np.inf
    return lo, hi


@nb.njit(inline="always")
def _project(t, px, py, pz, qx, qy, qz):
    return (t[0] * px + t[1] * py + t[2] * pz, t[0] * qx + t[1] * qy + t[2] * qz,
            t[3] * px + t[4] * py + t[5] * pz, t[3] * qx + t[4] * qy + t[5] * qz,
            t[6] * px + t[7] * py + t[8] * pz, t[6] * qx + t[7] * qy + t[8] * qz)


@nb.njit(inline="always")
def _apart_on(nx, ny, a, b, grow):
    """Are the 2-D triangles a and b (6-tuples) strictly apart along the axis n (beyond ``grow``)?"""
    a0 = nx * a[0] + ny * a[1]
    a1 = nx * a[2] + ny * a[3]
    a2 = nx * a[4] + ny * a[5]
    b0 = nx * b[0] + ny * b[1]
    b1 = nx * b[2] + ny * b[3]
    b2 = nx * b[4] + ny * b[5]
    g = grow * math.sqrt(nx * nx + ny * ny)
    return max(a0, a1, a2) + g < min(b0, b1, b2) or max(b0, b1, b2) + g < min(a0, a1, a2)


@nb.njit(inline="always")
def shadows_meet(a, b, grow):
    """Do the shadows of two triangles on the plane normal to u (2-D 6-tuples) meet? Separating axes, exact.

    The line s u meets A - B exactly when they do, so a pair whose shadows
    are apart never meets along u.
    """
    for k in range(3):
        k1 = (k + 1) % 3
        if _apart_on(a[2 * k + 1] - a[2 * k1 + 1], a[2 * k1] - a[2 * k], a, b, grow):
            return False
        if _apart_on(b[2 * k + 1] - b[2 * k1 + 1], b[2 * k1] - b[2 * k], a, b, grow):
            return False
    return True


@nb.njit(inline="always")
def _split_first(tree1, i, tree2, j):
    """Descend into node i of tree 1 (True) or node j of tree 2 (False)?"""
    if tree1.kids[i, 0] < 0:
        return False
    if tree2.kids[j, 0] < 0:
        return True
    return tree1.nodes[i, _R] >= tree2.nodes[j, _R]


@nb.njit(inline="always")
def _push_pair(stack_i, stack_j, stack_s, n, i0, j0, s0, ok0, i1, j1, s1, ok1):
    """Push the admissible of two node pairs, the farther first (so that the nearer is visited first)."""
    if ok0 and ok1 and s0 < s1:
        stack_i[n], stack_j[n], stack_s[n] = i1, j1, s1
        stack_i[n + 1], stack_j[n + 1], stack_s[n + 1] = i0, j0, s0
        return n + 2
    if ok0 and ok1:
        stack_i[n], stack_j[n], stack_s[n] = i0, j0, s0
        stack_i[n + 1], stack_j[n + 1], stack_s[n + 1] = i1, j1, s1
        return n + 2
    if ok0:
        stack_i[n], stack_j[n], stack_s[n] = i0, j0, s0
        return n + 1
    if ok1:
        stack_i[n], stack_j[n], stack_s[n] = i1, j1, s1
        return n + 1
    return n


@nb.njit(inline="always")
def _leaf_scratch():
    """Rows for the triangle pairs of two leaves: (LEAF^2, 3) int (f1, f2, piece), (LEAF^2, 2) float (lo, hi)."""
    return np.empty((LEAF * LEAF, 3), dtype=np.int64), np.empty((LEAF * LEAF, 2))


@nb.njit(inline="always")
def _leaf_intervals(tree1, i, tree2, j, r, tx, ty, tz, ux, uy, uz, basis, grow, ids, ends):
    """The triangle pairs of leaf i of soup 1 and leaf j of posed soup 2 whose shadows on the plane normal to u
    meet (``basis``: that plane's, :func:`~meshstaple._kernels.geometry.orthonormal_pair`), with their
    intervals along u (:func:`triangle_pair_interval`), in the rows of ``ids`` and ``ends``; their number."""
    px, py, pz, qx, qy, qz = basis
    a0, ac = tree1.span[i, 0], tree1.span[i, 1]
    b0, bc = tree2.span[j, 0], tree2.span[j, 1]
    k = 0
    for g in range(b0, b0 + bc):
        tb = _posed_triangle(tree2.tris, g, r, tx, ty, tz)
        sb = _project(tb, px, py, pz, qx, qy, qz)
        for f in range(a0, a0 + ac):
            ta = _triangle(tree1.tris, f)
            if not shadows_meet(_project(ta, px, py, pz, qx, qy, qz), sb, grow):
                continue
            ends[k, 0], ends[k, 1], ids[k, 2] = triangle_pair_interval(ta, tb, ux, uy, uz, grow)
            ids[k, 0] = f
            ids[k, 1] = g
            k += 1
    return k


@kernel
def _meeting_from(tree1, root1, tree2, root2, r, tx, ty, tz, ux, uy, uz, floor, lower, best, grow, found, ids, ends):
    """:func:`first_meeting` below one pair of roots; ``found`` (f1, piece, f2) is updated with a nearer meeting.

    ``ids``, ``ends``: scratch rows of :func:`_leaf_scratch`.
    """
    stack_i = np.empty(STACK, dtype=np.int64)
    stack_j = np.empty(STACK, dtype=np.int64)
    stack_s = np.empty(STACK)
    basis = orthonormal_pair(ux, uy, uz)
    lo, hi = _node_line(tree1.nodes, root1, tree2.nodes, root2, r, tx, ty, tz, ux, uy, uz)
    if lo > hi or hi < lower or hi <= floor or max(lo, 0.0) >= best:
        return best
    stack_i[0] = root1
    stack_j[0] = root2
    stack_s[0] = max(lo, 0.0)
    n = 1
    while n > 0:
        n -= 1
        i = stack_i[n]
        j = stack_j[n]
        if stack_s[n] >= best:
            continue
        if tree1.kids[i, 0] < 0 and tree2.kids[j, 0] < 0:
            for k in range(_leaf_intervals(tree1, i, tree2, j, r, tx, ty, tz, ux, uy, uz, basis, grow, ids, ends)):
                l, h = ends[k, 0], ends[k, 1]
                if l > h or h < 0.0 or h <= floor:
                    continue
                s = max(l, 0.0)
                if s < best:
                    best = s
                    found[0] = ids[k, 0]
                    found[1] = ids[k, 2]
                    found[2] = ids[k, 1]
            continue
        if _split_first(tree1, i, tree2, j):
            i0, j0, i1, j1 = tree1.kids[i, 0], j, tree1.kids[i, 1], j
        else:
            i0, j0, i1, j1 = i, tree2.kids[j, 0], i, tree2.kids[j, 1]
        l0, h0 = _node_line(tree1.nodes, i0, tree2.nodes, j0, r, tx, ty, tz, ux, uy, uz)
        l1, h1 = _node_line(tree1.nodes, i1, tree2.nodes, j1, r, tx, ty, tz, ux, uy, uz)
        s0 = max(l0, 0.0)
        s1 = max(l1, 0.0)
        ok0 = l0 <= h0 and h0 >= lower and h0 > floor and s0 < best
        ok1 = l1 <= h1 and h1 >= lower and h1 > floor and s1 < best
        n = _push_pair(stack_i, stack_j, stack_s, n, i0, j0, s0, ok0, i1, j1, s1, ok1)
    return best


@nb.njit(inline="always")
def _piece_line(tree1, p1, tree2, p2, segs, r_out, tau_out, r, tx, ty, tz, ux, uy, uz):
    """Interval of s where the outer capsules of the segments of pieces p1 and p2 meet along u (all s without)."""
    i = tree1.piece[p1]
    j = tree2.piece[p2]
    if r_out <= 0.0 or i < 0 or j < 0:
        return -np.inf, np.inf
    a = segs[i]
    q0x, q0y, q0z = pose_point(r, tx, ty, tz, segs[j, 0, 0], segs[j, 0, 1], segs[j, 0, 2])
    q1x, q1y, q1z = pose_point(r, tx, ty, tz, segs[j, 1, 0], segs[j, 1, 1], segs[j, 1, 2])
    return pair_interval(a[0, 0], a[0, 1], a[0, 2], a[1, 0], a[1, 1], a[1, 2], q0x, q0y, q0z, q1x, q1y, q1z,
                         ux, uy, uz, 2.0 * r_out, tau_out[i, j])


@kernel
def first_meeting(tree1, tree2, r, tx, ty, tz, ux, uy, uz, floor, lower, best, grow, segs, r_out, tau_out):
    """Least s >= 0 where posed soup 2 moving along u meets soup 1, among pairs whose interval ends beyond ``floor``.

    Only s in [``lower``, ``best``) are looked for (``lower``: a bound below
    which the soups are known not to meet, 0 if none). Pieces of backbone segments are
    visited in the order of their outer capsules' entry (radius ``r_out``,
    prism thresholds ``tau_out``; ``r_out = 0``: no proxies), and skipped
    when it lies beyond the best. Returns (s, f1, piece, f2): tree indices
    of the triangles and the piece of :func:`triangle_pair_interval`;
    (best, -1, -1, -1) if none is nearer.
    """
    n1 = tree1.roots.shape[0]
    n2 = tree2.roots.shape[0]
    entry = np.empty(n1 * n2)
    for p1 in range(n1):
        for p2 in range(n2):
            lo, hi = _piece_line(tree1, p1, tree2, p2, segs, r_out, tau_out, r, tx, ty, tz, ux, uy, uz)
            ok = lo <= hi and hi >= lower and hi > floor
            entry[p1 * n2 + p2] = max(lo, 0.0) if ok else np.inf
    found = np.full(3, -1, dtype=np.int64)
    ids, ends = _leaf_scratch()
    for k in np.argsort(entry):
        if entry[k] >= best:
            break
        best = _meeting_from(tree1, tree1.roots[k // n2], tree2, tree2.roots[k % n2], r, tx, ty, tz, ux, uy, uz,
                             floor, lower, best, grow, found, ids, ends)
    return best, found[0], found[1], found[2]


_CROSS, _MEET, _COLLECT = 0, 1, 2
# A soup without segments (nets): no proxies.
_NO_SEGS = np.zeros((0, 2, 3))
_NO_TAU = np.zeros((0, 0))


@kernel
def _walk(tree1, root1, tree2, root2, r, tx, ty, tz, ux, uy, uz, grow, mode, los, his, start, count, ids, ends):
    """Every triangle pair below a pair of roots whose interval along u is admissible, by ``mode``.

    ``_CROSS`` and ``_MEET``: stop at the first pair whose interval holds
    s = 0 in its interior, or at all (touching counts); returns (f1, f2, 0),
    (-1, -1, 0) if none. ``_COLLECT``: append every interval that reaches
    s >= 0 to the lists (``start`` marks those that hold s = 0); returns
    (-1, -1, count). ``ids``, ``ends``: scratch rows of :func:`_leaf_scratch`.
    """
    stack_i = np.empty(STACK, dtype=np.int64)
    stack_j = np.empty(STACK, dtype=np.int64)
    basis = orthonormal_pair(ux, uy, uz)
    stack_i[0] = root1
    stack_j[0] = root2
    n = 1
    while n > 0:
        n -= 1
        i = stack_i[n]
        j = stack_j[n]
        lo, hi = _node_line(tree1.nodes, i, tree2.nodes, j, r, tx, ty, tz, ux, uy, uz)
        if lo > hi or hi < 0.0 or (mode != _COLLECT and lo > 0.0):
            continue
        if tree1.kids[i, 0] < 0 and tree2.kids[j, 0] < 0:
            for k in range(_leaf_intervals(tree1, i, tree2, j, r, tx, ty, tz, ux, uy, uz, basis, grow, ids, ends)):
                l, h = ends[k, 0], ends[k, 1]
                if mode == _CROSS and l < 0.0 < h or mode == _MEET and l <= 0.0 <= h:
                    return ids[k, 0], ids[k, 1], 0
                if mode == _COLLECT and l <= h and h >= 0.0 and count < los.shape[0]:
                    count = keep_interval(los, his, start, count, l, h, l <= 0.0)
            continue
        if _split_first(tree1, i, tree2, j):
            stack_i[n], stack_j[n] = tree1.kids[i, 0], j
            stack_i[n + 1], stack_j[n + 1] = tree1.kids[i, 1], j
        else:
            stack_i[n], stack_j[n] = i, tree2.kids[j, 0]
            stack_i[n + 1], stack_j[n + 1] = i, tree2.kids[j, 1]
        n += 2
    return -1, -1, count


@entry
def soups_meet(tree1, tree2, r, tx, ty, tz, grow, strict, segs, r_out, tau_out):
    """Does posed soup 2 meet soup 1: some triangle pair whose interval along x holds s = 0?

    ``strict``: the pair must hold 0 in its interior (surfaces that cross;
    touching does not count); else touching counts. Pieces whose outer
    capsules are apart are skipped (``r_out = 0``: none is). Returns the
    tree indices (f1, f2) of one such pair, (-1, -1) if none.
    """
    none = np.empty(0)
    none_b = np.empty(0, dtype=np.bool_)
    ids, ends = _leaf_scratch()
    for p1 in range(tree1.roots.shape[0]):
        for p2 in range(tree2.roots.shape[0]):
            lo, hi = _piece_line(tree1, p1, tree2, p2, segs, r_out, tau_out, r, tx, ty, tz, 1.0, 0.0, 0.0)
            if not (lo <= 0.0 <= hi):
                continue
            f, g, _ = _walk(tree1, tree1.roots[p1], tree2, tree2.roots[p2], r, tx, ty, tz, 1.0, 0.0, 0.0, grow,
                            _CROSS if strict else _MEET, none, none, none_b, 0, ids, ends)
            if f >= 0:
                return f, g
    return -1, -1


@kernel
def soup_intervals(tree1, tree2, r, tx, ty, tz, ux, uy, uz, grow, los, his, start, count):
    """Append to the lists every triangle-pair interval along u that reaches s >= 0; the new count.

    ``start`` marks the intervals that hold s = 0.
    """
    ids, ends = _leaf_scratch()
    for p1 in range(tree1.roots.shape[0]):
        for p2 in range(tree2.roots.shape[0]):
            count = _walk(tree1, tree1.roots[p1], tree2, tree2.roots[p2], r, tx, ty, tz, ux, uy, uz, grow, _COLLECT,
                          los, his, start, count, ids, ends)[2]
    return count


# -- the registry entries --------------------------------------------------------------




@ENGINES.rule("mesh", Meshes, operation=pair_overlaps)
@kernel
def mesh_overlaps(engine, pair, r, tx, ty, tz):
    if not tx * tx + ty * ty + tz * tz < pair.reach * pair.reach:
        return False
    segs = pair.one.segs
    if engine.r_in > 0.0 and chains_overlap(segs, pair.one.spheres, segs, pair.one.spheres, r, tx, ty, tz,
                                            2.0 * engine.r_in, pair.reach):
        return True
    if engine.r_out > 0.0 and not chains_overlap(segs, pair.one.spheres, segs, pair.one.spheres, r, tx, ty, tz,
                                                 2.0 * engine.r_out, pair.reach):
        return False
    return soups_meet(engine.tree, engine.tree, r, tx, ty, tz, engine.grow, True, segs, engine.r_out,
                      engine.tau_out)[0] >= 0


@ENGINES.rule("mesh", Meshes, operation=pair_contact)
@kernel
def mesh_contact(engine, pair, r, tx, ty, tz, ux, uy, uz, floor, apart):
    """(s, 16 f1 + piece, f2) in tree indices; (inf, -1, -1) on a miss (``apart`` changes nothing here)."""
    lo, hi = ray_sphere(ux, uy, uz, -tx, -ty, -tz, pair.reach)
    if lo > hi or hi < 0.0:
        return np.inf, -1, -1
    best = np.inf
    lower = 0.0
    segs = pair.one.segs
    if engine.r_out > 0.0 and floor == -np.inf:
        s_out = chain_impact(segs, pair.one.spheres, segs, pair.one.spheres, engine.tau_out, r, tx, ty, tz,
                             ux, uy, uz, 2.0 * engine.r_out, pair.reach)[0]
        if s_out == np.inf:
            return np.inf, -1, -1
        # the meshes lie inside the outer capsules: they meet no earlier
        lower = max(s_out - pair.eps, 0.0)
    if engine.r_in > 0.0:
        s_in = chain_impact(segs, pair.one.spheres, segs, pair.one.spheres, engine.tau_in, r, tx, ty, tz,
                            ux, uy, uz, 2.0 * engine.r_in, pair.reach)[0]
        if s_in < np.inf:
            # the meshes overlap at s_in: their contact is no later
            best = s_in + pair.eps
    s, f, piece, g = first_meeting(engine.tree, engine.tree, r, tx, ty, tz, ux, uy, uz, floor, lower, best,
                                   engine.grow, segs, engine.r_out, engine.tau_out)
    if f < 0:
        if best < np.inf:
            # only reachable by rounding at the inner proxy's contact: report it
            return max(best - pair.eps, 0.0), -1, -1
        return np.inf, -1, -1
    return s, 16 * f + piece, g


@ENGINES.rule("mesh", Meshes, operation=contact_frame)
@kernel
def mesh_contact_frame(engine, pair, r, tx, ty, tz, ux, uy, uz, s, i, j):
    """Point on 1 and normal (1 to 2, against u) of the piece the throw entered by (the wire's: ``wire_normals``)."""
    if i < 0:
        return np.nan, np.nan, np.nan, -ux, -uy, -uz
    f = i // 16
    if engine.wire_normals and engine.tri_segment[f] >= 0 and engine.tri_segment[j] >= 0:
        return impact_contact(pair.one.segs, pair.two.segs, r, tx, ty, tz, ux, uy, uz, s, engine.tri_segment[f],
                              engine.tri_segment[j], pair.one.radius)
    piece = i % 16
    a = _triangle(engine.tree.tris, f)
    b = _posed_triangle(engine.tree.tris, j, r, tx + s * ux, ty + s * uy, tz + s * uz)
    if piece < 3:
        px, py, pz = _vertex(a, piece)
        nx, ny, nz, ok = _unit_normal(b[0], b[1], b[2], b[3], b[4], b[5], b[6], b[7], b[8])
    elif piece < 6:
        px, py, pz = _vertex(b, piece - 3)
        nx, ny, nz, ok = _unit_normal(a[0], a[1], a[2], a[3], a[4], a[5], a[6], a[7], a[8])
    else:
        e = piece - 6
        i0 = e // 3
        j0 = e % 3
        p0x, p0y, p0z = _vertex(a, i0)
        p1x, p1y, p1z = _vertex(a, (i0 + 1) % 3)
        q0x, q0y, q0z = _vertex(b, j0)
        q1x, q1y, q1z = _vertex(b, (j0 + 1) % 3)
        fa = segment_segment_closest_xyz(p0x, p0y, p0z, p1x, p1y, p1z, q0x, q0y, q0z, q1x, q1y, q1z)[0]
        px = p0x + fa * (p1x - p0x)
        py = p0y + fa * (p1y - p0y)
        pz = p0z + fa * (p1z - p0z)
        nx, ny, nz = cross(p1x - p0x, p1y - p0y, p1z - p0z, q1x - q0x, q1y - q0y, q1z - q0z)
        nl = math.sqrt(dot(nx, ny, nz, nx, ny, nz))
        ok = nl > 0.0
        if ok:
            nx /= nl
            ny /= nl
            nz /= nl
    if not ok:
        return px, py, pz, -ux, -uy, -uz
    if dot(nx, ny, nz, ux, uy, uz) > 0.0:
        return px, py, pz, -nx, -ny, -nz
    return px, py, pz, nx, ny, nz


@kernel
def _solid_meets_net(engine, r, tx, ty, tz, forward):
    """First (solid triangle, net triangle) pair that meets: solid 2 against nets of 1, or solid 1 against nets of 2.

    Net triangles in the indices of the body's ``tris``; (-1, -1) if none.
    """
    if forward:
        # nets of 1 fixed, solid 2 posed
        f, g = soups_meet(engine.net_tree, engine.tree, r, tx, ty, tz, engine.grow, False, _NO_SEGS, 0.0, _NO_TAU)
        return g, (engine.net_tree.order[f] if f >= 0 else -1)
    # solid 1 fixed, nets of 2 posed
    f, g = soups_meet(engine.tree, engine.net_tree, r, tx, ty, tz, engine.grow, False, _NO_SEGS, 0.0, _NO_TAU)
    return f, (engine.net_tree.order[g] if g >= 0 else -1)


@ENGINES.rule("mesh", Meshes, operation=pair_engagement)
@kernel
def mesh_engagement(engine, pair, r, tx, ty, tz):
    if not engine.solid:
        return backbone_engagement(pair, r, tx, ty, tz)
    if pair.one.tris.shape[0] == 0:
        return -1, -1, 0.0, False
    d2 = tx * tx + ty * ty + tz * tz
    if not d2 < pair.reach_f * pair.reach_f:
        return -1, -1, 0.0, False
    g, t = _solid_meets_net(engine, r, tx, ty, tz, True)
    if g < 0:
        return -1, -1, 0.0, False
    return g, t, np.nan, _solid_meets_net(engine, r, tx, ty, tz, False)[0] >= 0


@ENGINES.rule("mesh", Meshes, operation=pair_escape)
@kernel
def mesh_escape(engine, pair, r, tx, ty, tz, bx, by, bz, los, his, start):
    if not engine.solid:
        return crossing_escape(pair, r, tx, ty, tz, bx, by, bz, los, his, start)
    # solid 2 moving along b against the nets of 1
    count = soup_intervals(engine.net_tree, engine.tree, r, tx, ty, tz, bx, by, bz, engine.grow, los, his, start, 0)
    s_e = coverage_end(los, his, start, count, pair.eps)
    # the nets of 2 moving along b against solid 1
    count = soup_intervals(engine.tree, engine.net_tree, r, tx, ty, tz, bx, by, bz, engine.grow, los, his, start, 0)
    return min(s_e, coverage_end(los, his, start, count, pair.eps))


@ENGINES.rule("mesh", Meshes, operation=pair_work)
@kernel
def mesh_work(engine, pair):
    if not engine.solid:
        return crossing_work(pair)
    m = engine.tree.tris.shape[0] * engine.net_tree.tris.shape[0] + 1
    return np.empty(m), np.empty(m), np.empty(m, dtype=np.bool_)


@ENGINES.rule("mesh", Meshes, operation=edge_recontact)
@kernel
def mesh_edge_recontact(engine, pair, r, tx, ty, tz, bx, by, bz, edges, s_c):
    """The renewed contact at s_c is made by a triangle of 1 nearest a backbone segment among ``edges``."""
    s, i, j = mesh_contact(engine, pair, r, tx, ty, tz, bx, by, bz, pair.eps, False)
    if i < 0:
        return False
    seg = engine.tri_segment[i // 16]
    for e in range(edges.shape[0]):
        if edges[e] >= 0 and edges[e] == seg:
            return True
    return False


@entry
def solid_net_flags(tree1, nets1, tree2, nets2, grow, rotations, translations):
    """(k,) forward and (k,) backward: solid 2 meets a net of 1, solid 1 meets a net of 2, for k poses of 2.

    Trees of the two meshes and of their net triangles (an empty net tree is
    given as a tree of no triangles: it meets nothing).
    """
    k = rotations.shape[0]
    fwd = np.zeros(k, dtype=np.bool_)
    bwd = np.zeros(k, dtype=np.bool_)
    for p in range(k):
        r = matrix9(rotations[p])
        t = translations[p]
        if nets1.tris.shape[0]:
            fwd[p] = soups_meet(nets1, tree2, r, t[0], t[1], t[2], grow, False, _NO_SEGS, 0.0, _NO_TAU)[0] >= 0
        if nets2.tris.shape[0]:
            bwd[p] = soups_meet(tree1, nets2, r, t[0], t[1], t[2], grow, False, _NO_SEGS, 0.0, _NO_TAU)[0] >= 0
    return fwd, bwd
