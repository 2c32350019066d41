"""Orthographic views of a particle design.

The figure is drawn on a :class:`matplotlib.figure.Figure` with its own Agg
canvas, so rendering needs no display and sets no global matplotlib state.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.collections import PatchCollection, PolyCollection
from matplotlib.figure import Figure
from matplotlib.patches import Circle, Polygon

from meshstaple.particle.particle import Particle

__all__ = ["render_design"]

VIEWS = ((0, 1), (0, 2), (1, 2))
AXIS_NAMES = "xyz"
BACKBONE_COLOUR = "0.25"
NET_COLOUR = "tab:orange"


def render_design(particle: Particle, path: str | Path | None = None, ax: Sequence[Axes] | None = None) -> Figure:
    """Draw the xy, xz and yz views of a particle in its body frame.

    The backbone is drawn to scale as its outline in each view (a band of
    width d along each edge, a disc of diameter d at each node), the catch
    nets are filled in a highlight colour, and the reference point is marked
    with a cross. An imported particle shows its projected surface. All
    views share one scale, the bounding radius about the reference point.
    The title gives the kind, the cross-section, the lengths and the volume.

    Parameters
    ----------
    particle : Particle
    path : str or Path, optional
        Where to save the figure; the format follows the suffix.
    ax : sequence of three Axes, optional
        Axes for the xy, xz and yz views; default a new 12 x 4.4 inch figure.

    Returns
    -------
    matplotlib.figure.Figure
    """
    if ax is None:
        fig = Figure(figsize=(12.0, 4.4), layout="constrained")
        FigureCanvasAgg(fig)
        axes = list(fig.subplots(1, 3))
    else:
        axes = list(ax)
        if len(axes) != 3:
            raise ValueError(f"render_design draws three views and needs three Axes, got {len(axes)}")
        fig = axes[0].figure
    for axis, view in zip(axes, VIEWS):
        _draw_view(axis, particle, view)
    fig.suptitle(_title(particle))
    if path is not None:
        fig.savefig(path, dpi=150)
    return fig


def _draw_view(ax: Axes, particle: Particle, view: tuple[int, int]) -> None:
    cols = list(view)
    if particle.surface is not None:
        faces = (np.asarray(particle.surface.triangles) - particle.centroid)[:, :, cols]
        ax.add_collection(PolyCollection(faces, facecolors="0.6", edgecolors="none", zorder=2))
    else:
        r = 0.5 * particle.thickness
        patches = [Circle(tuple(p), r) for p in particle.body_nodes[:, cols]]
        for p0, p1 in particle.body_segments[:, :, cols]:
            along = p1 - p0
            length = float(np.hypot(*along))
            if length > 1e-12 * r:
                side = r * np.array([-along[1], along[0]]) / length
                patches.append(Polygon(np.array([p0 + side, p1 + side, p1 - side, p0 - side])))
        ax.add_collection(PatchCollection(patches, facecolors=BACKBONE_COLOUR, edgecolors="none", zorder=2))
    if len(particle.nets):
        triangles = particle.body_net_triangles[:, :, cols]
        ax.add_collection(PolyCollection(triangles, facecolors=NET_COLOUR, alpha=0.6, edgecolors="none", zorder=1))
    ax.plot([0.0], [0.0], marker="+", color="tab:red", zorder=4)
    reach = 1.05 * particle.bounding_radius
    ax.set_xlim(-reach, reach)
    ax.set_ylim(-reach, reach)
    ax.set_aspect("equal")
    ax.set_xlabel(AXIS_NAMES[view[0]])
    ax.set_ylabel(AXIS_NAMES[view[1]])
    ax.set_title(f"{AXIS_NAMES[view[0]]}{AXIS_NAMES[view[1]]} view")


def _title(particle: Particle) -> str:
    if particle.surface is not None:
        size = " x ".join(f"{e:.4g}" for e in particle.surface.extents)
        shape = f"surface {size}"
    else:
        cs = particle.cross_section
        if cs.is_round:
            section = f"round d = {cs.a:.4g}"
        elif cs.a == cs.b:
            section = f"square d = {cs.a:.4g}"
        else:
            section = f"rectangle {cs.a:.4g} x {cs.b:.4g}"
        shape = f"{section}, backbone length {particle.length:.4g}"
    return f"{particle.kind}: {shape}, l = {particle.reference_length:.4g}, V = {particle.volume:.4g}"
