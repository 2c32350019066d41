"""The pick-up tool: three staples held at the end of a handle (paper, Fig. 1c).

The arrangement (our reading of Fig. 1c, which shows no dimensions): three
standard staples (l = 1, w/l = 0.5, theta = 90 deg, d/l = 0.035, scaled to
the bundle's l) hang as hooks, crown down and legs up, their crowns crossing
under the handle's end at 0, 60 and 120 degrees about the vertical axis and
stacked 1.5 d apart so that they do not touch. The six legs stand on a
circle of radius l/2 about the axis. The handle is a vertical capsule on
the axis from just above the top crown to above the bundle. The tool stands
in the centre of the container before the pour (particles settle around
it); lifting it lifts what hangs from its staples.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from meshstaple.particle.factories import staple
from meshstaple.particle.particle import Particle

__all__ = ["Tool", "three_staple_tool", "TOOL_ANGLES"]

TOOL_ANGLES = (0.0, 60.0, 120.0)


@dataclass(frozen=True)
class Tool:
    """The tool's staples (one design, k poses) and its handle.

    Attributes
    ----------
    particle : Particle
        The tool staples' design.
    rotations : (k, 3, 3) float
    positions : (k, 3) float
        Poses of the tool staples (reference points) [length].
    handle : (2, 3) float
        The handle's axis segment [length].
    handle_radius : float
    """

    particle: Particle
    rotations: np.ndarray
    positions: np.ndarray
    handle: np.ndarray
    handle_radius: float

    def capsules(self) -> tuple[np.ndarray, np.ndarray]:
        """Every fixed capsule of the tool in world coordinates: segments (k, 2, 3) and radii (k,)."""
        segs = self.particle.posed_segments(self.rotations, self.positions).reshape(-1, 2, 3)
        radii = np.full(len(segs), 0.5 * self.particle.cross_section.a)
        return (np.ascontiguousarray(np.concatenate([segs, self.handle[None]])),
                np.concatenate([radii, [self.handle_radius]]))

    def handle_below(self, top: float) -> np.ndarray:
        """The handle's axis cut at height ``top`` (for pictures of a bundle whose surface is below it)."""
        a, b = self.handle
        return np.array([a, [b[0], b[1], max(a[2], min(b[2], top))]])

    @property
    def top(self) -> float:
        """Highest point of the staples (not the handle) [length]."""
        segs = self.particle.posed_segments(self.rotations, self.positions)
        return float(segs[..., 2].max() + 0.5 * self.particle.cross_section.a)


def three_staple_tool(length: float, height: float, handle_radius: float, handle_top: float) -> Tool:
    """The three-staple tool for particles of reference length ``length``.

    Parameters
    ----------
    length : float
        l of the bundle's particles; the tool staples are standard staples of crown l [length].
    height : float
        Height of the lowest crown's centreline above the floor [length].
    handle_radius : float
        [length].
    handle_top : float
        Height the handle reaches [length].
    """
    hook = staple(crown=length, leg=0.5 * length, angle=90.0, twist=0.0, diameter=0.035 * length)
    d = hook.thickness
    crown_mid = hook.body_nodes[hook.edges[1]].mean(axis=0)  # the crown (edge 1, along design x): its midpoint
    rots, poss = [], []
    for k, a in enumerate(np.radians(TOOL_ANGLES)):
        ex = np.array([np.cos(a), np.sin(a), 0.0])
        ey = np.array([0.0, 0.0, 1.0])  # legs (design +y) up
        rot = np.stack([ex, ey, np.cross(ex, ey)], axis=1)
        rots.append(rot)
        poss.append(np.array([0.0, 0.0, height + 1.5 * d * k]) - rot @ crown_mid)
    bottom = height + 1.5 * d * (len(TOOL_ANGLES) - 1) + 0.5 * d + handle_radius + 0.25 * d
    handle = np.array([[0.0, 0.0, bottom], [0.0, 0.0, max(handle_top, bottom)]])
    return Tool(hook, np.array(rots), np.array(poss), handle, float(handle_radius))
