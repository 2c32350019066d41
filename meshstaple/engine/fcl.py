r"""The mesh engine: python-fcl on the triangle meshes of any particle.

Each particle becomes an fcl ``BVHModel`` (OBBRSS) of
:func:`meshstaple.mesh.build.build_mesh` in its body frame. fcl objects are
built once per particle and their transforms are set in place for each pose.

fcl has absolute tolerances inside, so every query runs in a unit of length
``2**round(log2(R_1 + R_2))`` (R the bounding radii): a power of two, so
that rescaling is exact and fcl sees the same numbers, up to rounding, for a
pair at any scale.

Filters before fcl
------------------
Python-level fcl calls cost ~1-30 us each, so poses are first sorted in
compiled code:

* **Bounding spheres.** Nothing meets beyond the sum of the meshes' bounding
  radii about the reference points.
* **Capsule proxies** (particles with a backbone). The mesh lies inside the
  capsule chain of radius :math:`r_\mathrm{out}` and contains the chain of
  radius :math:`r_\mathrm{in}` about the same backbone, where
  :math:`r_\mathrm{out} = \max_f \min_j \max_{v \in f} \operatorname{dist}(v, B_j)`
  (each triangle f lies in the convex capsule of some segment B_j) and
  :math:`r_\mathrm{in}` is the backbone's clearance to the surface (a ball
  about an interior point that does not reach the surface is inside). So
  chains closer than :math:`r_\mathrm{in,1} + r_\mathrm{in,2}` overlap,
  chains farther than :math:`r_\mathrm{out,1} + r_\mathrm{out,2}` do not,
  and fcl is only asked about the thin shell in between; for round sections
  :math:`r_\mathrm{out} - r_\mathrm{in} \approx r (1 - \cos(\pi/n))`.

Overlap
-------
``fcl.collide`` tests triangle intersections, so a particle wholly inside
the other is also tested by a winding number, when the volumes allow it
(a solid cannot hold one of equal or larger volume, up to measure zero).

Time of impact
--------------
Conservative advancement along the direction: from s, the meshes cannot
meet before s + d(s), with d the exact mesh distance (``fcl.distance``),
because every point of particle 2 moves by exactly the translation. The
advance starts where the outer proxies first touch (the exact capsule time
of impact; a miss there is a miss) and stops when
:math:`d < \mathrm{tolerance} \times (R_1 + R_2)` (bounding radii),
reporting :math:`s + d` (never past the contact) and the contact point and
normal from the nearest points of that last query. The default relative
tolerance 1e-7 keeps the normal's rounding error near
:math:`10^{-16}/10^{-7} \approx 10^{-9}` and the distance error below
:math:`10^{-7}` of the size divided by the cosine of the approach angle,
both far below the mesh's own geometric error
:math:`r (1 - \cos(\pi/n))` (:math:`\approx 5\times 10^{-5}` of the size for
the standard staple at n = 32).

``fcl.continuousCollide`` is not used: measured on this project, it misses
6-35% of capsule contacts, misses every mesh-mesh contact, crashes on
shape-versus-mesh pairs and ignores ``toc_err``.

For an initially overlapping pose the distance is 0 and the point and normal
are those of fcl's first triangle-triangle contact (the normal is a triangle
normal, from 1 to 2 only up to sign); if the surfaces do not intersect (one
particle inside the other) the point is particle 2's reference point and the
normal is -u.
"""

from __future__ import annotations

import warnings
import weakref
from dataclasses import dataclass

import numpy as np

from meshstaple._kernels.crossings import CROSSINGS
from meshstaple._kernels.meshes import GROW, build_tree, solid_net_flags
from meshstaple._kernels.overlap import capsule_distances, chain_mesh_clearance, winding_numbers
from meshstaple._kernels.toi import capsule_impact_distances
from meshstaple.engine.backend import (
    ImpactResult,
    NetCrossings,
    OverlapResult,
    as_directions,
    as_poses,
    backbone_segments,
    live_net_triangles,
    named_rule,
    net_crossings,
)
from meshstaple.errors import InputError
from meshstaple.particle.particle import Particle
from meshstaple.schema import SEGMENTS

__all__ = ["MeshBackend", "outer_assignment"]


def _fcl():
    try:
        import fcl
    except ImportError as exc:  # pragma: no cover - depends on the environment
        raise ImportError("the mesh engine needs python-fcl: pip install python-fcl") from exc
    return fcl


@dataclass(frozen=True, eq=False)
class _Model:
    """A particle's mesh, fcl geometry and proxies (body frame, lengths in the query unit)."""

    bvh: object
    triangles: np.ndarray  # (f, 3, 3) float
    reach: float  # largest |vertex| [unit]
    volume: float
    probe: np.ndarray  # (3,) a vertex, for containment tests
    chain: np.ndarray | None  # (m, 2, 3) backbone, or None
    r_out: float
    r_in: float


def outer_assignment(chain: np.ndarray, tris: np.ndarray) -> tuple[float, np.ndarray]:
    """r_out and, per triangle, the segment whose capsule of radius r_out holds it.

    Each triangle goes to the segment of least largest vertex distance; r_out
    is the largest of those distances over the triangles.
    """
    a = chain[:, 0]
    e = chain[:, 1] - a
    ee = np.einsum("ij,ij->i", e, e)
    w = tris[:, :, None, :] - a  # (f, 3, m, 3)
    lam = np.where(ee > 0, np.einsum("fvmi,mi->fvm", w, e) / np.where(ee > 0, ee, 1.0), 0.0)
    lam = np.clip(lam, 0.0, 1.0)
    far = np.linalg.norm(w - lam[..., None] * e, axis=-1).max(axis=1)  # (f, m)
    seg = far.argmin(axis=1)
    return float(far[np.arange(len(far)), seg].max()), seg.astype(np.int64)


def _build_model(p: Particle, mesh, unit: float) -> _Model:
    fcl = _fcl()
    verts = np.ascontiguousarray(mesh.vertices, dtype=np.float64) / unit
    faces = np.ascontiguousarray(mesh.faces, dtype=np.int64)
    bvh = fcl.BVHModel()
    bvh.beginModel(len(verts), len(faces))
    bvh.addSubModel(verts, faces)
    bvh.endModel()
    tris = np.ascontiguousarray(verts[faces])
    chain = None if p.surface is not None else backbone_segments(p)
    r_out = r_in = 0.0
    if chain is not None:
        chain = chain / unit
        r_out = outer_assignment(chain, tris)[0]
        nodes = np.ascontiguousarray(p.body_nodes, dtype=np.float64) / unit
        if (winding_numbers(nodes, tris) > 0.5).all():
            r_in = chain_mesh_clearance(chain, tris)
    return _Model(bvh, tris, float(np.linalg.norm(verts, axis=1).max()), float(abs(mesh.volume)) / unit ** 3,
                  verts[0].copy(), chain, r_out, r_in)


class MeshBackend:
    """Overlap, time of impact and net crossings of meshed particles with python-fcl.

    Parameters
    ----------
    segments : int
        Sides of each cylinder and ball of the meshes (see
        :func:`~meshstaple.mesh.build.build_mesh`).
    tolerance : float
        Conservative advancement stops when the mesh distance falls below
        ``tolerance`` times the sum of the bounding radii.
    max_iterations : int
        Most advancement steps per direction (a grazing approach converges
        slowly); past it a ``RuntimeWarning`` is issued and the safe lower
        bound reached is returned.

    Meshes are built once per particle, fcl models once per particle and
    query unit (kept while the particle lives).
    """

    name = "mesh"

    def __init__(self, segments: int = 32, tolerance: float = 1e-7, max_iterations: int = 10_000):
        segments = SEGMENTS("mesh.segments", segments)
        if not (np.isfinite(tolerance) and 0 < tolerance < 1e-2):
            raise InputError("engine.tolerance", f"must be in (0, 0.01), got {tolerance!r}")
        if not (isinstance(max_iterations, (int, np.integer)) and max_iterations >= 1):
            raise InputError("engine.max_iterations", f"must be a whole number >= 1, got {max_iterations!r}")
        self.segments = int(segments)
        self.tolerance = float(tolerance)
        self.max_iterations = int(max_iterations)
        self._meshes: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()
        self._models: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()
        self._trees: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()

    def prepare(self, p: Particle, unit: float = 1.0) -> _Model:
        """Build (once) the mesh of ``p``, and its fcl model and proxies in ``unit`` [length]."""
        mesh = self._meshes.get(p)
        if mesh is None:
            from meshstaple.mesh.build import build_mesh

            mesh = self._meshes[p] = build_mesh(p, self.segments)
        models = self._models.setdefault(p, {})
        if unit not in models:
            models[unit] = _build_model(p, mesh, unit)
        return models[unit]

    def _pair(self, p1: Particle, p2: Particle) -> tuple[_Model, _Model, float]:
        unit = float(2.0 ** np.round(np.log2(p1.bounding_radius + p2.bounding_radius)))
        return self.prepare(p1, unit), self.prepare(p2, unit), unit

    def _objects(self, m1: _Model, m2: _Model):
        fcl = _fcl()
        return fcl, fcl.CollisionObject(m1.bvh, fcl.Transform()), fcl.CollisionObject(m2.bvh, fcl.Transform())

    # -- overlap -----------------------------------------------------------------

    def overlap(self, p1: Particle, p2: Particle, rotations, translations, with_distance: bool = True) -> OverlapResult:
        """Overlap and surface distance of k poses of particle 2.

        Parameters
        ----------
        p1, p2 : Particle
        rotations : (k, 3, 3) float
        translations : (k, 3) float [length]
        with_distance : bool
            Compute the exact mesh distance of every separated pose (one
            ``fcl.distance`` each). Without it ``distance`` is NaN for
            separated poses, and only poses that the filters cannot decide
            reach fcl.

        Returns
        -------
        OverlapResult
            ``distance`` is 0 for overlapping poses (no penetration depth).
        """
        m1, m2, unit = self._pair(p1, p2)
        rot, tr = as_poses(rotations, translations)
        tr = tr / unit
        hit = self._overlaps(m1, m2, rot, tr)
        dist = np.where(hit, 0.0, np.nan)
        if with_distance:
            fcl, o1, o2 = self._objects(m1, m2)
            request = fcl.DistanceRequest()
            for p in np.flatnonzero(~hit):
                o2.setRotation(rot[p])
                o2.setTranslation(tr[p])
                dist[p] = max(fcl.distance(o1, o2, request, fcl.DistanceResult()), 0.0)
        return OverlapResult(hit, dist * unit)

    def _overlaps(self, m1: _Model, m2: _Model, rot: np.ndarray, tr: np.ndarray) -> np.ndarray:
        k = len(rot)
        hit = np.zeros(k, dtype=bool)
        reach = m1.reach + m2.reach
        idx = np.flatnonzero(np.einsum("ij,ij->i", tr, tr) < reach * reach)
        if m1.chain is not None and m2.chain is not None and len(idx):
            cd = capsule_distances(m1.chain, m2.chain, rot[idx], tr[idx])
            sure = cd < m1.r_in + m2.r_in
            hit[idx[sure]] = True
            idx = idx[~sure & (cd < m1.r_out + m2.r_out)]
        if len(idx) == 0:
            return hit
        fcl, o1, o2 = self._objects(m1, m2)
        request = fcl.CollisionRequest()
        for p in idx:
            o2.setRotation(rot[p])
            o2.setTranslation(tr[p])
            hit[p] = fcl.collide(o1, o2, request, fcl.CollisionResult()) > 0
        rest = idx[~hit[idx]]
        hit[rest] = self._contained(m1, m2, rot[rest], tr[rest])
        return hit

    @staticmethod
    def _contained(m1: _Model, m2: _Model, rot: np.ndarray, tr: np.ndarray) -> np.ndarray:
        """Is one particle wholly inside the other (surfaces disjoint)?"""
        out = np.zeros(len(rot), dtype=bool)
        if len(rot) == 0:
            return out
        if m2.volume < m1.volume:
            x = np.einsum("kij,j->ki", rot, m2.probe) + tr
            near = np.flatnonzero(np.einsum("ij,ij->i", x, x) < m1.reach * m1.reach)
            out[near] = winding_numbers(np.ascontiguousarray(x[near]), m1.triangles) > 0.5
        if m1.volume < m2.volume:
            x = np.einsum("kji,kj->ki", rot, m1.probe - tr)
            near = np.flatnonzero(np.einsum("ij,ij->i", x, x) < m2.reach * m2.reach)
            out[near] |= winding_numbers(np.ascontiguousarray(x[near]), m2.triangles) > 0.5
        return out

    # -- time of impact ------------------------------------------------------------

    def time_of_impact(self, p1: Particle, p2: Particle, rotations, translations, directions) -> ImpactResult:
        """First contact of particle 2 translating along unit ``directions`` (k, 3).

        Conservative advancement on the exact mesh distance, after the
        bounding-sphere and outer-proxy time-of-impact filters (see the
        module docstring); accurate to ``tolerance`` times the size.
        """
        m1, m2, unit = self._pair(p1, p2)
        rot, tr = as_poses(rotations, translations)
        d = as_directions(directions, len(rot))
        tr = tr / unit
        k = len(rot)
        reach = m1.reach + m2.reach
        dist = np.full(k, np.inf)
        point = np.full((k, 3), np.nan)
        normal = np.full((k, 3), np.nan)
        # Exit of the bounding-sphere ray: no contact after it.
        b = np.einsum("ij,ij->i", tr, d)
        disc = b * b - (np.einsum("ij,ij->i", tr, tr) - reach * reach)
        exit_ = np.where(disc >= 0, -b + np.sqrt(np.maximum(disc, 0.0)), -np.inf)
        start = np.where(disc >= 0, np.maximum(-b - np.sqrt(np.maximum(disc, 0.0)), 0.0), np.inf)
        start[exit_ < 0] = np.inf
        if m1.chain is not None and m2.chain is not None:
            live = np.flatnonzero(np.isfinite(start))
            start[live] = capsule_impact_distances(m1.chain, m2.chain, m1.r_out + m2.r_out, reach,
                                                   rot[live], tr[live], d[live])
        todo = np.flatnonzero(np.isfinite(start))
        if len(todo) == 0:
            return ImpactResult(dist, point, normal)
        self._advance(m1, m2, rot, tr, d, start, exit_, todo, dist, point, normal)
        return ImpactResult(dist * unit, point * unit, normal)

    def _advance(self, m1, m2, rot, tr, d, start, exit_, todo, dist, point, normal):
        """Conservative advancement of the poses ``todo`` from ``start``; fills dist, point, normal."""
        reach = m1.reach + m2.reach
        at_zero = todo[start[todo] == 0.0]
        if len(at_zero):
            touching = self._overlaps(m1, m2, rot[at_zero], tr[at_zero])
            for p in at_zero[touching]:
                dist[p], point[p], normal[p] = self._initial_contact(m1, m2, rot[p], tr[p], d[p])
            todo = np.setdiff1d(todo, at_zero[touching])
        fcl, o1, o2 = self._objects(m1, m2)
        request = fcl.DistanceRequest(enable_nearest_points=True)
        tol = self.tolerance * reach
        slow = 0
        for p in todo:
            o2.setRotation(rot[p])
            s = start[p]
            u = d[p]
            t = tr[p]
            for _ in range(self.max_iterations):
                o2.setTranslation(t + s * u)
                res = fcl.DistanceResult()
                gap = fcl.distance(o1, o2, request, res)
                if gap < tol:
                    pa, pb = res.nearest_points
                    n = pb - pa
                    nl = np.linalg.norm(n)
                    dist[p] = s + max(gap, 0.0)
                    point[p] = pa
                    normal[p] = n / nl if nl > 0 else -u
                    break
                s += gap
                if s > exit_[p]:
                    break
            else:
                slow += 1
                dist[p] = s
        if slow:
            warnings.warn(f"conservative advancement did not converge in {self.max_iterations} steps for {slow} "
                          "directions; their distance is a lower bound", RuntimeWarning, stacklevel=3)

    def _initial_contact(self, m1: _Model, m2: _Model, rot, t, u):
        fcl, o1, o2 = self._objects(m1, m2)
        o2.setRotation(rot)
        o2.setTranslation(t)
        res = fcl.CollisionResult()
        fcl.collide(o1, o2, fcl.CollisionRequest(num_max_contacts=1, enable_contact=True), res)
        if res.contacts:
            c = res.contacts[0]
            n = np.asarray(c.normal, dtype=np.float64)
            return 0.0, np.asarray(c.pos, dtype=np.float64), n / np.linalg.norm(n)
        return 0.0, np.asarray(t, dtype=np.float64), -np.asarray(u)

    # -- net crossings -------------------------------------------------------------

    def net_crossings(self, p1: Particle, p2: Particle, rotations, translations, detail: bool = False,
                      crossing: str = "centreline") -> NetCrossings:
        """Branch-net crossings, both ways.

        ``centreline``: the backbones' segments through the nets (the mesh
        plays no part; see :func:`meshstaple.engine.backend.net_crossings`);
        a particle without a backbone (an imported surface) only contributes
        its nets. ``surface``: the branch is the solid, its mesh meeting the
        closed net triangles of the other (exact triangle-pair intervals,
        :mod:`meshstaple._kernels.meshes`); ``detail`` lists centreline
        crossings only.
        """
        if named_rule(CROSSINGS, crossing).name == "centreline":
            return net_crossings(p1, p2, rotations, translations, detail=detail)
        if detail:
            raise InputError("engine.detail", "the solid crossing test lists no crossings; use detail=False")
        rot, tr = as_poses(rotations, translations)
        trees = [self.solid_trees(p) for p in (p1, p2)]
        grow = GROW * (p1.bounding_radius + p2.bounding_radius)
        fwd, bwd = solid_net_flags(trees[0][0], trees[0][1], trees[1][0], trees[1][1], grow, rot, tr)
        return NetCrossings(fwd, bwd)

    def solid_trees(self, p: Particle):
        """Bounding-volume trees of ``p``'s mesh and of its net triangles (body frame, particle units), built once."""
        trees = self._trees.get(p)
        if trees is None:
            trees = self._trees[p] = (build_tree(self.prepare(p).triangles), build_tree(live_net_triangles(p)[0]))
        return trees
