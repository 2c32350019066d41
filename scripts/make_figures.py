"""Regenerate the paper's figure set: every configs/paper sweep, then the plots.

Run from anywhere: ``python scripts/make_figures.py``. Each config in
configs/paper/ is swept into results/<config name>.sqlite (finished designs
are kept, so an interrupted run resumes and a second run only plots), then
``meshstaple plot`` draws every store into docs/figures/.

Options pass through to ``meshstaple sweep``: ``--workers N``,
``--scheduler tcp://HOST:PORT``, ``--dask-local N``, ``--set KEY=VALUE``
(applied to every config, e.g. ``--set sampling.samples=100000`` for a
quicker, noisier set; the stores then get other rows, so give them their
own ``--results`` folder). ``--only fig7_leg fig13_design_map`` limits the
configs; ``--plot-only`` skips the sweeps.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from meshstaple.cli import main as meshstaple

ROOT = Path(__file__).resolve().parents[1]


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--configs", default=str(ROOT / "configs/paper"), help="folder of sweep configs")
    parser.add_argument("--results", default=str(ROOT / "results"), help="folder of the stores")
    parser.add_argument("--figures", default=str(ROOT / "docs/figures"), help="folder of the figures")
    parser.add_argument("--only", nargs="+", metavar="NAME", help="config names (file stems) to run")
    parser.add_argument("--plot-only", action="store_true", help="draw the existing stores; run no sweep")
    parser.add_argument("--workers", type=int)
    where = parser.add_mutually_exclusive_group()
    where.add_argument("--scheduler")
    where.add_argument("--dask-local", type=int)
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    args = parser.parse_args(argv)

    configs = sorted(Path(args.configs).glob("*.yaml"))
    if args.only:
        configs = [c for c in configs if c.stem in args.only]
        missing = set(args.only) - {c.stem for c in configs}
        if missing:
            parser.error(f"no config named {', '.join(sorted(missing))} in {args.configs}")
    stores = [Path(args.results) / f"{c.stem}.sqlite" for c in configs]
    flags = [f"--set={s}" for s in args.set]
    for opt, value in (("--workers", args.workers), ("--scheduler", args.scheduler),
                       ("--dask-local", args.dask_local)):
        if value is not None:
            flags += [opt, str(value)]
    if not args.plot_only:
        for config, store in zip(configs, stores):
            print(f"== {config.name}", flush=True)
            t0 = time.perf_counter()
            status = meshstaple(["sweep", str(config), "--store", str(store), *flags])
            print(f"== {config.name}: exit {status} after {time.perf_counter() - t0:.0f} s", flush=True)
            if status not in (0, 1):
                return status
    present = [str(s) for s in stores if s.exists()]
    if not present:
        print("no stores to plot", file=sys.stderr)
        return 1
    return meshstaple(["plot", *present, "-o", args.figures])


if __name__ == "__main__":
    sys.exit(main())
