"""Factories for particle designs, with the paper's conventions.

See docs/geometry.md for figures. Angles are in degrees. Every factory
checks its arguments against the ``particle`` declaration
(:func:`~meshstaple.particle.spec.declared`): the same rules, defaults and
messages as a config, and its parameters are the keys its kind takes.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from meshstaple.errors import InputError
from meshstaple.particle.frames import best_fit_normal
from meshstaple.particle.particle import CrossSection, Particle
from meshstaple.particle.spec import DEFAULTS as D
from meshstaple.particle.spec import declared
from meshstaple.schema import check_ratios

__all__ = ["staple", "zshape", "barbed_staple", "star", "backbone", "sphere", "cross_section", "crossing_leg",
           "legs_cross", "on_best_fit_plane", "vector_area"]

#: |sin(beta/2)| below which a staple counts as untwisted (its legs can cross).
UNTWISTED = 1e-8


def cross_section(diameter: float, kind: str | Sequence = "round") -> CrossSection:
    """The cross-section of a checked ``cross_section`` value.

    ``round`` (diameter d), ``square`` (side d) or ``("rectangle", (a, b))``.
    """
    if kind == "round":
        return CrossSection.round(diameter)
    if kind == "square":
        return CrossSection.square(diameter)
    a, b = kind[1]
    return CrossSection.rectangle(a, b)


def crossing_leg(crown: float, angle: float, twist: float = 0.0) -> float:
    r"""The leg length at which an untwisted staple's legs meet, :math:`l / (2\cos\theta)`.

    ``inf`` where the legs cannot cross (theta >= 90 degrees, or a twist).
    Legs longer than this cross each other (paper, Sec. 7).
    """
    c = math.cos(math.radians(angle))
    if abs(math.sin(math.radians(twist) / 2.0)) > UNTWISTED or c <= 0:
        return math.inf
    return crown / (2.0 * c)


def legs_cross(crown: float, leg: float, angle: float, twist: float = 0.0) -> bool:
    r"""Whether a staple's legs cross each other: untwisted and :math:`2 w \cos\theta > l`."""
    untwisted = abs(math.sin(math.radians(twist) / 2.0)) <= UNTWISTED
    return untwisted and 2.0 * leg * math.cos(math.radians(angle)) > crown * (1 + 1e-12)


def _rot_x(v: np.ndarray, angle: float) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    return np.array([v[0], c * v[1] - s * v[2], s * v[1] + c * v[2]])


def _staple_legs(crown: float, leg: float, angle: float, twist: float, opposite: bool):
    """Crown ends A, B and leg tips for a staple (opposite=False) or z-shape."""
    th, be = np.radians(angle), np.radians(twist)
    a = np.array([-0.5 * crown, 0.0, 0.0])
    b = np.array([0.5 * crown, 0.0, 0.0])
    left = _rot_x(np.array([np.cos(th), np.sin(th), 0.0]), 0.5 * be)
    right = _rot_x(np.array([-np.cos(th), np.sin(th), 0.0]), -0.5 * be)
    if opposite:
        left = _rot_x(np.array([np.cos(th), -np.sin(th), 0.0]), 0.5 * be)
    return a, b, a + leg * left, b + leg * right


def vector_area(polygon: np.ndarray) -> np.ndarray:
    r"""The vector area of a closed polygon, :math:`\tfrac12 \sum_i v_i \times v_{i+1}`, (3,) float.

    Its length is the largest area of the polygon's projection onto any
    plane, reached on the plane normal to it (Newell's method).
    """
    return 0.5 * np.cross(polygon, np.roll(polygon, -1, axis=0)).sum(axis=0)


def on_best_fit_plane(polygon: np.ndarray) -> np.ndarray:
    """A polygon's vertices projected onto its best-fit plane, (k, 3) float.

    The plane passes through the vertex mean, normal to the polygon's
    :func:`vector_area` (Newell's plane: the polygon's projected area on it
    is the largest, the length of the vector area); a polygon of zero vector
    area uses the least-squares plane of its vertices. A polygon already
    planar to 1e-12 of its size is returned unchanged.
    """
    centred = polygon - polygon.mean(axis=0)
    size = np.linalg.norm(centred, axis=1).max()
    s = vector_area(polygon)
    n = s / np.linalg.norm(s) if np.linalg.norm(s) > 1e-12 * size * size else best_fit_normal(polygon)
    off = centred @ n
    if np.abs(off).max() <= 1e-12 * size:
        return polygon
    return polygon - np.outer(off, n)


@declared(reference="crown")
def staple(
    crown: float = D.crown,
    leg: float = D.leg,
    angle: float = D.angle,
    twist: float = D.twist,
    diameter: float = D.diameter,
    section: str | Sequence = D.cross_section,
    catch_net: str = D.catch_net,
    reference_length: float | None = D.reference_length,
) -> Particle:
    """A staple: a crown and two legs (paper, Fig. 3a).

    Parameters
    ----------
    crown : float
        Crown length l [length]; the crown runs from (-l/2, 0, 0) to (l/2, 0, 0).
    leg : float
        Leg length w [length].
    angle : float
        Crown-leg angle theta in [0, 180] degrees. At 90 the legs are
        perpendicular to the crown, on the +y side; below 90 the tips lean
        inward; at 180 the staple is a rod of length l + 2w; at 0 the legs fold
        back onto the crown.
    twist : float
        Twist beta [degrees]: the left leg turns by +beta/2 and the right leg
        by -beta/2 about the crown (x) axis.
    diameter : float
        Backbone thickness d [length].
    section : {"round", "square"} or ("rectangle", (a, b))
    catch_net : {"span", "legs", "planar"}
        ``span`` (default): one net, the quadrilateral bounded by the crown,
        the legs and the segment joining the leg tips (non-planar when
        twisted, fanned about its vertex mean). ``legs``: one planar
        triangle per leg, bounded by the leg, the crown and the chord from
        the leg tip to the far crown end (as for z-shapes), which stays
        planar under twist. ``planar``: the ``span`` quadrilateral projected
        onto its best-fit plane (:func:`on_best_fit_plane`), whose area is
        the length of the quadrilateral's vector area; identical to ``span``
        when untwisted.
    reference_length : float, optional
        l of Eqs. 3 and 9 [length]; default the crown.

    Returns
    -------
    Particle

    Raises
    ------
    InputError
        Arguments outside the ``particle`` declaration, lengths more than
        1e12 apart, or legs that cross (:func:`legs_cross`).
    """
    if legs_cross(crown, leg, angle, twist):
        raise InputError(
            "particle.leg",
            f"legs cross each other: 2 w cos(theta) = {2 * leg * np.cos(np.radians(angle)):.6g} > l = {crown:.6g}",
        )
    a, b, ta, tb = _staple_legs(crown, leg, angle, twist, opposite=False)
    nodes = np.array([ta, a, b, tb])
    edges = np.array([[0, 1], [1, 2], [2, 3]])
    if catch_net == "legs":
        nets = (np.array([a, ta, b]), np.array([b, tb, a]))
    else:
        span = nodes[[1, 2, 3, 0]]
        nets = (on_best_fit_plane(span) if catch_net == "planar" else span,)
    ref = crown if reference_length is None else reference_length
    return Particle(nodes, edges, cross_section(diameter, section), nets=nets, reference_length=ref, kind="staple")


@declared(reference="crown")
def zshape(
    crown: float = D.crown,
    leg: float = D.leg,
    angle: float = D.angle,
    twist: float = D.twist,
    diameter: float = D.diameter,
    section: str | Sequence = D.cross_section,
    reference_length: float | None = D.reference_length,
) -> Particle:
    """A z-shape: a crown with one leg on each side (Murphy et al., ref. 20).

    The right leg is that of :func:`staple`; the left leg is mirrored to the
    -y side. Each leg has its own net: the triangle of the leg, the crown and
    the segment from the leg tip to the far crown end. ``reference_length``
    defaults to the crown.
    """
    a, b, ta, tb = _staple_legs(crown, leg, angle, twist, opposite=True)
    nodes = np.array([ta, a, b, tb])
    edges = np.array([[0, 1], [1, 2], [2, 3]])
    nets = (np.array([a, b, tb]), np.array([b, a, ta]))
    ref = crown if reference_length is None else reference_length
    return Particle(nodes, edges, cross_section(diameter, section), nets=nets, reference_length=ref, kind="zshape")


@declared(reference="crown")
def barbed_staple(
    crown: float = D.crown,
    leg: float = D.leg,
    angle: float = D.angle,
    twist: float = D.twist,
    diameter: float = D.diameter,
    section: str | Sequence = D.cross_section,
    barb_length: float = D.barb_length,
    barb_angle: float = D.barb_angle,
    barb_position: float = D.barb_position,
    catch_net: str = D.catch_net,
    reference_length: float | None = D.reference_length,
) -> Particle:
    """A staple with a barb on each leg, like a harpoon.

    Parameters
    ----------
    barb_length : float
        Barb length [length].
    barb_angle : float
        Angle between the barb and the leg, pointing back toward the crown,
        in (0, 180) degrees; the barb lies on the outer side of the leg, in the
        plane of the leg and the crown.
    barb_position : float
        Where the barb starts, as a fraction of the leg from the crown, in (0, 1].
    catch_net : {"span", "legs", "planar"}
        The staple's own nets, see :func:`staple`.
    reference_length : float, optional
        Default the crown.

    Other parameters are those of :func:`staple`.

    Returns
    -------
    Particle
        The staple's nets, plus one triangular net per barb, enclosed by the
        barb, the leg and the segment joining the barb tip to the leg.
    """
    ba = np.radians(barb_angle)
    base = staple(crown, leg, angle, twist, diameter, section, catch_net, reference_length)
    ta, a, b, tb = base.nodes
    nodes = [ta, a, b, tb]
    edges = [[1, 2]]
    nets = list(base.nets)
    centre = 0.5 * (a + b)
    for joint, tip, joint_idx, tip_idx in ((a, ta, 1, 0), (b, tb, 2, 3)):
        d = tip - joint
        dn = d / np.linalg.norm(d)
        root = joint + barb_position * d
        outward = (joint - centre) - dn * ((joint - centre) @ dn)
        if np.linalg.norm(outward) < 1e-12 * crown:
            outward = np.cross(dn, np.array([0.0, 0.0, 1.0]))
        outward /= np.linalg.norm(outward)
        barb_dir = -np.cos(ba) * dn + np.sin(ba) * outward
        barb_tip = root + barb_length * barb_dir
        back = root - barb_length * np.cos(ba) * dn if np.cos(ba) > 0 else root - 1e-3 * barb_length * dn
        if barb_position < 1.0:
            nodes.append(root)
            r = len(nodes) - 1
            edges += [[joint_idx, r], [r, tip_idx]]
        else:
            r = tip_idx
            edges.append([joint_idx, tip_idx])
        nodes.append(barb_tip)
        edges.append([r, len(nodes) - 1])
        nets.append(np.array([root, barb_tip, back]))
    return Particle(np.array(nodes), np.array(edges), base.cross_section, nets=tuple(nets),
                    reference_length=base.reference_length, kind="barbed_staple")


def _spread_directions(k: int) -> np.ndarray:
    """k well-spread unit vectors: regular for k in {1, 2, 3, 4, 6}, Fibonacci otherwise."""
    if k == 1:
        return np.array([[1.0, 0.0, 0.0]])
    if k == 2:
        return np.array([[1.0, 0.0, 0.0], [-1.0, 0.0, 0.0]])
    if k == 3:
        ang = 2 * np.pi * np.arange(3) / 3
        return np.stack([np.cos(ang), np.sin(ang), np.zeros(3)], axis=1)
    if k == 4:
        return np.array([[1, 1, 1], [1, -1, -1], [-1, 1, -1], [-1, -1, 1]]) / np.sqrt(3.0)
    if k == 6:
        return np.concatenate([np.eye(3), -np.eye(3)])
    i = np.arange(k) + 0.5
    z = 1 - 2 * i / k
    phi = np.pi * (1 + 5**0.5) * i
    rr = np.sqrt(1 - z * z)
    return np.stack([rr * np.cos(phi), rr * np.sin(phi), z], axis=1)


@declared(reference="arm")
def star(
    arms: int = D.arms,
    arm: float = D.arm,
    diameter: float = D.diameter,
    section: str | Sequence = D.cross_section,
    layout: str = D.layout,
    reference_length: float | None = D.reference_length,
) -> Particle:
    """A star or branched particle: k straight arms from a common centre.

    Parameters
    ----------
    arms : int
        Number of arms, 1 <= k <= 64.
    arm : float
        Arm length [length].
    layout : {"planar", "spatial"}
        ``planar``: arms equally spaced in the xy plane, one net (triangle of
        the centre and two tips) between each pair of neighbouring arms.
        ``spatial``: arms spread over the sphere (tetrahedral for k = 4,
        hexapod for k = 6), one net per face of the convex hull of the tips,
        as a fan from the centre.
    reference_length : float, optional
        l of Eq. 3; default the tip-to-tip span 2 * arm.
    """
    if layout == "planar":
        ang = 2 * np.pi * np.arange(arms) / arms
        dirs = np.stack([np.cos(ang), np.sin(ang), np.zeros(arms)], axis=1)
    else:
        dirs = _spread_directions(arms)
    nodes = np.concatenate([np.zeros((1, 3)), arm * dirs])
    edges = np.array([[0, i + 1] for i in range(arms)])
    nets = []
    if layout == "planar" and arms >= 2:
        pairs = [(i, (i + 1) % arms) for i in range(arms)] if arms > 2 else []
        nets = [np.array([nodes[0], nodes[i + 1], nodes[j + 1]]) for i, j in pairs]
    elif layout == "spatial" and arms >= 4:
        from scipy.spatial import ConvexHull

        for face in ConvexHull(dirs).simplices:
            nets.append(np.array([nodes[0], nodes[face[0] + 1], nodes[face[1] + 1]]))
            nets.append(np.array([nodes[0], nodes[face[1] + 1], nodes[face[2] + 1]]))
            nets.append(np.array([nodes[0], nodes[face[2] + 1], nodes[face[0] + 1]]))
        unique = {}
        for n in nets:
            unique.setdefault(tuple(sorted(map(tuple, np.round(n, 12)))), n)
        nets = list(unique.values())
    ref = 2.0 * arm if reference_length is None else reference_length
    return Particle(nodes, edges, cross_section(diameter, section), nets=tuple(nets), reference_length=ref,
                    kind="star")


def _span(nodes: np.ndarray) -> float:
    """The largest distance between two nodes [length]."""
    return float(max(np.linalg.norm(nodes[i:i + 256, None] - nodes[None], axis=-1).max()
                     for i in range(0, len(nodes), 256)))


@declared()
def backbone(
    nodes: Sequence,
    edges: Sequence = D.edges,
    nets: Sequence = D.nets,
    diameter: float = D.diameter,
    section: str | Sequence = D.cross_section,
    reference_length: float | None = D.reference_length,
) -> Particle:
    """An arbitrary backbone: nodes, edges and nets given as node indices.

    Parameters
    ----------
    nodes : (n, 3) float
        At most 1000 nodes.
    edges : (m, 2) int
        At most 1000 edges.
    nets : sequence of sequences of int
        Each net is a polygon over node indices (at least 3).
    reference_length : float, optional
        l of Eq. 3; default the largest node-to-node distance (or the
        diameter for a single node). The thickness and the reference length
        must be within 1e12 of the span.
    """
    if nodes is None:
        raise InputError("particle.nodes", "required for kind backbone")
    nodes = np.asarray(nodes, dtype=np.float64)
    edges = np.asarray(edges, dtype=np.int64).reshape(-1, 2)
    n = len(nodes)
    for e in edges:
        if e.min() < 0 or e.max() >= n:
            raise InputError("particle.edges", f"edge {e.tolist()} references a node outside 0..{n - 1}")
    polys = []
    for k, net in enumerate(nets):
        idx = np.asarray(net)
        if idx.ndim != 1 or not np.issubdtype(idx.dtype, np.integer):
            raise InputError(f"particle.nets[{k}]", "a net is a list of at least 3 node indices")
        if idx.max() >= n:
            raise InputError(f"particle.nets[{k}]", f"references node {int(idx.max())}, but nodes are 0..{n - 1}")
        polys.append(nodes[idx])
    cs = cross_section(diameter, section)
    span = _span(nodes)
    lengths = {"particle.diameter": cs.a, "particle.cross_section": cs.b}
    if span > 0:
        lengths["particle.reference_length"] = reference_length
        check_ratios("the largest node distance", span, lengths)
    if reference_length is None:
        reference_length = span if span > 0 else cs.thickness
    return Particle(nodes, edges, cs, nets=tuple(polys), reference_length=reference_length, kind="backbone")


@declared()
def sphere(diameter: float = 1.0) -> Particle:
    """A sphere: one node, no edges; unit diameter by default (a config's default is ``particle.diameter``'s)."""
    return Particle(np.zeros((1, 3)), np.zeros((0, 2), dtype=np.int64), cross_section(diameter),
                    reference_length=diameter, kind="sphere")
