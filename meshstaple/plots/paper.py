"""The paper's figures from sweep stores (Figs. 3-5, 7, 9, 11, 12c-d, 13).

Which figure a store makes follows from the parameters that vary in it:

=====================================  =================================
varying                                figures
=====================================  =================================
``particle.angle``                     fig3 (V_ex/l^3, phi), fig4 (p_v),
                                       fig5 (p_e, p_et, p_t, phi_t)
``particle.leg``                       fig7 (phi, p_v, p_e, p_et, p_t,
                                       phi_t vs w/l)
``particle.diameter``                  fig9 (the same vs d/l)
``particle.twist``, isotropic          fig11 (phi, p_v, p_t, phi_t vs beta)
``particle.twist``, pancake            fig12 (phi_t vs beta, one panel per
                                       theta; an isotropic twist store
                                       given too is drawn for reference)
``particle.angle`` and ``particle.leg``  fig13 (heat map of phi_t with its
                                       optimum, :mod:`meshstaple.analysis.optimum`)
anything else                          every output against the parameter
                                       (a non-numeric one, such as
                                       ``particle.cross_section``, as
                                       categories)
=====================================  =================================

Other varying parameters with a few values (the theta of Fig. 11) become
series. Panels show only the outputs the store holds. Error bars are one
standard error. Figures are drawn on :class:`matplotlib.figure.Figure`
with an Agg canvas: no display, no global matplotlib state.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from meshstaple.errors import InputError
from meshstaple.model.outputs import REGISTRY
from meshstaple.particle.kinds import KINDS
from meshstaple.sweep.store import Store, unique_designs, varying

__all__ = ["plot_stores", "classify", "categories", "StoreData", "heat_map", "line_figure"]

MAP_MIN_VALUES = 8
# Sideways step between the series of a categorical axis, in category widths.
CATEGORY_DODGE = 0.08
# Tilt [°] of category tick labels longer than ten characters.
CATEGORY_TILT = 15

LABELS = {name: o.label for name, o in REGISTRY.items()}
AXES = {
    "particle.angle": (r"crown-leg angle $\theta$ [°]", None),
    "particle.leg": (r"leg length $w/l$", "crown"),
    "particle.diameter": (r"backbone thickness $d/l$", "crown"),
    "particle.twist": (r"twist angle $\beta$ [°]", None),
    "particle.crown": (r"crown length $l$", None),
}
SYMBOLS = {"particle.angle": ("θ", "°"), "particle.twist": ("β", "°"), "particle.leg": ("w/l", ""),
           "particle.diameter": ("d/l", ""), "model.orientation": ("", "")}
FAMILIES = {
    "theta": [("fig3", "Excluded volume and density (Fig. 3b-c)", ["v_ex", "phi"]),
              ("fig4", "Visibility (Fig. 4b)", ["p_v"]),
              ("fig5", "Throw-bounce-tangle probabilities and entanglement density (Fig. 5a-d)",
               ["p_e", "p_et", "p_t", "phi_t"])],
    "leg": [("fig7", "Effect of leg length (Fig. 7)", ["phi", "p_v", "p_e", "p_et", "p_t", "phi_t"])],
    "thickness": [("fig9", "Effect of backbone thickness (Fig. 9)", ["phi", "p_v", "p_e", "p_et", "p_t", "phi_t"])],
    "twist": [("fig11", "Effect of twist, isotropic (Fig. 11)", ["phi", "p_v", "p_t", "phi_t"])],
}
X_OF = {"particle.angle": "theta", "particle.leg": "leg", "particle.diameter": "thickness", "particle.twist": "twist"}


@dataclass
class StoreData:
    """The rows of one store and what they sweep.

    Attributes
    ----------
    path : Path
    rows : list of dict
        One row per design (:func:`~meshstaple.sweep.store.unique_designs`).
    outputs : list of str
    family : str
        ``theta``, ``leg``, ``thickness``, ``twist``, ``pancake``, ``map`` or ``generic``.
    x_key : str or None
        The swept parameter drawn on the x axis.
    series : list of str
        Other varying parameters, one line each.
    """

    path: Path
    rows: list
    outputs: list
    family: str
    x_key: str | None
    series: list


def classify(rows: list[dict]) -> tuple[str, str | None, list[str]]:
    """(family, x_key, series keys) of a store's rows; see the module docstring."""
    vary = varying(rows)
    if not vary:
        return "generic", None, []
    wl_key = "particle.leg" if "particle.leg" in vary else "particle.crown"
    if ("particle.angle" in vary and wl_key in vary and len(vary["particle.angle"]) >= MAP_MIN_VALUES
            and len(vary[wl_key]) >= MAP_MIN_VALUES):
        return "map", None, [k for k in vary if k not in ("particle.angle", wl_key)]
    order = list(X_OF)
    x_key = max(vary, key=lambda k: (len(vary[k]), -order.index(k) if k in order else -len(order)))
    series = [k for k in vary if k != x_key]
    family = X_OF.get(x_key, "generic")
    if family == "twist" and all(r.get("model.orientation") == "pancake" for r in rows):
        family = "pancake"
    return family, x_key, series


def load(path: str | Path) -> StoreData:
    with Store(path, create=False) as st:
        rows = unique_designs(st.rows())
        outputs = st.outputs()
    if not rows:
        raise InputError(str(path), "the store has no rows")
    family, x_key, series = classify(rows)
    return StoreData(Path(path), rows, outputs, family, x_key, series)


# -- values -------------------------------------------------------------------


def _column(rows, name) -> np.ndarray:
    return np.array([math.nan if r.get(name) is None else r[name] for r in rows], dtype=np.float64)


def _word(value) -> str:
    return "none" if value is None else str(value)


def categories(rows, key) -> list[str] | None:
    """The values of a non-numeric axis (``particle.cross_section``, ``model.bounce``), sorted, as words;
    None for a numeric axis (every value a number or missing)."""
    values = [r.get(key) for r in rows]
    if all(v is None or (isinstance(v, (int, float)) and not isinstance(v, bool)) for v in values):
        return None
    return sorted({_word(v) for v in values})


def _x(rows, key) -> np.ndarray:
    x = _column(rows, key)
    ref = AXES.get(key, (None, None))[1]
    return x / _column(rows, f"particle.{ref}") if ref else x


def _y(rows, output) -> tuple[np.ndarray, np.ndarray]:
    """An output and its stderr; V_ex over l^3 and R_ex over l."""
    v, s = _column(rows, output), _column(rows, f"{output}_stderr")
    crown = _column(rows, "particle.crown")
    power = {"v_ex": 3, "r_ex": 1}.get(output)
    if power:
        v, s = v / crown**power, s / crown**power
    return v, s


def _label(key: str, value) -> str:
    sym, unit = SYMBOLS.get(key, (key.split(".")[-1], ""))
    if isinstance(value, float):
        value = f"{value:g}"
    return f"{sym} = {value}{unit}" if sym else str(value)


def _fixed(rows, skip) -> str:
    r = rows[0]
    parts = [r.get("particle.kind", "")]
    crown = r.get("particle.crown") or 1.0
    for key, text in (("particle.angle", lambda v: f"θ = {v:g}°"), ("particle.leg", lambda v: f"w/l = {v / crown:.3g}"),
                      ("particle.diameter", lambda v: f"d/l = {v / crown:.3g}"),
                      ("particle.twist", lambda v: f"β = {v:g}°"), ("model.orientation", str)):
        if key not in skip and r.get(key) is not None:
            parts.append(text(r[key]))
    return ", ".join(p for p in parts if p)


def _groups(rows, series):
    if not series:
        return [("", rows)]
    groups = {}
    for r in rows:
        groups.setdefault(tuple(r.get(k) for k in series), []).append(r)
    return [(", ".join(_label(k, v) for k, v in zip(series, key)), g) for key, g in sorted(groups.items(), key=str)]


# -- drawing ------------------------------------------------------------------


def _new_figure(panels: int, ncols: int | None = None) -> tuple[Figure, list]:
    ncols = ncols or (2 if panels == 4 else min(panels, 3))
    nrows = math.ceil(panels / ncols)
    fig = Figure(figsize=(3.6 * ncols, 3.0 * nrows + 0.6), layout="constrained")
    FigureCanvasAgg(fig)
    axes = [fig.add_subplot(nrows, ncols, i + 1) for i in range(panels)]
    return fig, axes


def _errorbars(ax, rows, x_key, output, label="", words=None, shift=0.0, **style):
    """An output against ``x_key``, or, given the axis's ``words``, at their positions 0..n-1 (shifted
    by ``shift``) as points, unjoined."""
    if words is None:
        x = _x(rows, x_key)
    else:
        x = np.array([words.index(_word(r.get(x_key))) for r in rows], dtype=np.float64) + shift
        style.setdefault("ls", "none")
    v, s = _y(rows, output)
    order = np.argsort(x)
    ax.errorbar(x[order], v[order], yerr=s[order], marker="o", ms=3, lw=1, capsize=2, label=label or None, **style)


def line_figure(data: StoreData, title: str, outputs: list[str], path: Path):
    """One panel per output against the swept parameter, a line per series.

    A non-numeric parameter (:func:`categories`) is drawn as categories: its
    words as tick labels at 0..n-1, each series' points with error bars,
    side by side.
    """
    outputs = [o for o in outputs if o in data.outputs]
    if not outputs:
        return None
    fig, axes = _new_figure(len(outputs))
    groups = _groups(data.rows, data.series)
    words = categories(data.rows, data.x_key)
    for ax, output, letter in zip(axes, outputs, "abcdefghij"):
        for k, (label, rows) in enumerate(groups):
            shift = CATEGORY_DODGE * (k - (len(groups) - 1) / 2) if words else 0.0
            _errorbars(ax, rows, data.x_key, output, label, words=words, shift=shift)
        if words:
            ax.set_xticks(range(len(words)), words, rotation=CATEGORY_TILT if max(map(len, words)) > 10 else 0)
            ax.set_xlim(-0.5, len(words) - 0.5)
        ax.set_xlabel(AXES.get(data.x_key, (data.x_key,))[0])
        ax.set_ylabel(LABELS.get(output, output))
        ax.set_title(f"({letter})", loc="left", fontsize=9)
        ax.grid(alpha=0.3)
        if len(groups) > 1:
            ax.legend(fontsize=7)
    fig.suptitle(f"{title}\n{_fixed(data.rows, [data.x_key, *data.series])}; error bars ±1 s.e.", fontsize=9)
    fig.savefig(path, dpi=150)
    return path


def pancake_figure(data: StoreData, path: Path, reference: StoreData | None = None):
    """phi_t against twist, one panel per theta, isotropic reference dashed (Fig. 12c-d)."""
    output = "phi_t" if "phi_t" in data.outputs else next(iter(data.outputs), None)
    if output is None:
        return None
    panels = _groups(data.rows, data.series)
    panels = sorted(panels, key=lambda p: p[0], reverse=True)  # theta = 90 first, as in the paper
    fig, axes = _new_figure(len(panels), ncols=min(len(panels), 2))
    for ax, (label, rows), letter in zip(axes, panels, "cdefgh"):
        _errorbars(ax, rows, data.x_key, output, "pancake")
        if reference is not None and output in reference.outputs:
            angle = rows[0].get("particle.angle")
            ref = [r for r in reference.rows if r.get("particle.angle") == angle]
            if ref:
                _errorbars(ax, ref, reference.x_key, output, "isotropic", ls="--", color="0.5")
        ax.set_xlabel(AXES["particle.twist"][0])
        ax.set_ylabel(LABELS.get(output, output))
        ax.set_title(f"({letter}) {label}", loc="left", fontsize=9)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    fig.suptitle(f"Effect of pancaking (Fig. 12c-d)\n{_fixed(data.rows, [data.x_key, *data.series])}; "
                 "error bars ±1 s.e.", fontsize=9)
    fig.savefig(path, dpi=150)
    return path


def heat_map(data: StoreData, path: Path, output: str | None = None):
    """theta - w/l map of an output with the located optimum (Fig. 13)."""
    from meshstaple.analysis.optimum import map_axes, map_optimum

    output = output or next((o for o in ("phi_t", "p_t", "p_e", "p_v", "phi", "v_ex") if o in data.outputs), None)
    if output is None:
        return None
    theta, wl = map_axes(data.rows)
    value, _ = _y(data.rows, output)
    xs, ys = np.unique(theta), np.unique(wl)
    grid = np.full((len(ys), len(xs)), np.nan)
    grid[np.searchsorted(ys, wl), np.searchsorted(xs, theta)] = value

    def edges(c):
        mid = 0.5 * (c[1:] + c[:-1])
        return np.concatenate([[c[0] - (mid[0] - c[0])], mid, [c[-1] + (c[-1] - mid[-1])]])

    fig = Figure(figsize=(6.4, 5.0), layout="constrained")
    FigureCanvasAgg(fig)
    ax = fig.add_subplot()
    mesh = ax.pcolormesh(edges(xs), edges(ys), np.ma.masked_invalid(grid), cmap="viridis", shading="flat")
    fig.colorbar(mesh, ax=ax, label=LABELS.get(output, output))
    crossing = KINDS[data.rows[0]["particle.kind"]].crossing_leg
    if crossing is not None:
        t = np.linspace(xs.min(), xs.max(), 200)
        boundary = np.array([crossing(1.0, a, data.rows[0].get("particle.twist") or 0.0) for a in t])
        inside = boundary <= ys.max()
        ax.plot(t[inside], boundary[inside], color="k", lw=1, ls=":", label=r"legs cross: $2(w/l)\cos\theta = 1$")
    text = ""
    try:
        opt = map_optimum(data.rows, output)
    except InputError:
        opt = None
    if opt is not None:
        ax.errorbar([opt.x], [opt.y], xerr=[2 * opt.x_err], yerr=[2 * opt.y_err], color="r", marker="+", ms=12,
                    capsize=3, label="optimum (±2 s.e.)")
        text = (f"; optimum θ = {opt.x:.3g} ± {opt.x_err:.2g}°, w/l = {opt.y:.3g} ± {opt.y_err:.2g}, "
                f"{output} = {opt.value:.3g} ± {opt.value_err:.2g}")
    ax.set_xlabel(AXES["particle.angle"][0])
    ax.set_ylabel(AXES["particle.leg"][0])
    ax.set_ylim(edges(ys)[0], edges(ys)[-1])
    ax.legend(loc="upper right", fontsize=7)
    fig.suptitle(f"Design map of {output} (Fig. 13), {len(data.rows)} designs\n"
                 f"{_fixed(data.rows, ['particle.angle', 'particle.leg'])}{text}", fontsize=8)
    fig.savefig(path, dpi=150)
    return path


def plot_stores(paths, out_dir: str | Path) -> list[Path]:
    """Draw every figure the stores make into ``out_dir``; returns the files written."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    stores = [load(p) for p in paths]
    reference = next((s for s in stores if s.family == "twist"), None)
    written, used = [], set()

    def target(name, data):
        stem = name if name not in used else f"{name}_{data.path.stem}"
        used.add(stem)
        return out / f"{stem}.png"

    for data in stores:
        if data.family == "map":
            made = [heat_map(data, target("fig13", data))]
        elif data.family == "pancake":
            made = [pancake_figure(data, target("fig12", data), reference)]
        elif data.family in FAMILIES:
            made = [line_figure(data, title, outputs, target(name, data))
                    for name, title, outputs in FAMILIES[data.family]]
        elif data.x_key is not None:
            key = data.x_key.split(".")[-1]
            made = [line_figure(data, f"Sweep over {data.x_key}", data.outputs, target(f"sweep_{key}", data))]
        else:
            made = []
        written += [p for p in made if p is not None]
    return written
