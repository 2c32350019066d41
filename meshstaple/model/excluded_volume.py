r"""Excluded volume, packing density and excluded radius (paper Eqs. 1-4).

Three estimators of the same orientation-averaged excluded volume:

``plain`` (Eq. 1)
    Particle 2 is placed with a random orientation and its reference point
    uniform in a ball of volume :math:`V` about particle 1's:

    .. math:: V_{ex} = \frac{c}{N} V

    with c overlaps in N placements. Works with every backend.

``union`` (round backbones)
    For a fixed relative rotation R the overlap region is the union of
    convex pieces :math:`A_{kl} = s_k \oplus (-R s_l) \oplus B(\rho)`,
    :math:`\rho = r_1 + r_2`, whose volumes are exact (Steiner):

    .. math:: |A_{kl}| = \tfrac{4\pi}{3}\rho^3 + \pi\rho^2 (L_k + L_l)
              + 2\rho L_k L_l |\sin\gamma_{kl}|.

    A Karp-Luby-Madras estimator picks a piece in proportion to its volume,
    a point uniformly inside it, and weights it by 1/(number of pieces
    holding the point). For isotropic orientations
    :math:`E|\sin\gamma| = \pi/4` gives :math:`E[W]` in closed form and is used
    as a control variate. No sample is wasted outside the overlap region.
    One pseudo-random point per rotation.

``rqmc`` (round backbones; the default)
    The same union estimator driven by randomised quasi-Monte Carlo: R
    independently scrambled Sobol sequences over the rotation and the
    in-piece coordinates, P points per rotation (a digitally shifted net),
    the same control variate where E[W] is known (isotropic or fixed
    orientations; pancake rests go without it). The estimate is the mean of
    the R replicate estimates, its standard error their spread over
    :math:`\sqrt{R}`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from meshstaple._kernels import sampling as ks
from meshstaple._kernels import sobol
from meshstaple._kernels import vex as kv
from meshstaple._kernels import vex_rqmc as kq
from meshstaple.errors import InputError
from meshstaple.model.estimate import Estimate, RunStats
from meshstaple.model.montecarlo import Budget, run_chunks, run_scrambles
from meshstaple._kernels.sampling import EULER, FIXED, ISOTROPIC, PANCAKE
from meshstaple.particle.orient import pancake_bases
from meshstaple.particle.particle import Particle

__all__ = [
    "ExcludedVolume",
    "ExcludedVolumeResult",
    "packing_density",
    "packing_fraction",
    "excluded_radius",
    "orientation_bases",
]

STREAM = 1
ESTIMATORS = ("auto", "rqmc", "union", "plain")
SCRAMBLES = 16  # R: replicates of the rqmc estimator
ROTATION_POINTS = 16  # P: rqmc points per rotation, chosen by measurement (docs/performance.md)
MAX_ROTATION_POINTS = 1024


@dataclass(frozen=True)
class ExcludedVolumeResult:
    """Result of :meth:`ExcludedVolume.run`.

    Attributes
    ----------
    v_ex : Estimate
        Excluded volume [length^3]. For ``rqmc`` the standard error is the
        spread of the R replicate estimates over sqrt(R) (R - 1 degrees of
        freedom) and ``n_samples`` counts points: R x rotations x P.
    stats : RunStats
    estimator : str
        ``plain``, ``union`` or ``rqmc``.
    backend : str
        ``capsule`` or ``mesh``.
    sampling_radius : float or None
        Radius of the placement ball of the plain estimator [length]; None
        for ``union`` and ``rqmc``, which place no ball.
    scrambles : int or None
        R, for ``rqmc``.
    rotation_points : int or None
        P, for ``rqmc``.
    """

    v_ex: Estimate
    stats: RunStats
    estimator: str
    backend: str
    sampling_radius: float | None
    scrambles: int | None = None
    rotation_points: int | None = None


def orientation_bases(p1: Particle, p2: Particle, orientation: str, pancake_rule: str = "symmetric"):
    """Kernel mode code and resting orientations for an orientation mode.

    The pancake kernels draw both particles' rests from one table, so the two
    particles must be the same design (the only case the model uses).
    """
    if orientation == "isotropic":
        return ISOTROPIC, np.eye(3)[None].copy()
    if orientation == "euler":
        return EULER, np.eye(3)[None].copy()
    if orientation == "pancake":
        if p1 is not p2:
            raise InputError("model.orientation", "pancake orientations need two particles of the same design")
        return PANCAKE, np.ascontiguousarray(pancake_bases(p1, pancake_rule))
    raise InputError("model.orientation", f"{orientation!r} is not one of isotropic, pancake, euler")


class ExcludedVolume:
    """Orientation-averaged excluded volume of two particles (Eq. 1).

    Parameters
    ----------
    estimator : {"auto", "rqmc", "union", "plain"}
        ``auto`` is ``rqmc`` for round backbones on the capsule backend and
        ``plain`` otherwise.
    orientation : {"isotropic", "pancake", "euler"}
        ``euler``: uniform ZYZ Euler angles, an implementation hypothesis (not Haar); its
        ``auto`` estimator is ``union``, since ``rqmc`` maps its points to Haar rotations.
    pancake_rule : {"symmetric", "minimum"}
        See :mod:`meshstaple.particle.orient`.
    sampling_radius : float, optional
        Radius of the placement ball of the plain estimator [length]; by
        default the smallest holding every overlapping placement, the sum of
        the bounding radii. Eq. (1) does not depend on it once it is large
        enough; a larger ball only wastes samples.
    backend : {"auto", "capsule", "mesh"}
    segments : int
        Circular resolution of meshes built for the mesh backend.
    relative_rotation : (3, 3) float, optional
        Hold particle 2 at this orientation instead of averaging
        (validation against closed forms at a fixed angle).
    scrambles : int
        R, independent scrambles of the ``rqmc`` estimator (at least 2).
    rotation_points : int
        P, ``rqmc`` points per rotation (a power of two).
    """

    def __init__(
        self,
        estimator: str = "auto",
        orientation: str = "isotropic",
        pancake_rule: str = "symmetric",
        sampling_radius: float | None = None,
        backend: str = "auto",
        segments: int = 32,
        relative_rotation: np.ndarray | None = None,
        scrambles: int = SCRAMBLES,
        rotation_points: int = ROTATION_POINTS,
    ):
        if estimator not in ESTIMATORS:
            raise InputError("sampling.estimator", f"{estimator!r} is not one of {', '.join(ESTIMATORS)}")
        if not (isinstance(scrambles, int) and scrambles >= 2):
            raise InputError("sampling.scrambles", f"must be a whole number >= 2, got {scrambles!r}")
        if not (isinstance(rotation_points, int) and rotation_points >= 1
                and rotation_points & (rotation_points - 1) == 0 and rotation_points <= MAX_ROTATION_POINTS):
            raise InputError("sampling.rotation_points",
                             f"must be a power of two from 1 to {MAX_ROTATION_POINTS}, got {rotation_points!r}")
        self.estimator = estimator
        self.orientation = orientation
        self.pancake_rule = pancake_rule
        self.sampling_radius = sampling_radius
        self.backend = backend
        self.segments = segments
        self.relative_rotation = relative_rotation
        self.scrambles = scrambles
        self.rotation_points = rotation_points

    def _resolve(self, p1: Particle, p2: Particle) -> tuple[str, str]:
        round_pair = p1.is_round and p2.is_round
        backend = self.backend
        if backend == "auto":
            backend = "capsule" if round_pair else "mesh"
        if backend == "capsule" and not round_pair:
            raise InputError("sampling.backend", "capsule needs round cross-sections; use mesh or auto")
        estimator = self.estimator
        if estimator == "auto":
            estimator = "plain" if backend != "capsule" else "union" if self.orientation == "euler" else "rqmc"
        if estimator == "rqmc" and self.orientation == "euler":
            raise InputError("sampling.estimator", "rqmc maps its points to Haar rotations; orientation euler "
                                                   "needs union or plain")
        if estimator in ("union", "rqmc") and backend != "capsule":
            raise InputError("sampling.estimator",
                             f"{estimator} needs round backbones on the capsule backend; use plain")
        return estimator, backend

    def run(
        self,
        p1: Particle,
        p2: Particle | None = None,
        *,
        seed: int = 1,
        budget: Budget = Budget(),
        progress=None,
        observer=None,
    ) -> ExcludedVolumeResult:
        """Estimate V_ex of particle 1 and particle 2 (default: a copy of 1).

        Parameters
        ----------
        p1, p2 : Particle
        seed : int
            Sole source of randomness.
        budget : Budget
            Sample count, target relative standard error, time budget.
        progress : callable, optional
            Called as progress(samples, rse) after each chunk.
        observer : callable, optional
            Called as observer(Estimate, seconds) after each chunk.

        Returns
        -------
        ExcludedVolumeResult
            V_ex [length^3] with its standard error.
        """
        p2 = p1 if p2 is None else p2
        estimator, backend = self._resolve(p1, p2)
        if self.relative_rotation is not None:
            mode, bases = FIXED, np.ascontiguousarray(np.asarray(self.relative_rotation, dtype=np.float64)[None])
        else:
            mode, bases = orientation_bases(p1, p2, self.orientation, self.pancake_rule)
        radius = self.sampling_radius or (p1.bounding_radius + p2.bounding_radius)
        if radius < p1.bounding_radius + p2.bounding_radius and estimator == "plain":
            raise InputError(
                "model.sampling_radius",
                f"{radius:g} is smaller than the sum of bounding radii {p1.bounding_radius + p2.bounding_radius:g}; "
                "overlaps outside the ball would be missed",
            )
        s1 = p1.body_segments
        s2 = p2.body_segments
        rho = 0.5 * (p1.cross_section.a + p2.cross_section.a)
        if estimator == "rqmc":
            return self._run_rqmc(s1, s2, rho, mode, bases, seed, budget, progress, observer, backend)
        if estimator == "union":
            mean_total = _known_total(s1, s2, rho, mode, bases)

            def kernel(key, n):
                return kv.union_samples(s1, s2, rho, key, n, mode, bases, mean_total)

            scale = 1.0
        elif backend == "capsule":

            def kernel(key, n):
                return kv.plain_hits(s1, s2, rho, radius, key, n, mode, bases)

            scale = 4.0 / 3.0 * math.pi * radius**3
        else:
            from meshstaple.engine.backend import get_backend

            engine = get_backend(backend, p1, p2, segments=self.segments)

            def kernel(key, n):
                R = ks.rotations(key, n, kv.PLAIN_DIMS, 0, mode, bases)
                u = ks.uniforms(key, n, kv.PLAIN_DIMS)
                x = _ball_points(u[:, 3], u[:, 4], u[:, 5], radius)
                return engine.overlap(p1, p2, R, x, with_distance=False).overlap.astype(np.float64)

            scale = 4.0 / 3.0 * math.pi * radius**3

        def rse(acc):
            m = acc.mean[0]
            return math.sqrt(max(acc.covariance_of_mean[0, 0], 0.0)) / abs(m) if m != 0 else math.inf

        def estimate(acc):
            se = scale * math.sqrt(max(float(acc.covariance_of_mean[0, 0]), 0.0))
            return Estimate(scale * float(acc.mean[0]), se, acc.n)

        watch = (lambda acc, t: observer(estimate(acc), t)) if observer is not None else None
        acc, stats = run_chunks(kernel, 1, seed, budget, rse=rse, stream=STREAM, progress=progress, observer=watch)
        return ExcludedVolumeResult(estimate(acc), stats, estimator, backend,
                                    float(radius) if estimator == "plain" else None)

    def _run_rqmc(self, s1, s2, rho, mode, bases, seed, budget, progress, observer, backend):
        """The ``rqmc`` estimator: R scrambles of the union kernel at P points per rotation."""
        mean_total = _known_total(s1, s2, rho, mode, bases)
        net = _rotation_net(self.rotation_points)

        def kernel(columns, shifts, start, count):
            return kq.union_scores(s1, s2, rho, columns, shifts, start, count, net, mode, bases, mean_total)

        def estimate(reps):
            return Estimate(reps.mean, reps.stderr, reps.n)

        watch = (lambda reps, t: observer(estimate(reps), t)) if observer is not None else None
        reps, stats = run_scrambles(kernel, kq.DIMS, seed, budget, scrambles=self.scrambles,
                                    samples_per_row=self.rotation_points, stream=STREAM, progress=progress,
                                    observer=watch)
        return ExcludedVolumeResult(estimate(reps), stats, "rqmc", backend, None, self.scrambles,
                                    self.rotation_points)


def _rotation_net(points: int) -> np.ndarray:
    """(P, 5) int64: the first P unscrambled Sobol points over a rotation's point dimensions."""
    return sobol.digit_block(sobol.generator_columns(kq.POINT_DIMS), np.zeros(kq.POINT_DIMS, dtype=np.int64), 0, points)


def _ball_points(u1, u2, u3, radius):
    z = 2.0 * u1 - 1.0
    s = np.sqrt(np.maximum(0.0, 1.0 - z * z))
    phi = 2.0 * np.pi * u2
    r = radius * np.cbrt(u3)
    return np.stack([r * s * np.cos(phi), r * s * np.sin(phi), r * z], axis=1)


def _lengths(segs):
    return np.linalg.norm(segs[:, 1] - segs[:, 0], axis=1)


def _known_total(s1, s2, rho, mode, bases) -> float:
    """E[W], the control variate's mean: closed form for isotropic or fixed orientations, else -1."""
    if mode == ISOTROPIC:
        return _mean_total(s1, s2, rho)
    if mode == FIXED:
        return _fixed_total(s1, s2, rho, bases[0])
    return -1.0


def _mean_total(s1, s2, rho) -> float:
    """E[sum_kl |A_kl|] over Haar rotations (E|sin gamma| = pi / 4)."""
    l1, l2 = _lengths(s1), _lengths(s2)
    m1, m2 = len(l1), len(l2)
    return float(
        m1 * m2 * 4.0 / 3.0 * math.pi * rho**3
        + math.pi * rho * rho * (m2 * l1.sum() + m1 * l2.sum())
        + 2.0 * rho * (math.pi / 4.0) * l1.sum() * l2.sum()
    )


def _fixed_total(s1, s2, rho, R) -> float:
    """sum_kl |A_kl| at a fixed relative rotation."""
    a = s1[:, 1] - s1[:, 0]
    b = (s2[:, 1] - s2[:, 0]) @ R.T
    area = np.linalg.norm(np.cross(a[:, None], b[None]), axis=-1)
    la, lb = np.linalg.norm(a, axis=1), np.linalg.norm(b, axis=1)
    return float((4.0 / 3.0 * math.pi * rho**3 + math.pi * rho * rho * (la[:, None] + lb[None]) + 2 * rho * area).sum())


def packing_density(v_ex: Estimate, packing_constant: float, reference_length: float) -> Estimate:
    r"""Volumetric particle density per :math:`l^3`, Eq. (3): :math:`\phi = C l^3 / V_{ex}`.

    Infinite, with an undefined standard error, when no V_ex sample hit (an
    estimate of 0: too few samples for the design).
    """
    if v_ex.value <= 0:
        return Estimate(math.inf, math.nan, v_ex.n_samples)
    value = packing_constant * reference_length**3 / v_ex.value
    return Estimate(value, value * v_ex.rse, v_ex.n_samples)


def packing_fraction(v_ex: Estimate, packing_constant: float, particle_volume: float) -> Estimate:
    r"""Packing fraction, Eq. (2): :math:`PF = C V_p / V_{ex}` (V_p exact); infinite when V_ex is estimated 0."""
    if v_ex.value <= 0:
        return Estimate(math.inf, math.nan, v_ex.n_samples)
    value = packing_constant * particle_volume / v_ex.value
    return Estimate(value, value * v_ex.rse, v_ex.n_samples)


def excluded_radius(v_ex: Estimate) -> Estimate:
    r"""Excluded radius, Eq. (4): :math:`R_{ex} = (3 V_{ex} / 4\pi)^{1/3}` [length]."""
    value = (3.0 * v_ex.value / (4.0 * math.pi)) ** (1.0 / 3.0)
    return Estimate(value, value * v_ex.rse / 3.0, v_ex.n_samples)
