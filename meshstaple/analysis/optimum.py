r"""The optimum of a design map, with its uncertainty.

The argmax of a map of noisy Monte Carlo cells is biased upward and jumps
between neighbouring cells. Instead the maximum is located on a smooth
local fit, and its uncertainty comes from a parametric bootstrap of the
surface.

Method
------
Coordinates are scaled to the unit square, :math:`u = (x - x_0)/\Delta x`.

1. *Start.* Among the 50 best cells, the one where a Nadaraya-Watson
   smooth (Gaussian kernel of width :math:`h/2`, weights :math:`1/s_i^2`)
   is highest.
2. *Local fit.* A quadratic
   :math:`f(u) = a + b^\top (u - c) + \tfrac12 (u - c)^\top H (u - c)` is
   fitted by weighted least squares to the cells within distance :math:`h`
   of the centre :math:`c`, weights :math:`(1 - d^2/h^2)^2 / s_i^2`. If
   :math:`H` is negative definite and its stationary point
   :math:`c - H^{-1} b` lies within :math:`h` of :math:`c` and inside the
   explored designs, the centre moves there; otherwise to the highest point
   of :math:`f` among the window's cells and the explored region's boundary
   edges (the optimum is then on the edge). The fit is repeated until the
   centre stops moving. The optimum is the final
   centre and :math:`a` its value.
3. *Bootstrap.* Each cell is redrawn as :math:`v_i^* = v_i + k s_i z_i`,
   :math:`z_i \sim N(0, 1)`, and steps 1-2 repeated; the standard
   deviations of the replicates' location and value are the reported
   uncertainties. :math:`k = \max(1, \sqrt{\chi^2/\nu})` of the final fit,
   so a window where the quadratic fits worse than the stderrs allow
   widens the errors.
4. *Fit systematics.* Steps 1-2 are repeated with the bandwidth times 2/3
   and 3/2; the larger shift of the location and value is reported apart,
   as the bias of a quadratic over the window.

Where the fitted maximum is not inside the explored designs (the
Delaunay triangles of the cells, less those bridging gaps such as the
crossing-legs corner of the theta - w/l map), the optimum is the maximum
of the fit along the boundary of the explored region, found exactly on each
boundary edge, and is flagged as on the edge.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from meshstaple.errors import InputError

__all__ = ["Optimum", "surface_optimum", "map_optimum", "map_axes"]

CANDIDATES = 50
MIN_CELLS = 12
MAX_STEPS = 25
ALPHA = 5.0


@dataclass(frozen=True, kw_only=True)
class Optimum:
    """The maximum of a surface, with standard errors.

    Attributes
    ----------
    x, x_err, y, y_err : float
        Location and its standard errors [units of the axes].
    value, value_err : float
        The fitted maximum and its standard error.
    interior : bool
        Whether the fit has an interior maximum (False: on the map's edge).
    cells : int
        Cells in the final fit window.
    chi2_dof : float
        Reduced chi-square of the final fit.
    bootstrap : int
        Bootstrap replicates behind the errors.
    argmax : tuple of float
        (x, y, value, stderr) of the best raw cell, for comparison.
    bandwidth : float
        Window radius in unit-square coordinates.
    output, x_name, y_name : str
    x_sys, y_sys, value_sys : float
        Fit systematics: the larger shift under bandwidths x2/3 and x3/2.
    """

    x: float
    x_err: float
    y: float
    y_err: float
    value: float
    value_err: float
    interior: bool
    cells: int
    chi2_dof: float
    bootstrap: int
    argmax: tuple
    bandwidth: float
    output: str = "phi_t"
    x_name: str = "theta"
    y_name: str = "w/l"
    x_sys: float = math.nan
    y_sys: float = math.nan
    value_sys: float = math.nan

    def describe(self) -> str:
        ax, ay, av, aerr = self.argmax
        where = "" if self.interior else " (on the edge of the explored designs)"
        return (f"optimum of {self.output}{where}: {self.x_name} = {self.x:.3g} ± {self.x_err:.2g}, "
                f"{self.y_name} = {self.y:.3g} ± {self.y_err:.2g}, {self.output} = {self.value:.4g} ± "
                f"{self.value_err:.2g} (Monte Carlo, 1 s.e.)\n"
                f"  bandwidth x2/3 and x3/2 move it by {self.x_name} {self.x_sys:.2g}, {self.y_name} "
                f"{self.y_sys:.2g}, {self.output} {self.value_sys:.2g} (fit systematics)\n"
                f"  quadratic fit over {self.cells} cells (radius {self.bandwidth:g} of the map), chi2/dof "
                f"{self.chi2_dof:.2f}, {self.bootstrap} bootstrap replicates; best raw cell {self.x_name} = "
                f"{ax:.3g}, {self.y_name} = {ay:.3g}: {av:.4g} ± {aerr:.2g}")

    def to_dict(self) -> dict:
        return {k: getattr(self, k) for k in self.__dataclass_fields__}


def _fit(u: np.ndarray, v: np.ndarray, s: np.ndarray, c: np.ndarray, h: float):
    """Weighted quadratic about c over the cells within h; None if too few cells."""
    d = u - c
    r2 = (d * d).sum(axis=1) / (h * h)
    inside = r2 < 1.0
    if inside.sum() < MIN_CELLS:
        return None
    d, v, s, r2 = d[inside], v[inside], s[inside], r2[inside]
    a = np.column_stack([np.ones(len(d)), d[:, 0], d[:, 1], 0.5 * d[:, 0] ** 2, d[:, 0] * d[:, 1], 0.5 * d[:, 1] ** 2])
    sw = (1.0 - r2) / s
    beta = np.linalg.lstsq(a * sw[:, None], v * sw, rcond=None)[0]
    resid = (v - a @ beta) / s
    chi2_dof = float(resid @ resid / max(len(v) - 6, 1))
    grad = beta[1:3]
    hess = np.array([[beta[3], beta[4]], [beta[4], beta[5]]])
    return beta, grad, hess, d, a, chi2_dof, int(inside.sum())


class _Region:
    """The explored design space: the Delaunay triangles of the cells, less
    those with an edge longer than ``ALPHA`` cell spacings (which would bridge
    a gap such as the crossing-legs corner of the map)."""

    def __init__(self, u: np.ndarray):
        from scipy.spatial import Delaunay, cKDTree

        self.tri = Delaunay(u)
        spacing = float(np.median(cKDTree(u).query(u, k=2)[0][:, 1]))
        simplices = self.tri.simplices
        corners = u[simplices]
        longest = np.max(np.linalg.norm(corners - np.roll(corners, 1, axis=1), axis=2), axis=1)
        self.keep = longest <= ALPHA * max(spacing, 1e-12)
        pairs = np.sort(np.concatenate([simplices[self.keep][:, [i, (i + 1) % 3]] for i in range(3)]), axis=1)
        edges, count = np.unique(pairs, axis=0, return_counts=True)
        boundary = edges[count == 1]
        self.p, self.q = u[boundary[:, 0]], u[boundary[:, 1]]

    def contains(self, point: np.ndarray) -> bool:
        k = int(self.tri.find_simplex(point[None, :])[0])
        return k >= 0 and bool(self.keep[k])

    def edge_maxima(self, beta, hess, c, width):
        """Maxima of the fitted quadratic along the region's boundary edges within the window."""
        inside = (np.linalg.norm(self.p - c, axis=1) < width) & (np.linalg.norm(self.q - c, axis=1) < width)
        p, e = self.p[inside] - c, self.q[inside] - self.p[inside]
        if not len(p):
            return np.empty((0, 2)), np.empty(0)
        grad = beta[1:3]
        slope = np.einsum("ij,ij->i", grad + p @ hess, e)
        curv = np.einsum("ij,jk,ik->i", e, hess, e)
        with np.errstate(divide="ignore", invalid="ignore"):
            t = np.where(curv < 0, -slope / curv, 0.0)
        t = np.clip(np.nan_to_num(t), 0.0, 1.0)
        best = []
        for tt in (t, np.zeros_like(t), np.ones_like(t)):
            d = p + tt[:, None] * e
            best.append((d, beta[0] + d @ grad + 0.5 * np.einsum("ij,jk,ik->i", d, hess, d)))
        points = np.concatenate([b[0] for b in best])
        return points + c, np.concatenate([b[1] for b in best])


def _widening_fit(u, v, s, c, width):
    """:func:`_fit` about c, the window widened by 1.5 until it holds enough cells: (fit, width)."""
    fit = _fit(u, v, s, c, width)
    while fit is None and width < 1.5:
        width *= 1.5
        fit = _fit(u, v, s, c, width)
    if fit is None:
        raise InputError("map", f"too few cells to fit a surface ({len(v)})")
    return fit, width


def _locate(u, v, s, h, region: _Region):
    """Steps 1-2 of the method: (centre, value, interior, cells, chi2/dof)."""
    top = np.argsort(v)[-CANDIDATES:]
    d2 = ((u[top, None, :] - u[None, :, :]) ** 2).sum(axis=2)
    w = np.exp(-d2 / (2 * (h / 2) ** 2)) / (s * s)[None, :]
    smooth = (w @ v) / w.sum(axis=1)
    c = u[top[np.argmax(smooth)]].copy()
    width = h
    interior = False
    for _ in range(MAX_STEPS):
        fit, width = _widening_fit(u, v, s, c, width)
        beta, grad, hess, d, a, _, _ = fit
        target = None
        if np.linalg.eigvalsh(hess).max() < 0:
            target = c - np.linalg.solve(hess, grad)
            if np.linalg.norm(target - c) > width or not region.contains(target):
                target = None
        interior = target is not None
        if target is None:
            points, values = region.edge_maxima(beta, hess, c, width)
            cells = c + d
            points = np.concatenate([points, cells])
            values = np.concatenate([values, a @ beta])
            target = points[np.argmax(values)]
        moved = np.linalg.norm(target - c)
        c = target
        if moved < 1e-4 * width:
            break
    fit, width = _widening_fit(u, v, s, c, width)
    return c, float(fit[0][0]), interior, fit[6], fit[5]


def surface_optimum(x, y, value, stderr, *, bandwidth: float = 0.15, bootstrap: int = 200, seed: int = 0,
                    output: str = "phi_t", x_name: str = "theta", y_name: str = "w/l") -> Optimum:
    """Maximum of a noisy surface sampled at scattered points (see the module docstring).

    Parameters
    ----------
    x, y : (n,) float
        Cell coordinates.
    value, stderr : (n,) float
        Cell estimates and standard errors; cells with a non-finite value
        are left out, and a zero or missing stderr is raised to the
        smallest positive one.
    bandwidth : float
        Fit window radius, in units of the map's extent (0, 1].
    bootstrap : int
        Parametric bootstrap replicates (0: no errors).
    seed : int
        Seed of the bootstrap draws.

    Returns
    -------
    Optimum
    """
    x, y, v, s = (np.asarray(a, dtype=np.float64).ravel() for a in (x, y, value, stderr))
    if not (len(x) == len(y) == len(v) == len(s)):
        raise ValueError("x, y, value and stderr must have the same length")
    if not 0 < bandwidth <= 1:
        raise ValueError(f"bandwidth must be in (0, 1], got {bandwidth}")
    keep = np.isfinite(x) & np.isfinite(y) & np.isfinite(v)
    x, y, v, s = x[keep], y[keep], v[keep], s[keep]
    if len(v) < MIN_CELLS:
        raise InputError("map", f"{len(v)} cells with a value; a surface fit needs at least {MIN_CELLS}")
    good = np.isfinite(s) & (s > 0)
    floor = s[good].min() if good.any() else max(1e-12, 1e-6 * np.abs(v).max())
    s = np.where(good, s, floor)
    x0, dx = x.min(), (np.ptp(x) or 1.0)
    y0, dy = y.min(), (np.ptp(y) or 1.0)
    u = np.column_stack([(x - x0) / dx, (y - y0) / dy])
    scale = np.array([dx, dy])

    region = _Region(u)
    c, f, interior, cells, chi2_dof = _locate(u, v, s, bandwidth, region)
    rng = np.random.default_rng(seed)
    k = max(1.0, math.sqrt(chi2_dof))
    reps = []
    for _ in range(bootstrap):
        cb, fb, *_ = _locate(u, v + k * s * rng.standard_normal(len(v)), s, bandwidth, region)
        reps.append((*cb, fb))
    if len(reps) >= 2:
        sd = np.std(np.array(reps), axis=0, ddof=1)
        x_err, y_err, v_err = sd[0] * dx, sd[1] * dy, sd[2]
    else:
        x_err = y_err = v_err = math.nan
    shifts = []
    for factor in (2 / 3, 3 / 2):
        cb, fb, *_ = _locate(u, v, s, min(bandwidth * factor, 1.0), region)
        shifts.append(np.abs([*((cb - c) * scale), fb - f]))
    x_sys, y_sys, v_sys = np.max(shifts, axis=0)
    best = int(np.argmax(v))
    cx, cy = np.array([x0, y0]) + c * scale
    return Optimum(x=float(cx), x_err=float(x_err), y=float(cy), y_err=float(y_err), value=f,
                   value_err=float(v_err), interior=interior, cells=cells, chi2_dof=chi2_dof, bootstrap=len(reps),
                   argmax=(float(x[best]), float(y[best]), float(v[best]), float(s[best])), bandwidth=bandwidth,
                   output=output, x_name=x_name, y_name=y_name, x_sys=float(x_sys), y_sys=float(y_sys),
                   value_sys=float(v_sys))


def map_axes(rows: list[dict]) -> tuple[np.ndarray, np.ndarray]:
    """theta [degrees] and w/l of a theta - w/l map's rows.

    Raises
    ------
    InputError
        If the rows are not a map over particle.angle and particle.leg (or
        particle.crown) alone.
    """
    from meshstaple.sweep.store import varying

    vary = set(varying(rows))
    if "particle.angle" not in vary or not vary & {"particle.leg", "particle.crown"}:
        raise InputError("store", f"not a theta - w/l map: the varying parameters are {sorted(vary) or 'none'}")
    other = vary - {"particle.angle", "particle.leg", "particle.crown"}
    if other:
        raise InputError("store", f"not a theta - w/l map: {', '.join(sorted(other))} also vary")
    theta = np.array([r["particle.angle"] for r in rows], dtype=np.float64)
    wl = np.array([r["particle.leg"] / r["particle.crown"] for r in rows], dtype=np.float64)
    return theta, wl


def map_optimum(rows: list[dict], output: str = "phi_t", **options) -> Optimum:
    """The optimum of ``output`` over the rows of a theta - w/l map store.

    Parameters
    ----------
    rows : list of dict
        Rows of a :class:`~meshstaple.sweep.store.Store`.
    output : str
    **options
        Passed to :func:`surface_optimum`.
    """
    from meshstaple.sweep.store import unique_designs

    rows = unique_designs(rows)
    if not rows or output not in rows[0]:
        present = sorted(k[:-7] for k in (rows[0] if rows else {}) if k.endswith("_stderr"))
        raise InputError(output, f"not in the store; its outputs are {', '.join(present) or 'none'}")
    theta, wl = map_axes(rows)
    nan = float("nan")
    value = np.array([nan if r[output] is None else r[output] for r in rows], dtype=np.float64)
    stderr = np.array([nan if r[f"{output}_stderr"] is None else r[f"{output}_stderr"] for r in rows],
                      dtype=np.float64)
    return surface_optimum(theta, wl, value, stderr, output=output, **options)
