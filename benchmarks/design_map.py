"""The paper's full theta - w/l design map (Fig. 13): timing, precision, optimum.

Run: ``python benchmarks/design_map.py --fresh`` (from the repository root).
It runs configs/paper/fig13_design_map.yaml (5750 designs after the
crossing-legs skip) into results/fig13_design_map.sqlite on all cores, then
prints

* the wall time, designs per second and core seconds per design, against
  the 30-minute target;
* the precision of phi_t: the share of designs with rse <= 5 % (among those
  with phi_t > 0), and the precision of the fitted surface at the optimum;
* the optimum of phi_t with its uncertainty (:mod:`meshstaple.analysis.optimum`).

Without ``--fresh`` a store holding part of the map is completed (resumed)
and only the designs run now are timed. ``--set`` overrides config keys,
e.g. a quick check of the plumbing without the throw-bounce-tangle model::

    python benchmarks/design_map.py --fresh --store /tmp/map.sqlite --output phi \\
        --set model.outputs=[v_ex,phi] --set sampling.samples=20000

``scripts/make_figures.py`` then reuses the store for Fig. 13.
"""

from __future__ import annotations

import argparse
import math
import os
import platform
import sys
from pathlib import Path

import numpy as np

from meshstaple.config import load_config
from meshstaple.analysis.optimum import map_optimum
from meshstaple.sweep.run import default_store, run_sweep
from meshstaple.sweep.store import Store, unique_designs

ROOT = Path(__file__).resolve().parents[1]
TARGET_S = 30 * 60


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--config", default=str(ROOT / "configs/paper/fig13_design_map.yaml"))
    parser.add_argument("--store", help="default results/<config name>.sqlite")
    parser.add_argument("--fresh", action="store_true", help="delete the store first, so the whole map is timed")
    parser.add_argument("--workers", type=int, help="local processes (default all cores)")
    parser.add_argument("--scheduler", help="Dask scheduler address instead of local processes")
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    parser.add_argument("--output", default="phi_t", help="output whose optimum is reported")
    parser.add_argument("--rse", type=float, default=0.05, help="per-design precision target")
    parser.add_argument("--bootstrap", type=int, default=200)
    args = parser.parse_args(argv)

    cfg = load_config(args.config, args.set)
    store = Path(args.store) if args.store else default_store(cfg)
    if args.fresh:
        for suffix in ("", "-wal", "-shm"):
            Path(f"{store}{suffix}").unlink(missing_ok=True)
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    print(f"machine: {platform.processor() or platform.machine()}, {cores} cores, Python {platform.python_version()}")
    report = run_sweep(cfg, store, workers=args.workers, scheduler=args.scheduler, log=print)
    print(report.summary())

    with Store(store, create=False) as st:
        rows = unique_designs(st.rows())
    n = len(rows)
    core_s = sum(r["wall_s"] for r in rows)
    wall = report.wall_s
    print(f"\ntiming: {report.ran} designs run in {wall:.1f} s = {wall / 60:.1f} min "
          f"({report.ran / wall if wall else 0:.3g} designs/s), {core_s / max(n, 1):.3f} core-s per design "
          f"over the {n} stored; samples per design {cfg.sampling.samples}")
    if report.ran == len(report.grid.designs):
        verdict = "met" if wall <= TARGET_S else "NOT met"
        print(f"target: the full map ({n} designs) in <= {TARGET_S / 60:.0f} min: {verdict}")
    else:
        print(f"target: not judged, {report.already} designs were already stored (use --fresh)")

    out = args.output
    if rows and out in rows[0]:
        value = np.array([math.nan if r[out] is None else r[out] for r in rows])
        stderr = np.array([math.nan if r[f"{out}_stderr"] is None else r[f"{out}_stderr"] for r in rows])
        positive = np.isfinite(value) & (value > 0)
        rse = stderr[positive] / value[positive]
        peak = positive & (value >= 0.5 * np.nanmax(value))
        print(f"\nprecision of {out}: rse <= {args.rse:.0%} in {np.mean(rse <= args.rse):.1%} of the "
              f"{positive.sum()} designs with {out} > 0 ({(~positive).sum()} are 0 or undefined); "
              f"median rse {np.median(rse):.2%}; median rse where {out} >= half its maximum "
              f"{np.median(stderr[peak] / value[peak]):.2%}")
        opt = map_optimum(rows, out, bootstrap=args.bootstrap)
        print(f"fitted surface at the optimum: rse {opt.value_err / opt.value:.2%}")
        print(opt.describe())
    else:
        print(f"{out} is not in the store; pass --output")
    return 1 if report.failed else 0


if __name__ == "__main__":
    sys.exit(main())
