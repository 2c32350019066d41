"""Factories for particle designs, with the paper's conventions.

See docs/geometry.md for figures. Angles are in degrees.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from meshstaple.errors import InputError
from meshstaple.particle.particle import CrossSection, Particle

__all__ = ["staple", "zshape", "barbed_staple", "star", "backbone", "sphere", "cross_section"]


def cross_section(diameter: float, kind: str | Sequence = "round") -> CrossSection:
    """Build a cross-section from the config's ``cross_section`` value.

    ``round`` (diameter d), ``square`` (side d) or ``("rectangle", (a, b))``.
    """
    _positive("particle.diameter", diameter)
    if kind == "round":
        return CrossSection.round(diameter)
    if kind == "square":
        return CrossSection.square(diameter)
    if isinstance(kind, (tuple, list)) and len(kind) == 2 and kind[0] == "rectangle":
        a, b = kind[1]
        _positive("particle.cross_section.rectangle[0]", a)
        _positive("particle.cross_section.rectangle[1]", b)
        return CrossSection.rectangle(a, b)
    raise InputError("particle.cross_section", f"{kind!r} is not one of round, square, {{rectangle: [a, b]}}")


def _positive(key: str, value: float) -> None:
    if not (isinstance(value, (int, float, np.floating)) and np.isfinite(value) and value > 0):
        raise InputError(key, f"must be a positive finite length, got {value!r}")


def _nonnegative(key: str, value: float) -> None:
    if not (isinstance(value, (int, float, np.floating)) and np.isfinite(value) and value >= 0):
        raise InputError(key, f"must be a non-negative finite length, got {value!r}")


def _angle(key: str, value: float, lo: float = 0.0, hi: float = 180.0) -> float:
    if not (isinstance(value, (int, float, np.floating)) and np.isfinite(value) and lo <= value <= hi):
        raise InputError(key, f"must be an angle in [{lo:g}, {hi:g}] degrees, got {value!r}")
    return float(np.radians(value))


def _twist(key: str, value: float) -> float:
    if not (isinstance(value, (int, float, np.floating)) and np.isfinite(value)):
        raise InputError(key, f"must be a finite angle in degrees, got {value!r}")
    return float(np.radians(value))


def _rot_x(v: np.ndarray, angle: float) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    return np.array([v[0], c * v[1] - s * v[2], s * v[1] + c * v[2]])


def _staple_legs(crown: float, leg: float, angle: float, twist: float, opposite: bool):
    """Crown ends A, B and leg tips for a staple (opposite=False) or z-shape."""
    th = _angle("particle.angle", angle)
    be = _twist("particle.twist", twist)
    a = np.array([-0.5 * crown, 0.0, 0.0])
    b = np.array([0.5 * crown, 0.0, 0.0])
    left = _rot_x(np.array([np.cos(th), np.sin(th), 0.0]), 0.5 * be)
    right = _rot_x(np.array([-np.cos(th), np.sin(th), 0.0]), -0.5 * be)
    if opposite:
        left = _rot_x(np.array([np.cos(th), -np.sin(th), 0.0]), 0.5 * be)
    return a, b, a + leg * left, b + leg * right


def _chain(crown, leg, angle, twist, diameter, section, opposite):
    """Validated cross-section and crown/leg points of a staple or z-shape."""
    _positive("particle.crown", crown)
    _positive("particle.leg", leg)
    return cross_section(diameter, section), _staple_legs(crown, leg, angle, twist, opposite)


def staple(
    crown: float = 1.0,
    leg: float = 0.5,
    angle: float = 90.0,
    twist: float = 0.0,
    diameter: float = 0.035,
    section: str | Sequence = "round",
    catch_net: str = "span",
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
    catch_net : {"span", "legs"}
        ``span`` (default): one net, the quadrilateral bounded by the crown,
        the legs and the segment joining the leg tips (non-planar when
        twisted). ``legs``: one planar triangle per leg, bounded by the leg,
        the crown and the chord from the leg tip to the far crown end (as
        for z-shapes), which stays planar under twist.

    Returns
    -------
    Particle

    Raises
    ------
    InputError
        Non-positive lengths, angles out of range, or legs that cross
        (untwisted with 2 w cos(theta) > l).
    """
    cs, (a, b, ta, tb) = _chain(crown, leg, angle, twist, diameter, section, opposite=False)
    if np.isclose(np.sin(np.radians(twist) / 2.0), 0.0) and 2.0 * leg * np.cos(np.radians(angle)) > crown * (1 + 1e-12):
        raise InputError(
            "particle.leg",
            f"legs cross each other: 2 w cos(theta) = {2 * leg * np.cos(np.radians(angle)):.6g} > l = {crown:.6g}",
        )
    nodes = np.array([ta, a, b, tb])
    edges = np.array([[0, 1], [1, 2], [2, 3]])
    if catch_net == "span":
        nets = (nodes[[1, 2, 3, 0]],)
    elif catch_net == "legs":
        nets = (np.array([a, ta, b]), np.array([b, tb, a]))
    else:
        raise InputError("particle.catch_net", f"{catch_net!r} is not one of span, legs")
    return Particle(nodes, edges, cs, nets=nets, reference_length=crown, kind="staple")


def zshape(
    crown: float = 1.0,
    leg: float = 0.5,
    angle: float = 90.0,
    twist: float = 0.0,
    diameter: float = 0.035,
    section: str | Sequence = "round",
) -> Particle:
    """A z-shape: a crown with one leg on each side (Murphy et al., ref. 20).

    The right leg is that of :func:`staple`; the left leg is mirrored to the
    -y side. Each leg has its own net: the triangle of the leg, the crown and
    the segment from the leg tip to the far crown end.
    """
    cs, (a, b, ta, tb) = _chain(crown, leg, angle, twist, diameter, section, opposite=True)
    nodes = np.array([ta, a, b, tb])
    edges = np.array([[0, 1], [1, 2], [2, 3]])
    nets = (np.array([a, b, tb]), np.array([b, a, ta]))
    return Particle(nodes, edges, cs, nets=nets, reference_length=crown, kind="zshape")


def barbed_staple(
    crown: float = 1.0,
    leg: float = 0.5,
    angle: float = 90.0,
    twist: float = 0.0,
    diameter: float = 0.035,
    section: str | Sequence = "round",
    barb_length: float = 0.15,
    barb_angle: float = 30.0,
    barb_position: float = 1.0,
    catch_net: str = "span",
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

    catch_net : {"span", "legs"}
        The staple's own nets, see :func:`staple`.

    Returns
    -------
    Particle
        The staple's nets, plus one triangular net per barb, enclosed by the
        barb, the leg and the segment joining the barb tip to the leg.
    """
    _positive("particle.barb_length", barb_length)
    ba = _angle("particle.barb_angle", barb_angle)
    if not (0.0 < ba < np.pi):
        raise InputError("particle.barb_angle", f"must be in (0, 180) degrees, got {barb_angle!r}")
    if not (isinstance(barb_position, (int, float)) and 0.0 < barb_position <= 1.0):
        raise InputError("particle.barb_position", f"must be in (0, 1], got {barb_position!r}")
    base = staple(crown, leg, angle, twist, diameter, section, catch_net)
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
                    reference_length=crown, kind="barbed_staple")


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


def star(
    arms: int = 3,
    arm: float = 0.5,
    diameter: float = 0.035,
    section: str | Sequence = "round",
    layout: str = "planar",
    reference_length: float | None = None,
) -> Particle:
    """A star or branched particle: k straight arms from a common centre.

    Parameters
    ----------
    arms : int
        Number of arms k >= 1.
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
    if not (isinstance(arms, (int, np.integer)) and not isinstance(arms, bool) and arms >= 1):
        raise InputError("particle.arms", f"must be a whole number >= 1, got {arms!r}")
    _positive("particle.arm", arm)
    cs = cross_section(diameter, section)
    if layout == "planar":
        ang = 2 * np.pi * np.arange(arms) / arms
        dirs = np.stack([np.cos(ang), np.sin(ang), np.zeros(arms)], axis=1)
    elif layout == "spatial":
        dirs = _spread_directions(arms)
    else:
        raise InputError("particle.layout", f"{layout!r} is not one of planar, spatial")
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
    _positive("particle.reference_length", ref)
    return Particle(nodes, edges, cs, nets=tuple(nets), reference_length=ref, kind="star")


def backbone(
    nodes: Sequence,
    edges: Sequence = (),
    nets: Sequence = (),
    diameter: float = 0.035,
    section: str | Sequence = "round",
    reference_length: float | None = None,
) -> Particle:
    """An arbitrary backbone: nodes, edges and nets given as node indices.

    Parameters
    ----------
    nodes : (n, 3) float
    edges : (m, 2) int
    nets : sequence of sequences of int
        Each net is a polygon over node indices (at least 3).
    reference_length : float, optional
        l of Eq. 3; default the largest node-to-node distance (or the
        diameter for a single node).
    """
    try:
        nodes = np.asarray(nodes, dtype=np.float64)
    except (TypeError, ValueError):
        raise InputError("particle.nodes", "must be a list of [x, y, z] coordinates") from None
    if nodes.ndim != 2 or nodes.shape[1] != 3 or len(nodes) == 0:
        raise InputError("particle.nodes", f"must be a non-empty list of [x, y, z] coordinates, got shape {nodes.shape}")
    try:
        edges = np.asarray(edges, dtype=np.int64).reshape(-1, 2)
    except (TypeError, ValueError):
        raise InputError("particle.edges", "must be a list of [i, j] node index pairs") from None
    n = len(nodes)
    for e in edges:
        if e.min() < 0 or e.max() >= n:
            raise InputError("particle.edges", f"edge {e.tolist()} references a node outside 0..{n - 1}")
    polys = []
    for k, net in enumerate(nets):
        idx = np.asarray(net)
        if idx.ndim != 1 or len(idx) < 3 or not np.issubdtype(idx.dtype, np.integer):
            raise InputError(f"particle.nets[{k}]", "a net is a list of at least 3 node indices")
        if idx.min() < 0 or idx.max() >= n:
            raise InputError(f"particle.nets[{k}]", f"references node {int(idx.max() if idx.max() >= n else idx.min())}, but nodes are 0..{n - 1}")
        polys.append(nodes[idx])
    cs = cross_section(diameter, section)
    if reference_length is None:
        span = np.linalg.norm(nodes[:, None] - nodes[None], axis=-1).max()
        reference_length = float(span) if span > 0 else cs.thickness
    return Particle(nodes, edges, cs, nets=tuple(polys), reference_length=reference_length, kind="backbone")


def sphere(diameter: float = 1.0) -> Particle:
    """A sphere: one node, no edges."""
    cs = cross_section(diameter, "round")
    return Particle(np.zeros((1, 3)), np.zeros((0, 2), dtype=np.int64), cs, reference_length=diameter, kind="sphere")
