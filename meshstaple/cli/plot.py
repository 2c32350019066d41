"""``meshstaple plot STORE [STORE ...] -o DIR``: the paper's figures from sweep stores, an
optimization's figures from an Optuna store (:mod:`meshstaple.plots.optimize`)."""

from __future__ import annotations

from meshstaple.cli.common import output_folder
from meshstaple.errors import InputError

__all__ = ["register"]


def plot(args) -> int:
    from meshstaple.optimize.study import is_optuna_store, store_errors
    from meshstaple.plots.optimize import plot_store
    from meshstaple.plots.paper import plot_stores

    output_folder(args.output)
    studies = [s for s in args.stores if is_optuna_store(s)]
    written = plot_stores([s for s in args.stores if s not in studies], args.output)
    for store in studies:
        with store_errors(store):
            written += plot_store(store, args.output)
    if not written:
        raise InputError(" ".join(map(str, args.stores)), "no paper figure matches these stores: a figure needs a "
                         "particle or model key that takes two or more values, and an output to draw")
    for path in written:
        print(f"wrote {path}")
    return 0


def register(sub) -> None:
    """Add ``plot`` to the CLI's subparsers."""
    p = sub.add_parser("plot", help="draw the paper's figures from sweep stores, or an optimization's")
    p.add_argument("stores", nargs="+", metavar="STORE",
                   help="SQLite stores written by meshstaple sweep or meshstaple optimize")
    p.add_argument("-o", "--output", required=True, metavar="DIR", help="folder for the figures")
    p.set_defaults(func=plot)
