r"""The exact solid of a rectangular-section particle: convex pieces and their union.

A rectangular (or square) section swept along a backbone is the union of
convex pieces; its volume (:attr:`~meshstaple.particle.Particle.volume`)
and its mesh (:func:`~meshstaple.mesh.build.build_mesh`) are those of that
union, computed by manifold3d.

Rectangular sections
--------------------
Each edge of positive length is a convex piece: the hull of its two end
rectangles, side ``a`` along ``u`` and side ``b`` along ``v`` of
:attr:`~meshstaple.particle.Particle.frames`. Where the end rectangles lie
is the joint rule, as for SVG ``stroke-linejoin: miter`` with a
``stroke-miterlimit``:

* **Free end** (one edge): flat, perpendicular to the edge.
* **Mitre** (two edges at interior angle :math:`\alpha`, outward unit
  directions :math:`d_a, d_b`): both end rectangles are projected along
  their edges onto the bisector plane through the node, of normal
  :math:`(d_b - d_a)/|d_b - d_a|`. There they coincide, so the two pieces
  meet face to face and the sweep is exact: its volume is
  :math:`a b \sum_i L_i` wherever nothing else overlaps.
* **Bevel** (hull joint): flat ends, plus the convex hull of all the end
  rectangles at the node. Used at every node of three or more edges, and
  at a node of two edges when

  - :math:`1/\sin(\alpha/2)` exceeds ``mitre_limit`` (default 4, so
    :math:`\alpha < 28.96^\circ`: sharp hooks and folds);
  - the mitres at the two ends of an edge would cross inside it: their
    setbacks (the furthest a corner moves along the edge) sum to more than
    the edge length; then both joints of that edge are bevelled;
  - the two edges' end rectangles, projected onto the bisector plane, do not
    coincide: their frames do not match across the joint. The transported
    frames match wherever the backbone is planar; a twisted joint, a cycle
    or a zero-length edge can break that.

Nodes joined by a zero-length edge are merged first; a node with no edge of
positive length adds nothing.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import manifold3d
import numpy as np

from meshstaple.errors import InputError
from meshstaple.particle.frames import any_perpendicular

if TYPE_CHECKING:
    from meshstaple.particle.particle import Particle

__all__ = ["rectangle_pieces", "rectangle_solid", "union", "unit_of", "edge_vectors", "edge_frame"]

_CORNER_SIGNS = np.array([[-1.0, -1.0], [1.0, -1.0], [1.0, 1.0], [-1.0, 1.0]])


def unit_of(particle: Particle) -> float:
    """The power of two nearest the bounding radius: manifold3d's tolerances
    are absolute, so solids are built at unit size and scaled back."""
    return float(2.0 ** np.round(np.log2(particle.bounding_radius)))


def rectangle_solid(particle: Particle, mitre_limit: float = 4.0) -> manifold3d.Manifold:
    """The union of :func:`rectangle_pieces`, in the body frame of ``particle``
    (which should be near unit size, see :func:`unit_of`)."""
    return union([manifold3d.Manifold.hull_points(p) for p in rectangle_pieces(particle, mitre_limit)])


def rectangle_pieces(particle: Particle, mitre_limit: float = 4.0) -> list[np.ndarray]:
    """Convex pieces whose union is a rectangular-section particle.

    Parameters
    ----------
    particle : Particle
        Rectangular cross-section.
    mitre_limit : float
        Largest 1/sin(alpha/2) of a mitred joint (see the module docstring).

    Returns
    -------
    list of (k, 3) float
        Vertex sets in the body frame: k = 8 for each edge (its two end
        rectangles), then k = 4 x degree for each hull joint that is not flat
        (the end rectangles of a fold back onto an edge are coplanar).
    """
    nodes = particle.body_nodes
    edges, dirs, lengths, frames = _positive_edges(particle)
    half = 0.5 * np.array([particle.cross_section.a, particle.cross_section.b])
    offsets = np.einsum("ks,msx->mkx", _CORNER_SIGNS * half, frames)
    flat = nodes[edges][:, :, None, :] + offsets[:, None]  # (m, 2, 4, 3): end k at node edges[e, k]
    outward = np.stack([dirs, -dirs], axis=1)
    incident: dict[int, list[tuple[int, int]]] = {}
    for e, pair in enumerate(edges):
        for k in range(2):
            incident.setdefault(int(pair[k]), []).append((e, k))
    tol = 1e-9 * (float(np.ptp(nodes, axis=0).max()) + particle.cross_section.half_extent)
    caps = flat.copy()
    setback = np.zeros((len(edges), 2))
    mitred = set()
    for node, members in incident.items():
        if len(members) != 2:
            continue
        (ea, ka), (eb, kb) = members
        quad = _mitre(nodes[node], flat[ea, ka], outward[ea, ka], flat[eb, kb], outward[eb, kb], mitre_limit, tol)
        if quad is None:
            continue
        mitred.add(node)
        for e, k in members:
            caps[e, k] = quad
            setback[e, k] = float(((quad - flat[e, k]) @ outward[e, k]).max())
    for e in np.flatnonzero(setback.sum(axis=1) > lengths):
        for k in range(2):
            node = int(edges[e, k])
            if node in mitred:
                mitred.discard(node)
                for f, j in incident[node]:
                    caps[f, j] = flat[f, j]
                    setback[f, j] = 0.0
    pieces = [caps[e].reshape(8, 3) for e in range(len(edges))]
    for node, members in incident.items():
        if len(members) >= 2 and node not in mitred:
            joint = np.concatenate([flat[e, k] for e, k in members])
            if np.linalg.matrix_rank(joint - nodes[node], tol=tol) == 3:
                pieces.append(joint)
    return pieces


def _positive_edges(particle: Particle):
    """Edges of positive length with zero-length edges contracted.

    Returns (m, 2) int node indices (merged nodes share their lowest index),
    (m, 3) unit directions, (m,) lengths and (m, 2, 3) frames.
    """
    nodes = particle.nodes
    vectors, all_lengths, zero = edge_vectors(particle)
    label = np.arange(len(nodes))
    for i, j in particle.edges[zero]:
        a, b = _root(label, i), _root(label, j)
        label[max(a, b)] = min(a, b)
    keep = np.flatnonzero(~zero)
    if len(keep) == 0:
        raise InputError(
            "particle.cross_section",
            "a rectangular section needs an edge of positive length; a single node is a sphere, use a round section",
        )
    edges = np.array([[_root(label, i), _root(label, j)] for i, j in particle.edges[keep]], dtype=np.int64)
    lengths = all_lengths[keep]
    dirs = vectors[keep] / lengths[:, None]
    return edges, dirs, lengths, np.array([edge_frame(particle.frames[e], d) for e, d in zip(keep, dirs)])


def edge_frame(frame: np.ndarray, d: np.ndarray) -> np.ndarray:
    """The edge's (u, v), or an arbitrary frame about unit ``d`` where transport left none.

    Transport across a zero-length edge can hand an edge a ``u`` along the
    edge itself, which normalises to NaN.
    """
    if np.all(np.isfinite(frame)):
        return frame
    u = any_perpendicular(d)
    return np.stack([u, np.cross(d, u)])


def edge_vectors(particle: Particle):
    """(m, 3) edge vectors, (m,) lengths and (m,) bool: zero length, to 1e-12 of the size."""
    vectors = particle.nodes[particle.edges[:, 1]] - particle.nodes[particle.edges[:, 0]]
    lengths = np.linalg.norm(vectors, axis=1)
    scale = float(np.ptp(particle.nodes, axis=0).max()) + particle.thickness
    return vectors, lengths, lengths <= 1e-12 * scale


def _root(label: np.ndarray, i: int) -> int:
    while label[i] != i:
        i = label[i]
    return int(i)


def _mitre(p, quad_a, d_a, quad_b, d_b, limit, tol):
    """The shared mitre rectangle of two edges at node p, or None for a bevel.

    ``quad_*`` are the flat end rectangles (4, 3) and ``d_*`` the outward unit
    directions of the two edges.
    """
    chord = d_b - d_a
    half_sin = 0.5 * float(np.linalg.norm(chord))  # sin(alpha / 2)
    if half_sin == 0.0 or 1.0 / half_sin > limit:
        return None
    n = chord / (2.0 * half_sin)
    on_a = quad_a - np.outer((quad_a - p) @ n / (d_a @ n), d_a)
    on_b = quad_b - np.outer((quad_b - p) @ n / (d_b @ n), d_b)
    gaps = np.linalg.norm(on_a[:, None] - on_b[None], axis=-1).min(axis=1)
    return on_a if gaps.max() <= tol else None


def union(parts: list[manifold3d.Manifold]) -> manifold3d.Manifold:
    """Union of solids, without the zero-volume sheets that faces shared
    exactly between two pieces (mitre planes) can leave behind."""
    solid = manifold3d.Manifold.batch_boolean(parts, manifold3d.OpType.Add)
    if solid.status() != manifold3d.Error.NoError or solid.is_empty():
        raise RuntimeError(f"manifold3d union failed: {solid.status()}")
    bodies = solid.decompose()
    if len(bodies) > 1:
        total = solid.volume()
        kept = [b for b in bodies if b.volume() > 1e-9 * total]
        solid = manifold3d.Manifold.compose(kept) if len(kept) > 1 else kept[0]
    return solid
