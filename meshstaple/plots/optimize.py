"""Figures of an optimization store: history, parallel coordinates, slices, a 2-D map.

``<name>-history.png``
    The objective of every evaluated trial against the trial number, ±1
    standard error, exploration and refinement apart, with the best
    exploration value so far and the winner's band (±2 s.e.).
``<name>-parallel.png``
    Parallel coordinates: one line per exploration trial across the space's
    axes (scaled to their bounds), coloured by the objective; the winner in red.
``<name>-slices.png``
    The objective against each parameter, ±1 s.e., with the fitted optimum
    and its ±2 s.e. band.
``<name>-map.png`` (spaces of two dimensions)
    The trials in the plane of the two parameters, coloured by the objective,
    with the fitted optimum and the winner.

Drawn with matplotlib on :class:`~matplotlib.figure.Figure` and an Agg canvas
(no global state), with error bars, which Optuna's own plots do not draw.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from meshstaple.model.outputs import REGISTRY
from meshstaple.plots.paper import AXES

__all__ = ["plot_study", "plot_store"]


LABELS = {**{k: v[0] for k, v in AXES.items()},
          "particle.barb_length": "barb length / l", "particle.barb_angle": "barb angle [°]",
          "particle.barb_position": "barb position (fraction of the leg)", "particle.arm": "arm length",
          "particle.arms": "arms", "model.packing_constant": "packing constant C"}


def _axis_label(key: str) -> str:
    return LABELS.get(key, key)


def _figure(w: float, h: float) -> Figure:
    fig = Figure(figsize=(w, h), layout="constrained")
    FigureCanvasAgg(fig)
    return fig


def _evaluated(study, keys):
    """(numbers, values, stderrs, refine mask, params (n, d)) of the evaluated trials."""
    rows = []
    for t in study.get_trials(deepcopy=False):
        res = t.user_attrs.get("result", {})
        if res.get("value") is None:
            continue
        rows.append((t.number, res["value"], res["stderr"], t.user_attrs.get("meshstaple", {}).get("stage") == "refine",
                     [t.params[k] for k in keys]))
    if not rows:
        return None
    num, val, err, ref, par = zip(*rows)
    return np.array(num), np.array(val), np.array(err), np.array(ref), np.array(par, dtype=np.float64)


def _history(data, objective, sign, winner, title, path):
    num, val, err, ref, _ = data
    fig = _figure(7.0, 4.0)
    ax = fig.add_subplot()
    ax.errorbar(num[~ref], val[~ref], yerr=err[~ref], fmt="o", ms=2.5, lw=0.6, color="0.45", alpha=0.7,
                label="exploration (cheap)")
    if ref.any():
        ax.errorbar(num[ref], val[ref], yerr=err[ref], fmt="s", ms=3.5, lw=1, color="C1", label="refinement")
    explore = np.flatnonzero(~ref)
    if len(explore):
        best = (np.maximum.accumulate(sign * val[explore])) * sign
        ax.step(num[explore], best, where="post", color="C0", lw=1.2, label="best exploration value so far")
    if winner is not None:
        ax.axhspan(winner["value"] - 2 * winner["stderr"], winner["value"] + 2 * winner["stderr"], color="C3",
                   alpha=0.25, label=f"winner {winner['value']:.4g} ± {winner['stderr']:.2g} (band ±2 s.e.)")
    ax.set_xlabel("trial")
    ax.set_ylabel(REGISTRY[objective].label if objective in REGISTRY else objective)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    fig.suptitle(f"Optimization history: {title}; error bars ±1 s.e.", fontsize=9)
    fig.savefig(path, dpi=150)
    return path


def _parallel(data, keys, bounds, objective, sign, winner, title, path):
    num, val, err, ref, par = data
    x = (par[~ref] - bounds[:, 0]) / (bounds[:, 1] - bounds[:, 0])
    v = val[~ref]
    fig = _figure(max(5.0, 1.6 * len(keys) + 2), 4.0)
    ax = fig.add_subplot()
    order = np.argsort(sign * v)
    lo, hi = np.nanmin(v), np.nanmax(v)
    cmap = fig.colorbar(
        ax.scatter([], [], c=[], cmap="viridis", vmin=lo, vmax=hi), ax=ax,
        label=REGISTRY[objective].label if objective in REGISTRY else objective).cmap
    span = (hi - lo) or 1.0
    axis = np.arange(len(keys))
    for i in order:
        ax.plot(axis, x[i], color=cmap((v[i] - lo) / span), lw=0.7, alpha=0.6)
    if winner is not None:
        w = np.array([(winner["values"][k] - b[0]) / (b[1] - b[0]) for k, b in zip(keys, bounds)])
        ax.plot(axis, w, color="C3", lw=2.2, label="winner")
        ax.legend(fontsize=7, loc="upper right")
    ax.set_xticks(axis, [_axis_label(k) for k in keys], fontsize=8)
    for i, b in enumerate(bounds):
        ax.annotate(f"{b[0]:.3g}", (i, 0), xytext=(3, -10), textcoords="offset points", fontsize=6)
        ax.annotate(f"{b[1]:.3g}", (i, 1), xytext=(3, 4), textcoords="offset points", fontsize=6)
    ax.set_ylim(-0.08, 1.08)
    ax.set_yticks([])
    ax.grid(axis="x", alpha=0.4)
    fig.suptitle(f"Parallel coordinates of the exploration trials: {title}", fontsize=9)
    fig.savefig(path, dpi=150)
    return path


def _slices(data, keys, objective, fit, winner, title, path):
    num, val, err, ref, par = data
    ncols = min(len(keys), 3)
    nrows = math.ceil(len(keys) / ncols)
    fig = _figure(3.6 * ncols, 3.0 * nrows + 0.5)
    for i, key in enumerate(keys):
        ax = fig.add_subplot(nrows, ncols, i + 1)
        ax.errorbar(par[~ref, i], val[~ref], yerr=err[~ref], fmt="o", ms=2, lw=0.5, color="0.45", alpha=0.6)
        if ref.any():
            ax.errorbar(par[ref, i], val[ref], yerr=err[ref], fmt="s", ms=3, lw=0.8, color="C1")
        if fit is not None:
            loc, e = fit["location"][key], fit["location_err"][key] or math.nan
            ax.axvline(loc, color="C3", lw=1)
            if math.isfinite(e):
                ax.axvspan(loc - 2 * e, loc + 2 * e, color="C3", alpha=0.2)
        if winner is not None:
            ax.plot([winner["values"][key]], [winner["value"]], marker="*", ms=10, color="C3", ls="none")
        ax.set_xlabel(_axis_label(key))
        ax.set_ylabel(REGISTRY[objective].label if objective in REGISTRY else objective)
        ax.grid(alpha=0.3)
    fig.suptitle(f"Slices: {title}; grey exploration, orange refinement (±1 s.e.), red the fitted optimum "
                 "(band ±2 s.e.) and the winner (star)", fontsize=8)
    fig.savefig(path, dpi=150)
    return path


def _map(data, keys, objective, fit, winner, title, path):
    num, val, err, ref, par = data
    fig = _figure(6.0, 4.8)
    ax = fig.add_subplot()
    sc = ax.scatter(par[~ref, 0], par[~ref, 1], c=val[~ref], s=9, cmap="viridis")
    fig.colorbar(sc, ax=ax, label=REGISTRY[objective].label if objective in REGISTRY else objective)
    if set(keys) == {"particle.angle", "particle.leg"}:
        t = np.linspace(max(par[:, keys.index("particle.angle")].min(), 0.0), 89.0, 300)
        wl = 1.0 / (2.0 * np.cos(np.radians(t)))
        keep = wl <= par[:, keys.index("particle.leg")].max()
        xy = (t[keep], wl[keep]) if keys[0] == "particle.angle" else (wl[keep], t[keep])
        ax.plot(*xy, color="k", lw=1, ls=":", label=r"legs cross: $2(w/l)\cos\theta = 1$ (crown 1)")
    if fit is not None:
        err = [2 * (fit["location_err"][k] or 0.0) for k in keys]
        ax.errorbar([fit["location"][keys[0]]], [fit["location"][keys[1]]], xerr=[err[0]], yerr=[err[1]],
                    color="r", marker="+", ms=12, capsize=3, label="fitted optimum (±2 s.e.)")
    if winner is not None:
        ax.plot([winner["values"][keys[0]]], [winner["values"][keys[1]]], marker="*", ms=11, color="C3", ls="none",
                label="winner")
    ax.set_xlabel(_axis_label(keys[0]))
    ax.set_ylabel(_axis_label(keys[1]))
    ax.legend(fontsize=7)
    fig.suptitle(f"Trials in the design plane: {title}", fontsize=9)
    fig.savefig(path, dpi=150)
    return path


def plot_study(study, folder: str | Path, name: str | None = None) -> list[Path]:
    """Draw the figures of an optimization study into ``folder``; returns the files written.

    Parameters
    ----------
    study : optuna.Study
        A study written by :func:`meshstaple.optimize.run.run_optimize`; the
        winner and the fitted optimum are read from its
        ``meshstaple.optimum`` attribute when the optimization got that far.
    folder : str or Path
    name : str, optional
        File prefix; default the config name stored in the study.
    """
    config = study.user_attrs.get("meshstaple.config", {})
    opt = config.get("optimize", {})
    keys = list(opt.get("space", {}))
    objective = opt.get("objective", "phi_t")
    sign = 1.0 if opt.get("direction", "maximize") == "maximize" else -1.0
    name = name or study.user_attrs.get("meshstaple.name", "optimize")
    optimum = study.user_attrs.get("meshstaple.optimum", {})
    winner, fit = optimum.get("winner"), optimum.get("fit")
    data = _evaluated(study, keys)
    if data is None or not keys:
        return []
    bounds = np.array([(s["range"] if isinstance(s, dict) else s) for s in opt["space"].values()], dtype=np.float64)
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    title = f"{name}, {objective} ({opt.get('direction', 'maximize')}), {opt.get('sampler', '')}"
    written = [_history(data, objective, sign, winner, title, folder / f"{name}-history.png"),
               _parallel(data, keys, bounds, objective, sign, winner, title, folder / f"{name}-parallel.png"),
               _slices(data, keys, objective, fit, winner, title, folder / f"{name}-slices.png")]
    if len(keys) == 2:
        written.append(_map(data, keys, objective, fit, winner, title, folder / f"{name}-map.png"))
    return written


def plot_store(path: str | Path, folder: str | Path) -> list[Path]:
    """The figures of an optimization store, for ``meshstaple plot STORE``."""
    from meshstaple.optimize.study import load_problem

    study, _ = load_problem(path)
    return plot_study(study, folder)
