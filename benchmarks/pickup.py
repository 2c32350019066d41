"""The virtual pick-up test against the paper's measured pick-up fractions and densities (issue 14).

Run from the repository root::

    python benchmarks/pickup.py                       # theta series and densities, N = 1000, 3 bundles
    python benchmarks/pickup.py --series legs thickness --particles 300
    python benchmarks/pickup.py --table               # only print the table of what is stored

Every bundle is kept under ``--out`` (default ``results/pickup_bench/``) as
soon as it is done (``meshstaple.bundle.run``), so an interrupted run
resumes where it stopped and a longer run reuses the shorter one's bundles.
Designs run in ``--workers`` processes (default 2). The table it prints is
the one docs/pickup.md quotes; nothing in it is fitted to the fractions.

Series (w/l = 0.5, d/l = 0.035, theta = 90 deg unless stated):

``theta``
    theta = 20, 45, 60, 90, 120 deg; measured < 0.02, 0.8, > 0.8, ~0.03, < 0.03 (Fig. 2b).
``legs``
    legs of 1.5, 2.7, 4.1, 5.1, 6.35, 9.5, 12.7 mm on a 12.7 mm crown (Fig. 6a: a peak at w/l = 0.4);
    the two longest are the 0.74 x 0.59 mm^2 staples, taken as the round wire of equal area, d/l = 0.0587.
``thickness``
    theta = 60 deg, d/l = 0.035 and 0.065 (Fig. 8a: -75 %).
``density``
    theta series poured without the tool into the paper's 38 mm tube (diameter 2.99 l), phi against
    Fig. 3c (about 75 at 20 deg, 50 at 120 deg) and against Eq. 3 with C = 11.5 (V_ex by meshstaple).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from pathlib import Path

import numpy as np
from scipy.stats import spearmanr

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from meshstaple.bundle.run import run_pickup  # noqa: E402
from meshstaple.config.pickup import PickupSpec  # noqa: E402
from meshstaple.particle.factories import staple  # noqa: E402

CROWN_MM = 12.7
# (label, particle keys, measured text, stand-in number for the rank correlation)
THETA = [(f"theta={a}", {"angle": a}, text, value) for a, text, value in
         ((20, "< 0.02", 0.02), (45, "0.8", 0.8), (60, "> 0.8", 0.85), (90, "~ 0.03", 0.03), (120, "< 0.03", 0.02))]
LEGS = [(f"w={w}mm", {"leg": w / CROWN_MM, **({"diameter": 0.0587} if w > 7 else {})}, "peak at w/l = 0.4" if w == 5.1
         else "", None) for w in (1.5, 2.7, 4.1, 5.1, 6.35, 9.5, 12.7)]
THICKNESS = [("d/l=0.035", {"angle": 60}, "reference", None), ("d/l=0.065", {"angle": 60, "diameter": 0.065},
                                                                 "-75 % of the reference", None)]
TUBE = 38.0 / CROWN_MM
PAPER_PHI = {20: "about 75", 120: "about 50"}


def particle_of(keys: dict):
    base = {"crown": 1.0, "leg": 0.5, "angle": 90.0, "diameter": 0.035}
    return staple(**{**base, **keys})


def run_design(name: str, keys: dict, spec_values: dict, folder: str) -> dict:
    os.environ.setdefault("NUMBA_NUM_THREADS", "1")
    spec = PickupSpec(**spec_values)
    t0 = time.perf_counter()
    result = run_pickup(particle_of(keys), spec, folder=folder)
    out = {"name": name, "keys": keys, **result.summary(), "wall_s": time.perf_counter() - t0,
           "bundles": [b.to_dict() for b in result.bundles], "load_average": list(os.getloadavg())}
    Path(folder, "summary.json").write_text(json.dumps(out, indent=1))
    return out


def v_ex_phi(keys: dict, constant: float = 11.5) -> tuple[float, float]:
    """phi of Eq. 3, C l^3 / V_ex, and its standard error (V_ex by the rqmc estimator)."""
    from meshstaple.model.excluded_volume import ExcludedVolume
    from meshstaple.model.montecarlo import Budget

    vex = ExcludedVolume().run(particle_of(keys), seed=1, budget=Budget(target_rse=2e-3)).v_ex
    return constant / vex.value, constant * vex.stderr / vex.value**2


def fmt(e, spec=".3g") -> str:
    if e is None or e.get("value") is None:
        return "n/a"
    return f"{e['value']:{spec}}" + (f" ± {e['stderr']:.2g}" if e.get("stderr") is not None else "")


def verdict(f: dict, text: str) -> str:
    """z-score against a measured value ("0.8", "~ 0.03"), or whether a bound ("< 0.02") holds, and by how much."""
    words = text.replace("~", "").split()
    if not words or len(words) > 2 or (len(words) == 2 and words[0] not in ("<", ">")):
        return ""
    try:
        bound = float(words[-1])
    except ValueError:
        return ""
    se = f["stderr"]
    z = (f["value"] - bound) / se if se else math.copysign(math.inf, f["value"] - bound)
    if words[0] in ("<", ">"):
        holds = f["value"] < bound if words[0] == "<" else f["value"] > bound
        return f"{'holds' if holds else 'fails'} (z = {z:+.1f} against {bound:g})"
    return f"z = {z:+.1f}"


def fraction_table(rows, series) -> list[str]:
    lines = ["| design | measured | predicted fraction | against the measurement | phi_height | phi_core | mean engaged degree | "
             "mean hangs-from degree | largest hangs cluster / N | bundles x N | wall s per bundle |",
             "|---|---|---|---|---|---|---|---|---|---|---|"]
    for label, keys, text, value in series:
        r = rows.get(label)
        if r is None:
            lines.append(f"| {label} | {text} | not run | | | | | | | | |")
            continue
        f = r["fraction"]
        z = verdict(f, text)
        n = r["bundles"][0]["n"]
        per = np.mean([b["pour_s"] + b["links_s"] for b in r["bundles"]])
        lines.append(f"| {label} | {text} | {fmt(f)} | {z} | {fmt(r['phi_height'])} | {fmt(r['phi_core'])} | "
                     f"{fmt(r['mean_degree']['engaged'])} | {fmt(r['mean_degree']['hangs_from'])} | "
                     f"{fmt(r['largest_cluster_fraction']['hangs'])} | {len(r['bundles'])} x {n} | {per:.0f} |")
    return lines


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--series", nargs="+", default=["theta", "density"],
                    choices=["theta", "legs", "thickness", "density"])
    ap.add_argument("--particles", type=int, default=1000)
    ap.add_argument("--bundles", type=int, default=3)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--out", default=str(ROOT / "results" / "pickup_bench"))
    ap.add_argument("--table", action="store_true", help="only print the table of the stored summaries")
    args = ap.parse_args(argv)
    from tqdm import tqdm

    out = Path(args.out)
    base = {**PickupSpec().values(), "particles": args.particles, "bundles": args.bundles}
    jobs = []
    for s in args.series:
        if s == "density":
            for label, keys, _, _ in THETA:
                jobs.append((f"density/{label}", keys, {**base, "bundles": 1, "tool": "none",
                                                         "container_diameter": TUBE}))
        else:
            for label, keys, _, _ in {"theta": THETA, "legs": LEGS, "thickness": THICKNESS}[s]:
                jobs.append((f"{s}/{label}", keys, base))
    done = {}
    for name, keys, spec in jobs:
        path = out / f"N{args.particles}" / name / "summary.json"
        if path.exists():
            data = json.loads(path.read_text())
            if len(data["bundles"]) >= spec["bundles"]:
                done[name] = data
    todo = [j for j in jobs if j[0] not in done]
    if not args.table and todo:
        t0 = time.time()
        with ProcessPoolExecutor(max_workers=args.workers) as pool, \
                tqdm(total=len(todo), desc="pickup designs", unit=" design") as bar:
            futures = {pool.submit(run_design, name, keys, spec, str(out / f"N{args.particles}" / name)): name
                       for name, keys, spec in todo}
            for fut in as_completed(futures):
                done[futures[fut]] = fut.result()
                bar.update(1)
        print(f"ran {len(todo)} designs in {time.time() - t0:.0f} s wall, load {os.getloadavg()}")
    print(f"N = {args.particles}, {args.bundles} bundles per design; load average now {os.getloadavg()}\n")
    for s in args.series:
        if s == "density":
            continue
        series = {"theta": THETA, "legs": LEGS, "thickness": THICKNESS}[s]
        rows = {label: done.get(f"{s}/{label}") for label, _, _, _ in series}
        print(f"### {s}\n")
        print("\n".join(fraction_table(rows, series)))
        got = [(rows[label]["fraction"]["value"], value) for label, _, _, value in series
               if value is not None and rows.get(label)]
        if len(got) >= 3:
            rho, p = spearmanr([g[0] for g in got], [g[1] for g in got])
            print(f"\nSpearman rank correlation, predicted against measured (stand-ins 0.02, 0.8, 0.85, 0.03, "
                  f"0.02): {rho:.2f} (p = {p:.2g}, {len(got)} designs)\n")
        if s == "legs" and all(rows.values()):
            best = max(series, key=lambda r: rows[r[0]]["fraction"]["value"])
            print(f"\npredicted peak: {best[0]} (w/l = {best[1]['leg']:.3f}); measured peak w/l = 0.4\n")
        if s == "thickness" and all(rows.values()):
            a, b = (rows[r[0]]["fraction"] for r in series)
            if a["value"]:
                change = b["value"] / a["value"] - 1
                err = abs(b["value"] / a["value"]) * math.hypot((a["stderr"] or 0) / a["value"],
                                                                 (b["stderr"] or 0) / max(b["value"], 1e-300))
                print(f"\npredicted change d/l 0.035 -> 0.065: {100 * change:+.0f} % ± {100 * err:.0f} % "
                      "(measured -75 %)\n")
    if "density" in args.series:
        print("### density (38 mm tube, no tool)\n")
        print("| theta | paper Fig. 3c | phi_height | phi_core | Eq. 3, C = 11.5 | phi_height / Eq. 3 | "
              "phi_core / Eq. 3 | height / l |")
        print("|---|---|---|---|---|---|---|---|")
        for label, keys, _, _ in THETA:
            r = done.get(f"density/{label}")
            if r is None:
                print(f"| {keys['angle']} | {PAPER_PHI.get(keys['angle'], '')} | not run | | | | | |")
                continue
            eq3, se = v_ex_phi(keys)
            ph = r["phi_height"]["value"]
            pc = r["phi_core"]["value"]
            print(f"| {keys['angle']} | {PAPER_PHI.get(keys['angle'], '')} | {ph:.3g} | "
                  f"{'n/a' if pc is None else f'{pc:.3g}'} | {eq3:.3g} ± {se:.1g} | {ph / eq3:.2f} | "
                  f"{'n/a' if pc is None else f'{pc / eq3:.2f}'} | {r['height_l']['value']:.2f} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
