"""``meshstaple show CONFIG -o IMAGE [--pairs]``: a design, or sampled pairs, as a picture."""

from __future__ import annotations

from meshstaple.cli.common import output_image, with_config

__all__ = ["register"]


def show(args) -> int:
    from meshstaple.config import build_particle, load_config

    output = output_image(args.output)
    cfg = load_config(args.config, args.set)
    particle = build_particle(cfg.particle, cfg.base_dir)
    if args.pairs:
        from meshstaple.plots.pairs import render_pairs

        render_pairs(particle, cfg, output)
    else:
        from meshstaple.plots.design import render_design

        render_design(particle, output)
    print(f"wrote {output}")
    return 0


def register(sub) -> None:
    """Add ``show`` to the CLI's subparsers."""
    p = with_config(sub.add_parser("show", help="render a design (or sampled pairs) to an image"))
    p.add_argument("-o", "--output", required=True, metavar="IMAGE",
                   help="image file, e.g. design.png (a format matplotlib writes)")
    p.add_argument("--pairs", action="store_true",
                   help="render the run's first sampled engaged and entangled pairs instead of the design")
    p.set_defaults(func=show)
