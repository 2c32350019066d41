"""``meshstaple convergence CONFIG [-o FIGURE] [--json FILE]``: error against run time, per estimator and engine."""

from __future__ import annotations

import json

from meshstaple.cli.common import output_file, output_image, with_config
from meshstaple.errors import InputError
from meshstaple.schema import SEGMENTS

__all__ = ["register"]

DEFAULT_SEGMENTS = (16, 32, 64)


def convergence(args) -> int:
    from meshstaple.config import load_config
    from meshstaple.model.convergence import convergence_report

    figure, data = output_image(args.output), output_file(args.json, "--json")
    if args.segments is not None and "mesh" not in args.backends:
        raise InputError("--segments", f"used only by the mesh backend; --backends is {' '.join(args.backends)} "
                                       "(add --backends mesh, or leave --segments out)")
    cfg = load_config(args.config, args.set)
    segments = [SEGMENTS("--segments", s) for s in args.segments or DEFAULT_SEGMENTS]
    report = convergence_report(cfg, estimators=args.estimators, backends=args.backends, segments=segments,
                                budget=args.budget)
    print(report.table())
    if figure:
        from meshstaple.plots.convergence import plot_convergence

        plot_convergence(report, figure)
        print(f"wrote {figure}")
    if data:
        data.write_text(json.dumps(report.to_dict(), indent=2))
        print(f"wrote {data}")
    return 0


def register(sub) -> None:
    """Add ``convergence`` to the CLI's subparsers."""
    p = with_config(sub.add_parser("convergence", help="error against run time report"))
    p.add_argument("-o", "--output", metavar="IMAGE",
                   help="write the figure to this image file, e.g. report.png (a format matplotlib writes)")
    p.add_argument("--json", metavar="FILE", help="write the report as JSON to this file")
    p.add_argument("--estimators", nargs="+", default=["rqmc", "union", "plain"], choices=["rqmc", "union", "plain"],
                   help="V_ex estimators to trace (default: rqmc union plain); rqmc and union run on the capsule "
                        "backend only")
    p.add_argument("--backends", nargs="+", default=["capsule"], choices=["capsule", "mesh"],
                   help="geometry engines to trace (default: capsule); capsule needs round sections")
    p.add_argument("--segments", nargs="+", type=int, default=None, metavar="N",
                   help="mesh resolutions for the mesh backend (default: 16 32 64; only with --backends mesh)")
    p.add_argument("--budget", type=float, default=20.0, metavar="SECONDS",
                   help="seconds per estimator/backend curve, in (0, 1e9] (default: 20)")
    p.set_defaults(func=convergence)
