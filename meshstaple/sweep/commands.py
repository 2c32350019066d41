"""Command-line commands of the sweep package: sweep, results, plot.

``meshstaple sweep CONFIG [--store PATH] [--workers N | --scheduler ADDR | --dask-local N]``
    Run the config's ``sweep:`` grid into an SQLite store, skipping the
    designs already there; prints the optimum of a theta - w/l map.
``meshstaple results STORE [--csv FILE] [--optimum [OUTPUT]]``
    Summarise a store, export its rows, locate a map's optimum.
``meshstaple plot STORE [STORE ...] -o DIR``
    The paper's figures from sweep stores; an optimization's figures from
    an Optuna store (:mod:`meshstaple.plots.optimize`).
"""

from __future__ import annotations

import sys

from meshstaple.errors import InputError

__all__ = ["register"]


def _cmd_sweep(args) -> int:
    from meshstaple.config import load_config
    from meshstaple.sweep.run import plan_sweep, run_sweep

    cfg = load_config(args.config, args.set)
    if args.dry_run:
        report = plan_sweep(cfg, args.store)
        print(report.plan())
        return 0
    report = run_sweep(cfg, args.store, workers=args.workers, scheduler=args.scheduler,
                       dask_local=args.dask_local, log=print)
    print(report.summary())
    _print_optimum(report.store, quiet=True)
    return 1 if report.failed else 0


def _print_optimum(path, output: str = "phi_t", quiet: bool = False) -> None:
    from meshstaple.sweep.optimum import map_optimum
    from meshstaple.sweep.store import Store

    with Store(path, create=False) as st:
        rows = st.rows()
    try:
        opt = map_optimum(rows, output)
    except InputError:
        if quiet:
            return
        raise
    print(opt.describe())


def _cmd_results(args) -> int:
    from meshstaple.sweep.store import Store, varying

    with Store(args.store, create=False) as st:
        rows = st.rows()
        outputs = st.outputs()
        if args.csv:
            n = st.to_csv(args.csv)
            print(f"wrote {args.csv}: {n} rows, {len(st.columns)} columns")
    print(f"{args.store}: {len(rows)} designs; outputs {', '.join(outputs) or 'none'}")
    for key, values in varying(rows).items():
        print(f"  {key}: {len(values)} values in [{values[0]}, {values[-1]}]")
    if args.optimum:
        _print_optimum(args.store, args.optimum)
    return 0


def _cmd_plot(args) -> int:
    from meshstaple.optimize.study import is_optuna_store
    from meshstaple.plots.optimize import plot_store
    from meshstaple.plots.paper import plot_stores

    studies = [s for s in args.stores if is_optuna_store(s)]
    written = plot_stores([s for s in args.stores if s not in studies], args.output)
    for store in studies:
        written += plot_store(store, args.output)
    for path in written:
        print(f"wrote {path}")
    if not written:
        print("no paper figure matches these stores", file=sys.stderr)
        return 1
    return 0


def register(sub, with_config) -> None:
    """Add the sweep commands to the CLI's subparsers."""
    sweep = with_config(sub.add_parser("sweep", help="run a config's sweep grid into a resumable SQLite store"))
    sweep.add_argument("--store", help="SQLite store (default results/<config name>.sqlite)")
    where = sweep.add_mutually_exclusive_group()
    where.add_argument("--scheduler", metavar="tcp://HOST:PORT", help="run on this Dask distributed scheduler")
    where.add_argument("--dask-local", type=int, metavar="N", help="run on a Dask LocalCluster of N workers")
    sweep.add_argument("--workers", type=int, metavar="N",
                       help="local processes (default all cores; 1 runs in this process)")
    sweep.add_argument("--dry-run", action="store_true", help="count the designs and what the store holds; run nothing")
    sweep.set_defaults(func=_cmd_sweep)

    results = sub.add_parser("results", help="summarise or export a sweep store")
    results.add_argument("store", help="SQLite store written by meshstaple sweep")
    results.add_argument("--csv", metavar="FILE", help="write every row to this CSV file")
    results.add_argument("--optimum", nargs="?", const="phi_t", metavar="OUTPUT",
                         help="maximum of OUTPUT (default phi_t) over a theta - w/l map, with uncertainty")
    results.set_defaults(func=_cmd_results)

    plot = sub.add_parser("plot", help="draw the paper's figures from sweep stores")
    plot.add_argument("stores", nargs="+", metavar="STORE",
                      help="SQLite stores written by meshstaple sweep or meshstaple optimize")
    plot.add_argument("-o", "--output", required=True, metavar="DIR", help="folder for the figures")
    plot.set_defaults(func=_cmd_plot)
