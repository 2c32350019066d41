"""``meshstaple optimize CONFIG [--store PATH] [-o DIR] [--workers N | --dask-local N | --scheduler ADDR]``.

Optimizes the config's ``optimize.objective`` over ``optimize.space`` into a
resumable Optuna SQLite store (default ``results/<config name>.optuna.sqlite``);
rerunning the same command resumes. Writes the best design's YAML and STL,
the trials CSV, the optimum as JSON and the figures into DIR (default
``results/<config name>/``). See docs/optimize.md.
"""

from __future__ import annotations

from meshstaple.cli.common import output_folder, with_config
from meshstaple.cli.sweep import MAX_WORKERS
from meshstaple.schema import Count, Length

__all__ = ["register"]


def optimize(args) -> int:
    from meshstaple.config import load_config
    from meshstaple.optimize.run import default_output, run_optimize
    from meshstaple.optimize.study import default_store, store_errors
    from meshstaple.plots.optimize import plot_store

    Length(unit="mm")("--scale", args.scale)
    for flag, value in (("--workers", args.workers), ("--dask-local", args.dask_local)):
        if value is not None:
            Count(1, MAX_WORKERS, "processes on one machine")(flag, value)
    output_folder(args.output)
    cfg = load_config(args.config, args.set)
    with store_errors(args.store or default_store(cfg)):
        report = run_optimize(cfg, args.store, args.output, workers=args.workers, scheduler=args.scheduler,
                              dask_local=args.dask_local, scale=args.scale, log=print)
        print(report.describe())
        written = report.written + plot_store(report.store, args.output or default_output(cfg))
    for path in written:
        print(f"wrote {path}")
    return 0


def register(sub) -> None:
    """Add ``optimize`` to the CLI's subparsers."""
    p = with_config(sub.add_parser("optimize", help="search the config's optimize: space for the best design "
                                                    "(Optuna, resumable)"))
    p.add_argument("--store", help="Optuna SQLite store (default results/<config name>.optuna.sqlite)")
    p.add_argument("-o", "--output", metavar="DIR",
                   help="folder for the best design, the trials and the figures (default results/<config name>/)")
    where = p.add_mutually_exclusive_group()
    where.add_argument("--scheduler", metavar="tcp://HOST:PORT", help="run the trials on this Dask scheduler")
    where.add_argument("--dask-local", type=int, metavar="N", help="run the trials on a Dask LocalCluster of N workers")
    p.add_argument("--workers", type=int, metavar="N",
                   help=f"local processes (default all cores; 1 runs in this process; at most {MAX_WORKERS})")
    p.add_argument("--scale", type=float, default=1.0, help="millimetres per config length unit of the best STL")
    p.set_defaults(func=optimize)
