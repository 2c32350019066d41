"""The paper's full theta - w/l design map (Fig. 13): timing, precision, optimum.

Run: ``python benchmarks/design_map.py --fresh`` (from the repository root).
It runs configs/paper/fig13_design_map.yaml (5750 designs after the
crossing-legs skip) into results/fig13_design_map.sqlite on all cores, each
design to phi_t rse <= 5 % (``--target``; sampling.target_rse, with the
config's 60,000 samples as the cap, and a design that reaches the cap first
flagged in its notes), then prints

* the wall time, designs per second and core seconds per design, against
  the 10-minute target;
* the precision of phi_t: the share of designs with rse <= 5 % (among those
  with phi_t > 0), and the precision of the fitted surface at the optimum;
* the optimum of phi_t with its uncertainty (:mod:`meshstaple.analysis.optimum`).

Every timing is printed beside the load average and beside a yardstick
timed in the same run, just before and after the map: the plain numba
Monte Carlo of V_ex at a fixed 1,000,000 samples (``benchmarks/tbt.py``).
The CPU time of the worker processes (``getrusage``) is printed too: on a
shared machine it is what extrapolates to an idle one (CPU seconds over the
cores). A stated fraction of the map runs on a coarser grid over the same
ranges (``--grid-points ANGLES LEGS``, the full map is 101 x 75), e.g.
about a tenth::

    python benchmarks/design_map.py --fresh --store /tmp/map10.sqlite --grid-points 32 24

Without ``--fresh`` a store holding part of the map is completed (resumed)
and only the designs run now are timed. ``--set`` overrides config keys,
e.g. a quick check of the plumbing without the throw-bounce-tangle model::

    python benchmarks/design_map.py --fresh --store /tmp/map.sqlite --output phi \\
        --set model.outputs=[v_ex,phi] --set sampling.samples=20000

``--target 0`` runs the config as it is (60,000 samples per design), the
precision of the map that ``scripts/make_figures.py`` reuses for Fig. 13.
"""

from __future__ import annotations

import argparse
import math
import os
import platform
import resource
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import yaml

from meshstaple.config import load_config
from meshstaple.analysis.optimum import map_optimum
from meshstaple.sweep.run import default_store, run_sweep
from meshstaple.sweep.store import Store, unique_designs

sys.path.insert(0, str(Path(__file__).resolve().parent))
from tbt import load, yardstick_time  # noqa: E402  (the same yardstick as benchmarks/tbt.py)

ROOT = Path(__file__).resolve().parents[1]
TARGET_S = 10 * 60
FULL_MAP = 5750  # designs of configs/paper/fig13_design_map.yaml after the crossing-legs skip


def coarse_copy(path: str, angles: int, legs: int) -> str:
    """A copy of the map config (in a temporary directory) whose grid has angles x legs points, same ranges."""
    raw = yaml.safe_load(Path(path).read_text())
    for key, count in (("particle.angle", angles), ("particle.leg", legs)):
        lo, hi, _ = raw["sweep"]["grid"][key]["linspace"]
        raw["sweep"]["grid"][key]["linspace"] = [lo, hi, count]
    out = Path(tempfile.mkdtemp()) / Path(path).name
    out.write_text(yaml.safe_dump(raw, sort_keys=False))
    return str(out)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--config", default=str(ROOT / "configs/paper/fig13_design_map.yaml"))
    parser.add_argument("--store", help="default results/<config name>.sqlite (with --target: <name>_rse5.sqlite)")
    parser.add_argument("--fresh", action="store_true", help="delete the store first, so the whole map is timed")
    parser.add_argument("--workers", type=int, help="local processes (default all cores)")
    parser.add_argument("--scheduler", help="Dask scheduler address instead of local processes")
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    parser.add_argument("--output", default="phi_t", help="output whose optimum is reported")
    parser.add_argument("--rse", type=float, default=0.05, help="per-design precision target")
    parser.add_argument("--bootstrap", type=int, default=200)
    parser.add_argument("--target", type=float, default=0.05,
                        help="sampling.target_rse of every design, the config's samples its cap (0: the config as is)")
    parser.add_argument("--tbt-chunk", type=int, default=1024, help="sampling.tbt_chunk with --target")
    parser.add_argument("--grid-points", type=int, nargs=2, metavar=("ANGLES", "LEGS"),
                        help="run a coarser grid over the same ranges (a fraction of the map)")
    args = parser.parse_args(argv)

    config = args.config
    if args.grid_points:
        config = coarse_copy(config, *args.grid_points)
    sets = list(args.set)
    if args.target:
        # the map: each design stops at phi_t rse <= target, or at the config's samples (flagged in its notes)
        sets = [f"sampling.target_rse={args.target}", f"sampling.tbt_chunk={args.tbt_chunk}"] + sets
    cfg = load_config(config, sets)
    store = Path(args.store) if args.store else default_store(cfg)
    if args.target and not args.store:  # apart from the 60,000-sample map that Fig. 13 is drawn from
        store = store.with_name(f"{store.stem}_rse{args.target * 100:g}{store.suffix}")
    if args.fresh:
        for suffix in ("", "-wal", "-shm"):
            Path(f"{store}{suffix}").unlink(missing_ok=True)
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    print(f"machine: {platform.processor() or platform.machine()}, {cores} cores, Python {platform.python_version()}")
    yardstick_time()  # compile
    yard = yardstick_time()
    print(f"load average at start {load()}; yardstick (plain V_ex, 1,000,000 samples) {yard:.3f} s")
    cpu0 = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    report = run_sweep(cfg, store, workers=args.workers, scheduler=args.scheduler, log=print)
    wall_all = time.perf_counter() - t0
    cpu1 = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (cpu1.ru_utime + cpu1.ru_stime) - (cpu0.ru_utime + cpu0.ru_stime)
    yard = 0.5 * (yard + yardstick_time())
    print(report.summary())
    print(f"load average at end {load()}; yardstick {yard:.3f} s (mean of before and after)")
    if report.ran:
        scale = FULL_MAP / report.ran
        print(f"workers' CPU time {cpu:.1f} s = {cpu / report.ran:.3f} CPU-s per design; "
              f"map wall {wall_all:.1f} s = {wall_all / yard:.0f} yardsticks")
        print(f"extrapolated to the full map ({FULL_MAP} designs, x{scale:.1f}): CPU {cpu * scale:.0f} s, "
              f"{cpu * scale / cores / 60:.1f} min on {cores} idle cores (target {TARGET_S / 60:.0f} min); "
              f"wall at this load {wall_all * scale / 60:.1f} min")

    with Store(store, create=False) as st:
        rows = unique_designs(st.rows())
    n = len(rows)
    core_s = sum(r["wall_s"] for r in rows)
    wall = report.wall_s
    print(f"\ntiming: {report.ran} designs run in {wall:.1f} s = {wall / 60:.1f} min "
          f"({report.ran / wall if wall else 0:.3g} designs/s), {core_s / max(n, 1):.3f} core-s per design "
          f"over the {n} stored; samples per design {cfg.sampling.samples}"
          + (f" at most (target_rse {cfg.sampling.target_rse:g})" if cfg.sampling.target_rse else ""))
    if args.grid_points:
        print("target: not judged on a fraction of the map (see the extrapolation above)")
    elif report.ran == len(report.grid.designs):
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
        capped = sum(1 for r in rows if r.get("notes") and "stopped at the cap" in r["notes"])
        print(f"designs flagged in their notes as stopped at the sample cap before the target: {capped} of {n}")
        print(f"fitted surface at the optimum: rse {opt.value_err / opt.value:.2%}")
        print(opt.describe())
    else:
        print(f"{out} is not in the store; pass --output")
    return 1 if report.failed else 0


if __name__ == "__main__":
    sys.exit(main())
