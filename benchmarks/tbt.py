"""Throw-bounce-tangle performance: warm wall time of the full model of the
standard staple (V_ex, then Eqs. 4-9) to phi_t relative standard error <= 5%.

    python benchmarks/tbt.py
"""

from __future__ import annotations

import time

from meshstaple.config import Config, ModelSpec, SamplingSpec
from meshstaple.model.pipeline import run_particle
from meshstaple.particle import staple

OUTPUTS = ("v_ex", "phi", "r_ex", "p_v", "p_e", "p_et", "p_t", "phi_t")


def main() -> None:
    p = staple()
    warm = Config(model=ModelSpec(outputs=OUTPUTS), sampling=SamplingSpec(samples=5000, seed=0))
    run_particle(p, warm)  # compile
    cfg = Config(model=ModelSpec(outputs=OUTPUTS), sampling=SamplingSpec(target_rse=0.05, seed=1, tbt_chunk=2048))
    t0 = time.perf_counter()
    res = run_particle(p, cfg)
    wall = time.perf_counter() - t0
    print("| output | value | stderr | rse |")
    print("|---|---|---|---|")
    for k, e in res.results.items():
        print(f"| {k} | {e.value:.5g} | {e.stderr:.2g} | {e.rse:.2%} |")
    for stage, st in res.stages.items():
        print(f"\n{stage}: {st.samples} samples, {st.wall_s:.2f} s, stopped on {st.stop}")
    print(f"\nfull model, target phi_t rse 5%: {wall:.2f} s warm wall time "
          f"(phi_t rse {res.results['phi_t'].rse:.2%})")


if __name__ == "__main__":
    main()
