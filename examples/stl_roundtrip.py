"""Export a design as STL, load it back as ``kind: mesh`` with its nets, and compare the two.

The generated design and the imported surface run on the mesh engine with
``model.crossing: surface`` (an imported surface has no backbone: its branch
is its solid, so the generated design is read the same way). Every estimate
should agree within its errors; the table gives the z-score of each
difference. Run from any folder: writes staple_<section>.stl there (or into
the folder given as the first argument).

    python examples/stl_roundtrip.py [folder] [samples]
"""

import math
import sys
from pathlib import Path

from meshstaple.config import Config, ModelSpec, SamplingSpec
from meshstaple.mesh import export_particle
from meshstaple.mesh.load import load_mesh_particle
from meshstaple.model.pipeline import run_particle
from meshstaple.particle import staple

OUTPUTS = ("v_ex", "phi", "r_ex", "p_v", "p_e", "p_et", "p_t", "phi_t")


def roundtrip(section: str, folder: Path, samples: int, segments: int = 16) -> dict:
    """Estimates of the generated design and of its exported-and-reloaded surface, same seed."""
    design = staple(crown=1.0, leg=0.5, angle=60.0, diameter=0.067, section=section)
    path = folder / f"staple_{section}.stl"
    report = export_particle(design, path, scale=1.0, segments=segments)
    # the nets, carried into the file's frame like the surface
    surface = load_mesh_particle(path, nets=[report.file_points(net).tolist() for net in design.nets],
                                 reference_length=design.reference_length)
    # the default sector trap follows a branch's centreline through the net; a surface has none, so both
    # runs name the blocked trap (the mesh engine refuses a corner-following trap on a solid branch); a
    # surface has no wire either, so both bounce about the facets' normals: the runs differ by the file alone
    config = Config(model=ModelSpec(outputs=OUTPUTS, crossing="surface", trap="blocked"),
                    sampling=SamplingSpec(samples=samples, seed=1, backend="mesh", segments=segments,
                                          mesh_normals="facets"))
    return {"generated": run_particle(design, config).results, "imported": run_particle(surface, config).results}


def main() -> None:
    folder = Path(sys.argv[1]) if len(sys.argv) > 1 else Path.cwd()
    samples = int(sys.argv[2]) if len(sys.argv) > 2 else 20000
    print("| section | output | generated | imported | z |")
    print("|---|---|---|---|---|")
    for section in ("round", "square"):
        res = roundtrip(section, folder, samples)
        for name in OUTPUTS:
            a, b = res["generated"][name], res["imported"][name]
            se = math.hypot(a.stderr, b.stderr)
            z = (b.value - a.value) / se if se > 0 else 0.0
            print(f"| {section} | {name} | {a.value:.4g} ± {a.stderr:.2g} | {b.value:.4g} ± {b.stderr:.2g} | {z:+.2f} |")


if __name__ == "__main__":
    main()
