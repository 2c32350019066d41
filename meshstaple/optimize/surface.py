r"""The optimum of the evaluated trials: a local quadratic fit, with bootstrap errors.

The best trial of a noisy search is biased (upward when maximizing) and its
location jumps between neighbouring trials. As for a design map
(:mod:`meshstaple.analysis.optimum`), the optimum is located on a smooth local
fit instead, in any number of dimensions, and its uncertainty comes from a
parametric bootstrap.

Method
------
Coordinates are the unit cube of the space, :math:`u_j = (x_j - x_j^{lo}) /
(x_j^{hi} - x_j^{lo})` (in :math:`\log x` for a log axis). The objective is
:math:`y = \pm v` so that it is maximized. One design enters once: where a
design was evaluated more than once, its most precise evaluation.

1. *Window.* About a centre :math:`c` (first: the given start), the
   :math:`k = \max(3p, 30)` trials nearest :math:`c`, where
   :math:`p = (d+1)(d+2)/2` is the number of coefficients of a quadratic in
   :math:`d` dimensions; the radius is :math:`h = 1.25\,r_k`.
2. *Fit.* :math:`f(u) = a + b^\top (u - c) + \tfrac12 (u - c)^\top H (u - c)`
   by weighted least squares, weights :math:`(1 - r_i^2/h^2)^2 / s_i^2`.
3. *Maximum.* If :math:`H` is negative definite and its stationary point
   :math:`c - H^{-1} b` is within :math:`h`, inside the cube and feasible
   (``optimize.constraints``), it is the maximum (interior). Otherwise the
   maximum is the best of a dense set of feasible points of the window:
   scrambled Sobol points in the ball of radius :math:`h` (clipped to the
   cube, so that faces are reached) and the window's trials, refined twice
   with points in balls of radius :math:`h/6` and :math:`h/36` about the
   best; the optimum then lies on the edge of the feasible region (a
   constraint or a bound). The centre moves to the maximum and steps 1-3
   repeat until it moves by less than :math:`10^{-3} h` (12 times at most).
4. *Bootstrap.* Each trial is redrawn as :math:`y_i^* = y_i + \kappa s_i z_i`,
   :math:`z_i \sim N(0, 1)`, :math:`\kappa = \max(1, \sqrt{\chi^2/\nu})` of
   the final fit; the fit of the final window is redone and maximized over
   the final candidate set. The standard deviations of the replicates'
   location and value are the reported errors (one Monte Carlo standard
   error).
5. *Fit systematics.* Steps 1-3 are redone with :math:`k` times 2/3 and 3/2;
   the larger shift of location and value is reported apart.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["SurfaceFit", "local_fit"]

MIN_WINDOW = 30
MAX_STEPS = 12
BALL_POINTS = 2**9
ZOOM_POINTS = 2**7


@dataclass(frozen=True)
class SurfaceFit:
    """The optimum of a local quadratic fit.

    Attributes
    ----------
    location, location_err : dict
        Dotted key -> value at the optimum, and its bootstrap standard error.
    value, value_err : float
        The fitted objective at the optimum and its standard error.
    interior : bool
        True: the fit's stationary point; False: on the edge of the feasible
        region (a constraint or a bound).
    cells : int
        Trials in the final window.
    chi2_dof : float
    radius : float
        Window radius in unit-cube coordinates.
    bootstrap : int
    location_sys : dict
        The larger shift of the location with the window's trial count times
        2/3 and 3/2 (fit systematics), and ``value`` for the objective.
    """

    location: dict
    location_err: dict
    value: float
    value_err: float
    interior: bool
    cells: int
    chi2_dof: float
    radius: float
    bootstrap: int
    location_sys: dict

    def describe(self, objective: str) -> str:
        where = "interior maximum" if self.interior else "on the edge of the feasible region"
        loc = ", ".join(f"{k} = {v:.5g} ± {self.location_err[k]:.2g} (sys {self.location_sys[k]:.2g})"
                        for k, v in self.location.items())
        return (f"local quadratic fit over {self.cells} trials (radius {self.radius:.3g} of the space, chi2/dof "
                f"{self.chi2_dof:.2f}, {self.bootstrap} bootstrap replicates; {where}): {loc}; fitted {objective} = "
                f"{self.value:.5g} ± {self.value_err:.2g} (sys {self.location_sys['value']:.2g})")


def _design_matrix(d: np.ndarray) -> np.ndarray:
    m, n = d.shape
    cols = [np.ones(m)] + [d[:, i] for i in range(n)]
    for i in range(n):
        for j in range(i, n):
            cols.append(d[:, i] * d[:, j] * (0.5 if i == j else 1.0))
    return np.column_stack(cols)


def _unpack(beta: np.ndarray, n: int):
    b = beta[1:n + 1]
    hess = np.zeros((n, n))
    k = n + 1
    for i in range(n):
        for j in range(i, n):
            hess[i, j] = hess[j, i] = beta[k]
            k += 1
    return beta[0], b, hess


def _quadratic(beta: np.ndarray, c: np.ndarray, points: np.ndarray) -> np.ndarray:
    a, b, hess = _unpack(beta, len(c))
    d = points - c
    return a + d @ b + 0.5 * np.einsum("ij,jk,ik->i", d, hess, d)


class _Fit:
    """A weighted quadratic about ``c`` over the ``k`` nearest trials."""

    def __init__(self, u, y, s, c, k):
        dist = np.linalg.norm(u - c, axis=1)
        k = min(k, len(u))
        self.h = 1.25 * max(float(np.partition(dist, k - 1)[k - 1]), 1e-9)
        self.inside = np.flatnonzero(dist < self.h)
        self.c = c
        d = u[self.inside] - c
        self.a_mat = _design_matrix(d)
        self.kernel = (1.0 - (dist[self.inside] / self.h) ** 2) ** 2
        self.s = s[self.inside]
        self.beta, self.chi2_dof = self.solve(y[self.inside])

    def solve(self, y):
        sw = np.sqrt(self.kernel) / self.s
        beta = np.linalg.lstsq(self.a_mat * sw[:, None], y * sw, rcond=None)[0]
        resid = (y - self.a_mat @ beta) / self.s
        return beta, float(resid @ resid / max(len(y) - self.a_mat.shape[1], 1))


def _ball(c: np.ndarray, radius: float, n: int, seed: int) -> np.ndarray:
    """n (a power of 2) scrambled-Sobol points uniform in the ball about c, clipped to the unit cube."""
    from scipy.stats import norm, qmc

    d = len(c)
    q = qmc.Sobol(d + 1, scramble=True, seed=seed).random_base2(int(math.log2(n)))
    z = norm.ppf(np.clip(q[:, :d], 1e-12, 1 - 1e-12))
    z /= np.linalg.norm(z, axis=1, keepdims=True)
    r = radius * q[:, d] ** (1.0 / d)
    return np.clip(c + z * r[:, None], 0.0, 1.0)


def _stationary(beta, c, h, feasible):
    _, b, hess = _unpack(beta, len(c))
    if np.linalg.eigvalsh(hess).max() >= 0:
        return None
    x = c - np.linalg.solve(hess, b)
    if np.linalg.norm(x - c) > h or np.any(x < 0) or np.any(x > 1) or not feasible(x[None, :])[0]:
        return None
    return x


def _maximize(fit: _Fit, u, feasible, seed: int):
    """(point, dense feasible candidates, interior) of the fit's maximum over the feasible window."""
    pts = _ball(fit.c, fit.h, BALL_POINTS, seed)
    cands = np.concatenate([pts[feasible(pts)], u[fit.inside]])
    best = cands[np.argmax(_quadratic(fit.beta, fit.c, cands))]
    for level, radius in enumerate((fit.h / 6, fit.h / 36)):
        pts = _ball(best, radius, ZOOM_POINTS, seed + 1 + level)
        cands = np.concatenate([cands, pts[feasible(pts)]])
        best = cands[np.argmax(_quadratic(fit.beta, fit.c, cands))]
    x = _stationary(fit.beta, fit.c, fit.h, feasible)
    return (best, cands, False) if x is None else (x, cands, True)


def _locate(u, y, s, start, k, feasible, seed):
    c = start.copy()
    for _ in range(MAX_STEPS):
        fit = _Fit(u, y, s, c, k)
        x, cands, interior = _maximize(fit, u, feasible, seed)
        moved = np.linalg.norm(x - c)
        c = x
        if moved < 1e-3 * fit.h:
            break
    fit = _Fit(u, y, s, c, k)
    x, cands, interior = _maximize(fit, u, feasible, seed)
    return fit, x, cands, interior


def local_fit(space, u, value, stderr, start, *, sign: float = 1.0, bootstrap: int = 200,
              seed: int = 0) -> SurfaceFit | None:
    """Optimum of the trials by a local quadratic fit (see the module docstring).

    Parameters
    ----------
    space : meshstaple.optimize.space.Space
        Gives the axes and the feasibility of a point.
    u : (n, d) float
        The trials in unit-cube coordinates, one per design.
    value, stderr : (n,) float
        The objective and its standard error.
    start : (d,) float
        Where to start (the best candidate).
    sign : float
        +1 to maximize, -1 to minimize.
    bootstrap : int
    seed : int
        Seed of the candidate points and the bootstrap draws.

    Returns
    -------
    SurfaceFit or None
        None when there are fewer trials than ``p + 10`` (too few to fit).
    """
    u = np.asarray(u, dtype=np.float64)
    y = sign * np.asarray(value, dtype=np.float64)
    s = np.asarray(stderr, dtype=np.float64)
    n, d = u.shape
    p = (d + 1) * (d + 2) // 2
    if n < p + 10:
        return None
    good = np.isfinite(s) & (s > 0)
    s = np.where(good, s, s[good].min() if good.any() else 1.0)

    def feasible(points):
        return np.array([space.violates(space.from_unit(row)) is None for row in points], dtype=bool)

    def natural(x):
        return {dim.key: dim.from_unit(float(min(max(xi, 0.0), 1.0))) for dim, xi in zip(space.dims, x)}

    k = max(3 * p, MIN_WINDOW)
    fit, x, cands, interior = _locate(u, y, s, np.asarray(start, dtype=np.float64), k, feasible, seed)
    f = float(_quadratic(fit.beta, fit.c, x[None, :])[0])
    rng = np.random.default_rng(seed)
    kappa = max(1.0, math.sqrt(fit.chi2_dof))
    reps = []
    yw = y[fit.inside]
    for _ in range(bootstrap):
        beta, _ = fit.solve(yw + kappa * fit.s * rng.standard_normal(len(yw)))
        xb = _stationary(beta, fit.c, fit.h, feasible)
        pool = cands if xb is None else np.concatenate([cands, xb[None, :]])
        vals = _quadratic(beta, fit.c, pool)
        best = int(np.argmax(vals))
        reps.append((natural(pool[best]), float(vals[best])))
    loc = natural(x)
    keys = list(loc)
    if len(reps) >= 2:
        err = {key: float(np.std([r[0][key] for r in reps], ddof=1)) for key in keys}
        value_err = float(np.std([r[1] for r in reps], ddof=1))
    else:
        err, value_err = {key: math.nan for key in keys}, math.nan
    shifts = []
    for factor in (2 / 3, 3 / 2):
        kk = max(p + 5, int(round(k * factor)))
        fb, xb, _, _ = _locate(u, y, s, x, kk, feasible, seed)
        lb = natural(xb)
        shifts.append({**{key: abs(lb[key] - loc[key]) for key in keys},
                       "value": abs(float(_quadratic(fb.beta, fb.c, xb[None, :])[0]) - f)})
    sys = {key: max(sh[key] for sh in shifts) for key in [*keys, "value"]}
    return SurfaceFit(loc, err, sign * f, value_err, interior, len(fit.inside), fit.chi2_dof, fit.h, len(reps), sys)
