"""Measure the paper's trends (Secs. 3-6) with the model's default reading, the
previous default and the per-corner nets, and print markdown tables for docs/trends.md.

    python benchmarks/trends.py [--samples N] [--json trends.json]
"""

from __future__ import annotations

import argparse
import json
import time

from meshstaple.config import Config, ModelSpec, SamplingSpec
from meshstaple.model.pipeline import run_particle
from meshstaple.particle import staple

OUTPUTS = ("v_ex", "phi", "p_v", "p_e", "p_et", "p_t", "phi_t")

SERIES = {
    "theta": ("angle", [10, 20, 30, 40, 50, 60, 70, 80, 90, 105, 120, 150, 170], dict(leg=0.5, diameter=0.035)),
    "leg": ("leg", [0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.8, 1.0, 1.2, 1.5], dict(angle=90, diameter=0.035)),
    "diameter": ("diameter", [0.02, 0.035, 0.045, 0.055, 0.065, 0.08, 0.1], dict(angle=60, leg=0.5)),
    "twist60": ("twist", [0, 30, 60, 90, 120, 150, 180], dict(angle=60, leg=0.5, diameter=0.035)),
    "twist90": ("twist", [0, 30, 60, 90, 120, 150, 180], dict(angle=90, leg=0.5, diameter=0.035)),
}


def measure(series: str, samples: int, catch_net: str = "span", **model) -> list[dict]:
    key, values, fixed = SERIES[series]
    rows = []
    for v in values:
        p = staple(**{**fixed, key: v}, catch_net=catch_net)
        cfg = Config(model=ModelSpec(outputs=OUTPUTS, **model), sampling=SamplingSpec(samples=samples, seed=1))
        res = run_particle(p, cfg)
        rows.append({key: v, **{k: (e.value, e.stderr) for k, e in res.results.items()}, "wall_s": res.wall_s})
    return rows


def table(rows: list[dict], key: str) -> str:
    head = f"| {key} | " + " | ".join(OUTPUTS[1:]) + " |"
    lines = [head, "|" + "---|" * (len(OUTPUTS))]
    for r in rows:
        cells = []
        for k in OUTPUTS[1:]:
            v, s = r[k]
            cells.append("undefined" if v != v else f"{v:.4g} ± {s:.2g}")
        lines.append(f"| {r[key]:g} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--samples", type=int, default=200000)
    ap.add_argument("--json")
    ap.add_argument("--only", help="run only the series whose title contains this text")
    args = ap.parse_args()
    t0 = time.time()
    out = {}
    previous = dict(trap="blocked", bounce="hemisphere", placement_centre="centroid")
    plans = [(name, dict(orientation="isotropic"), f"{name}, isotropic, default reading") for name in SERIES]
    plans += [(name, dict(orientation="pancake"), f"{name}, pancake, default reading") for name in ("twist60", "twist90")]
    plans += [(name, dict(previous, orientation="isotropic"),
               f"{name}, isotropic, previous default (trap=blocked, bounce=hemisphere, placement_centre=centroid)")
              for name in SERIES]
    plans += [(name, dict(catch_net="legs"), f"{name}, isotropic, default reading, catch_net=legs")
              for name in ("twist60", "twist90")]
    for name, model, title in plans:
        if args.only and args.only not in title:
            continue
        rows = measure(name, args.samples, **model)
        out[title] = rows
        print(f"\n### {title}\n")
        print(table(rows, SERIES[name][0]))
    print(f"\ntotal {time.time() - t0:.0f} s")
    if args.json:
        with open(args.json, "w") as f:
            json.dump(out, f, indent=1)


if __name__ == "__main__":
    main()
