r"""Watertight triangle meshes of particles, built with manifold3d.

Every mesh is in the particle's body frame (origin at
:attr:`~meshstaple.particle.Particle.centroid`, design axes) and is a union
computed by manifold3d, so it is a closed, consistently wound 2-manifold.

Round sections
--------------
The union of one cylinder per edge of positive length and one ball per
node, all of radius r = d/2 and inscribed in the exact solid (every vertex
lies on the exact surface, to manifold3d's tolerance of about 1e-8 of the
size, so the mesh volume is a lower bound). Cylinders
have ``n = segments`` sides; balls are latitude-longitude spheres with
``n`` sides about their axis and ``2 n`` along a meridian, posed in the frame
of an incident edge so that their equator is that edge's end ring. A node
without edges is a ball. The relative volume error is that of the polygons,

.. math::

    \frac{V_\mathrm{mesh} - V}{V} \approx
    \frac{n}{2\pi}\sin\frac{2\pi}{n} - 1 \approx -\frac{6.6}{n^2}

for a cylinder and about :math:`-7.2/n^2` for a ball.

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

Imported surfaces
-----------------
The stored surface, translated to the body frame.
"""

from __future__ import annotations

import manifold3d
import numpy as np
import trimesh

from meshstaple.errors import InputError
from meshstaple.particle.frames import any_perpendicular
from meshstaple.particle.particle import Particle

__all__ = ["build_mesh", "rectangle_pieces", "mesh_volume_error", "resting_frame"]

_CORNER_SIGNS = np.array([[-1.0, -1.0], [1.0, -1.0], [1.0, 1.0], [-1.0, 1.0]])


def build_mesh(particle: Particle, segments: int = 32, mitre_limit: float = 4.0) -> trimesh.Trimesh:
    """Watertight mesh of a particle in its body frame.

    Parameters
    ----------
    particle : Particle
    segments : int
        Sides n >= 3 of each cylinder and ball (round sections only).
    mitre_limit : float
        Largest :math:`1/\\sin(\\alpha/2)` of a mitred joint, >= 1
        (rectangular sections only); see the module docstring.

    Returns
    -------
    trimesh.Trimesh
        Closed, consistently wound, outward-facing [length].

    Raises
    ------
    InputError
        Bad ``segments`` or ``mitre_limit``, or a rectangular section on a
        backbone without an edge of positive length.

    Notes
    -----
    Vertices are float64, and the booleans leave sliver edges far shorter
    than any feature; rounded to float32 (STL, PLY, glTF) their ends can
    merge and open the surface. Write files with
    :func:`~meshstaple.mesh.export.export_particle`, which collapses them.
    """
    if isinstance(segments, bool) or not isinstance(segments, (int, np.integer)) or segments < 3:
        raise InputError("mesh.segments", f"must be a whole number >= 3, got {segments!r}")
    if not (isinstance(mitre_limit, (int, float, np.floating)) and mitre_limit >= 1):
        raise InputError("mesh.mitre_limit", f"must be a number >= 1, got {mitre_limit!r}")
    if particle.surface is not None:
        mesh = particle.surface.copy()
        mesh.apply_translation(-particle.centroid)
        return mesh
    # manifold3d's tolerances are absolute: build at unit size, scale back
    unit = 2.0 ** np.round(np.log2(particle.bounding_radius))
    scaled = particle.scaled(1.0 / unit)
    if scaled.cross_section.is_round:
        solid = _round_solid(scaled, int(segments))
    else:
        solid = _union([manifold3d.Manifold.hull_points(p) for p in rectangle_pieces(scaled, mitre_limit)])
    out = solid.to_mesh64()
    vertices = np.asarray(out.vert_properties)[:, :3] * unit
    return trimesh.Trimesh(vertices=vertices, faces=np.asarray(out.tri_verts), process=False)


def mesh_volume_error(particle: Particle, segments: int = 32) -> float:
    """Relative volume error of a round particle's mesh, (V_mesh - V) / V.

    Parameters
    ----------
    particle : Particle
        Round cross-section, with a backbone.
    segments : int
        As in :func:`build_mesh`.

    Raises
    ------
    ValueError
        The particle is not round (its mesh is then exact by definition).
    """
    if not particle.is_round:
        raise ValueError("mesh_volume_error needs a round backbone; rectangular and imported meshes are exact")
    return float(build_mesh(particle, segments).volume / particle.volume - 1.0)


def resting_frame(mesh: trimesh.Trimesh) -> tuple[np.ndarray, np.ndarray]:
    """Axes of a mesh lying flat, and its extents along them.

    ``z`` is the face normal of the convex hull along which the mesh is
    thinnest (the exact least width of a part that can lie on a face), ``x``
    and ``y`` the long and short sides of the least-area rectangle about its
    shadow on the plane normal to ``z``.

    Returns
    -------
    rotation : (3, 3) float
        Rows x, y, z: a proper rotation from mesh to resting coordinates.
    extents : (3,) float
        Extents along x, y, z [length].
    """
    points = mesh.convex_hull.vertices
    normals = mesh.convex_hull.face_normals
    chunks = np.array_split(normals, len(normals) // 256 + 1)
    widths = np.concatenate([np.ptp(points @ chunk.T, axis=0) for chunk in chunks])
    z = normals[np.argmin(widths)]
    u = any_perpendicular(z)
    plane = np.stack([u, np.cross(z, u)])
    turn, sides = trimesh.bounds.oriented_bounds_2D(points @ plane.T)
    x, y = turn[:2, :2] @ plane
    if sides[1] > sides[0]:
        x, y = y, -x
    rotation = np.stack([x, y, np.cross(x, y)])
    return rotation, np.ptp(points @ rotation.T, axis=0)


def rectangle_pieces(particle: Particle, mitre_limit: float = 4.0) -> list[np.ndarray]:
    """Convex pieces whose union is a rectangular-section particle.

    Parameters
    ----------
    particle : Particle
        Rectangular cross-section.
    mitre_limit : float
        As in :func:`build_mesh`.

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
    vectors, all_lengths, zero = _edge_vectors(particle)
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
    return edges, dirs, lengths, np.array([_frame(particle.frames[e], d) for e, d in zip(keep, dirs)])


def _frame(frame: np.ndarray, d: np.ndarray) -> np.ndarray:
    """The edge's (u, v), or an arbitrary frame about unit ``d`` where transport left none.

    Transport across a zero-length edge can hand an edge a ``u`` along the
    edge itself, which normalises to NaN.
    """
    if np.all(np.isfinite(frame)):
        return frame
    u = any_perpendicular(d)
    return np.stack([u, np.cross(d, u)])


def _edge_vectors(particle: Particle):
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


def _round_solid(particle: Particle, segments: int) -> manifold3d.Manifold:
    r = 0.5 * particle.cross_section.a
    nodes = particle.body_nodes
    vectors, lengths, zero = _edge_vectors(particle)
    ball = _ball(r, segments)
    poses: dict[int, np.ndarray] = {}
    parts = []
    for e in np.flatnonzero(~zero):
        i, j = particle.edges[e]
        length = float(lengths[e])
        d = vectors[e] / length
        u = _frame(particle.frames[e], d)[0]
        rot = np.column_stack([u, np.cross(d, u), d])
        parts.append(manifold3d.Manifold.cylinder(length, r, r, segments).transform(np.column_stack([rot, nodes[i]])))
        poses.setdefault(int(i), rot)
        poses.setdefault(int(j), rot)
    for k, p in enumerate(nodes):
        parts.append(ball.transform(np.column_stack([poses.get(k, np.eye(3)), p])))
    return _union(parts)


def _ball(r: float, segments: int) -> manifold3d.Manifold:
    """Latitude-longitude ball about z: ``segments`` sides, ``2 segments`` per meridian."""
    t = np.linspace(-0.5 * np.pi, 0.5 * np.pi, 2 * segments + 1)
    meridian = r * np.stack([np.cos(t), np.sin(t)], axis=1)
    meridian[[0, -1], 0] = 0.0
    return manifold3d.Manifold.revolve(manifold3d.CrossSection([meridian]), segments)


def _union(parts: list[manifold3d.Manifold]) -> manifold3d.Manifold:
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
