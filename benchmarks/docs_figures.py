"""Figures of docs/geometry.md and README: the conventions and the designs.

    python benchmarks/docs_figures.py
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from meshstaple.particle import barbed_staple, staple, star, zshape
from meshstaple.plots.design import render_design

OUT = Path(__file__).resolve().parents[1] / "docs" / "figures"


def conventions() -> None:
    fig = Figure(figsize=(10, 4.2), layout="constrained")
    FigureCanvasAgg(fig)
    ax, ax2 = fig.subplots(1, 2)
    p = staple(angle=60, leg=0.5)
    tip_a, a, b, tip_b = p.nodes
    ax.fill(*p.nets[0][:, :2].T, color="tab:orange", alpha=0.4, label="catch net")
    for s in p.segments:
        ax.plot(*s[:, :2].T, color="0.2", lw=4, solid_capstyle="round")
    ax.annotate("", xy=b[:2] + [0, -0.06], xytext=a[:2] + [0, -0.06], arrowprops=dict(arrowstyle="<->"))
    ax.text(0, -0.12, "crown l, from (-l/2, 0, 0) to (l/2, 0, 0)", ha="center")
    ax.text(*(0.5 * (b + tip_b))[:2] + [0.05, 0], "leg w", va="center")
    arc = np.radians(np.linspace(0, 60, 30))
    ax.plot(b[0] - 0.12 * np.cos(arc), 0.12 * np.sin(arc), color="tab:blue")
    ax.text(b[0] - 0.2, 0.05, "θ", color="tab:blue", fontsize=14)
    ax.plot(*p.centroid[:2], "r+", ms=12)
    ax.text(p.centroid[0] + 0.03, p.centroid[1], "reference point\n(length-weighted centroid)", color="r", fontsize=8)
    ax.set_aspect("equal")
    ax.set_xlim(-0.75, 0.75)
    ax.set_ylim(-0.2, 0.6)
    ax.set_title("staple(crown=l, leg=w, angle=θ): the xy plane")
    ax.legend(loc="upper right")
    for beta, colour in ((0, "0.6"), (90, "tab:green"), (180, "tab:purple")):
        q = staple(angle=90, twist=beta)
        for k, s in enumerate(q.segments[[0, 2]]):
            ax2.plot(s[:, 1], s[:, 2], color=colour, lw=3, label=None if k else f"β = {beta}°")
    ax2.plot([0], [0], "ko")
    ax2.text(0.02, -0.05, "crown (x axis, out of page)", fontsize=8)
    ax2.set_aspect("equal")
    ax2.set_xlim(-0.6, 0.6)
    ax2.set_ylim(-0.6, 0.6)
    ax2.set_xlabel("y")
    ax2.set_ylabel("z")
    ax2.set_title("twist β: legs turned by +β/2 (left) and -β/2 (right) about x")
    ax2.legend()
    fig.savefig(OUT / "geometry.png", dpi=110)


def designs() -> None:
    items = [("standard staple", staple()), ("hooked θ=60", staple(angle=60)),
             ("twisted β=90", staple(twist=90)), ("z-shape", zshape(angle=60)),
             ("barbed", barbed_staple()), ("star, 3 arms", star(3))]
    fig = Figure(figsize=(12, 2.9 * len(items)), layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(len(items), 3)
    for row, (name, p) in zip(axes, items):
        render_design(p, ax=row)
        row[0].set_ylabel(name)
    fig.savefig(OUT / "designs.png", dpi=80)


if __name__ == "__main__":
    OUT.mkdir(parents=True, exist_ok=True)
    conventions()
    designs()
