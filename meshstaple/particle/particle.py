"""The particle model: a backbone, a cross-section, catch nets and a body frame.

A particle is the solid swept by a cross-section along a backbone graph
(nodes in 3D joined by straight edges), together with a set of *catch nets*:
polygons over which another particle's backbone must pass to *engage*
(paper, Sec. 3, Eq. 6). Imported meshes are particles with a surface and no
backbone.

Lengths are in config units throughout; the paper's standard staple has
crown ``l = 1``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property
from typing import Literal

import numpy as np

from meshstaple.errors import InputError

__all__ = ["CrossSection", "Particle"]


@dataclass(frozen=True)
class CrossSection:
    """Cross-section of the backbone.

    Parameters
    ----------
    kind : {"round", "rectangle"}
        ``round`` sweeps a ball of diameter ``a`` (capsules with spherical
        caps and joints, as in the paper, Fig. 3a). ``rectangle`` sweeps an
        ``a`` x ``b`` rectangle (``a == b`` is the square section of the
        paper's laser-cut staples, Sec. 5).
    a, b : float
        Diameter (round; ``b == a``) or side lengths [length].
    """

    kind: Literal["round", "rectangle"]
    a: float
    b: float

    @classmethod
    def round(cls, diameter: float) -> "CrossSection":
        return cls("round", float(diameter), float(diameter))

    @classmethod
    def square(cls, side: float) -> "CrossSection":
        return cls("rectangle", float(side), float(side))

    @classmethod
    def rectangle(cls, a: float, b: float) -> "CrossSection":
        return cls("rectangle", float(a), float(b))

    @property
    def is_round(self) -> bool:
        return self.kind == "round"

    @property
    def thickness(self) -> float:
        """The thickness d of the paper (largest side for rectangles) [length]."""
        return max(self.a, self.b)

    @property
    def half_extent(self) -> float:
        """Largest distance from the backbone to the surface [length]."""
        if self.is_round:
            return 0.5 * self.a
        return 0.5 * float(np.hypot(self.a, self.b))

    @property
    def area(self) -> float:
        if self.is_round:
            return float(np.pi * 0.25 * self.a * self.a)
        return self.a * self.b

    def scaled(self, factor: float) -> "CrossSection":
        return CrossSection(self.kind, self.a * factor, self.b * factor)


@dataclass(frozen=True, eq=False)
class Particle:
    """A rigid particle: backbone graph, cross-section, catch nets and frame.

    Parameters
    ----------
    nodes : (n, 3) float
        Backbone nodes in design coordinates [length]. A single node with no
        edges is a sphere of the cross-section's diameter.
    edges : (m, 2) int
        Backbone edges as pairs of node indices. Zero-length edges are allowed.
    cross_section : CrossSection
    nets : tuple of (k, 3) float
        Catch-net polygons in design coordinates, k >= 3 vertices each,
        possibly non-planar. Each is triangulated as a fan about its vertex
        mean (see :attr:`net_triangles`).
    reference_length : float
        The length l of the paper's nondimensional densities (Eq. 3, Eq. 9).
    kind : str
        Factory that built the particle (``staple``, ``mesh``, ...).
    surface : trimesh.Trimesh, optional
        Watertight surface of an imported particle, in design coordinates.
        Imported particles have no backbone.

    Notes
    -----
    The body frame has its origin at the reference point, the length-weighted
    centroid of the backbone (the volume centroid for imported surfaces); its
    axes are the design axes. A pose ``(R, t)`` maps design coordinates as
    ``x -> R (x - centroid) + t``.
    """

    nodes: np.ndarray
    edges: np.ndarray
    cross_section: CrossSection
    nets: tuple = ()
    reference_length: float = 1.0
    kind: str = "backbone"
    surface: object | None = field(default=None, repr=False)

    def __post_init__(self):
        nodes = np.ascontiguousarray(np.asarray(self.nodes, dtype=np.float64).reshape(-1, 3))
        edges = np.ascontiguousarray(np.asarray(self.edges, dtype=np.int64).reshape(-1, 2))
        nets = tuple(np.ascontiguousarray(np.asarray(p, dtype=np.float64).reshape(-1, 3)) for p in self.nets)
        if not np.all(np.isfinite(nodes)):
            raise InputError("particle.nodes", "every coordinate must be finite")
        if self.surface is None and len(nodes) == 0:
            raise InputError("particle.nodes", "a backbone needs at least one node")
        if len(edges) and (edges.min() < 0 or edges.max() >= len(nodes)):
            raise InputError("particle.edges", f"edges must reference nodes 0..{len(nodes) - 1}")
        if np.any(edges[:, 0] == edges[:, 1]) if len(edges) else False:
            raise InputError("particle.edges", "an edge must join two different nodes")
        for k, poly in enumerate(nets):
            if len(poly) < 3:
                raise InputError(f"particle.nets[{k}]", "a net needs at least 3 vertices")
            if not np.all(np.isfinite(poly)):
                raise InputError(f"particle.nets[{k}]", "every coordinate must be finite")
        cs = self.cross_section
        if not (np.isfinite(cs.a) and np.isfinite(cs.b) and cs.a > 0 and cs.b > 0):
            raise InputError("particle.diameter", f"cross-section sizes must be positive and finite, got {cs.a}, {cs.b}")
        if not (np.isfinite(self.reference_length) and self.reference_length > 0):
            raise InputError("particle.reference_length", f"must be positive, got {self.reference_length}")
        for a in (nodes, edges, *nets):
            a.setflags(write=False)
        object.__setattr__(self, "nodes", nodes)
        object.__setattr__(self, "edges", edges)
        object.__setattr__(self, "nets", nets)
        object.__setattr__(self, "reference_length", float(self.reference_length))

    # -- geometry in design coordinates ------------------------------------

    @property
    def is_round(self) -> bool:
        """True when the exact capsule-chain geometry applies."""
        return self.surface is None and self.cross_section.is_round

    @property
    def thickness(self) -> float:
        """Backbone thickness d [length]."""
        return self.cross_section.thickness

    @cached_property
    def segments(self) -> np.ndarray:
        """(m, 2, 3) float: backbone segments in design coordinates.

        Nodes on no edge (a sphere is one node) appear as zero-length
        segments, so that every engine sees the same balls as the mesh.
        """
        if self.surface is not None:
            return np.zeros((0, 2, 3))
        isolated = np.setdiff1d(np.arange(len(self.nodes)), self.edges.ravel())
        pairs = np.concatenate([self.edges, np.repeat(isolated[:, None], 2, axis=1)])
        return self.nodes[pairs]

    @cached_property
    def segment_lengths(self) -> np.ndarray:
        """(m,) float: edge lengths [length]."""
        return np.linalg.norm(self.segments[:, 1] - self.segments[:, 0], axis=1)

    @property
    def length(self) -> float:
        """Total backbone length [length]."""
        return float(self.segment_lengths.sum())

    @cached_property
    def centroid(self) -> np.ndarray:
        """(3,) float: the reference point, the length-weighted backbone centroid."""
        if self.surface is not None:
            return np.asarray(self.surface.center_mass, dtype=np.float64)
        lengths = self.segment_lengths
        if lengths.sum() > 0:
            mids = self.segments.mean(axis=1)
            return (mids * lengths[:, None]).sum(axis=0) / lengths.sum()
        return self.nodes.mean(axis=0)

    @cached_property
    def net_triangles(self) -> np.ndarray:
        """(t, 3, 3) float: catch nets as triangles, in design coordinates.

        A triangle net is kept as is; a polygon of k > 3 vertices becomes the
        fan of k triangles about its vertex mean, which also triangulates
        non-planar nets (twisted staples).
        """
        tris = []
        for poly in self.nets:
            if len(poly) == 3:
                tris.append(poly[None])
                continue
            c = poly.mean(axis=0)
            nxt = np.roll(poly, -1, axis=0)
            tris.append(np.stack([np.broadcast_to(c, poly.shape), poly, nxt], axis=1))
        return np.concatenate(tris) if tris else np.zeros((0, 3, 3))

    @cached_property
    def net_ids(self) -> np.ndarray:
        """(t,) int: the net each of :attr:`net_triangles` belongs to."""
        counts = [1 if len(p) == 3 else len(p) for p in self.nets]
        return np.repeat(np.arange(len(self.nets)), counts).astype(np.int64)

    @cached_property
    def net_area(self) -> float:
        """Total catch-net area [length^2]."""
        t = self.net_triangles
        if len(t) == 0:
            return 0.0
        return float(0.5 * np.linalg.norm(np.cross(t[:, 1] - t[:, 0], t[:, 2] - t[:, 0]), axis=1).sum())

    # -- body frame ----------------------------------------------------------

    @cached_property
    def body_nodes(self) -> np.ndarray:
        """(n, 3) float: nodes relative to the reference point."""
        return self.nodes - self.centroid

    @cached_property
    def body_segments(self) -> np.ndarray:
        """(m, 2, 3) float: segments in the body frame."""
        return np.ascontiguousarray(self.segments - self.centroid)

    @cached_property
    def body_net_triangles(self) -> np.ndarray:
        """(t, 3, 3) float: net triangles in the body frame."""
        return np.ascontiguousarray(self.net_triangles - self.centroid)

    @cached_property
    def bounding_radius(self) -> float:
        """Radius of the smallest ball about the reference point holding the solid [length]."""
        if self.surface is not None:
            v = np.asarray(self.surface.vertices) - self.centroid
            return float(np.linalg.norm(v, axis=1).max())
        core = float(np.linalg.norm(self.body_nodes, axis=1).max())
        return core + self.cross_section.half_extent

    @cached_property
    def frames(self) -> np.ndarray:
        """(m, 2, 3) float: cross-section axes (u, v) of each edge.

        ``u`` carries the side ``a`` and ``v`` the side ``b`` of a rectangular
        section. The first edge's ``v`` is the normal of the backbone's
        best-fit plane; the frame is then carried from edge to edge across
        each shared node by the mirror in the bisecting (mitre) plane, so
        that neighbouring prisms meet face to face.
        """
        from meshstaple.particle.frames import transport_frames

        return transport_frames(self.nodes, self.edges)

    @cached_property
    def volume(self) -> float:
        """Exact solid volume [length^3].

        Round backbones: the union of capsules, analytic where the joints are
        the only overlaps, otherwise by converged quadrature (see
        :mod:`meshstaple.particle.volume`). Rectangular sections: the volume
        of the exact polyhedral solid (:mod:`meshstaple.particle.solid`).
        Imported surfaces: the surface's volume.
        """
        if self.surface is not None:
            return float(self.surface.volume)
        if self.cross_section.is_round:
            from meshstaple.particle.volume import round_volume

            return round_volume(self.body_segments, 0.5 * self.cross_section.a)
        from meshstaple.particle.solid import rectangle_solid, unit_of

        unit = unit_of(self)
        return float(rectangle_solid(self.scaled(1.0 / unit)).volume()) * unit**3

    # -- poses ---------------------------------------------------------------

    def posed_segments(self, rotations: np.ndarray, translations: np.ndarray) -> np.ndarray:
        """Segments of the particle in a batch of rigid poses.

        Parameters
        ----------
        rotations : (k, 3, 3) float
        translations : (k, 3) float

        Returns
        -------
        (k, m, 2, 3) float
        """
        return _pose(self.body_segments, rotations, translations)

    def scaled(self, factor: float) -> "Particle":
        """The same design with every length multiplied by ``factor``."""
        surface = None
        if self.surface is not None:
            surface = self.surface.copy()
            surface.apply_scale(factor)
        return Particle(
            nodes=self.nodes * factor,
            edges=self.edges,
            cross_section=self.cross_section.scaled(factor),
            nets=tuple(p * factor for p in self.nets),
            reference_length=self.reference_length * factor,
            kind=self.kind,
            surface=surface,
        )


def _pose(points: np.ndarray, rotations: np.ndarray, translations: np.ndarray) -> np.ndarray:
    rotations = np.asarray(rotations, dtype=np.float64).reshape(-1, 3, 3)
    translations = np.asarray(translations, dtype=np.float64).reshape(-1, 3)
    out = np.einsum("kij,...j->k...i", rotations, points)
    return out + translations.reshape((-1,) + (1,) * (points.ndim - 1) + (3,))
