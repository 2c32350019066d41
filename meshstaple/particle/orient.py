"""Orientation modes: isotropic, and the 'pancake' bias of Sec. 6.

Pancaking (Murphy et al., paper Sec. 6, Fig. 12): under vibration and
gravity, a particle comes to rest with (i) its crown in the horizontal plane
and (ii) the sum of the angles of its other edges (the legs) to that plane
as small as possible. Its yaw about the vertical stays uniform.

The rule implemented by :func:`pancake_bases`:

1. Turn the crown onto the x axis; the remaining freedom is the roll phi
   about the crown.
2. Minimise S(phi) = sum over non-crown edges of asin(|e_z|), the angle of
   each edge to the horizontal plane.
3. ``rule="symmetric"`` (default) only considers rests in which every leg
   makes the same angle with the plane, the mirror symmetry of the staple
   kept: this is the family of rests the paper describes for Fig. 12b (legs
   protruding on either side for beta < 90, from one side only for
   beta > 90, with a sharp switch at 90). ``rule="minimum"`` takes the
   unconstrained minimum, which for theta < 90 lays one leg flat and lifts
   the other; its ties are broken toward the most symmetric rest
   (smallest max - min of the leg angles).
4. Remaining ties (the upside-down rest phi + pi; at beta = 90 the
   two-sided and the one-sided rests) are equally likely: each sample
   picks one uniformly.

The crown is the edge the particle's kind names
(:attr:`meshstaple.particle.kinds.Kind.crown_edge`): the edge joining nodes
1 and 2 for staple-like factories and the longest edge otherwise; an
imported surface lies with its smallest principal axis of inertia vertical.
"""

from __future__ import annotations

import numpy as np

from meshstaple.particle.kinds import KINDS, longest_edge
from meshstaple.particle.particle import Particle

__all__ = ["pancake_bases", "crown_edge"]

_GRID = 7200
_ANGLE_TOL = 1e-9
_SYMMETRY_WEIGHT = 1e-6
_SYMMETRIC_WEIGHT = 1e3


def crown_edge(particle: Particle) -> int:
    """Index of the crown edge: the rule of the particle's kind (see module notes)."""
    kind = KINDS.get(particle.kind)
    return (kind.crown_edge if kind is not None else longest_edge)(particle)


def _align(d: np.ndarray) -> np.ndarray:
    """A rotation taking unit d onto +x."""
    x = np.array([1.0, 0.0, 0.0])
    v = np.cross(d, x)
    c = float(d @ x)
    if np.linalg.norm(v) < 1e-12:
        return np.eye(3) if c > 0 else np.diag([-1.0, -1.0, 1.0])
    k = np.array([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]])
    return np.eye(3) + k + k @ k / (1.0 + c)


def _roll(phi: np.ndarray) -> np.ndarray:
    c, s = np.cos(phi), np.sin(phi)
    out = np.zeros(np.shape(phi) + (3, 3))
    out[..., 0, 0] = 1.0
    out[..., 1, 1] = c
    out[..., 1, 2] = -s
    out[..., 2, 1] = s
    out[..., 2, 2] = c
    return out


def pancake_bases(particle: Particle, rule: str = "symmetric") -> np.ndarray:
    """Resting orientations of a particle, (q, 3, 3) float, equally likely.

    Each maps body coordinates to a world frame whose z axis is vertical;
    a sample adds a uniform yaw about z.

    Parameters
    ----------
    particle : Particle
    rule : {"symmetric", "minimum"}
        ``minimum`` minimises the sum of leg angles over all rolls, breaking
        ties by symmetry. ``symmetric`` minimises it over the rolls at which
        all legs make the same angle with the plane (falling back to
        ``minimum`` when there are none).
    """
    if particle.surface is not None:
        _, vecs = np.linalg.eigh(particle.surface.moment_inertia)
        # the axis of largest moment of inertia is the thinnest: make it vertical
        base = np.stack([vecs[:, 0], np.cross(vecs[:, 2], vecs[:, 0]), vecs[:, 2]])
        return np.stack([base, _roll(np.array(np.pi)) @ base])
    seg = particle.body_segments
    vec = seg[:, 1] - seg[:, 0]
    lengths = np.linalg.norm(vec, axis=1)
    if len(seg) == 0 or lengths.max() == 0:
        return np.eye(3)[None]
    crown = crown_edge(particle)
    align = _align(vec[crown] / lengths[crown])
    others = [e for e in range(len(seg)) if e != crown and lengths[e] > 0]
    if not others:
        return np.stack([align, _roll(np.array(np.pi)) @ align])
    dirs = (align @ (vec[others] / lengths[others, None]).T).T  # (k, 3), crown on x

    def angles(phi):
        z = np.sin(phi)[..., None] * dirs[:, 1] + np.cos(phi)[..., None] * dirs[:, 2]
        return np.arcsin(np.clip(np.abs(z), 0.0, 1.0))

    def total(phi):
        return angles(phi).sum(axis=-1)

    def spread(phi):
        a = angles(phi)
        return a.max(axis=-1) - a.min(axis=-1)

    if rule == "symmetric":
        phis = _rests(lambda phi: total(phi) + _SYMMETRIC_WEIGHT * spread(phi), len(others))
        phis = phis[spread(phis) <= 1e-6]
        if len(phis):
            return _roll(phis) @ align
    elif rule != "minimum":
        raise ValueError(f"unknown pancake rule {rule!r}")
    return _roll(_rests(lambda phi: total(phi) + _SYMMETRY_WEIGHT * spread(phi), len(others))) @ align


def _rests(objective, n_legs: int) -> np.ndarray:
    """The global minimisers of a periodic objective of the roll, refined."""
    grid = np.linspace(0.0, 2 * np.pi, _GRID, endpoint=False)
    step = 2 * np.pi / _GRID
    f = objective(grid)
    tol = 1e-9 * max(1.0, abs(f.min())) + _SYMMETRY_WEIGHT * step * n_legs
    if np.count_nonzero(f <= f.min() + tol) > _GRID // 4:
        return np.linspace(0.0, 2 * np.pi, 64, endpoint=False)
    phis = _local_minima(objective, grid, step)
    fp = objective(phis)
    return phis[fp <= fp.min() + tol]


def _local_minima(fun, grid: np.ndarray, step: float) -> np.ndarray:
    """Refined local minima of a periodic function sampled on ``grid``."""
    from scipy.optimize import minimize_scalar

    f = fun(grid)
    is_min = (f <= np.roll(f, 1)) & (f <= np.roll(f, -1))
    out = []
    for i in np.flatnonzero(is_min):
        centre = grid[i]
        res = minimize_scalar(fun, bounds=(centre - step, centre + step), method="bounded", options={"xatol": 1e-13})
        x = res.x if res.fun <= f[i] else centre
        if not any(abs(((x - y) + np.pi) % (2 * np.pi) - np.pi) < 2 * step for y in out):
            out.append(x)
    return np.array(out)
