r"""The exact capsule-chain engine for round cross-sections.

A round particle is the union of capsules of radius :math:`r = d/2` about
its backbone segments (paper, Fig. 3a), so its surface distance to another
is the centreline distance minus :math:`r_1 + r_2`:

.. math:: \delta = \min_{i, j} \operatorname{dist}(A_i, R B_j + t) - r_1 - r_2 .

Overlap is :math:`\delta < 0`, computed exactly for every pose with the
segment-segment kernel. The time of impact solves, per segment pair, for the
ray's entry into the Minkowski difference thickened by :math:`r_1 + r_2`, in
closed form (:mod:`meshstaple._kernels.toi`). A backbone of a single
node is a ball: a zero-length segment.

This module validates and converts arguments, then calls the kernels; the
kernels are also the fast path for Monte Carlo loops.
"""

from __future__ import annotations

import numpy as np

from meshstaple._kernels.overlap import capsule_overlap_distances
from meshstaple._kernels.toi import capsule_impacts
from meshstaple.engine.backend import (
    ImpactResult,
    NetCrossings,
    OverlapResult,
    as_directions,
    as_poses,
    backbone_segments,
    net_crossings,
)
from meshstaple.errors import InputError
from meshstaple.particle.particle import Particle

__all__ = ["CapsuleBackend", "capsule_chain"]


def capsule_chain(p: Particle) -> tuple[np.ndarray, float]:
    """Body-frame centreline segments (m, 2, 3) float and radius [length] of a round particle.

    A backbone without edges becomes zero-length segments at its nodes.

    Raises
    ------
    InputError
        The particle is not round (rectangular section or imported surface).
    """
    if not p.is_round:
        raise InputError("sampling.backend", f"the capsule engine needs round particles; {p.kind!r} is not round "
                                           "(use backend 'mesh' or 'auto')")
    return backbone_segments(p), 0.5 * p.cross_section.a


class CapsuleBackend:
    """Exact overlap, time of impact and net crossings of round particles.

    Stateless; :meth:`prepare` only checks that a particle is round.
    """

    name = "capsule"

    def prepare(self, p: Particle) -> None:
        """Check that ``p`` can be handled (it is round)."""
        capsule_chain(p)

    def overlap(self, p1: Particle, p2: Particle, rotations, translations) -> OverlapResult:
        """Overlap and surface distance of k poses of particle 2.

        Parameters
        ----------
        p1, p2 : Particle
            Round particles.
        rotations : (k, 3, 3) float
        translations : (k, 3) float [length]

        Returns
        -------
        OverlapResult
            ``distance`` is centreline distance - r1 - r2 (negative inside);
            ``overlap`` is squared centreline distance < (r1 + r2)^2, the
            predicate of the throw-bounce-tangle placement test
            (:func:`~meshstaple._kernels.overlap.chains_overlap`).
        """
        s1, r1 = capsule_chain(p1)
        s2, r2 = capsule_chain(p2)
        rot, tr = as_poses(rotations, translations)
        overlap, dist = capsule_overlap_distances(s1, s2, r1 + r2, rot, tr)
        return OverlapResult(overlap, dist - (r1 + r2))

    def time_of_impact(self, p1: Particle, p2: Particle, rotations, translations, directions) -> ImpactResult:
        """Exact first contact of particle 2 translating along unit ``directions`` (k, 3).

        The smallest s >= 0 with centreline distance <= r1 + r2 at pose
        (R, t + s u), exact up to rounding (no stepping). See
        :class:`~meshstaple.engine.backend.ImpactResult`.
        """
        s1, r1 = capsule_chain(p1)
        s2, r2 = capsule_chain(p2)
        rot, tr = as_poses(rotations, translations)
        d = as_directions(directions, len(rot))
        reach = p1.bounding_radius + p2.bounding_radius
        dist, point, normal = capsule_impacts(s1, s2, r1, r2, reach, rot, tr, d)
        return ImpactResult(dist, point, normal)

    def net_crossings(self, p1: Particle, p2: Particle, rotations, translations, detail: bool = False,
                      crossing: str = "centreline") -> NetCrossings:
        """Branch-net crossings, both ways; see :func:`meshstaple.engine.backend.net_crossings`."""
        return net_crossings(p1, p2, rotations, translations, detail=detail, crossing=crossing)
