"""A poured bundle: N copies of one round particle settled in a cylinder, around the tool.

The pour is :func:`meshstaple._kernels.pour.pour` (drops that settle one by
one, then a sedimentation Monte Carlo annealed to rest, hard-core capsule overlaps,
gravity). What it represents: a loose random packing that gravity has
compacted without friction, inertia or vibration, each particle free to
hook into its neighbours while it settles (no wire ever passes through
another). What it does not: the dynamics of a real pour (impacts, bouncing,
friction that holds a loose heap up), so its density is a result to compare
with the paper's, not an input.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

from meshstaple._kernels import pour as kp
from meshstaple._kernels.sampling import chunk_key
from meshstaple.bundle.tool import Tool
from meshstaple.errors import InputError
from meshstaple.particle.particle import Particle

__all__ = ["Bundle", "pour_bundle", "STREAM_DROPS", "STREAM_MOVES"]

# random streams of a bundle: SeedSequence(seed) children (stream, bundle index)
STREAM_DROPS = 101
STREAM_MOVES = 102
# the cell grid holds a pile down to this density [particles per l^3]
MIN_DENSITY = 1.0


@dataclass(frozen=True)
class Bundle:
    """A settled bundle.

    Attributes
    ----------
    particle : Particle
    rotations : (N, 3, 3) float
    positions : (N, 3) float
        Reference points [length].
    radius : float
        The container's radius [length].
    tool : Tool or None
    heights : (sweeps + 1,) float
        Mean reference-point height after the drops and after each sweep [length].
    accepted : (sweeps,) float
        Share of accepted moves per sweep.
    seed, index : int
        The run's seed and this bundle's stream.
    wall_s : float
        Wall time of the pour [s].
    """

    particle: Particle
    rotations: np.ndarray
    positions: np.ndarray
    radius: float
    tool: Tool | None
    heights: np.ndarray
    accepted: np.ndarray
    seed: int
    index: int
    wall_s: float

    @property
    def n(self) -> int:
        return len(self.positions)

    def segments(self) -> np.ndarray:
        """(N, m, 2, 3) world segments."""
        return self.particle.posed_segments(self.rotations, self.positions)


def pour_bundle(particle: Particle, n: int, radius: float, tool: Tool | None, *, seed: int, index: int = 0,
                settle: int = 1000, sweeps: int = 50, temperature: float = 0.02, step: float = 0.2) -> Bundle:
    """Pour ``n`` copies of ``particle`` into a cylinder of ``radius`` around ``tool``.

    Each particle makes ``settle`` downward moves after it lands, then the
    bundle makes ``sweeps`` annealed sweeps (:mod:`meshstaple._kernels.pour`);
    ``temperature`` and ``step`` are in units of the particle's reference
    length l. Bundle ``index`` draws streams (101, index) and (102, index) of
    ``seed``: the same (seed, index) gives the same bundle.

    Raises
    ------
    InputError
        A particle that is not a round capsule chain, or a container too
        narrow for one particle.
    """
    if not particle.is_round or particle.surface is not None:
        raise InputError("particle.cross_section", "the pick-up test needs round capsule chains")
    if radius <= particle.bounding_radius:
        raise InputError("pickup.container_diameter",
                         f"must exceed the particle's bounding diameter {2 * particle.bounding_radius / particle.reference_length:.4g} l")
    l = particle.reference_length
    segs = np.ascontiguousarray(particle.body_segments)
    core = float(np.linalg.norm(segs.reshape(-1, 3), axis=1).max())
    if tool is not None:
        fixed, fixed_r = tool.capsules()
        start = tool.top
    else:
        fixed, fixed_r = np.zeros((0, 2, 3)), np.zeros(0)
        start = 0.0
    h = 2.0 * particle.bounding_radius + step * l
    zmax = start + 4.0 * h + n * l**3 / (MIN_DENSITY * math.pi * radius * radius)
    cap = int(min(n, max(64, 400.0 * (h / l) ** 3)))
    t0 = time.perf_counter()
    rot, pos, heights, accepted, status = kp.pour(
        segs, 0.5 * particle.cross_section.a, float(particle.bounding_radius), core, np.ascontiguousarray(fixed),
        np.ascontiguousarray(fixed_r, dtype=np.float64), int(n), float(radius), float(start), int(settle),
        chunk_key(seed, index, STREAM_DROPS), chunk_key(seed, index, STREAM_MOVES), int(sweeps),
        float(temperature * l), float(step * l), float(zmax), cap)
    if status == kp.GRID_FULL:
        raise RuntimeError(f"pour: a cell holds more than {cap} particles")
    if status == kp.NO_ROOM:
        raise InputError("pickup.container_diameter", "no drop point clears the tool; widen the container")
    if status == kp.TOO_HIGH:
        raise RuntimeError(f"pour: the pile is looser than {MIN_DENSITY} particles per l^3 and outgrew its grid")
    return Bundle(particle, rot.reshape(-1, 3, 3), pos, float(radius), tool, heights, accepted, int(seed),
                  int(index), time.perf_counter() - t0)
