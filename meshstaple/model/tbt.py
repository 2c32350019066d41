r"""The throw-bounce-tangle model (paper Sec. 3, Eqs. 4-9).

Particle 1 is fixed. Particle 2 is placed with its reference point on the
sphere of radius :math:`R_{ex}` (Eq. 4) about particle 1's, at a random
orientation; overlapping placements are rejected.

Throw (Eq. 5)
    :math:`\Omega_v` is the solid angle of translation directions along which
    particle 2 hits particle 1, :math:`p_v = \langle \Omega_v / 4\pi\rangle`.
Engagement (Eq. 6)
    A director drawn uniformly in :math:`\Omega_v` carries particle 2 to
    contact; the pair is engaged if a branch of 2 crosses a net of 1 and a
    branch of 1 crosses a net of 2. :math:`p_e = \langle \Omega_e \rangle / 4\pi`.
Bounce (Eq. 7)
    From each engaged contact a bounce direction is drawn in the sector
    :math:`\Omega_b`; it traps if it carries particle 2 further toward the
    corner of the net (see ``trap``). :math:`p_{et} = \langle\Omega_t/\Omega_b\rangle`
    over engaged throws.
Entanglement (Eqs. 8-9)
    :math:`p_t = p_e\, p_{et}` and :math:`\phi_t = \phi\, p_t`.

docs/model.md gives the geometric definitions chosen where the paper is
vague, and the alternatives offered as options.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from meshstaple._kernels import tbt as kt
from meshstaple.errors import InputError
from meshstaple.model.estimate import Estimate, RunStats
from meshstaple.model.excluded_volume import orientation_bases
from meshstaple.model.montecarlo import Accumulator, Budget, run_chunks
from meshstaple.particle.particle import Particle

__all__ = ["ThrowBounceTangle", "TBTResult", "net_corners", "ratio", "overlapping", "throw", "engaged", "bounce"]

STREAM = 2
BOUNCE = {"hemisphere": 0, "reflection_cone": 1}
TRAP = {"blocked": 0, "corner": 1}


def ratio(acc: Accumulator, i: int, j: int) -> Estimate:
    """Ratio of two column means with its delta-method standard error."""
    mean = acc.mean
    cov = acc.covariance_of_mean
    x, y = mean[i], mean[j]
    if y == 0:
        return Estimate(math.nan, math.nan, acc.n)
    r = x / y
    var = (cov[i, i] - 2.0 * r * cov[i, j] + r * r * cov[j, j]) / (y * y)
    return Estimate(float(r), float(math.sqrt(max(var, 0.0))), acc.n)


def fibonacci_directions(k: int) -> np.ndarray:
    """k unit vectors of a spherical Fibonacci lattice, (k, 3) float."""
    i = np.arange(k) + 0.5
    z = 1.0 - 2.0 * i / k
    phi = np.pi * (1.0 + 5.0**0.5) * i
    r = np.sqrt(1.0 - z * z)
    return np.ascontiguousarray(np.stack([r * np.cos(phi), r * np.sin(phi), z], axis=1))


def net_corners(particle: Particle) -> tuple[np.ndarray, np.ndarray]:
    """Enclosed corners of each net, in the body frame.

    A net vertex is an enclosed corner when both polygon edges at it run
    along the backbone (the crown-leg joints of a staple, not its leg tips).
    Nets with no such vertex (imported meshes) use all their vertices.

    Returns
    -------
    corners : (c, 3) float
    net : (c,) int
    """
    segs = particle.segments
    scale = max(particle.bounding_radius, 1e-300)
    tol = 1e-9 * scale

    def on_backbone(a, b):
        for p, q in segs:
            d = q - p
            dd = d @ d
            if dd == 0:
                continue
            ok = True
            for x in (a, b):
                t = np.clip((x - p) @ d / dd, 0.0, 1.0)
                if np.linalg.norm(p + t * d - x) > tol:
                    ok = False
            if ok:
                return True
        return False

    corners, ids = [], []
    for k, poly in enumerate(particle.nets):
        found = []
        for j in range(len(poly)):
            prev, here, nxt = poly[j - 1], poly[j], poly[(j + 1) % len(poly)]
            if on_backbone(prev, here) and on_backbone(here, nxt):
                found.append(here)
        for c in found or list(poly):
            corners.append(c - particle.centroid)
            ids.append(k)
    return np.ascontiguousarray(np.array(corners).reshape(-1, 3)), np.array(ids, dtype=np.int64)


def _posed(particle: Particle, rotation: np.ndarray, position: np.ndarray):
    R = np.asarray(rotation, dtype=np.float64)
    x = np.asarray(position, dtype=np.float64)
    segs = np.ascontiguousarray(particle.body_segments @ R.T + x)
    tris = np.ascontiguousarray(particle.body_net_triangles @ R.T + x)
    return segs, tris


def overlapping(particle: Particle, rotation: np.ndarray, position: np.ndarray) -> bool:
    """Placement test: does particle 2 at this pose overlap particle 1?"""
    segs2, _ = _posed(particle, rotation, position)
    return bool(kt.chains_overlap(particle.body_segments, segs2, float(particle.cross_section.a)))


def throw(particle: Particle, rotation: np.ndarray, position: np.ndarray, directions: np.ndarray) -> np.ndarray:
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

    Returns
    -------
    (K,) float
        Translation to first contact [length]; inf where particle 2 misses,
        so ``isfinite`` marks the directions of Omega_v.
    """
    R = np.asarray(rotation, dtype=np.float64)
    rot2 = np.ascontiguousarray(particle.body_segments @ R.T)
    dirs = np.ascontiguousarray(np.asarray(directions, dtype=np.float64).reshape(-1, 3))
    return kt.throw_distances(particle.body_segments, rot2, np.asarray(position, dtype=np.float64), dirs,
                              float(particle.cross_section.a))


def engaged(particle: Particle, rotation: np.ndarray, position: np.ndarray) -> bool:
    """Engagement test (Sec. 3, Eq. 6) of a posed pair.

    True when a branch of particle 2 crosses a net of particle 1 and a branch
    of particle 1 crosses a net of particle 2.
    """
    segs2, tris2 = _posed(particle, rotation, position)
    return bool(kt.engaged_at(particle.body_segments, particle.body_net_triangles, segs2, tris2))


def bounce(particle: Particle, rotation: np.ndarray, position: np.ndarray, directions: np.ndarray,
           trap: str = "blocked") -> np.ndarray:
    """Bounce stage (Eq. 7): which bounce directions trap an engaged pair.

    Parameters
    ----------
    directions : (B, 3) float
        Bounce directions of particle 2 (Omega_b is the caller's choice).
    trap : {"blocked", "corner"}
        See :class:`ThrowBounceTangle`.

    Returns
    -------
    (B,) bool
        All False if the pair is not engaged.
    """
    segs2, tris2 = _posed(particle, rotation, position)
    corners, corner_net = net_corners(particle)
    dirs = np.ascontiguousarray(np.asarray(directions, dtype=np.float64).reshape(-1, 3))
    return kt.traps_at(particle.body_segments, particle.body_net_triangles, particle.net_ids, corners, corner_net,
                       segs2, tris2, dirs, float(particle.cross_section.a), TRAP[trap],
                       1e-9 * particle.bounding_radius)


@dataclass(frozen=True)
class TBTResult:
    """Result of :meth:`ThrowBounceTangle.run`.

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
    """

    probabilities: dict
    stats: RunStats
    accepted: int
    rejection_rate: float

    def density(self, phi: Estimate) -> Estimate:
        r"""Entanglement density :math:`\phi_t = \phi\, p_t` (Eq. 9), errors in quadrature."""
        p_t = self.probabilities["p_t"]
        value = phi.value * p_t.value
        rel = math.hypot(phi.rse, p_t.rse) if value != 0 else 0.0
        se = abs(value) * rel if value != 0 else phi.value * p_t.stderr
        return Estimate(value, se, p_t.n_samples)


class ThrowBounceTangle:
    """The throw-bounce-tangle model of a pair of identical particles.

    Parameters
    ----------
    orientation : {"isotropic", "pancake"}
    pancake_rule : {"symmetric", "minimum"}
    directions : int
        Throw directions per placement: 1 draws one uniform direction
        (unbiased), K > 1 a randomly turned spherical Fibonacci set of K.
    bounce : {"hemisphere", "reflection_cone"}
        Omega_b: the hemisphere of directions leaving the contact
        (u . n >= 0), or the cone of half-angle ``bounce_cone`` about the
        mirror reflection of the throw direction, within that hemisphere.
    bounce_cone : float
        Half-angle of the reflection cone [degrees].
    trap : {"blocked", "corner"}
        Omega_t: ``blocked`` if, moving along the bounce direction, particle 2
        runs into particle 1 again before the reciprocal engagement is lost
        (it is driven into the closed corner of the net, not out of it);
        ``corner`` if the point where particle 2's branch crosses particle
        1's net moves toward that net's nearest enclosed corner.
    placement_centre : {"centroid", "box"}
        The point of each particle that the placement sphere (Eq. 4) joins:
        the reference point (length-weighted backbone centroid), or the
        centre of the backbone's bounding box.
    """

    def __init__(
        self,
        orientation: str = "isotropic",
        pancake_rule: str = "symmetric",
        directions: int = 1,
        bounce: str = "hemisphere",
        bounce_cone: float = 45.0,
        trap: str = "blocked",
        placement_centre: str = "centroid",
    ):
        if bounce not in BOUNCE:
            raise InputError("model.bounce", f"{bounce!r} is not one of {', '.join(BOUNCE)}")
        if trap not in TRAP:
            raise InputError("model.trap", f"{trap!r} is not one of {', '.join(TRAP)}")
        if placement_centre not in ("centroid", "box"):
            raise InputError("model.placement_centre", f"{placement_centre!r} is not one of centroid, box")
        self.placement_centre = placement_centre
        self.orientation = orientation
        self.pancake_rule = pancake_rule
        self.directions = int(directions)
        self.bounce = bounce
        self.bounce_cone = float(bounce_cone)
        self.trap = trap

    @classmethod
    def from_spec(cls, model, sampling) -> "ThrowBounceTangle":
        """Build from the config's model and sampling sections."""
        return cls(model.orientation, model.pancake_rule, sampling.directions, model.bounce,
                   model.bounce_cone, model.trap, model.placement_centre)

    def run(
        self,
        particle: Particle,
        r_ex: float,
        *,
        seed: int = 1,
        budget: Budget = Budget(samples=100000, chunk=4096),
        outputs: tuple[str, ...] = ("p_v", "p_e", "p_et", "p_t"),
        progress=None,
    ) -> TBTResult:
        """Estimate the requested probabilities of Eqs. 5-8.

        Parameters
        ----------
        particle : Particle
            A round backbone (the capsule engine).
        r_ex : float
            Radius of the placement sphere [length], Eq. 4.
        seed : int
        budget : Budget
            ``samples`` counts placements, accepted or not.
        outputs : tuple of str
            Which of p_v, p_e, p_et, p_t (phi_t needs p_t) to estimate; the
            engagement and bounce stages run only when needed.
        """
        if not particle.is_round:
            raise InputError("sampling.backend",
                             "the throw-bounce-tangle model needs the exact capsule engine (round cross-section)")
        need_engage = bool(set(outputs) & {"p_e", "p_et", "p_t", "phi_t"})
        need_bounce = bool(set(outputs) & {"p_et", "p_t", "phi_t"})
        mode, bases = orientation_bases(particle, particle, self.orientation, self.pancake_rule)
        segs = particle.body_segments
        tris = particle.body_net_triangles
        tri_net = particle.net_ids
        corners, corner_net = net_corners(particle)
        rho = float(particle.cross_section.a)
        dirs = fibonacci_directions(self.directions)
        eps = 1e-9 * particle.bounding_radius
        cone_cos = math.cos(math.radians(self.bounce_cone))
        bounce_mode = BOUNCE[self.bounce]
        trap_mode = TRAP[self.trap]
        centre = np.zeros(3)
        if self.placement_centre == "box":
            pts = segs.reshape(-1, 3)
            centre = 0.5 * (pts.min(axis=0) + pts.max(axis=0))

        def kernel(key, n):
            return kt.tbt_samples(segs, tris, tri_net, corners, corner_net, segs, tris, rho, float(r_ex), centre, key,
                                  n, mode, bases, dirs, need_engage, need_bounce, bounce_mode, cone_cos, trap_mode, eps)

        wanted = [o for o in outputs if o in ("p_v", "p_e", "p_et", "p_t", "phi_t")]

        def estimates(acc):
            out = {}
            if "p_v" in wanted:
                out["p_v"] = ratio(acc, 1, 0)
            if "p_e" in wanted:
                out["p_e"] = ratio(acc, 2, 0)
            if "p_et" in wanted:
                out["p_et"] = ratio(acc, 3, 2)
            if "p_t" in wanted or "phi_t" in wanted:
                out["p_t"] = ratio(acc, 3, 0)
            return out

        def rse(acc):
            values = [e.rse for e in estimates(acc).values()]
            return max(values) if values else math.inf

        acc, stats = run_chunks(kernel, kt.COLUMNS, seed, budget, rse=rse, stream=STREAM, progress=progress)
        accepted = int(round(acc.s1[0]))
        rejection = 1.0 - accepted / acc.n if acc.n else math.nan
        return TBTResult(estimates(acc), stats, accepted, rejection)
