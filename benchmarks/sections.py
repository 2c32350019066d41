"""Square sections beside round ones of the same d (the Fig. 9 experiment was square acrylic).

The whole model (V_ex, then Eqs. 4-9) of the theta = 60, w/l = 0.5 staple for each d/l, round on the
exact capsules and square on meshes (segments 32), same seed; the table for docs/trends.md with the
z-score of each square - round difference.

    python benchmarks/sections.py [samples]
"""

from __future__ import annotations

import math
import os
import sys
import time

from meshstaple.config import Config, ModelSpec, SamplingSpec
from meshstaple.model.pipeline import run_particle
from meshstaple.particle import staple

OUTPUTS = ("v_ex", "phi", "r_ex", "p_v", "p_e", "p_et", "p_t", "phi_t")
SHOWN = ("v_ex", "p_v", "p_e", "p_et", "p_t", "phi_t")
DIAMETERS = (0.035, 0.05, 0.067, 0.1)


def main() -> None:
    samples = int(sys.argv[1]) if len(sys.argv) > 1 else 40000
    print(f"samples {samples} (V_ex and TBT each), seed 1, load average "
          + " ".join(f"{x:.1f}" for x in os.getloadavg()) + "\n")
    print("| d/l | " + " | ".join(f"{o} round | {o} square (z)" for o in SHOWN) + " | wall s round / square |")
    print("|---|" + "---|---|" * len(SHOWN) + "---|")
    for d in DIAMETERS:
        res, wall = {}, {}
        for section in ("round", "square"):
            p = staple(crown=1.0, leg=0.5, angle=60, diameter=d, section=section)
            cfg = Config(model=ModelSpec(outputs=OUTPUTS),
                         sampling=SamplingSpec(samples=samples, seed=1, backend="auto", segments=32))
            t0 = time.perf_counter()
            res[section] = run_particle(p, cfg).results
            wall[section] = time.perf_counter() - t0
        cells = []
        for o in SHOWN:
            a, b = res["round"][o], res["square"][o]
            se = math.hypot(a.stderr, b.stderr)
            z = (b.value - a.value) / se if se > 0 else 0.0
            cells.append(f"{a.value:.4g} ± {a.stderr:.2g} | {b.value:.4g} ± {b.stderr:.2g} ({z:+.1f})")
        print(f"| {d:g} | " + " | ".join(cells) + f" | {wall['round']:.0f} / {wall['square']:.0f} |", flush=True)


if __name__ == "__main__":
    main()
