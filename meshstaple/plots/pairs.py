"""Sampled engaged and entangled pairs (``meshstaple show --pairs``).

Draws what the criteria of Sec. 3 accept, as the model samples it: the
placements come from :meth:`meshstaple.model.tbt.ThrowBounceTangle.placements`,
the same kernels, seeds, counters and sectors as ``meshstaple run``, so the
pictured pairs are the first engaged and the first entangled director of the
run itself (chunk, placement and throw are named in the titles), with nets,
the contact point and normal, the throw and the bounce drawn in Omega_b.
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from mpl_toolkits.mplot3d.art3d import Poly3DCollection

from meshstaple.config import Config
from meshstaple.errors import InputError
from meshstaple.model.pipeline import run_particle
from meshstaple.model.tbt import ThrowBounceTangle
from meshstaple.particle.particle import Particle

__all__ = ["sample_pairs", "render_pairs"]

# Placements examined per call of the detail kernel.
BATCH = 256


def sample_pairs(particle: Particle, r_ex: float, config: Config, max_chunks: int = 50):
    """First engaged and first entangled director of the model run of ``config``.

    Parameters
    ----------
    particle : Particle
    r_ex : float
        Placement radius [length] (Eq. 4), as the run computes it.
    config : Config
        Its model options (orientation, sectors, rules) and sampling seed,
        ``directions`` and ``tbt_chunk`` are those of the run.
    max_chunks : int
        Chunks of the run to search before giving up.

    Returns
    -------
    engaged_pair, entangled_pair : dict or None
        ``rotation``, ``position`` (at contact), ``direction`` (throw),
        ``point`` and ``normal`` (contact), ``chunk``, ``placement`` and
        ``throw`` (where the run draws it) and, for the entangled pair,
        ``bounce``.
    """
    model = ThrowBounceTangle.from_spec(config.model, config.sampling)
    chunk = config.sampling.tbt_chunk
    found = {}
    for index in range(max_chunks):
        for first in range(0, chunk, BATCH):
            pl = model.placements(particle, r_ex, seed=config.sampling.seed, chunk=chunk, index=index, first=first,
                                  count=BATCH)
            d = pl.detail
            for key, column in (("engaged", "engaged"), ("entangled", "trapped")):
                if key in found:
                    continue
                rows = np.flatnonzero(d[column] == 1.0)
                if len(rows):
                    k = int(rows[0])
                    rot, x = pl.pose(k)
                    u = pl.vector(k, "u")
                    pair = {"rotation": rot, "position": x + d["distance"][k] * u, "direction": u,
                            "point": pl.vector(k, "p"), "normal": pl.vector(k, "n"), "chunk": index,
                            "placement": int(d["placement"][k]), "throw": int(d["direction"][k])}
                    if key == "entangled":
                        pair["bounce"] = pl.vector(k, "b")
                    found[key] = pair
            if len(found) == 2:
                return found["engaged"], found["entangled"]
    return found.get("engaged"), found.get("entangled")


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
    p = pair["point"]
    ax.quiver(*(p - 0.6 * span * u), *(0.5 * span * u), color="k", lw=1.2, label="throw")
    ax.quiver(*p, *(0.25 * span * pair["normal"]), color="tab:purple", lw=1.0, label="contact normal")
    if "bounce" in pair:
        ax.quiver(*p, *(0.5 * span * pair["bounce"]), color="tab:green", lw=1.5, label="bounce")
    ax.legend(fontsize=7, loc="upper left")
    for setter, m in zip((ax.set_xlim, ax.set_ylim, ax.set_zlim), mid):
        setter(m - span, m + span)
    ax.set_box_aspect((1, 1, 1))


def _where(pair: dict | None) -> str:
    if pair is None:
        return ""
    throw = "director" if pair["throw"] < 0 else f"throw {pair['throw']}"
    return f"\n(chunk {pair['chunk']}, placement {pair['placement']}, {throw})"


def render_pairs(particle: Particle, config: Config, path: str | Path | None = None) -> Figure:
    """Render the run's first engaged pair and first entangled pair side by side."""
    if not particle.is_round:
        raise InputError("particle.cross_section", "pair rendering uses the capsule engine: round sections only")
    vex_config = replace(config, model=replace(config.model, outputs=("r_ex",)))
    r_ex = run_particle(particle, vex_config).results["r_ex"].value
    eng, ent = sample_pairs(particle, r_ex, config)
    m = config.model
    fig = Figure(figsize=(11.0, 5.2), layout="constrained")
    FigureCanvasAgg(fig)
    left = fig.add_subplot(1, 2, 1, projection="3d")
    right = fig.add_subplot(1, 2, 2, projection="3d")
    _draw(left, particle, eng, "engaged: each branch through the other's net" + _where(eng))
    _draw(right, particle, ent, f"entangled: the bounce is trapped ({m.trap})" + _where(ent))
    fig.suptitle(f"{particle.kind}: particle 1 blue, particle 2 red at contact; R_ex = {r_ex:.4g}; "
                 f"bounce {m.bounce}, crossing {m.crossing}, seed {config.sampling.seed}")
    if path is not None:
        fig.savefig(path, dpi=120)
    return fig
