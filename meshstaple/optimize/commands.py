"""The ``meshstaple optimize`` command.

``meshstaple optimize CONFIG [--store PATH] [-o DIR] [--workers N | --dask-local N | --scheduler ADDR]``
    Optimize the config's ``optimize.objective`` over ``optimize.space``
    into a resumable Optuna SQLite store (default
    ``results/<config name>.optuna.sqlite``); rerunning the same command
    resumes. Writes the best design's YAML and STL, the trials CSV, the
    optimum as JSON and the figures into DIR (default ``results/<config name>/``).
"""

from __future__ import annotations

import math

from meshstaple.errors import InputError

__all__ = ["register"]


def _cmd_optimize(args) -> int:
    from meshstaple.config import load_config
    from meshstaple.optimize.run import run_optimize

    if not (math.isfinite(args.scale) and args.scale > 0):
        raise InputError("--scale", f"must be a positive number of millimetres per unit, got {args.scale}")
    cfg = load_config(args.config, args.set)
    report = run_optimize(cfg, args.store, args.output, workers=args.workers, scheduler=args.scheduler,
                          dask_local=args.dask_local, scale=args.scale, log=print)
    print(report.describe())
    for path in report.written:
        print(f"wrote {path}")
    return 0


def register(sub, with_config) -> None:
    """Add ``optimize`` to the CLI's subparsers."""
    opt = with_config(sub.add_parser("optimize", help="optimize a design over the config's optimize: space "
                                                      "(Optuna, resumable)"))
    opt.add_argument("--store", help="Optuna SQLite store (default results/<config name>.optuna.sqlite)")
    opt.add_argument("-o", "--output", metavar="DIR", help="folder for the best design, trials and figures "
                                                           "(default results/<config name>/)")
    where = opt.add_mutually_exclusive_group()
    where.add_argument("--scheduler", metavar="tcp://HOST:PORT", help="run the trials on this Dask scheduler")
    where.add_argument("--dask-local", type=int, metavar="N", help="run the trials on a Dask LocalCluster of N workers")
    opt.add_argument("--workers", type=int, metavar="N",
                     help="local processes (default all cores; 1 runs in this process)")
    opt.add_argument("--scale", type=float, default=1.0, help="millimetres per config length unit of the best STL")
    opt.set_defaults(func=_cmd_optimize)
