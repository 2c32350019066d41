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
The union of the convex pieces of :mod:`meshstaple.particle.solid` (the
joint rule, mitres and bevels, is described there): the exact solid.

Size
----
A round mesh is refused before it is built when its pieces would hold more
than :data:`MAX_TRIANGLES` triangles (about ``4 n^2`` per node and ``4 n``
per edge), and ``segments`` is at most :data:`~meshstaple.schema.MAX_SEGMENTS`.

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
from meshstaple.particle.solid import edge_frame, edge_vectors, rectangle_pieces, rectangle_solid, union, unit_of
from meshstaple.schema import SEGMENTS, Real

__all__ = ["build_mesh", "rectangle_pieces", "mesh_volume_error", "resting_frame", "triangle_estimate",
           "MAX_TRIANGLES"]

MAX_TRIANGLES = 2_000_000
MITRE_LIMIT = Real(1.0)


def build_mesh(particle: Particle, segments: int = 32, mitre_limit: float = 4.0) -> trimesh.Trimesh:
    """Watertight mesh of a particle in its body frame.

    Parameters
    ----------
    particle : Particle
    segments : int
        Sides n of each cylinder and ball, 3 <= n <= 256 (round sections only).
    mitre_limit : float
        Largest :math:`1/\\sin(\\alpha/2)` of a mitred joint, >= 1
        (rectangular sections only); see :mod:`meshstaple.particle.solid`.

    Returns
    -------
    trimesh.Trimesh
        Closed, consistently wound, outward-facing [length].

    Raises
    ------
    InputError
        Bad ``segments`` or ``mitre_limit``, a round mesh of more than
        :data:`MAX_TRIANGLES` triangles (:func:`triangle_estimate`), or a
        rectangular section on a backbone without an edge of positive length.

    Notes
    -----
    Vertices are float64, and the booleans leave sliver edges far shorter
    than any feature; rounded to float32 (STL, PLY, glTF) their ends can
    merge and open the surface. Write files with
    :func:`~meshstaple.mesh.export.export_particle`, which collapses them.
    """
    segments = SEGMENTS("mesh.segments", segments)
    mitre_limit = MITRE_LIMIT("mesh.mitre_limit", mitre_limit)
    if particle.surface is not None:
        mesh = particle.surface.copy()
        mesh.apply_translation(-particle.centroid)
        return mesh
    estimate = triangle_estimate(particle, segments)
    if estimate > MAX_TRIANGLES:
        raise InputError("mesh.segments", f"a mesh of {len(particle.nodes)} nodes at {segments} segments would hold "
                                          f"~{estimate:.2g} triangles; at most {MAX_TRIANGLES:.2g} are built")
    # manifold3d's tolerances are absolute: build at unit size, scale back
    unit = unit_of(particle)
    scaled = particle.scaled(1.0 / unit)
    if scaled.cross_section.is_round:
        solid = _round_solid(scaled, segments)
    else:
        solid = rectangle_solid(scaled, mitre_limit)
    out = solid.to_mesh64()
    vertices = np.asarray(out.vert_properties)[:, :3] * unit
    return trimesh.Trimesh(vertices=vertices, faces=np.asarray(out.tri_verts), process=False)


def triangle_estimate(particle: Particle, segments: int) -> int:
    """Triangles of a particle's mesh pieces before their union (an upper bound for round sections).

    Round: about ``4 n^2`` per node (a ball) and ``4 n`` per edge (a
    cylinder); rectangular: 12 per edge and per joint; an imported surface:
    its own triangles.
    """
    if particle.surface is not None:
        return len(particle.surface.faces)
    if particle.cross_section.is_round:
        return 4 * segments * segments * len(particle.nodes) + 4 * segments * len(particle.edges)
    return 24 * len(particle.edges)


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


def _round_solid(particle: Particle, segments: int) -> manifold3d.Manifold:
    r = 0.5 * particle.cross_section.a
    nodes = particle.body_nodes
    vectors, lengths, zero = edge_vectors(particle)
    ball = _ball(r, segments)
    poses: dict[int, np.ndarray] = {}
    parts = []
    for e in np.flatnonzero(~zero):
        i, j = particle.edges[e]
        length = float(lengths[e])
        d = vectors[e] / length
        u = edge_frame(particle.frames[e], d)[0]
        rot = np.column_stack([u, np.cross(d, u), d])
        parts.append(manifold3d.Manifold.cylinder(length, r, r, segments).transform(np.column_stack([rot, nodes[i]])))
        poses.setdefault(int(i), rot)
        poses.setdefault(int(j), rot)
    for k, p in enumerate(nodes):
        parts.append(ball.transform(np.column_stack([poses.get(k, np.eye(3)), p])))
    return union(parts)


def _ball(r: float, segments: int) -> manifold3d.Manifold:
    """Latitude-longitude ball about z: ``segments`` sides, ``2 segments`` per meridian."""
    t = np.linspace(-0.5 * np.pi, 0.5 * np.pi, 2 * segments + 1)
    meridian = r * np.stack([np.cos(t), np.sin(t)], axis=1)
    meridian[[0, -1], 0] = 0.0
    return manifold3d.Manifold.revolve(manifold3d.CrossSection([meridian]), segments)
