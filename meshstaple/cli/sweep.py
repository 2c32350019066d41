"""``meshstaple sweep CONFIG [--store PATH] [--workers N | --scheduler ADDR | --dask-local N] [--dry-run]``.

Runs the config's ``sweep:`` grid into an SQLite store, skipping the designs
already there, and prints the optimum of a theta - w/l map.
"""

from __future__ import annotations

from meshstaple.cli.common import print_optimum, with_config
from meshstaple.schema import Count

__all__ = ["register", "MAX_WORKERS"]

MAX_WORKERS = 1024


def sweep(args) -> int:
    from meshstaple.config import load_config
    from meshstaple.sweep.run import plan_sweep, run_sweep

    cfg = load_config(args.config, args.set)
    for flag, value in (("--workers", args.workers), ("--dask-local", args.dask_local)):
        if value is not None:
            Count(1, MAX_WORKERS, "processes on one machine")(flag, value)
    if args.dry_run:
        report = plan_sweep(cfg, args.store)
        print(report.plan())
        return 0
    report = run_sweep(cfg, args.store, workers=args.workers, scheduler=args.scheduler,
                       dask_local=args.dask_local, log=print)
    print(report.summary())
    print_optimum(report.store, quiet=True)
    return 1 if report.failed else 0


def register(sub) -> None:
    """Add ``sweep`` to the CLI's subparsers."""
    p = with_config(sub.add_parser("sweep", help="run a config's sweep grid into a resumable SQLite store"))
    p.add_argument("--store", help="SQLite store (default results/<config name>.sqlite)")
    where = p.add_mutually_exclusive_group()
    where.add_argument("--scheduler", metavar="tcp://HOST:PORT", help="run on this Dask distributed scheduler")
    where.add_argument("--dask-local", type=int, metavar="N", help="run on a Dask LocalCluster of N workers")
    p.add_argument("--workers", type=int, metavar="N",
                   help=f"local processes (default all cores; 1 runs in this process; at most {MAX_WORKERS})")
    p.add_argument("--dry-run", action="store_true", help="count the designs and what the store holds; run nothing")
    p.set_defaults(func=sweep)
