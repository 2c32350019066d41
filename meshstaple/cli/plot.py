"""``meshstaple plot STORE [STORE ...] -o DIR``: the paper's figures from sweep stores."""

from __future__ import annotations

import sys

__all__ = ["register"]


def plot(args) -> int:
    from meshstaple.plots.paper import plot_stores

    written = plot_stores(args.stores, args.output)
    for path in written:
        print(f"wrote {path}")
    if not written:
        print("no paper figure matches these stores", file=sys.stderr)
        return 1
    return 0


def register(sub) -> None:
    """Add ``plot`` to the CLI's subparsers."""
    p = sub.add_parser("plot", help="draw the paper's figures from sweep stores")
    p.add_argument("stores", nargs="+", metavar="STORE", help="SQLite stores written by meshstaple sweep")
    p.add_argument("-o", "--output", required=True, metavar="DIR", help="folder for the figures")
    p.set_defaults(func=plot)
