"""A poured bundle seen from the side and from above, the lifted cluster coloured (``meshstaple pickup``)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.collections import LineCollection
from matplotlib.figure import Figure

__all__ = ["render_bundle"]


def render_bundle(bundle, lifted_ids, path: str | Path, title: str = "", dpi: int = 130) -> Path:
    """Side (x-z) and top (x-y) projections of every backbone segment: lifted red, the rest grey, the tool blue."""
    path = Path(path)
    segs = bundle.segments()
    up = np.zeros(bundle.n, dtype=bool)
    up[np.asarray(lifted_ids, dtype=np.int64)] = True
    tool = None
    if bundle.tool is not None:
        t = bundle.tool
        handle = t.handle_below(float(segs[..., 2].max()) + 0.5 * bundle.particle.reference_length)
        tool = np.concatenate([t.particle.posed_segments(t.rotations, t.positions).reshape(-1, 2, 3), handle[None]])
    l = bundle.particle.reference_length
    fig = Figure(figsize=(11, 5.2))
    FigureCanvasAgg(fig)
    for k, (axes, name) in enumerate((((0, 2), "side (x, z)"), ((0, 1), "top (x, y)"))):
        ax = fig.add_subplot(1, 2, k + 1)
        for mask, colour, width in ((~up, "0.65", 0.6), (up, "tab:red", 1.0)):
            lines = segs[mask][..., list(axes)].reshape(-1, 2, 2) / l
            ax.add_collection(LineCollection(lines, colors=colour, linewidths=width))
        if tool is not None:
            ax.add_collection(LineCollection(tool[..., list(axes)] / l, colors="tab:blue", linewidths=1.6))
        ax.autoscale()
        ax.set_aspect("equal")
        ax.set_xlabel("x / l")
        ax.set_ylabel(("z" if axes[1] == 2 else "y") + " / l")
        ax.set_title(name)
    fig.suptitle(title or f"bundle of {bundle.n}: {int(up.sum())} lifted (red), tool (blue)")
    fig.tight_layout()
    fig.savefig(path, dpi=dpi)
    return path
