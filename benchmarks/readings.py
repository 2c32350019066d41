"""The reading study of Eqs. 5-7: every reading through the same checks (issue 10).

    python benchmarks/readings.py                       # every reading, writes docs/readings.md
    python benchmarks/readings.py --readings base R5    # a subset (the table keeps the others' rows)
    python benchmarks/readings.py --readings base --map-check R4s+R5+R10   # F9 again, at --map-samples
    python benchmarks/readings.py --samples 20000       # a quick, coarse pass

Each reading is a set of config options, each a discrete choice that the
paper's words admit (or a labelled implementation hypothesis). Every reading
runs the same scans (seed 1, the same placements per design) through the
ordinary sweep machinery, so the runs are resumable: designs already in
``results/readings/<reading>/<scan>.sqlite`` are not run again. The
findings F1-F9 of the paper's model and the experiments' orderings E1-E3 are
then scored from the stores, each with its tolerance stated in FINDINGS, and
written to docs/readings.md (and every number to benchmarks/readings.json).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from meshstaple.config import load_config  # noqa: E402
from meshstaple.sweep.run import run_sweep  # noqa: E402
from meshstaple.sweep.store import Store  # noqa: E402

OUTPUTS = ["v_ex", "phi", "p_v", "p_e", "p_et", "p_t", "phi_t"]
STORES = ROOT / "results" / "readings"


# -- the readings -------------------------------------------------------------------


@dataclass(frozen=True)
class Reading:
    """A reading of the paper's text: a label, what it reads, and its options."""

    label: str
    text: str
    options: dict
    hypothesis: bool = False


def _combo(label: str, *parts: str) -> Reading:
    options: dict = {}
    for p in parts:
        options.update(BY_LABEL[p].options)
    return Reading(label, " + ".join(BY_LABEL[p].text for p in parts), options,
                   any(BY_LABEL[p].hypothesis for p in parts))


#: The definitions every reading starts from: the first implementation's defaults, named
#: explicitly, so that a reading changes only what its label says whatever the defaults are.
BASE = {"model.weighting": "throw", "model.crossing": "centreline", "model.bounce": "hemisphere",
        "model.bounce_cone": 45.0, "model.trap": "blocked", "particle.catch_net": "span",
        "model.orientation": "isotropic", "model.placement": "area", "model.throw_limit": "none",
        "model.placement_centre": "centroid"}

SINGLE = [
    Reading("base", "the first implementation's definitions (throw-weighted Eq. 6, centreline crossing, hemisphere "
                    "bounce, blocked trap, quadrilateral net, centroid centre)", {}),
    Reading("R1", "Eq. 6 placement-weighted", {"model.weighting": "placement"}),
    Reading("R2", "wire as a solid crossing the net", {"model.crossing": "surface"}),
    Reading("R3", "corner trap (crossing point moves toward the corner)", {"model.trap": "corner"}),
    Reading("R4", "wedged trap (blocked, re-contact on the edges of that corner)", {"model.trap": "wedged"}),
    Reading("R4s", "sector trap (blocked, crossing stays in the corner's sector)", {"model.trap": "sector"}),
    Reading("R5", "bounce in a cone about the contact normal", {"model.bounce": "normal_cone"}),
    Reading("R5b", "bounce in a cone about the mirror reflection", {"model.bounce": "reflection_cone"}),
    Reading("R6", "one triangle net per crown-leg corner", {"particle.catch_net": "legs"}),
    Reading("R6p", "quadrilateral net projected on its plane", {"particle.catch_net": "planar"}),
    Reading("R7", "uniform Euler angles", {"model.orientation": "euler"}, hypothesis=True),
    Reading("R8", "placement uniform in spherical angles", {"model.placement": "polar"}, hypothesis=True),
    Reading("R9", "throw limited to s <= R_ex", {"model.throw_limit": "r_ex"}),
    Reading("R10", "placement centred on the bounding-box centre", {"model.placement_centre": "box"}),
    Reading("R10c", "placement centred on the crown's midpoint", {"model.placement_centre": "crown"}),
    Reading("R10v", "placement centred on the vertex mean", {"model.placement_centre": "vertex_mean"}),
]
BY_LABEL = {r.label: r for r in SINGLE}
COMBINATIONS = [
    _combo("R5+R10", "R5", "R10"),
    _combo("R4+R10", "R4", "R10"),
    _combo("R4+R5+R10", "R4", "R5", "R10"),
    _combo("R4+R5+R6+R10", "R4", "R5", "R6", "R10"),
    _combo("R4s+R5+R10", "R4s", "R5", "R10"),
    _combo("R5+R10c", "R5", "R10c"),
    _combo("R4+R5+R10c", "R4", "R5", "R10c"),
    _combo("R1+R4+R5+R10", "R1", "R4", "R5", "R10"),
    _combo("R2+R4+R5+R10", "R2", "R4", "R5", "R10"),
    _combo("R4+R5+R9+R10", "R4", "R5", "R9", "R10"),
]
#: The normal cone's half-angle is a continuous choice (45°, fixed before any run): the same
#: combination at 30° and 60° shows how much the findings depend on it.
CONE_SENSITIVITY = [
    Reading(f"R4s+R5@{a}+R10", f"R4s+R5+R10 with a {a}° normal cone (sensitivity)",
            {**_combo("R4s+R5+R10", "R4s", "R5", "R10").options, "model.bounce_cone": float(a)}) for a in (30, 60)
]
for _r in COMBINATIONS + CONE_SENSITIVITY:
    BY_LABEL[_r.label] = _r
ALL = SINGLE + COMBINATIONS + CONE_SENSITIVITY


# -- the scans ----------------------------------------------------------------------

THETA = [20, 30, 35, 40, 45, 50, 55, 60, 65, 70, 75, 80, 90, 100, 120, 150, 170]
EXPERIMENT_LEGS = [1.5, 2.7, 4.1, 5.1, 6.35, 9.5, 12.7]  # mm on a 12.7 mm crown (Sec. 4)
LEG = sorted({0.1, 0.2, 0.3, 0.35, 0.4, 0.45, 0.5, 0.6, 0.8, 1.0, 1.2, 1.5}
             | {round(w / 12.7, 4) for w in EXPERIMENT_LEGS})
TWIST = [0, 15, 30, 45, 60, 75, 90, 105, 120, 135, 150, 165, 180]
MAP_THETA = [30, 36, 43, 50, 58, 66, 75, 90]
MAP_LEG = [0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0]


def scans(samples: int) -> dict[str, dict]:
    """Scan name -> the ``sweep`` grid, the ``model`` overrides and the sample count."""
    return {
        "theta": {"grid": {"particle.angle": THETA}},
        "leg": {"grid": {"particle.leg": LEG}, "fixed": {"particle.angle": 90}},
        "thickness": {"grid": {"particle.diameter": [0.035, 0.05, 0.065]}, "fixed": {"particle.angle": 60}},
        "twist": {"grid": {"particle.angle": [60, 90], "particle.twist": [0, 90, 180]}},
        "pancake": {"grid": {"particle.angle": [60, 90], "particle.twist": TWIST},
                    "fixed": {"model.orientation": "pancake"}},
        "map": {"grid": {"particle.angle": MAP_THETA, "particle.leg": MAP_LEG}, "skip": ["crossing_legs"],
                "samples": max(samples // 2, 1000)},
    }


def _raw_config(reading: Reading, scan: dict, samples: int) -> dict:
    base = load_config(ROOT / "configs" / "standard_staple.yaml").to_raw()
    base["model"]["outputs"] = OUTPUTS
    base["sampling"] = {"samples": int(scan.get("samples", samples)), "seed": 1}
    for key, value in {**BASE, **reading.options, **scan.get("fixed", {})}.items():
        section, _, leaf = key.partition(".")
        base[section][leaf] = value
    grid = {k: list(v) for k, v in scan["grid"].items()}
    base["sweep"] = {"grid": grid, "skip": list(scan.get("skip", []))}
    return base


def run_reading(reading: Reading, samples: int, workers: int, only: tuple[str, ...] = (),
                extra: dict | None = None) -> dict[str, list[dict]]:
    """Run (or resume) every scan of a reading; returns the store rows per scan."""
    from meshstaple.config import parse_config

    rows = {}
    plan = scans(samples)
    if extra:
        plan.update(extra)
    for name, scan in plan.items():
        if only and name not in only:
            continue
        raw = _raw_config(reading, scan, samples)
        cfg = parse_config(raw, name=f"{reading.label}-{name}", base_dir=str(ROOT / "configs"))
        path = STORES / reading.label / f"{name}.sqlite"
        report = run_sweep(cfg, path, workers=workers, progress=True)
        if report.failed or report.rejected:
            print(f"{reading.label} {name}: {len(report.failed)} failed, {len(report.rejected)} rejected",
                  file=sys.stderr)
        keys = {d.key for d in report.grid.designs}  # a store may also hold rows of older configs
        with Store(path, create=False) as st:
            rows[name] = [r for r in st.rows() if r["config_hash"] in keys]
    return rows


# -- measuring curves ---------------------------------------------------------------


@dataclass(frozen=True)
class Value:
    """A measured number with its standard error."""

    value: float
    stderr: float

    def __format__(self, spec: str) -> str:
        spec = spec or ".3g"
        if not math.isfinite(self.value):
            return "undefined"
        return f"{self.value:{spec}} ± {self.stderr:.2g}"


def series(rows: list[dict], x_key: str, output: str, where: dict | None = None) -> tuple[np.ndarray, list[Value]]:
    """The rows' ``output`` against ``x_key`` (sorted), restricted to ``where``."""
    sel = [r for r in rows if all(r.get(k) == v for k, v in (where or {}).items())]
    sel.sort(key=lambda r: r[x_key])
    xs = np.array([r[x_key] for r in sel], dtype=float)
    vals = [Value(r[output] if r[output] is not None else math.nan,
                  r[f"{output}_stderr"] if r[f"{output}_stderr"] is not None else math.nan) for r in sel]
    return xs, vals


def at(rows: list[dict], output: str, **where) -> Value:
    """``output`` of the one design matching ``where`` (dotted keys written with __)."""
    cond = {k.replace("__", "."): v for k, v in where.items()}
    xs, vals = series(rows, next(iter(cond)), output, cond)
    if len(vals) != 1:
        raise KeyError(f"{len(vals)} designs match {cond}")
    return vals[0]


def peak(xs: np.ndarray, vals: list[Value], half_window: int = 2, bootstrap: int = 400, seed: int = 0) -> Value:
    """Location of a curve's maximum: the vertex of a weighted quadratic through
    the grid maximum and its ``half_window`` neighbours each side.

    The error is the spread of the vertex over a parametric bootstrap of the
    points (each redrawn with its standard error). A vertex that falls
    outside the fitted window is clamped to the window's ends (the maximum is
    then at the end of the scan or the fit is not peaked there).
    """
    v = np.array([x.value for x in vals])
    s = np.array([x.stderr for x in vals])
    ok = np.isfinite(v)
    xs, v, s = xs[ok], v[ok], np.where(np.isfinite(s[ok]) & (s[ok] > 0), s[ok], np.nan)
    s = np.where(np.isnan(s), np.nanmin(s) if np.isfinite(s).any() else 1.0, s)

    def vertex(vv):
        i = int(np.argmax(vv))
        lo, hi = max(0, i - half_window), min(len(xs), i + half_window + 1)
        x, y, w = xs[lo:hi], vv[lo:hi], 1.0 / s[lo:hi]
        if len(x) < 3:
            return float(xs[i])
        a, b, _ = np.polyfit(x, y, 2, w=w)
        if a >= 0:
            return float(xs[i])
        return float(np.clip(-b / (2 * a), x[0], x[-1]))

    best = vertex(v)
    rng = np.random.default_rng(seed)
    reps = [vertex(v + s * rng.standard_normal(len(v))) for _ in range(bootstrap)]
    return Value(best, float(np.std(reps, ddof=1)))


def ratio(a: Value, b: Value) -> Value:
    """a / b with independent errors."""
    if not (math.isfinite(a.value) and math.isfinite(b.value)) or b.value == 0:
        return Value(math.nan, math.nan)
    r = a.value / b.value
    rel = math.hypot(a.stderr / a.value if a.value else 0.0, b.stderr / b.value)
    return Value(r, abs(r) * rel)


def spearman(x: list[float], y: list[float]) -> float:
    """Spearman rank correlation (no ties expected)."""
    rx = np.argsort(np.argsort(x))
    ry = np.argsort(np.argsort(y))
    return float(np.corrcoef(rx, ry)[0, 1])


# -- the findings -------------------------------------------------------------------


@dataclass(frozen=True)
class Cell:
    """One finding for one reading: what was measured, and whether it passes."""

    text: str
    passed: bool
    numbers: dict = field(default_factory=dict)


Z = 2.0  # separations are demanded at Z combined standard errors


def _greater(a: Value, b: Value, z: float = Z) -> bool:
    return a.value - b.value > z * math.hypot(a.stderr, b.stderr)


def _peak_within(rows: list[dict], x_key: str, output: str, lo: float, hi: float, spec: str = ".3g",
                 unit: str = "°") -> Cell:
    """The :func:`peak` of ``output`` against ``x_key``, passing where it lies in [lo, hi].

    The table shows it with the format ``spec`` of :class:`Value`, then ``unit``.
    """
    x, v = series(rows, x_key, output)
    p = peak(x, v)
    return Cell(f"{p:{spec}}{unit}", lo <= p.value <= hi, {"peak": p.value, "peak_err": p.stderr})


def f1(rows) -> Cell:
    return _peak_within(rows["theta"], "particle.angle", "p_e", 60, 90)


def f2(rows) -> Cell:
    x, v = series(rows["theta"], "particle.angle", "p_et")
    pairs = [(a, b) for a, b in zip(v, v[1:]) if math.isfinite(a.value) and math.isfinite(b.value)]
    rises = [bool(_greater(b, a)) for a, b in pairs]  # p_et larger at the larger angle
    lo, hi = v[0], v[-1]
    ok = not any(rises) and _greater(lo, hi)
    return Cell(f"{lo:.2f} → {hi:.2f}" + ("" if ok else f" ({sum(rises)} rises)"), ok,
                {"p_et_low_theta": lo.value, "p_et_high_theta": hi.value, "rises": sum(rises)})


def f3(rows) -> Cell:
    return _peak_within(rows["theta"], "particle.angle", "p_t", 40, 60)


def f4(rows) -> Cell:
    return _peak_within(rows["theta"], "particle.angle", "phi_t", 35, 55)


def f5(rows) -> Cell:
    return _peak_within(rows["leg"], "particle.leg", "phi_t", 0.3, 0.5, spec=".2f", unit="")


def f6(rows) -> Cell:
    r = ratio(at(rows["thickness"], "phi_t", particle__diameter=0.065),
              at(rows["thickness"], "phi_t", particle__diameter=0.035))
    return Cell(f"{r:.2f}", r.value + Z * r.stderr < 0.5, {"ratio": r.value, "ratio_err": r.stderr})


F7_OUTPUTS = ("phi", "p_v", "p_e", "p_t", "phi_t")
F7_TOLERANCE = 0.15


def f7(rows) -> Cell:
    worst, where = 0.0, ""
    numbers = {}
    for theta in (60, 90):
        for out in F7_OUTPUTS:
            ref = at(rows["twist"], out, particle__angle=theta, particle__twist=0)
            for beta in (90, 180):
                r = ratio(at(rows["twist"], out, particle__angle=theta, particle__twist=beta), ref)
                numbers[f"{out}_{theta}_{beta}"] = r.value
                if abs(r.value - 1) > abs(worst):
                    worst, where = r.value - 1, f"{out} θ={theta} β={beta}"
    phi_t = [numbers[f"phi_t_60_{b}"] - 1 for b in (90, 180)]
    text = f"φ_t {100 * phi_t[0]:+.0f}%/{100 * phi_t[1]:+.0f}%; worst {100 * worst:+.0f}% ({where})"
    return Cell(text, abs(worst) <= F7_TOLERANCE, numbers)


def f8(rows) -> Cell:
    ok = True
    parts = []
    numbers = {}
    for theta in (60, 90):
        x, v = series([r for r in rows["pancake"] if r["particle.angle"] == theta], "particle.twist", "phi_t")
        vals = {int(b): val for b, val in zip(x, v)}
        top = max(vals, key=lambda b: vals[b].value)
        flat = max(vals[0].value, vals[180].value) <= 0.05 * vals[top].value
        kink = _greater(vals[75], vals[105])  # the drop just above 90° is steeper than the rise below it
        ok &= flat and top == 90 and kink
        parts.append(f"θ={theta}: max at {top}°, ends {vals[0].value:.2g}/{vals[180].value:.2g}"
                     + ("" if kink else ", no drop"))
        numbers[f"max_{theta}"] = top
    return Cell("; ".join(parts), ok, numbers)


F9_TARGET = (43.0, 0.43)
F9_TOLERANCE = (7.0, 0.1)


def f9(rows) -> Cell:
    from meshstaple.analysis.optimum import map_optimum

    cells = rows["map"] + rows.get("refine", [])
    opt = map_optimum(cells, "phi_t")
    near = abs(opt.x - F9_TARGET[0]) <= F9_TOLERANCE[0] and abs(opt.y - F9_TARGET[1]) <= F9_TOLERANCE[1]
    where = "interior" if opt.interior else "on the crossing ridge"
    text = f"{opt.x:.0f}° ± {opt.x_err:.1f}, {opt.y:.2f} ± {opt.y_err:.2f} ({where}); φ_t {opt.value:.2f}"
    return Cell(text, bool(opt.interior and near),
                {"theta": opt.x, "theta_err": opt.x_err, "wl": opt.y, "wl_err": opt.y_err, "phi_t": opt.value,
                 "phi_t_err": opt.value_err, "interior": bool(opt.interior)})


# measured pick-up fractions (Sec. 2, Fig. 2b): ranks from lowest to highest
E1_ORDER = {20: 0.02, 120: 0.025, 90: 0.03, 45: 0.8, 60: 0.85}


def e1(rows) -> Cell:
    v = {t: at(rows["theta"], "phi_t", particle__angle=t) for t in E1_ORDER}
    rho = spearman([E1_ORDER[t] for t in E1_ORDER], [v[t].value for t in E1_ORDER])
    high = min((v[45], v[60]), key=lambda a: a.value)
    ok = all(_greater(high, v[t]) for t in (90, 120, 20)) and _greater(v[90], v[120]) and _greater(v[90], v[20])
    return Cell(f"ρ = {rho:+.1f}", ok, {"spearman": rho, **{f"phi_t_{t}": v[t].value for t in v}})


def e2(rows) -> Cell:
    legs = [round(w / 12.7, 4) for w in EXPERIMENT_LEGS]
    v = {w: at(rows["leg"], "phi_t", particle__leg=w) for w in legs}
    best = max(v, key=lambda w: v[w].value)
    peak_ok = not _greater(v[best], v[0.4016]) if best != 0.4016 else True
    ends = _greater(v[0.4016], v[legs[0]]) and _greater(v[0.4016], v[legs[-1]])
    return Cell(f"max at {best:.2f}", peak_ok and ends, {"argmax": best})


def e3(rows) -> Cell:
    r = ratio(at(rows["thickness"], "phi_t", particle__diameter=0.065),
              at(rows["thickness"], "phi_t", particle__diameter=0.035))
    drop = 1 - r.value
    return Cell(f"{-100 * drop:.0f}%", 0.65 <= drop <= 0.85, {"drop": drop, "drop_err": r.stderr})


FINDINGS = {
    "F1": ("p_e peak in 60-90° (near 70°), Fig. 5a", "vertex of p_e(θ) in [60, 90]°", f1),
    "F2": ("p_et rises as θ falls, Fig. 5b", f"no rise with θ by > {Z:g} SE between neighbours, 20° > 170°", f2),
    "F3": ("p_t peak near 50°, Fig. 5c", "vertex of p_t(θ) in [40, 60]°", f3),
    "F4": ("φ_t peak in 35-55°, Fig. 5d", "vertex of φ_t(θ) in [35, 55]°", f4),
    "F5": ("φ_t optimum near w/l = 0.4 at θ = 90°, Fig. 7f", "vertex of φ_t(w/l) in [0.3, 0.5]", f5),
    "F6": ("φ_t falls steeply with d/l, Fig. 9f", f"φ_t(0.065)/φ_t(0.035) at θ = 60° below 0.5 by {Z:g} SE", f6),
    "F7": ("isotropic twist modest on every measure, Fig. 11",
           f"φ, p_v, p_e, p_t, φ_t at β = 90°, 180° within ±{100 * F7_TOLERANCE:.0f}% of β = 0 (θ = 60°, 90°)", f7),
    "F8": ("pancaked: 0 at β = 0°, 180°, max at 90°, sharp drop above, Fig. 12",
           f"ends ≤ 5% of max, max at 90°, slope 90→105° steeper than 75→90° by {Z:g} SE (θ = 60°, 90°)", f8),
    "F9": ("one interior map maximum near (43°, 0.43), Fig. 13",
           f"fitted maximum interior and within ±{F9_TOLERANCE[0]:g}°, ±{F9_TOLERANCE[1]:g}", f9),
    "E1": ("pick-up θ = 60 ≈ 45 ≫ 90 > 120, 20 (Fig. 2b)",
           f"φ_t(45), φ_t(60) > φ_t(90) > φ_t(120), φ_t(20), each by {Z:g} SE; ρ = Spearman with the fractions", e1),
    "E2": ("pick-up peak at w/l = 0.4 (Fig. 6a)",
           "at the experiment's legs, φ_t(0.40) not below the largest by 2 SE and above both ends", e2),
    "E3": ("pick-up −75% from d/l 0.035 to 0.065 (Fig. 8a)", "φ_t drop in [65, 85]%", e3),
}


def refine_scan(rows: dict, samples: int) -> dict:
    """A finer grid around the coarse map's fitted maximum (spacing 3°, 0.05)."""
    from meshstaple.analysis.optimum import map_optimum

    opt = map_optimum(rows["map"], "phi_t")
    thetas = sorted({float(np.clip(round(opt.x + 3 * k), 20, 120)) for k in range(-2, 3)})
    legs = sorted({float(np.clip(round(opt.y + 0.05 * k, 3), 0.05, 1.5)) for k in range(-2, 3)})
    return {"refine": {"grid": {"particle.angle": thetas, "particle.leg": legs}, "skip": ["crossing_legs"],
                       "samples": max(samples // 2, 1000)}}


def score(rows: dict) -> dict[str, Cell]:
    out = {}
    for key, (_, _, fn) in FINDINGS.items():
        try:
            out[key] = fn(rows)
        except (KeyError, ValueError, ZeroDivisionError) as exc:
            out[key] = Cell(f"n/a ({type(exc).__name__})", False)
    return out


def map_check(reading: Reading, samples: int, workers: int) -> Cell:
    """F9 again, on the map and its refinement only, at ``samples`` (the map runs half of them)."""
    rows = run_reading(reading, samples, workers, only=("map",))
    rows.update(run_reading(reading, samples, workers, only=("refine",), extra=refine_scan(rows, samples)))
    return f9(rows)


def write_report(table: dict[str, dict[str, Cell]], samples: int, path: Path, seconds: float,
                 checks: dict[str, dict] | None = None) -> None:
    keys = list(FINDINGS)
    lines = [
        "# Reading study: Eqs. 5-7 against every finding",
        "",
        f"Generated by `python benchmarks/readings.py --samples {samples}` (seed 1; {samples} placements and "
        f"V_ex samples per design, {max(samples // 2, 1000)} on the θ-w/l map; this invocation {seconds / 60:.0f} min, "
        "designs already in the stores not run again). "
        "Every number is an estimate ± one standard error; peak locations are vertices of a weighted "
        "quadratic through the grid maximum and two neighbours each side, with bootstrap errors. Readings "
        "marked * are implementation hypotheses, not readings of the text. The readings themselves are "
        "defined in [model.md](model.md), which also argues the choice of the default from this table "
        "(the reading most findings support), the runner-up, and why no reading reaches F7 and F9.",
        "",
        "## Findings and their tolerances",
        "",
        "| | finding | passes when |",
        "|---|---|---|",
    ]
    for k, (what, rule, _) in FINDINGS.items():
        lines.append(f"| {k} | {what} | {rule} |")
    lines += ["", "## Readings", "", "| reading | what it reads |", "|---|---|"]
    for r in ALL:
        if r.label in table:
            lines.append(f"| {r.label}{'*' if r.hypothesis else ''} | {r.text} |")
    lines += ["", "## Scores", "", "| reading | " + " | ".join(keys) + " | passed | n |",
              "|---|" + "---|" * (len(keys) + 2)]
    for r in ALL:
        if r.label not in table:
            continue
        cells = table[r.label]
        row = [f"{'✔' if cells[k].passed else '✘'} {cells[k].text}" for k in keys]
        passed = " ".join(k for k in keys if cells[k].passed)
        n = sum(cells[k].passed for k in keys)
        lines.append(f"| {r.label}{'*' if r.hypothesis else ''} | " + " | ".join(row) + f" | {passed} | {n} |")
    for n_samples, cells in sorted((checks or {}).items(), key=lambda kv: int(kv[0])):
        lines += ["", f"## F9 at higher precision ({int(n_samples) // 2} placements and V_ex samples per map "
                  "design)", "", "| reading | F9 |", "|---|---|"]
        for label, c in cells.items():
            lines.append(f"| {label} | {'✔' if c['passed'] else '✘'} {c['text']} |")
    path.write_text("\n".join(lines) + "\n")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--readings", nargs="+", default=[r.label for r in ALL], choices=list(BY_LABEL))
    ap.add_argument("--samples", type=int, default=200000)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--out", default=str(ROOT / "docs" / "readings.md"))
    ap.add_argument("--json", default=str(ROOT / "benchmarks" / "readings.json"))
    ap.add_argument("--map-check", nargs="+", default=[], choices=list(BY_LABEL),
                    help="after the table, run F9 again for these readings at --map-samples")
    ap.add_argument("--map-samples", type=int, default=400000)
    args = ap.parse_args(argv)
    t0 = time.perf_counter()
    json_path = Path(args.json)
    saved = json.loads(json_path.read_text()) if json_path.exists() else {}
    table = {label: {k: Cell(**c) for k, c in cells.items()} for label, cells in saved.get("scores", {}).items()}
    for label in args.readings:
        reading = BY_LABEL[label]
        rows = run_reading(reading, args.samples, args.workers)
        rows.update(run_reading(reading, args.samples, args.workers, only=("refine",),
                                extra=refine_scan(rows, args.samples)))
        table[label] = score(rows)
        print(label, " ".join(f"{k}:{'+' if c.passed else '-'}" for k, c in table[label].items()), flush=True)
        saved = {**saved, "samples": args.samples, "scores": {lab: {k: vars(c) for k, c in cells.items()}
                                                     for lab, cells in table.items()}}
        json_path.write_text(json.dumps(saved, indent=1, default=float))
    checks = saved.get("map_checks", {})
    for label in args.map_check:
        cell = map_check(BY_LABEL[label], args.map_samples, args.workers)
        print(label, "F9 at", args.map_samples, cell.text, flush=True)
        checks.setdefault(str(args.map_samples), {})[label] = vars(cell)
        saved = {**saved, "map_checks": checks}
        json_path.write_text(json.dumps(saved, indent=1, default=float))
    write_report(table, args.samples, Path(args.out), time.perf_counter() - t0, checks)
    return 0


if __name__ == "__main__":
    sys.exit(main())
