"""Sampled engaged and entangled pairs (``meshstaple show --pairs``).

Draws what the criteria of Sec. 3 accept: a pair thrown to contact that
engages (each particle's branch through the other's net), and one whose
bounce then traps it, with nets, the contact point and the bounce direction.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from mpl_toolkits.mplot3d.art3d import Poly3DCollection

from meshstaple.config import Config
from meshstaple.errors import InputError
from meshstaple.model.excluded_volume import ExcludedVolume, excluded_radius
from meshstaple.model.montecarlo import Budget
from meshstaple.model.tbt import bounce, engaged, overlapping, throw
from meshstaple.particle.particle import Particle

__all__ = ["sample_pairs", "render_pairs"]


def _random_rotation(rng: np.random.Generator) -> np.ndarray:
    q = rng.normal(size=4)
    w, x, y, z = q / np.linalg.norm(q)
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ])


def _unit(rng: np.random.Generator) -> np.ndarray:
    v = rng.normal(size=3)
    return v / np.linalg.norm(v)


def sample_pairs(particle: Particle, r_ex: float, seed: int = 1, trap: str = "blocked", max_tries: int = 200000):
    """First sampled engaged pair and first entangled pair (isotropic throws).

    Returns
    -------
    engaged_pair, entangled_pair : dict or None
        ``rotation``, ``position`` (at contact), ``direction`` (throw) and,
        for the entangled pair, ``bounce``.
    """
    rng = np.random.default_rng(seed)
    found_engaged = found_entangled = None
    for _ in range(max_tries):
        R = _random_rotation(rng)
        x = r_ex * _unit(rng)
        if overlapping(particle, R, x):
            continue
        u = _unit(rng)
        s = throw(particle, R, x, u[None])[0]
        if not np.isfinite(s):
            continue
        xc = x + s * u
        if not engaged(particle, R, xc):
            continue
        pair = {"rotation": R, "position": xc, "direction": u}
        found_engaged = found_engaged or pair
        b = _unit(rng)
        traps = bounce(particle, R, xc, np.stack([b, -b]), trap=trap)
        if traps.any():
            found_entangled = {**pair, "bounce": b if traps[0] else -b}
        if found_engaged and found_entangled:
            break
    return found_engaged, found_entangled


def _draw(ax, particle: Particle, pair: dict | None, title: str) -> None:
    ax.set_title(title, fontsize=10)
    if pair is None:
        ax.text2D(0.5, 0.5, "none found", transform=ax.transAxes, ha="center")
        return
    R, x = pair["rotation"], pair["position"]
    width = max(1.0, 600 * particle.thickness / particle.bounding_radius / 10)
    for segs, tris, colour in (
        (particle.body_segments, particle.body_net_triangles, "tab:blue"),
        (particle.body_segments @ R.T + x, particle.body_net_triangles @ R.T + x, "tab:red"),
    ):
        for a, b in segs:
            ax.plot(*np.stack([a, b]).T, color=colour, lw=width, solid_capstyle="round")
        if len(tris):
            ax.add_collection3d(Poly3DCollection(tris, facecolor=colour, alpha=0.18, edgecolor="none"))
    c = np.concatenate([particle.body_segments.reshape(-1, 3), (particle.body_segments @ R.T + x).reshape(-1, 3)])
    span = (c.max(axis=0) - c.min(axis=0)).max() / 2
    mid = (c.max(axis=0) + c.min(axis=0)) / 2
    u = pair["direction"]
    ax.quiver(*(x - 0.6 * span * u), *(0.5 * span * u), color="k", lw=1.2, label="throw")
    if "bounce" in pair:
        ax.quiver(*x, *(0.5 * span * pair["bounce"]), color="tab:green", lw=1.5, label="bounce")
    ax.legend(fontsize=7, loc="upper left")
    for setter, m in zip((ax.set_xlim, ax.set_ylim, ax.set_zlim), mid):
        setter(m - span, m + span)
    ax.set_box_aspect((1, 1, 1))


def render_pairs(particle: Particle, config: Config, path: str | Path | None = None) -> Figure:
    """Render a sampled engaged pair and a sampled entangled pair side by side."""
    if not particle.is_round:
        raise InputError("particle.cross_section", "pair rendering uses the capsule engine: round sections only")
    vex = ExcludedVolume(orientation="isotropic").run(particle, seed=config.sampling.seed,
                                                      budget=Budget(samples=100000))
    r_ex = excluded_radius(vex.v_ex).value
    eng, ent = sample_pairs(particle, r_ex, seed=config.sampling.seed, trap=config.model.trap)
    fig = Figure(figsize=(11.0, 5.2), layout="constrained")
    FigureCanvasAgg(fig)
    left = fig.add_subplot(1, 2, 1, projection="3d")
    right = fig.add_subplot(1, 2, 2, projection="3d")
    _draw(left, particle, eng, "engaged: each branch through the other's net")
    _draw(right, particle, ent, f"entangled: the bounce is trapped ({config.model.trap})")
    fig.suptitle(f"{particle.kind}: particle 1 blue, particle 2 red at contact; R_ex = {r_ex:.4g}")
    if path is not None:
        fig.savefig(path, dpi=120)
    return fig
