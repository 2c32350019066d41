r"""The collision-engine protocol, its result types and :func:`get_backend`.

Every query has particle 1 fixed at the identity of its body frame and
particle 2 in k poses given as rotations (k, 3, 3) and translations (k, 3),
:math:`x_\mathrm{world} = R\, x_\mathrm{body} + t`. Results are in particle
1's body frame. Lengths are in the particles' units [length].

Two engines implement :class:`Backend`:

* ``capsule`` (:class:`~meshstaple.engine.capsule.CapsuleBackend`): exact
  capsule chains, for round cross-sections;
* ``mesh`` (:class:`~meshstaple.engine.fcl.MeshBackend`): python-fcl on the
  triangle meshes of :func:`meshstaple.mesh.build.build_mesh`, for any
  particle.

Net crossings depend only on backbones and nets, so both engines share
:func:`net_crossings`.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np

from meshstaple._kernels import nets as _nets
from meshstaple._kernels.crossings import CROSSINGS
from meshstaple._kernels.rules import UnknownRule
from meshstaple._kernels.rotations import rotation_errors
from meshstaple.errors import InputError
from meshstaple.particle.particle import Particle

__all__ = [
    "Backend",
    "Crossings",
    "ImpactResult",
    "NetCrossings",
    "OverlapResult",
    "as_directions",
    "as_poses",
    "backbone_segments",
    "get_backend",
    "branch_radius",
    "live_net_triangles",
    "named_rule",
    "net_crossings",
    "net_kernel_arrays",
]

BACKENDS = ("auto", "capsule", "mesh")
# Largest accepted deviation of a rotation from orthonormality, and of a
# direction from unit length.
ROTATION_TOLERANCE = 1e-9
DIRECTION_TOLERANCE = 1e-9
# Triangles with area below this fraction of |e1| |e2| are degenerate.
DEGENERATE_TRIANGLE = 1e-12


def _frozen(*arrays):
    for a in arrays:
        if a is not None:
            a.setflags(write=False)


@dataclass(frozen=True)
class OverlapResult:
    """Overlap of k poses.

    Attributes
    ----------
    overlap : (k,) bool
        The solids share interior points (surface distance < 0).
    distance : (k,) float
        Surface distance [length]: > 0 apart, 0 touching. For capsule chains
        it is negative when they overlap (centreline distance - r1 - r2, a
        penetration-depth proxy); the mesh engine reports 0 for every
        overlapping pose.
    """

    overlap: np.ndarray
    distance: np.ndarray

    def __post_init__(self):
        _frozen(self.overlap, self.distance)


@dataclass(frozen=True)
class ImpactResult:
    """First contact of particle 2 translating along unit directions.

    Attributes
    ----------
    distance : (k,) float
        Translation s >= 0 to first contact [length]; 0 if the pose already
        touches or overlaps, +inf if particle 2 never meets particle 1.
    point : (k, 3) float
        Contact point on particle 1's surface, at the contact pose (NaN on a
        miss) [length].
    normal : (k, 3) float
        Unit contact normal from particle 1 to particle 2 (NaN on a miss).
    """

    distance: np.ndarray
    point: np.ndarray
    normal: np.ndarray

    def __post_init__(self):
        _frozen(self.distance, self.point, self.normal)

    @property
    def hit(self) -> np.ndarray:
        """(k,) bool: particle 2 meets particle 1."""
        return np.isfinite(self.distance)


@dataclass(frozen=True)
class Crossings:
    """A table of n segment-net crossings.

    Attributes
    ----------
    pose : (n,) int
        Index of the pose.
    segment : (n,) int
        Backbone segment (edge index) of the crossing particle.
    triangle : (n,) int
        Index into the netted particle's ``net_triangles``.
    net : (n,) int
        Net of the netted particle (index into its ``nets``).
    point : (n, 3) float
        Crossing point in particle 1's body frame [length]; for surface
        crossings, where the segment's line meets the triangle's plane (NaN
        for a segment parallel to it).

    A segment through an edge shared by two triangles of one net is listed
    once for each triangle.
    """

    pose: np.ndarray
    segment: np.ndarray
    triangle: np.ndarray
    net: np.ndarray
    point: np.ndarray

    def __post_init__(self):
        _frozen(self.pose, self.segment, self.triangle, self.net, self.point)

    def __len__(self) -> int:
        return len(self.pose)


@dataclass(frozen=True)
class NetCrossings:
    """Net crossings of k poses (paper, Sec. 3: reciprocal engagement).

    Attributes
    ----------
    forward : (k,) bool
        Some segment of particle 2 crosses some net of particle 1.
    backward : (k,) bool
        Some segment of particle 1 crosses some net of particle 2.
    forward_hits, backward_hits : Crossings or None
        Every crossing, when asked for with ``detail=True``.
    """

    forward: np.ndarray
    backward: np.ndarray
    forward_hits: Crossings | None = None
    backward_hits: Crossings | None = None

    def __post_init__(self):
        _frozen(self.forward, self.backward)

    @property
    def engaged(self) -> np.ndarray:
        """(k,) bool: both conditions of engagement hold."""
        return self.forward & self.backward


@runtime_checkable
class Backend(Protocol):
    """A collision engine for a pair of particles (see the module docstring)."""

    name: str

    def overlap(self, p1: Particle, p2: Particle, rotations, translations) -> OverlapResult:
        """Overlap and surface distance of k poses."""
        ...

    def time_of_impact(self, p1: Particle, p2: Particle, rotations, translations, directions) -> ImpactResult:
        """First contact of particle 2 translating along unit directions (k, 3)."""
        ...

    def net_crossings(self, p1: Particle, p2: Particle, rotations, translations, detail: bool = False,
                      crossing: str = "centreline") -> NetCrossings:
        """Which branches cross which nets, both ways (``crossing``: centreline or solid wire)."""
        ...


def get_backend(name: str, p1: Particle, p2: Particle, segments: int = 32) -> Backend:
    """The engine ``name`` for the pair (p1, p2).

    Parameters
    ----------
    name : {"auto", "capsule", "mesh"}
        ``auto`` is ``capsule`` when both particles are round (exact) and
        ``mesh`` otherwise.
    p1, p2 : Particle
    segments : int
        Sides of each cylinder and ball of the meshes (mesh engine only).

    Raises
    ------
    InputError
        Unknown name, or ``capsule`` for a particle that is not round.
    """
    if name not in BACKENDS:
        raise InputError("sampling.backend", f"{name!r} is not one of {', '.join(BACKENDS)}")
    if name == "auto":
        name = "capsule" if p1.is_round and p2.is_round else "mesh"
    if name == "capsule":
        from meshstaple.engine.capsule import CapsuleBackend

        backend = CapsuleBackend()
    else:
        from meshstaple.engine.fcl import MeshBackend

        backend = MeshBackend(segments=segments)
    backend.prepare(p1)
    backend.prepare(p2)
    return backend


# -- argument checks shared by the engines ----------------------------------------


def as_poses(rotations, translations) -> tuple[np.ndarray, np.ndarray]:
    """Validate k poses; returns float64 C-contiguous (k, 3, 3) and (k, 3).

    A single pose may be given as (3, 3) and (3,). Raises ``InputError`` on
    bad shapes, non-finite values or matrices that are not rotations
    (within :data:`ROTATION_TOLERANCE`).
    """
    rot = np.ascontiguousarray(rotations, dtype=np.float64)
    tr = np.ascontiguousarray(translations, dtype=np.float64)
    if rot.shape == (3, 3):
        rot = rot[None]
    if tr.shape == (3,):
        tr = tr[None]
    if rot.ndim != 3 or rot.shape[1:] != (3, 3):
        raise InputError("engine.rotations", f"must have shape (k, 3, 3), got {rot.shape}")
    if tr.ndim != 2 or tr.shape[1] != 3:
        raise InputError("engine.translations", f"must have shape (k, 3), got {tr.shape}")
    if len(rot) != len(tr):
        raise InputError("engine.translations", f"{len(tr)} translations for {len(rot)} rotations")
    if not (np.isfinite(rot).all() and np.isfinite(tr).all()):
        raise InputError("engine.poses", "rotations and translations must be finite")
    if len(rot) and rotation_errors(rot).max() > ROTATION_TOLERANCE:
        raise InputError("engine.rotations", f"every matrix must be a proper rotation (within {ROTATION_TOLERANCE:g})")
    return rot, tr


def as_directions(directions, k: int) -> np.ndarray:
    """Validate k unit directions; returns float64 C-contiguous (k, 3)."""
    d = np.ascontiguousarray(directions, dtype=np.float64)
    if d.shape == (3,):
        d = d[None]
    if d.ndim != 2 or d.shape != (k, 3):
        raise InputError("engine.directions", f"must have shape ({k}, 3), got {d.shape}")
    if not np.isfinite(d).all():
        raise InputError("engine.directions", "must be finite")
    if k and np.abs(np.einsum("ij,ij->i", d, d) - 1.0).max() > 2 * DIRECTION_TOLERANCE:
        raise InputError("engine.directions", f"must be unit vectors (within {DIRECTION_TOLERANCE:g})")
    return d


def backbone_segments(p: Particle) -> np.ndarray:
    """(m, 2, 3) float: body-frame backbone segments, C-contiguous.

    A backbone without edges becomes zero-length segments at its nodes (balls
    for round sections); an imported surface has none.
    """
    segs = p.body_segments
    if len(segs) == 0:
        segs = np.repeat(p.body_nodes[:, None, :], 2, axis=1)
    return np.ascontiguousarray(segs, dtype=np.float64)


# -- net crossings, shared by the engines --------------------------------------------


def live_net_triangles(p: Particle) -> tuple[np.ndarray, np.ndarray]:
    """Non-degenerate body-frame net triangles and their indices in ``net_triangles``."""
    tris = p.body_net_triangles
    if len(tris) == 0:
        return np.zeros((0, 3, 3)), np.zeros(0, dtype=np.int64)
    e1 = tris[:, 1] - tris[:, 0]
    e2 = tris[:, 2] - tris[:, 0]
    area2 = np.linalg.norm(np.cross(e1, e2), axis=1)
    keep = area2 > DEGENERATE_TRIANGLE * np.linalg.norm(e1, axis=1) * np.linalg.norm(e2, axis=1)
    idx = np.flatnonzero(keep)
    return np.ascontiguousarray(tris[idx]), idx


def _extent(points: np.ndarray) -> float:
    return float(np.linalg.norm(points.reshape(-1, 3), axis=1).max()) if points.size else 0.0


def named_rule(family, name: str):
    """The rule ``name`` of a registry of ``meshstaple._kernels.rules``; InputError naming its key otherwise."""
    try:
        return family.get(name)
    except UnknownRule as err:
        raise InputError(err.key, err.message) from None


def branch_radius(p: Particle, crossing: str) -> float:
    """Radius of ``p``'s branches in the crossing test: 0 for centrelines, d/2 for solid wires.

    Raises
    ------
    InputError
        Unknown crossing rule, or ``surface`` for a particle without a round
        wire (the capsule form of the solid crossing needs one).
    """
    named_rule(CROSSINGS, crossing)
    if crossing == "centreline":
        return 0.0
    if not p.is_round:
        raise InputError("model.crossing", "surface crossings of the capsule kernels need a round cross-section")
    return 0.5 * float(p.cross_section.a)


def net_kernel_arrays(p1: Particle, p2: Particle, crossing: str = "centreline") -> tuple:
    """Arguments of the net-crossing kernels for the pair (p1, p2).

    Returns (segs1, tris1, segs2, tris2, reach_f, reach_b, rule, radius_f,
    radius_b): body segments (m, 2, 3), non-degenerate body net triangles
    (t, 3, 3), the two early-out radii, the crossing rule
    (:data:`~meshstaple._kernels.crossings.CROSSINGS`) and the radii of the
    branches of 2 and of 1 (:func:`branch_radius`), as
    :func:`~meshstaple._kernels.nets.net_crossing_flags` takes them.
    """
    segs1 = p1.body_segments
    segs2 = p2.body_segments
    tris1 = live_net_triangles(p1)[0]
    tris2 = live_net_triangles(p2)[0]
    radius_f = branch_radius(p2, crossing)
    radius_b = branch_radius(p1, crossing)
    return (segs1, tris1, segs2, tris2, _extent(segs2) + _extent(tris1) + radius_f,
            _extent(segs1) + _extent(tris2) + radius_b, named_rule(CROSSINGS, crossing).params(), radius_f,
            radius_b)


def net_crossings(p1: Particle, p2: Particle, rotations, translations, detail: bool = False,
                  crossing: str = "centreline") -> NetCrossings:
    """Segment-net crossings of k poses, both ways (paper, Sec. 3).

    With ``crossing="centreline"`` a segment crosses a net triangle when its
    end points are strictly on opposite sides of the triangle's plane and it
    passes through the closed triangle; the test is exact in sign for the
    posed coordinates. Segments in a net's plane and zero-area triangles
    never cross (measure zero). With ``crossing="surface"`` the branch is the
    solid wire of radius d/2 about the segment: it crosses when it touches or
    pierces the triangle (segment-triangle distance < d/2). Particles
    without a backbone or without nets simply have nothing to cross with.

    Parameters
    ----------
    p1, p2 : Particle
    rotations : (k, 3, 3) float
    translations : (k, 3) float
    detail : bool
        Also list every crossing (for small k).
    crossing : {"centreline", "surface"}

    Returns
    -------
    NetCrossings
    """
    rot, tr = as_poses(rotations, translations)
    segs1, tris1, segs2, tris2, reach_f, reach_b, rule, rad_f, rad_b = net_kernel_arrays(p1, p2, crossing)
    fwd, bwd = _nets.net_crossing_flags(segs1, tris1, segs2, tris2, reach_f, reach_b, rule, rad_f, rad_b, rot, tr)
    if not detail:
        return NetCrossings(fwd, bwd)
    idx1 = live_net_triangles(p1)[1]
    idx2 = live_net_triangles(p2)[1]
    fp, fs, ft, fa, bp, bs, bt, ba = _nets.net_crossing_table(segs1, tris1, segs2, tris2, rule, rad_f, rad_b, rot, tr)
    # Forward points: on posed segments of 2. Backward points: on segments of 1.
    a = segs2[fs, 0]
    b = segs2[fs, 1]
    local = a + fa[:, None] * (b - a)
    fpoint = np.einsum("nij,nj->ni", rot[fp], local) + tr[fp]
    a = segs1[bs, 0]
    b = segs1[bs, 1]
    bpoint = a + ba[:, None] * (b - a)
    forward_hits = Crossings(fp, fs, idx1[ft], p1.net_ids[idx1[ft]], fpoint)
    backward_hits = Crossings(bp, bs, idx2[bt], p2.net_ids[idx2[bt]], bpoint)
    return NetCrossings(fwd, bwd, forward_hits, backward_hits)
