"""Figure of the error-against-run-time report (``meshstaple convergence``)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

__all__ = ["plot_convergence"]


def plot_convergence(report, path: str | Path | None = None) -> Figure:
    """Estimate, standard error and |error| of V_ex against wall time, log-log.

    Parameters
    ----------
    report : meshstaple.model.convergence.ConvergenceReport
    path : str or Path, optional
        Where to save the figure.
    """
    biases = [(c.segments, report.mesh_bias(c)) for c in report.curves if report.mesh_bias(c) is not None]
    fig = Figure(figsize=(16.0 if biases else 11.0, 4.2), layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(1, 3 if biases else 2)
    left, right = axes[0], axes[1]
    if biases:
        n, b = np.array(biases, dtype=float).T
        axes[2].loglog(n, np.abs(b), "o-", label="|mesh - capsule|, same placements")
        axes[2].loglog(n, np.abs(b[0]) * (n[0] / n) ** 2, "k--", lw=0.8, label="∝ 1/n²")
        axes[2].set_xlabel("circular segments n")
        axes[2].set_ylabel("|V_ex bias| [length^3]")
        axes[2].set_title("mesh bias (common random numbers)")
        axes[2].legend(fontsize=7)
    target = report.exact if report.exact is not None else report.reference
    name = "exact" if report.exact is not None else f"reference ({report.reference_label})"
    for c in report.curves:
        if not c.times:
            continue
        t = np.asarray(c.times)
        v = np.asarray(c.values)
        s = np.asarray(c.stderrs)
        line = left.plot(t, v, label=c.label)[0]
        left.fill_between(t, v - s, v + s, color=line.get_color(), alpha=0.2)
        right.loglog(t, s, color=line.get_color(), label=f"{c.label} stderr")
        err = np.abs(v - target)
        right.loglog(t, np.where(err > 0, err, np.nan), color=line.get_color(), ls=":", label=f"{c.label} |err|")
    left.axhline(target, color="k", lw=0.8, ls="--", label=name)
    left.set_xscale("log")
    left.set_xlabel("wall time [s]")
    left.set_ylabel("V_ex [length^3]")
    left.set_title(f"{report.design}: estimate ± stderr")
    left.legend(fontsize=7)
    right.set_xlabel("wall time [s]")
    right.set_ylabel("V_ex error [length^3]")
    right.set_title(f"stderr (solid) and |estimate - {name.split(' ')[0]}| (dotted)")
    right.legend(fontsize=6, ncol=2)
    if path is not None:
        fig.savefig(path, dpi=120)
    return fig
