r"""The throw-bounce-tangle model (paper Sec. 3, Eqs. 4-9).

Particle 1 is fixed. Particle 2 is placed with its placement centre on the
sphere of radius :math:`R_{ex}` (Eq. 4) about particle 1's, at a random
orientation; overlapping placements are rejected.

Throw (Eq. 5)
    :math:`\Omega_v` is the solid angle of translation directions along which
    particle 2 hits particle 1, :math:`p_v = \langle \Omega_v / 4\pi\rangle`.
Engagement (Eq. 6)
    A director drawn in :math:`\Omega_v` carries particle 2 to contact; the
    pair is engaged if a branch of 2 crosses a net of 1 and a branch of 1
    crosses a net of 2. :math:`p_e = p_v \langle \Omega_e/\Omega_v \rangle`,
    averaged over throws (``weighting: throw``, each placement weighted by its
    :math:`\Omega_v`) or over placements (``weighting: placement``, Eq. 6 as
    printed).
Bounce (Eq. 7)
    From each engaged contact a bounce direction is drawn in the sector
    :math:`\Omega_b`; it traps if it carries particle 2 further toward the
    corner of the net (see ``trap``). :math:`p_{et} = \langle\Omega_t/\Omega_b\rangle`
    over engaged directors.
Entanglement (Eqs. 8-9)
    :math:`p_t = p_e\, p_{et}` and :math:`\phi_t = \phi\, p_t`.

Each estimate is a product of ratios of the kernel's column means, as the
output registry (:mod:`meshstaple.model.outputs`) names them. docs/model.md
gives the geometric definitions chosen where the paper is vague, and the
alternatives offered as options.
"""

from __future__ import annotations

import math
import weakref
from dataclasses import dataclass

import numpy as np

from meshstaple._kernels import meshes as km
from meshstaple._kernels import tbt as kt
from meshstaple._kernels.bounces import BOUNCES
from meshstaple._kernels.crossings import CROSSINGS
from meshstaple._kernels.engines import Capsules
from meshstaple._kernels.overlap import segment_spheres
from meshstaple._kernels.sampling import AREA, POLAR, chunk_key
from meshstaple._kernels.sums import moment_sums
from meshstaple._kernels.toi import pair_thresholds
from meshstaple._kernels.traps import TRAPS
from meshstaple.engine.backend import BACKENDS, live_net_triangles, named_rule, net_kernel_arrays
from meshstaple.errors import InputError
from meshstaple.model.estimate import Estimate, RunStats
from meshstaple.model.aside import CompileAside
from meshstaple.model.excluded_volume import orientation_bases
from meshstaple.model.montecarlo import Accumulator, Budget, run_chunks
from meshstaple.model.outputs import REGISTRY, TBT_OUTPUTS, needed_stages
from meshstaple.particle.particle import Particle
from meshstaple.schema import Real

__all__ = ["ThrowBounceTangle", "TBTResult", "Placements", "net_corners", "placement_centre", "ratio_product",
           "capsule_pair", "mesh_pair", "tbt_pair", "engine_name", "overlapping", "throw", "engaged", "bounce",
           "NO_NET_OUTPUTS"]

STREAM = 2
# The rule registries' words, which the config declaration offers (model.bounce, model.trap, model.crossing).
BOUNCE = BOUNCES.names
TRAP = TRAPS.names
CROSSING = CROSSINGS.names
# What a particle without catch nets cannot have: it never engages, so p_e = p_t = 0 and p_et is undefined.
NO_NET_OUTPUTS = ("p_e", "p_et", "p_t")
# Director draws per placement of the placement weighting (see docs/model.md, Eq. 6).
DIRECTOR_DRAWS = 256
ORIENTATIONS = ("isotropic", "pancake", "euler")
PLACEMENTS = {"area": AREA, "polar": POLAR}
CENTRES = ("centroid", "box", "crown", "vertex_mean")
THROW_LIMITS = ("none", "r_ex")
# The placement sphere's radius: 0 where V_ex's estimate is 0 (a run of a few samples, all missed), as it is.
R_EX = Real(0.0)


def _choice(key: str, value: str, options) -> str:
    if value not in options:
        raise InputError(key, f"{value!r} is not one of {', '.join(options)}")
    return value


def _stages(outputs) -> dict[str, bool]:
    """The stages the model outputs among ``outputs`` need (:func:`needed_stages`; other names are ignored)."""
    return needed_stages([o for o in outputs if o in REGISTRY])


def ratio_product(acc: Accumulator, ratios) -> Estimate:
    r"""Product of ratios of column means, :math:`\prod_k \bar x_{n_k} / \bar x_{d_k}`, with its delta-method error.

    Parameters
    ----------
    acc : Accumulator
        Sums of the kernel's columns (:data:`meshstaple._kernels.tbt.COLUMNS`).
    ratios : sequence of (str, str)
        (numerator, denominator) column names.

    Returns
    -------
    Estimate
        NaN when a denominator mean is 0 and no factor is exactly 0 (then
        the product is 0: nothing hit, so nothing engaged); the standard
        error is NaN with fewer than two samples.
    """
    col = {name: k for k, name in enumerate(kt.COLUMNS)}
    mean = acc.mean
    cov = acc.covariance_of_mean
    factors = []
    for num, den in ratios:
        x, y = mean[col[num]], mean[col[den]]
        factors.append(x / y if y != 0 else math.nan)
    if any(f == 0 for f in factors):
        factors = [0.0 if math.isnan(f) else f for f in factors]
    if any(math.isnan(f) for f in factors):
        return Estimate(math.nan, math.nan, acc.n)
    value = float(np.prod(factors))
    if acc.n < 2:
        return Estimate(value, math.nan, acc.n)  # no spread from one sample
    grad = np.zeros(len(kt.COLUMNS))
    for k, (num, den) in enumerate(ratios):
        y = mean[col[den]]
        if y == 0:
            continue
        others = float(np.prod([f for j, f in enumerate(factors) if j != k]))
        grad[col[num]] += others / y
        grad[col[den]] -= others * factors[k] / y
    var = float(grad @ cov @ grad)
    return Estimate(value, math.sqrt(max(var, 0.0)), acc.n)


def fibonacci_directions(k: int) -> np.ndarray:
    """k unit vectors of a spherical Fibonacci lattice, (k, 3) float."""
    i = np.arange(k) + 0.5
    z = 1.0 - 2.0 * i / k
    phi = np.pi * (1.0 + 5.0**0.5) * i
    r = np.sqrt(1.0 - z * z)
    return np.ascontiguousarray(np.stack([r * np.cos(phi), r * np.sin(phi), z], axis=1))


def net_corners(particle: Particle) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Enclosed corners of each net and the backbone edges that bound them, in the body frame.

    A net vertex is an enclosed corner when both polygon edges at it run
    along the backbone (the crown-leg joints of a staple, not its leg tips);
    the segments they run along are the corner's edges (for a staple: the
    crown and that leg). A polygon edge runs along the backbone when
    collinear segments cover it, so a leg split by a node (a barb's root)
    bounds its corner whole, as the unsplit leg does. Nets with no such
    vertex (imported meshes) use all their vertices as corners, with no edges.

    Returns
    -------
    corners : (c, 3) float
    net : (c,) int
    edges : (c, k) int
        Indices into ``body_segments`` (k >= 2: the segments of both
        polygon edges), padded with -1; all -1 where a corner has no edge.
    """
    segs = particle.segments
    scale = max(particle.bounding_radius, 1e-300)
    tol = 1e-9 * scale

    def along_backbone(a, b) -> list[int]:
        """The segments that together cover the straight edge from a to b, or []."""
        d = b - a
        dd = d @ d
        spans, members = [], []
        for k, (p, q) in enumerate(segs):
            e = q - p
            ee = e @ e
            if ee == 0:
                continue
            # one segment holding both ends (a net vertex may sit inside a segment)
            if all(np.linalg.norm(p + np.clip((x - p) @ e / ee, 0.0, 1.0) * e - x) <= tol for x in (a, b)):
                return [k]
            if dd == 0 or any(np.linalg.norm(a + ((x - a) @ d / dd) * d - x) > tol for x in (p, q)):
                continue
            t0, t1 = sorted(((p - a) @ d / dd, (q - a) @ d / dd))
            if t1 > 0.0 and t0 < 1.0:
                spans.append((max(t0, 0.0), min(t1, 1.0)))
                members.append(k)
        length = np.sqrt(dd)
        reach = 0.0
        for t0, t1 in sorted(spans):
            if (t0 - reach) * length > tol:  # a gap between the covering segments
                return []
            reach = max(reach, t1)
        return members if spans and (1.0 - reach) * length <= tol else []

    corners, ids, edges = [], [], []
    for k, poly in enumerate(particle.nets):
        found = []
        for j in range(len(poly)):
            prev, here, nxt = poly[j - 1], poly[j], poly[(j + 1) % len(poly)]
            e1, e2 = along_backbone(prev, here), along_backbone(here, nxt)
            if e1 and e2:
                found.append((here, e1 + e2))
        for c, e in found or [(v, [-1, -1]) for v in poly]:
            corners.append(c - particle.centroid)
            ids.append(k)
            edges.append(e)
    width = max([2] + [len(e) for e in edges])
    table = np.full((len(edges), width), -1, dtype=np.int64)
    for row, e in zip(table, edges):
        row[: len(e)] = e
    return (np.ascontiguousarray(np.array(corners).reshape(-1, 3)), np.array(ids, dtype=np.int64),
            np.ascontiguousarray(table))


def placement_centre(particle: Particle, centre: str) -> np.ndarray:
    """The point of a particle that the placement sphere joins, in its body frame, (3,) float.

    ``centroid``: the reference point (length-weighted backbone centroid);
    ``box``: the centre of the backbone's bounding box (of the surface's,
    for an imported surface without backbone); ``crown``: the midpoint of
    the crown edge (:func:`meshstaple.particle.orient.crown_edge`);
    ``vertex_mean``: the mean of the backbone nodes.
    """
    _choice("model.placement_centre", centre, CENTRES)
    if centre == "centroid":
        return np.zeros(3)
    if centre == "box":
        pts = particle.body_segments.reshape(-1, 3)
        if len(pts) == 0 and particle.surface is not None:
            pts = np.asarray(particle.surface.vertices) - particle.centroid
        if len(pts) == 0:
            pts = particle.body_nodes
        return 0.5 * (pts.min(axis=0) + pts.max(axis=0))
    if centre == "vertex_mean":
        if len(particle.body_nodes) == 0:
            raise InputError("model.placement_centre", f"'vertex_mean' needs backbone nodes; {particle.kind!r} has none")
        return particle.body_nodes.mean(axis=0)
    from meshstaple.particle.orient import crown_edge

    if len(particle.edges) == 0:
        raise InputError("model.placement_centre", f"'crown' needs a backbone edge; {particle.kind!r} has none")
    return particle.body_nodes[particle.edges[crown_edge(particle)]].mean(axis=0)


def _body(particle: Particle) -> kt.Body:
    segs = np.ascontiguousarray(particle.body_segments, dtype=np.float64)
    tris, idx = live_net_triangles(particle)
    corners, corner_net, corner_edges = net_corners(particle)
    return kt.Body(segs, segment_spheres(segs), tris, np.ascontiguousarray(particle.net_ids[idx]), corners, corner_net,
                   corner_edges, 0.5 * float(particle.cross_section.a), float(particle.bounding_radius))


def capsule_pair(particle: Particle, crossing: str = "centreline", other: Particle | None = None) -> kt.Pair:
    """The kernel arrays of a pair of round particles (:class:`meshstaple._kernels.tbt.Pair`).

    Particle 1 is ``particle``; particle 2 is ``other``, by default a copy of it.
    """
    second = particle if other is None else other
    for p in (particle, second):
        if not p.is_round:
            raise InputError("sampling.backend",
                             "the throw-bounce-tangle model needs the exact capsule engine (round cross-section)")
    one = _body(particle)
    two = one if other is None else _body(second)
    _, _, _, _, reach_f, reach_b, rule, radius_f, radius_b = net_kernel_arrays(particle, second, crossing)
    rho = one.radius + two.radius
    return kt.Pair(one, two, rho, one.bounding + two.bounding, pair_thresholds(one.segs, two.segs, rho), reach_f,
                   reach_b, rule, radius_f, radius_b, 1e-9 * max(one.bounding, two.bounding), Capsules())


# Corner-following trap rules: they track a backbone branch's crossing point through the net.
CORNER_TRAPS = ("corner", "wedged", "sector")
# The mesh engine's contact normal on a round design (sampling.mesh_normals): the round wire's, or the facet's.
MESH_NORMALS = ("wire", "facets")
_MESH_PAIRS: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def solid_branches(particle: Particle, crossing: str) -> bool:
    """Does the mesh engine test the solid itself against the nets (``surface``, or a surface without backbone)?"""
    return named_rule(CROSSINGS, crossing).name == "surface" or len(particle.edges) == 0


def mesh_pair(particle: Particle, crossing: str = "centreline", segments: int = 32, progress=None,
              normals: str = "wire") -> kt.Pair:
    """The kernel arrays of a pair of copies of any particle on the mesh engine (:mod:`meshstaple._kernels.meshes`).

    The mesh is :func:`meshstaple.mesh.build.build_mesh` at ``segments``
    (the surface itself for ``kind: mesh``); the branches are the backbone's
    centrelines for ``crossing: centreline`` on a design with a backbone and
    the solid otherwise (:func:`solid_branches`). Cached per particle,
    crossing, segments and normals.

    ``normals`` (``sampling.mesh_normals``): ``wire``, a round design's
    contact normal is the round wire's (the capsule frame of the touching
    triangles' backbone segments, see
    :func:`~meshstaple._kernels.meshes.mesh_contact_frame`); ``facets``, the
    normal of the mesh's piece. Meshes of other sections are exact and
    ``kind: mesh`` has no wire: their normals are the pieces' either way.

    ``progress``, if given, is called as ``progress(done, total)`` in
    triangles while the pair is built: (0, the mesh's triangle estimate)
    before the mesh, then the mesh's and nets' triangles placed in their
    trees (:func:`~meshstaple._kernels.meshes.build_tree`) out of their
    number after subdivision. A cached pair reports nothing.
    """
    normals = _choice("sampling.mesh_normals", normals, MESH_NORMALS)
    key = (named_rule(CROSSINGS, crossing).name, int(segments), normals)
    cached = _MESH_PAIRS.setdefault(particle, {})
    if key in cached:
        return cached[key]
    from meshstaple.engine.fcl import MeshBackend, outer_assignment
    from meshstaple.mesh.build import triangle_estimate

    tell = progress if progress is not None else (lambda done, total: None)
    tell(0, triangle_estimate(particle, segments))
    model = MeshBackend(segments=segments).prepare(particle)
    tris = np.ascontiguousarray(model.triangles)
    body = _body(particle)
    bounding = max(float(body.bounding), float(np.linalg.norm(tris.reshape(-1, 3), axis=1).max()))
    body = body._replace(bounding=bounding)
    solid = solid_branches(particle, crossing)
    if solid:
        rule, radius = named_rule(CROSSINGS, "centreline").params(), 0.0
        nets = body.tris.reshape(-1, 3)
        reach = bounding + (float(np.linalg.norm(nets, axis=1).max()) if len(nets) else 0.0)
        reach_f = reach_b = reach
    else:
        reach_f, reach_b, rule, radius = net_kernel_arrays(particle, particle, crossing)[4:8]
    segs = body.segs
    r_in = r_out = 0.0
    segment = None
    if model.chain is not None and len(segs) and len(tris):
        r_out, segment = outer_assignment(segs, tris)
        r_in = float(model.r_in)
    # pieces no longer than the section (or 1/16 of a surface's size) keep the tree local
    tris, segment = km.subdivide(tris, 2.0 * r_out if r_out > 0 else bounding / 8.0, segment)
    segment = segment if r_out > 0 else None
    total = len(tris) + len(body.tris)
    tell(0, total)
    tree = km.build_tree(tris, segment, progress=lambda done, _: tell(done, total))
    tri_segment = (np.ascontiguousarray(segment[tree.order]) if segment is not None
                   else np.full(len(tree.tris), -1, dtype=np.int64))
    net_tree = km.build_tree(body.tris, progress=lambda done, _: tell(len(tris) + done, total))
    engine = km.Meshes(tree, tri_segment, net_tree, solid, r_in, r_out,
                       pair_thresholds(segs, segs, 2.0 * r_in), pair_thresholds(segs, segs, 2.0 * r_out),
                       km.GROW * bounding, normals == "wire" and particle.is_round and segment is not None)
    rho = 2.0 * body.radius
    pair = kt.Pair(body, body, rho, 2.0 * bounding, pair_thresholds(segs, segs, rho), reach_f, reach_b, rule, radius,
                   radius, 1e-9 * bounding, engine)
    cached[key] = pair
    return pair


def engine_name(particle: Particle, backend: str) -> str:
    """The engine that ``sampling.backend`` picks for the model's pair: ``auto`` is capsule for round designs."""
    _choice("sampling.backend", backend, BACKENDS)
    if backend == "auto":
        return "capsule" if particle.is_round else "mesh"
    if backend == "capsule" and not particle.is_round:
        raise InputError("sampling.backend", f"the capsule engine needs round particles; {particle.kind!r} is not "
                                             "round (use backend 'mesh' or 'auto')")
    return backend


def tbt_pair(particle: Particle, crossing: str = "centreline", backend: str = "auto", segments: int = 32,
             progress=None, normals: str = "wire") -> kt.Pair:
    """The kernel arrays of the pair on the engine ``backend`` picks (:func:`capsule_pair` or :func:`mesh_pair`).

    ``progress(done, total)``: the mesh pair's build (:func:`mesh_pair`); capsule pairs report nothing.
    ``normals``: the mesh engine's contact normals (:func:`mesh_pair`).
    """
    if engine_name(particle, backend) == "capsule":
        return capsule_pair(particle, crossing)
    return mesh_pair(particle, crossing, segments, progress, normals)


def _pose(rotation, position):
    return (np.ascontiguousarray(rotation, dtype=np.float64),
            np.ascontiguousarray(np.asarray(position, dtype=np.float64).reshape(3)))


def overlapping(particle: Particle, rotation: np.ndarray, position: np.ndarray) -> bool:
    """Placement test (stage 2): does particle 2 at this pose overlap particle 1?"""
    return bool(kt.overlaps_at(capsule_pair(particle), *_pose(rotation, position)))


def throw(particle: Particle, rotation: np.ndarray, position: np.ndarray, directions: np.ndarray,
          limit: float = math.inf) -> np.ndarray:
    """Throw stage (Eq. 5) for one placement: distance to contact per direction.

    Parameters
    ----------
    particle : Particle
        Both particles of the pair; particle 1 sits at the origin of its body frame.
    rotation : (3, 3) float
        Orientation of particle 2 in particle 1's frame.
    position : (3,) float
        Reference point of particle 2 [length].
    directions : (K, 3) float
        Unit translation directions of particle 2.
    limit : float
        Longest throw that counts (``model.throw_limit``) [length].

    Returns
    -------
    (K,) float
        Translation to first contact [length]; inf where particle 2 misses,
        so ``isfinite`` marks the directions of Omega_v.
    """
    dirs = np.ascontiguousarray(np.asarray(directions, dtype=np.float64).reshape(-1, 3))
    return kt.throw_distances(capsule_pair(particle), *_pose(rotation, position), dirs, float(limit))


def engaged(particle: Particle, rotation: np.ndarray, position: np.ndarray, crossing: str = "centreline") -> bool:
    """Engagement test (Sec. 3, Eq. 6) of a posed pair.

    True when a branch of particle 2 crosses a net of particle 1 and a branch
    of particle 1 crosses a net of particle 2 (``crossing``: centrelines, or
    the branches as solid wires).
    """
    return bool(kt.engaged_at(capsule_pair(particle, crossing), *_pose(rotation, position))[0])


def bounce(particle: Particle, rotation: np.ndarray, position: np.ndarray, directions: np.ndarray,
           trap: str = "blocked", crossing: str = "centreline") -> np.ndarray:
    """Bounce stage (Eq. 7): which bounce directions trap an engaged pair.

    Parameters
    ----------
    directions : (B, 3) float
        Bounce directions of particle 2 (Omega_b is the caller's choice).
    trap : str
        A rule of :data:`meshstaple._kernels.traps.TRAPS`; see :class:`ThrowBounceTangle`.

    Returns
    -------
    (B,) bool
        All False if the pair is not engaged.
    """
    dirs = np.ascontiguousarray(np.asarray(directions, dtype=np.float64).reshape(-1, 3))
    rule = named_rule(TRAPS, trap).params()
    return kt.traps_at(capsule_pair(particle, crossing), rule, *_pose(rotation, position), dirs)


@dataclass(frozen=True)
class TBTResult:
    r"""Result of :meth:`ThrowBounceTangle.run`.

    Attributes
    ----------
    probabilities : dict of str to Estimate
        The requested p_v, p_e, p_et, p_t (Eqs. 5-8).
    stats : RunStats
        Placements drawn (accepted and rejected), seed, wall time.
    accepted : int
        Placements that did not overlap.
    rejection_rate : float
        Fraction of placements rejected for overlapping.
    undirected : float
        Placement weighting only: fraction of accepted placements whose
        :data:`DIRECTOR_DRAWS` director draws all missed. They count with
        :math:`\Omega_e/\Omega_v = 0`; this fraction bounds the bias of
        :math:`\langle\Omega_e/\Omega_v\rangle` from the cap (0 otherwise).
    """

    probabilities: dict
    stats: RunStats
    accepted: int
    rejection_rate: float
    undirected: float = 0.0

    def density(self, phi: Estimate) -> Estimate:
        r"""Entanglement density :math:`\phi_t = \phi\, p_t` (Eq. 9), errors in quadrature."""
        p_t = self.probabilities["p_t"]
        value = phi.value * p_t.value
        rel = math.hypot(phi.rse, p_t.rse) if value != 0 else 0.0
        se = abs(value) * rel if value != 0 else phi.value * p_t.stderr
        return Estimate(value, se, p_t.n_samples)


@dataclass(frozen=True)
class Placements:
    """Sampled placements in detail (:meth:`ThrowBounceTangle.placements`).

    Attributes
    ----------
    rows : (n, len(COLUMNS)) float
        The model's per-placement columns (:data:`meshstaple._kernels.tbt.COLUMNS`).
    detail : dict of str to ndarray
        Per followed throw, the columns of :data:`meshstaple._kernels.tbt.DETAIL`.
    """

    rows: np.ndarray
    detail: dict

    def pose(self, k: int) -> tuple[np.ndarray, np.ndarray]:
        """Rotation (3, 3) and placement position (3,) of detail row k."""
        d = self.detail
        rot = np.array([[d[f"r{a}{b}"][k] for b in range(3)] for a in range(3)])
        return rot, np.array([d["x"][k], d["y"][k], d["z"][k]])

    def vector(self, k: int, prefix: str) -> np.ndarray:
        """A (3,) vector of detail row k: ``u`` (throw), ``p`` (contact), ``n`` (normal), ``b`` (bounce)."""
        return np.array([self.detail[prefix + a][k] for a in "xyz"])


class ThrowBounceTangle:
    """The throw-bounce-tangle model of a pair of identical particles.

    Parameters
    ----------
    orientation : {"isotropic", "pancake", "euler"}
        ``euler`` is the implementation hypothesis of uniform ZYZ Euler angles.
    pancake_rule : {"symmetric", "minimum"}
    directions : int
        Throw directions per placement: 1 draws one uniform direction
        (unbiased), K > 1 a randomly turned spherical Fibonacci set of K.
    bounce : {"hemisphere", "reflection_cone", "normal_cone"}
        Omega_b: the hemisphere of directions leaving the contact
        (u . n >= 0); the cone of half-angle ``bounce_cone`` about the mirror
        reflection of the throw direction, within that hemisphere; or the
        cone of half-angle ``bounce_cone`` about the contact normal.
    bounce_cone : float
        Half-angle of the cones [degrees].
    trap : {"blocked", "corner", "wedged", "sector"}
        Omega_t, see :mod:`meshstaple._kernels.traps`.
    placement_centre : {"centroid", "box", "crown", "vertex_mean"}
        The point of each particle that the placement sphere (Eq. 4) joins
        (:func:`placement_centre`).
    weighting : {"throw", "placement"}
        Eq. 6 averaged over throws (each placement weighted by Omega_v) or
        over placements, as printed (a director drawn uniformly in Omega_v of
        each placement by drawing uniform directions until one hits, at most
        :data:`DIRECTOR_DRAWS`).
    crossing : {"centreline", "surface"}
        A branch crosses a net with its centreline, or as the solid wire of
        radius d/2 (touching or piercing it).
    placement : {"area", "polar"}
        Placement point area-uniform on the sphere, or uniform in the
        spherical angles (implementation hypothesis).
    throw_limit : {"none", "r_ex"}
        A throw hits only when contact happens within this distance.
    backend : {"auto", "capsule", "mesh"}
        The engine of every stage (``auto``: capsules for round designs,
        meshes otherwise; see :func:`tbt_pair`).
    segments : int
        Sides of the meshes' cylinders and balls (mesh engine).
    mesh_normals : {"wire", "facets"}
        The mesh engine's contact normal on a round design: the round wire's
        or the mesh piece's (:func:`mesh_pair`).
    """

    def __init__(
        self,
        orientation: str = "isotropic",
        pancake_rule: str = "symmetric",
        directions: int = 1,
        bounce: str = "normal_cone",
        bounce_cone: float = 45.0,
        trap: str = "sector",
        placement_centre: str = "box",
        weighting: str = "throw",
        crossing: str = "centreline",
        placement: str = "area",
        throw_limit: str = "none",
        backend: str = "auto",
        segments: int = 32,
        mesh_normals: str = "wire",
    ):
        named_rule(BOUNCES, bounce)
        named_rule(TRAPS, trap)
        self.orientation = _choice("model.orientation", orientation, ORIENTATIONS)
        self.placement_centre = _choice("model.placement_centre", placement_centre, CENTRES)
        self.weighting = _choice("model.weighting", weighting, kt.WEIGHTINGS)
        self.crossing = named_rule(CROSSINGS, crossing).name
        self.placement = _choice("model.placement", placement, tuple(PLACEMENTS))
        self.throw_limit = _choice("model.throw_limit", throw_limit, THROW_LIMITS)
        self.pancake_rule = pancake_rule
        self.directions = int(directions)
        self.bounce = bounce
        self.bounce_cone = float(bounce_cone)
        self.trap = trap
        self.backend = _choice("sampling.backend", backend, BACKENDS)
        self.segments = int(segments)
        self.mesh_normals = _choice("sampling.mesh_normals", mesh_normals, MESH_NORMALS)

    @classmethod
    def from_spec(cls, model, sampling) -> "ThrowBounceTangle":
        """Build from the config's model and sampling sections."""
        return cls(model.orientation, model.pancake_rule, sampling.directions, model.bounce, model.bounce_cone,
                   model.trap, model.placement_centre, model.weighting, model.crossing, model.placement,
                   model.throw_limit, sampling.backend, sampling.segments, sampling.mesh_normals)

    def _bounce_rule(self):
        rule = named_rule(BOUNCES, self.bounce)
        if rule.params._fields:
            return rule, rule.params(math.cos(math.radians(self.bounce_cone)))
        return rule, rule.params()

    def check(self, particle: Particle) -> str:
        """The engine this model runs ``particle`` on, after the checks that need no geometry.

        Raises
        ------
        InputError
            ``sampling.backend``: ``capsule`` for a particle that is not
            round. ``model.trap``: a corner-following rule (corner, wedged,
            sector) with the solid as the branch on the mesh engine, which
            has no branch centreline to follow (for a particle with catch nets).
        """
        engine = engine_name(particle, self.backend)
        # a particle without catch nets never engages, so its trap rule is never asked
        if engine == "mesh" and self.trap in CORNER_TRAPS and particle.nets and solid_branches(particle,
                                                                                               self.crossing):
            raise InputError("model.trap", f"{self.trap!r} follows a branch's centreline through the net; on the mesh "
                             "engine the branch of this run is the solid (crossing 'surface' or a surface without "
                             "backbone): use trap 'blocked'")
        return engine

    def pair(self, particle: Particle, progress=None) -> kt.Pair:
        """The kernel arrays of the pair on this model's engine (:meth:`check` first; ``progress``: :func:`tbt_pair`)."""
        self.check(particle)
        return tbt_pair(particle, self.crossing, self.backend, self.segments, progress, self.mesh_normals)

    def kernel_arguments(self, particle: Particle, r_ex: float, outputs=("p_v", "p_e", "p_et", "p_t"),
                         build_progress=None):
        """The kernel arguments (pair, sampling, director, bounce rule, trap rule) of a run.

        What :func:`meshstaple._kernels.tbt.tbt_samples` takes before the
        chunk key and size; ``outputs`` decides which stages run;
        ``build_progress(done, total)`` follows the pair's build (:meth:`pair`).
        ``r_ex`` must be finite and not negative (:class:`InputError` keyed ``r_ex``).
        """
        r_ex = R_EX("r_ex", r_ex)
        pair = self.pair(particle, build_progress)
        stages = _stages(outputs)
        mode, bases = orientation_bases(particle, particle, self.orientation, self.pancake_rule)
        bounce_rule, bounce_params = self._bounce_rule()
        smp = kt.Sampling(
            float(r_ex), placement_centre(particle, self.placement_centre), mode, bases, PLACEMENTS[self.placement],
            fibonacci_directions(self.directions), float(r_ex) if self.throw_limit == "r_ex" else math.inf,
            stages["engage"], stages["bounce"], kt.counter_layout(self.directions, bounce_rule.uniforms))
        director = kt.director_layout(self.directions, DIRECTOR_DRAWS) if self.weighting == "placement" else None
        return pair, smp, director, bounce_params, named_rule(TRAPS, self.trap).params()

    def compile(self, particle: Particle, outputs: tuple[str, ...] = ("p_v", "p_e", "p_et", "p_t"),
                stages: tuple[str, ...] = kt.STAGES) -> None:
        """Compile (or load from the cache) the kernels :meth:`run` calls for ``outputs``, running none.

        ``stages``: of :data:`meshstaple._kernels.tbt.STAGES`; the chunks'
        sums (:func:`~meshstaple._kernels.sums.moment_sums`) are compiled
        with any of them. The job of a first run's helper process
        (:mod:`meshstaple.model.aside`), on :meth:`aside_stages`.
        """
        kt.compile_stages(*self.kernel_arguments(particle, 1.0, outputs), stages=stages)
        moment_sums(np.zeros((0, len(kt.COLUMNS))))

    @staticmethod
    def aside_stages(outputs: tuple[str, ...]) -> tuple[str, ...]:
        """The stages a first run's helper compiles while the run compiles V_ex and the others.

        The trap stage where ``outputs`` need it, else the placement stages.
        The trap stage calls the placement stages' first contact and
        crossing test, and the helper compiles those first, with the
        placement stages' contact frame
        (:func:`~meshstaple._kernels.tbt.compile_ahead`), so the run,
        compiling the placement stages meanwhile, loads them from the
        helper's cache; the other way round each process compiled most of
        them (measured in docs/performance.md, "First run").
        """
        return ("trap",) if _stages(outputs)["bounce"] else ("placement",)

    def run(
        self,
        particle: Particle,
        r_ex: float,
        *,
        seed: int = 1,
        budget: Budget = Budget(samples=100000, chunk=4096),
        outputs: tuple[str, ...] = ("p_v", "p_e", "p_et", "p_t"),
        progress=None,
        build_progress=None,
        helper: CompileAside | None = None,
    ) -> TBTResult:
        """Estimate the requested probabilities of Eqs. 5-8.

        Parameters
        ----------
        particle : Particle
            The design, on the engine :attr:`backend` picks (capsule for
            round designs, mesh otherwise, :func:`engine_name`).
        r_ex : float
            Radius of the placement sphere [length], Eq. 4: finite and not negative
            (0 where the V_ex estimate is 0, from a run of a few samples).
        seed : int
        budget : Budget
            ``samples`` counts placements, accepted or not. A target leaves
            out the outputs a particle without catch nets cannot have
            (:data:`NO_NET_OUTPUTS`: nothing engages), and stops as
            ``unreachable`` when after the first chunks no placement was
            accepted.
        outputs : tuple of str
            Which of p_v, p_e, p_et, p_t (phi_t needs p_t) to estimate; the
            engagement and bounce stages run only when needed.
        progress : callable, optional
            ``progress(placements, rse)`` after each chunk.
        build_progress : callable, optional
            ``build_progress(done, total)`` in triangles while a mesh pair is
            built (:func:`mesh_pair`), before the first chunk.
        helper : CompileAside, optional
            A helper process armed to compile the stages :meth:`aside_stages`
            names (``helper=CompileAside(model.compile, particle, outputs,
            model.aside_stages(outputs))``): this process compiles the other
            stages, then waits for it, so that on a first run the stages
            compile on two cores. No effect on the numbers.

        Raises
        ------
        InputError
            ``r_ex`` not finite or negative; the rules of :meth:`pair`.
        """
        args = self.kernel_arguments(particle, r_ex, outputs, build_progress)
        wanted = [o for o in TBT_OUTPUTS if o in outputs or (o == "p_t" and "phi_t" in outputs)]
        wanted = [o for o in wanted if REGISTRY[o].ratios]
        waiting = [helper] if helper is not None else []
        own = tuple(s for s in kt.STAGES if s not in self.aside_stages(outputs))

        def kernel(key, n):
            if waiting:  # the first chunk, where compiling is counted: this process's stages, then the helper's
                kt.compile_stages(*args, stages=own)  # a compile here starts the helper, if none started
                waiting.pop().wait()
            return kt.tbt_samples(*args, key, n)

        def estimates(acc):
            return {o: ratio_product(acc, REGISTRY[o].ratios) for o in wanted}

        never = set(NO_NET_OUTPUTS) if not particle.nets else set()

        def rse(acc):
            values = [e.rse for o, e in estimates(acc).items() if o not in never]
            return max(values) if values else 0.0

        def unreachable(acc):
            return acc.s1[kt.ACCEPTED] == 0  # every placement overlapped: nothing can be estimated

        acc, stats = run_chunks(kernel, len(kt.COLUMNS), seed, budget, rse=rse, stream=STREAM, progress=progress,
                                unreachable=unreachable)
        mean = acc.mean
        accepted = int(round(acc.s1[kt.ACCEPTED]))
        rejection = 1.0 - accepted / acc.n if acc.n else math.nan
        undirected = float(mean[kt.UNDIRECTED] / mean[kt.ACCEPTED]) if mean[kt.ACCEPTED] else 0.0
        return TBTResult(estimates(acc), stats, accepted, rejection, undirected)

    def placements(self, particle: Particle, r_ex: float, *, seed: int = 1, chunk: int = 4096, index: int = 0,
                   first: int = 0, count: int = 256,
                   outputs: tuple[str, ...] = ("p_v", "p_e", "p_et", "p_t")) -> Placements:
        """The placements ``first .. first + count - 1`` of chunk ``index`` of a run, in detail.

        They are exactly the placements that :meth:`run` with the same seed
        and ``budget.chunk == chunk`` draws (same kernels, counters and
        sectors), so what they show is what the model counts.
        """
        count = max(0, min(count, chunk - first))
        args = self.kernel_arguments(particle, r_ex, outputs)
        rows, detail = kt.tbt_detail(*args, chunk_key(seed, index, STREAM), first, count)
        return Placements(rows, {name: detail[:, k] for k, name in enumerate(kt.DETAIL)})
