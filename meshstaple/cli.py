"""Command line: flags -> config -> model.

Every user error (bad YAML, unknown keys, impossible geometry, unreadable
files) is printed as one line on stderr and exits with status 2.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

from meshstaple import __version__
from meshstaple.errors import InputError

__all__ = ["main"]


def _progress_bar(description: str):
    """A tqdm-backed progress callback (silent when stderr is not a terminal)."""
    from tqdm import tqdm

    bars = {}

    def update(stage: str, samples: int, rse: float):
        bar = bars.get(stage)
        if bar is None:
            bar = bars[stage] = tqdm(desc=f"{description} {stage}", unit=" samples", disable=None, leave=False)
        bar.update(samples - bar.n)
        if math.isfinite(rse):
            bar.set_postfix(rse=f"{rse:.2e}")

    def close():
        for bar in bars.values():
            bar.close()

    update.close = close
    return update


def format_table(name: str, result) -> str:
    """A readable table of a :class:`~meshstaple.model.pipeline.RunResult`."""
    lines = [
        f"meshstaple {result.version}  {name}  backend={result.backend}  seed={result.seed}",
        f"{'output':<8} {'value':>14} {'stderr':>11} {'rse':>9}",
    ]
    for key, est in result.results.items():
        if math.isnan(est.value):
            lines.append(f"{key:<8} {'undefined':>14}")
            continue
        rse = f"{100 * est.rse:.3f}%" if math.isfinite(est.rse) else "-"
        lines.append(f"{key:<8} {est.value:>14.6g} {est.stderr:>11.2g} {rse:>9}")
    lines.append(f"samples {result.samples}  wall {result.wall_s:.2f} s")
    for stage, st in result.stages.items():
        lines.append(f"  {stage}: {st.samples} samples in {st.wall_s:.2f} s ({st.rate:.3g}/s), stopped on {st.stop}")
    if "rejection_rate" in result.extra:
        lines.append(f"  placement rejection rate {result.extra['rejection_rate']:.4f}")
    for note in result.notes:
        lines.append(f"note: {note}")
    return "\n".join(lines)


def _cmd_run(args) -> int:
    from meshstaple.config import load_config
    from meshstaple.model.pipeline import run_config

    cfg = load_config(args.config, args.set)
    progress = _progress_bar(cfg.name)
    try:
        result = run_config(cfg, progress=progress)
    finally:
        progress.close()
    print(format_table(cfg.name, result))
    if args.json:
        Path(args.json).write_text(json.dumps(result.to_dict(), indent=2))
    return 0


def _cmd_export(args) -> int:
    from meshstaple.config import build_particle, load_config
    from meshstaple.mesh.export import export_particle

    cfg = load_config(args.config, args.set)
    if not (math.isfinite(args.scale) and args.scale > 0):
        raise InputError("--scale", f"must be a positive number of millimetres per unit, got {args.scale}")
    if args.segments < 3:
        raise InputError("--segments", f"must be >= 3, got {args.segments}")
    if args.copies < 1:
        raise InputError("--copies", f"must be >= 1, got {args.copies}")
    particle = build_particle(cfg.particle, cfg.base_dir)
    report = export_particle(particle, args.output, scale=args.scale, segments=args.segments, copies=args.copies)
    print(f"wrote {report.path}: {report.triangles} triangles, volume {report.volume:.6g} mm^3, "
          f"watertight {report.watertight}, copies {report.copies}")
    return 0


def _cmd_show(args) -> int:
    from meshstaple.config import build_particle, load_config

    cfg = load_config(args.config, args.set)
    particle = build_particle(cfg.particle, cfg.base_dir)
    if args.pairs:
        from meshstaple.plots.pairs import render_pairs

        render_pairs(particle, cfg, args.output)
    else:
        from meshstaple.plots.design import render_design

        render_design(particle, args.output)
    print(f"wrote {args.output}")
    return 0


def _cmd_convergence(args) -> int:
    from meshstaple.config import load_config
    from meshstaple.model.convergence import convergence_report

    cfg = load_config(args.config, args.set)
    report = convergence_report(
        cfg,
        estimators=args.estimators,
        backends=args.backends,
        segments=args.segments,
        budget=args.budget,
    )
    print(report.table())
    if args.output:
        from meshstaple.plots.convergence import plot_convergence

        plot_convergence(report, args.output)
    if args.json:
        Path(args.json).write_text(json.dumps(report.to_dict(), indent=2))
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="meshstaple", description=__doc__.splitlines()[0])
    parser.add_argument("--version", action="version", version=f"meshstaple {__version__}")
    sub = parser.add_subparsers(dest="command", required=True)

    def with_config(p):
        p.add_argument("config", help="YAML config file")
        p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                       help="override a config key, e.g. particle.angle=60 (repeatable)")
        return p

    run = with_config(sub.add_parser("run", help="run the models a config asks for"))
    run.add_argument("--json", help="write the results as JSON to this file")
    run.set_defaults(func=_cmd_run)

    export = with_config(sub.add_parser("export", help="export a watertight mesh for 3D printing"))
    export.add_argument("-o", "--output", required=True, help="output file: .stl .3mf .obj .ply .glb")
    export.add_argument("--scale", type=float, default=1.0, help="millimetres per config length unit")
    export.add_argument("--segments", type=int, default=32, help="circular segments of round sections")
    export.add_argument("--copies", type=int, default=1, help="copies laid flat on a build plate")
    export.set_defaults(func=_cmd_export)

    show = with_config(sub.add_parser("show", help="render a design (or sampled pairs) to an image"))
    show.add_argument("-o", "--output", required=True, help="image file, e.g. design.png")
    show.add_argument("--pairs", action="store_true", help="render a sampled engaged and entangled pair")
    show.set_defaults(func=_cmd_show)

    conv = with_config(sub.add_parser("convergence", help="error against run time report"))
    conv.add_argument("-o", "--output", help="figure file, e.g. report.png")
    conv.add_argument("--json", help="write the report as JSON to this file")
    conv.add_argument("--estimators", nargs="+", default=["union", "plain"], choices=["union", "plain"])
    conv.add_argument("--backends", nargs="+", default=["capsule"], choices=["capsule", "mesh"])
    conv.add_argument("--segments", nargs="+", type=int, default=[16, 32, 64],
                      help="mesh resolutions for the mesh backend")
    conv.add_argument("--budget", type=float, default=20.0, help="seconds per estimator/backend curve")
    conv.set_defaults(func=_cmd_convergence)

    from meshstaple.optimize.commands import register as register_optimize
    from meshstaple.sweep.commands import register

    register(sub, with_config)
    register_optimize(sub, with_config)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return args.func(args)
    except InputError as exc:
        print(f"meshstaple: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("meshstaple: interrupted; finished results are kept", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
