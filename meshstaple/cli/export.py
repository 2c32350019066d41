"""``meshstaple export CONFIG -o FILE [--scale MM] [--segments N] [--copies K]``: a watertight mesh to print."""

from __future__ import annotations

from meshstaple.cli.common import with_config
from meshstaple.config.sections import SamplingSpec
from meshstaple.errors import InputError
from meshstaple.schema import SEGMENTS, Count, Length

__all__ = ["register", "MAX_COPIES", "MAX_PLATE_TRIANGLES"]

MAX_COPIES = 1000
MAX_PLATE_TRIANGLES = 20_000_000


def export(args) -> int:
    from meshstaple.config import build_particle, load_config
    from meshstaple.mesh.build import triangle_estimate
    from meshstaple.mesh.export import export_particle
    from tqdm import tqdm

    cfg = load_config(args.config, args.set)
    scale = Length()("--scale", args.scale)
    segments = SEGMENTS("--segments", args.segments)
    copies = Count(1, MAX_COPIES, "copies on one build plate")("--copies", args.copies)
    particle = build_particle(cfg.particle, cfg.base_dir)
    triangles = triangle_estimate(particle, segments) * copies
    if triangles > MAX_PLATE_TRIANGLES:
        raise InputError("--copies", f"{copies} copies at {segments} segments would hold ~{triangles:.2g} triangles; "
                                     f"at most {MAX_PLATE_TRIANGLES:.2g} are written")
    bar = tqdm(total=copies, desc="plate", unit=" copies", disable=None if copies > 1 else True, leave=False)
    try:
        report = export_particle(particle, args.output, scale=scale, segments=segments, copies=copies,
                                 progress=lambda done, total: bar.update(done - bar.n))
    finally:
        bar.close()
    print(f"wrote {report.path}: {report.triangles} triangles, volume {report.volume:.6g} mm^3, "
          f"watertight {report.watertight}, copies {report.copies}")
    return 0


def register(sub) -> None:
    """Add ``export`` to the CLI's subparsers."""
    p = with_config(sub.add_parser("export", help="export a watertight mesh for 3D printing"))
    p.add_argument("-o", "--output", required=True, help="output file: .stl .3mf .obj .ply .glb")
    p.add_argument("--scale", type=float, default=1.0, help="millimetres per config length unit")
    p.add_argument("--segments", type=int, default=SamplingSpec.default("segments"),
                   help=f"circular segments of round sections ({SEGMENTS.lo} to {SEGMENTS.hi})")
    p.add_argument("--copies", type=int, default=1, help=f"copies laid flat on a build plate (at most {MAX_COPIES})")
    p.set_defaults(func=export)
