"""Design a staple, draw it and export it for printing.

Run from any folder: writes design.png and staple.stl there (or into the
folder given as the first argument).
"""

import sys
from pathlib import Path

from meshstaple.mesh import export_particle
from meshstaple.particle import staple
from meshstaple.plots.design import render_design

out = Path(sys.argv[1]) if len(sys.argv) > 1 else Path.cwd()
design = staple(crown=1.0, leg=0.5, angle=60.0, diameter=0.035)
render_design(design, out / "design.png")
# one config length unit = 20 mm: a 20 mm crown of 0.7 mm wire, four copies
report = export_particle(design, out / "staple.stl", scale=20.0, copies=4)
print(report)
