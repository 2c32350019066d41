"""``meshstaple results STORE [--csv FILE] [--optimum [OUTPUT]]``: summarise, export, locate a map's optimum."""

from __future__ import annotations

from meshstaple.cli.common import print_optimum
from meshstaple.errors import counted

__all__ = ["register"]


def results(args) -> int:
    from meshstaple.sweep.store import Store, varying

    with Store(args.store, create=False) as st:
        rows = st.rows()
        outputs = st.outputs()
        if args.csv:
            n = st.to_csv(args.csv)
            print(f"wrote {args.csv}: {counted(n, 'row')}, {counted(len(st.columns), 'column')}")
    print(f"{args.store}: {counted(len(rows), 'design')}; outputs {', '.join(outputs) or 'none'}")
    for key, values in varying(rows).items():
        print(f"  {key}: {len(values)} values in [{values[0]}, {values[-1]}]")
    if args.optimum:
        print_optimum(args.store, args.optimum)
    return 0


def register(sub) -> None:
    """Add ``results`` to the CLI's subparsers."""
    p = sub.add_parser("results", help="summarise or export a sweep store")
    p.add_argument("store", help="SQLite store written by meshstaple sweep")
    p.add_argument("--csv", metavar="FILE", help="write every row to this CSV file")
    p.add_argument("--optimum", nargs="?", const="phi_t", metavar="OUTPUT",
                   help="maximum of OUTPUT (default phi_t) over a theta - w/l map, with uncertainty")
    p.set_defaults(func=results)
