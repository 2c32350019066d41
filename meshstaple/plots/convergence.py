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
    fig = Figure(figsize=(11.0, 4.2), layout="constrained")
    FigureCanvasAgg(fig)
    left, right = fig.subplots(1, 2)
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
