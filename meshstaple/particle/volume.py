r"""Exact volume of a round backbone: the union of its capsules.

Where the only overlaps are at the joints, the union of a capsule chain of
radius r has the closed form

.. math::

    V = \pi r^2 \sum_i L_i + \tfrac{2}{3}\pi r^3 n_f
        + \sum_\text{joints} \tfrac{2}{3} r^3 \left[(\pi - \alpha) - 2\cot(\alpha/2)\right]

with :math:`n_f` free ends (hemispherical caps) and :math:`\alpha` the
interior angle at each joint: a lune of the joint ball of dihedral angle
:math:`\pi - \alpha` is gained on the outside of the bend, and on the inside
each cylinder gives up the wedge beyond the bisecting plane,
:math:`\tfrac{2}{3} r^3 \cot(\alpha/2)`. The form holds when every node joins
at most two edges, each edge is longer than the wedges cut from its two ends
(:math:`r\cot(\alpha/2)` each) and non-adjacent capsules are disjoint.

Every other design (folded legs, sharp hooks, branches, crossings) is
integrated numerically by nearest-segment ownership
(:func:`meshstaple.engine._kernels.volume.union_volume_quadrature`),
refined until two successive Richardson estimates agree to ``rtol``.
"""

from __future__ import annotations

import numpy as np

from meshstaple.engine._kernels.volume import union_volume_quadrature

__all__ = ["round_volume", "analytic_chain_volume", "quadrature_volume"]


def _segment_distance(p0, p1, q0, q1) -> float:
    """Closest distance between two segments (small helper for validity checks)."""
    from meshstaple.engine._kernels.geometry import segment_segment_dist2

    return float(np.sqrt(segment_segment_dist2(p0, p1, q0, q1)))


def analytic_chain_volume(segments: np.ndarray, r: float) -> float | None:
    """Closed-form union volume, or None where its assumptions fail.

    Parameters
    ----------
    segments : (m, 2, 3) float
    r : float
        Capsule radius [length].
    """
    segments = np.asarray(segments, dtype=np.float64)
    m = len(segments)
    if m == 0:
        return None
    lengths = np.linalg.norm(segments[:, 1] - segments[:, 0], axis=1)
    if np.any(lengths <= 0):
        return None
    keys = {}
    ends = np.zeros((m, 2), dtype=np.int64)
    scale = max(float(np.abs(segments).max()), r)
    for i in range(m):
        for k in range(2):
            key = tuple(np.round(segments[i, k] / (1e-12 * scale)).astype(np.int64))
            ends[i, k] = keys.setdefault(key, len(keys))
    incident: dict[int, list[tuple[int, int]]] = {}
    for i in range(m):
        for k in range(2):
            incident.setdefault(int(ends[i, k]), []).append((i, k))
    setback = np.zeros(m)
    joint_terms = 0.0
    n_free = 0
    for node, members in incident.items():
        if len(members) > 2:
            return None
        if len(members) == 1:
            n_free += 1
            continue
        (i, ki), (j, kj) = members
        if i == j:
            return None
        di = segments[i, 1 - ki] - segments[i, ki]
        dj = segments[j, 1 - kj] - segments[j, kj]
        cos_a = float(di @ dj / (lengths[i] * lengths[j]))
        alpha = float(np.arccos(np.clip(cos_a, -1.0, 1.0)))
        if alpha <= 1e-9:
            return None
        cot = 1.0 / np.tan(0.5 * alpha)
        setback[i] += r * max(cot, 0.0)
        setback[j] += r * max(cot, 0.0)
        joint_terms += (2.0 / 3.0) * r**3 * ((np.pi - alpha) - 2.0 * cot)
    if np.any(setback > lengths):
        return None
    shared = [set(ends[i]) for i in range(m)]
    for i in range(m):
        for j in range(i + 1, m):
            if shared[i] & shared[j]:
                continue
            if _segment_distance(*segments[i], *segments[j]) < 2.0 * r:
                return None
    return float(np.pi * r * r * lengths.sum() + (2.0 / 3.0) * np.pi * r**3 * n_free + joint_terms)


def quadrature_volume(segments: np.ndarray, r: float, rtol: float = 1e-7, max_n: int = 256) -> tuple[float, float]:
    """Union volume by ownership quadrature with Richardson refinement.

    Returns
    -------
    volume : float
    error : float
        Estimated absolute error of ``volume``.
    """
    segments = np.ascontiguousarray(segments, dtype=np.float64)
    n = 16
    prev = union_volume_quadrature(segments, r, n)
    prev_rich = None
    while True:
        n *= 2
        cur = union_volume_quadrature(segments, r, n)
        rich = (4.0 * cur - prev) / 3.0
        if prev_rich is not None:
            err = abs(rich - prev_rich)
            if err <= rtol * abs(rich) or n >= max_n:
                return float(rich), float(max(err, abs(cur - prev) / 3.0) if n >= max_n and err > rtol * abs(rich) else err)
        prev, prev_rich = cur, rich


def round_volume(segments: np.ndarray, r: float) -> float:
    """Exact volume of the union of capsules of radius ``r`` [length^3].

    A backbone without segments is a single ball.
    """
    segments = np.asarray(segments, dtype=np.float64).reshape(-1, 2, 3)
    if len(segments) == 0:
        return float(4.0 / 3.0 * np.pi * r**3)
    exact = analytic_chain_volume(segments, r)
    if exact is not None:
        return exact
    return quadrature_volume(segments, r)[0]
