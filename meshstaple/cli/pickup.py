"""``meshstaple pickup CONFIG [--bundles K] [-o DIR]``: the virtual pick-up test of the config's design.

Pours K bundles of ``pickup.particles`` particles around the three-staple
tool, finds who hangs from whom, lifts the tool and reports the picked-up
fraction ± its standard error over the bundles, the bundles' density phi,
the mean degrees and the largest cluster. Writes DIR/pickup.json,
DIR/bundle.png (the first bundle, the lifted cluster in red) and
DIR/bundle.ply (or ``--scene x.glb``); finished bundles are kept in
DIR/bundles/, so rerunning the command resumes. See docs/pickup.md.
"""

from __future__ import annotations

import json
from pathlib import Path

from meshstaple.cli.common import output_file, with_config
from meshstaple.config.pickup import PickupSpec

__all__ = ["register"]


def pickup(args) -> int:
    from tqdm import tqdm

    from meshstaple.bundle.run import run_pickup
    from meshstaple.bundle.scene import write_scene
    from meshstaple.config import load_config
    from meshstaple.particle.kinds import build_particle
    from meshstaple.plots.bundle import render_bundle

    cfg = load_config(args.config, args.set)
    spec = cfg.pickup
    bundles = spec.bundles if args.bundles is None else PickupSpec.check("bundles", args.bundles, "--bundles")
    particle = build_particle(cfg.particle, cfg.base_dir)
    out = Path(args.output or f"results/{cfg.name}.pickup")
    scene = output_file(args.scene, "--scene") or out / "bundle.ply"
    if scene.suffix.lower() not in (".ply", ".glb"):
        from meshstaple.errors import InputError

        raise InputError("--scene", f"the scene is written as .ply or .glb, got {scene.suffix or 'no suffix'}")
    out.mkdir(parents=True, exist_ok=True)
    with tqdm(total=bundles, desc="pickup bundles", unit=" bundle", disable=None) as bar:
        result = run_pickup(particle, spec, bundles=bundles, crossing=cfg.model.crossing, folder=out,
                            progress=lambda k, n: bar.update(k - bar.n))
    data = {"config": str(args.config), "design": cfg.to_dict()["particle"], "pickup": spec.values(),
            "crossing": cfg.model.crossing, **result.to_dict()}
    (out / "pickup.json").write_text(json.dumps(data, indent=1, default=list))
    print(result.describe())
    written = [out / "pickup.json"]
    if result.first is not None:
        written.append(render_bundle(result.first, result.first_lifted, out / "bundle.png"))
        written.append(write_scene(result.first, scene, result.first_lifted))
    for path in written:
        print(f"wrote {path}")
    return 0


def register(sub) -> None:
    """Add ``pickup`` to the CLI's subparsers."""
    p = with_config(sub.add_parser("pickup", help="virtual pick-up test: pour bundles, link, lift the tool"))
    p.add_argument("--bundles", type=int, metavar="K", help="independent bundles (default pickup.bundles)")
    p.add_argument("-o", "--output", metavar="DIR", help="output folder (default results/<config name>.pickup/)")
    p.add_argument("--scene", metavar="PATH", help="the first bundle as .ply or .glb (default DIR/bundle.ply)")
    p.set_defaults(func=pickup)
