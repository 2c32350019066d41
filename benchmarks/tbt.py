"""Throw-bounce-tangle performance: warm wall time of the full model of the
standard staple (V_ex, then Eqs. 4-9) to phi_t relative standard error <= 5%.

    python benchmarks/tbt.py          # the standard staple on capsules
    python benchmarks/tbt.py --mesh   # the mesh engine against the capsules: throughput ratio, 1/n^2 table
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



# -- the mesh engine against the capsule engine, in the same run ------------------------------

MESH_DESIGN = dict(crown=1.0, leg=0.5, angle=60, diameter=0.067)  # configs/square_thick_staple.yaml


def _load() -> str:
    import os

    return "load average " + " ".join(f"{x:.1f}" for x in os.getloadavg())


def mesh_against_capsule(target_rse: float = 0.05) -> None:
    """phi_t of the square thick staple on meshes (segments 32) and of the round one on capsules, same target."""
    print(f"\n## mesh TBT against capsule TBT ({_load()})\n")
    print("| design | engine | phi_t | rse | TBT placements | TBT wall s | placements/s | full model wall s |")
    print("|---|---|---|---|---|---|---|---|")
    rates = {}
    for section, backend in (("round", "capsule"), ("square", "mesh")):
        p = staple(section=section, **MESH_DESIGN)
        sampling = dict(seed=1, tbt_chunk=2048, backend=backend, segments=32)
        run_particle(p, Config(model=ModelSpec(outputs=OUTPUTS), sampling=SamplingSpec(samples=4096, **sampling)))
        cfg = Config(model=ModelSpec(outputs=OUTPUTS), sampling=SamplingSpec(target_rse=target_rse, **sampling))
        t0 = time.perf_counter()
        res = run_particle(p, cfg)
        wall = time.perf_counter() - t0
        st = res.stages["tbt"]
        rates[backend] = st.samples / st.wall_s
        e = res.results["phi_t"]
        print(f"| {section} | {backend} | {e.value:.4g} | {e.rse:.2%} | {st.samples} | {st.wall_s:.1f} | "
              f"{rates[backend]:.0f} | {wall:.1f} |")
    print(f"\nthroughput ratio capsule / mesh: {rates['capsule'] / rates['mesh']:.1f} ({_load()})")


def mesh_convergence(n: int = 16384, segments=(16, 32, 64), batches: int = 32) -> None:
    """Round staple: p_v ... p_t on meshes of n sides minus the exact capsules, on common random numbers.

    Same seed, so the same placements, throws and bounces; the standard error of each difference is from
    ``batches`` batch means of the paired runs.
    """
    import numpy as np

    from meshstaple._kernels import tbt as kt
    from meshstaple._kernels.sampling import chunk_key
    from meshstaple.model.montecarlo import Accumulator
    from meshstaple.model.outputs import REGISTRY
    from meshstaple.model.tbt import STREAM, ThrowBounceTangle, ratio_product

    p = staple(**MESH_DESIGN)
    r_ex = 0.45
    names = ("p_v", "p_e", "p_et", "p_t")
    per = n // batches

    def batch_estimates(model):
        args = model.kernel_arguments(p, r_ex)
        out = np.empty((batches, len(names)))
        t0 = time.perf_counter()
        for b in range(batches):
            rows = kt.tbt_samples(*args, chunk_key(7, b, STREAM), per)
            acc = Accumulator(len(kt.COLUMNS))
            acc.add(rows)
            out[b] = [ratio_product(acc, REGISTRY[o].ratios).value for o in names]
        return out, time.perf_counter() - t0

    cap, cap_wall = batch_estimates(ThrowBounceTangle(backend="capsule"))
    print(f"\n## round staple d/l = 0.067: mesh minus capsule, common random numbers, {n} placements "
          f"({_load()})\n")
    print("| segments | " + " | ".join(f"d{o} (z)" for o in names) + " | wall ratio mesh/capsule |")
    print("|---|" + "---|" * (len(names) + 1))
    for seg in segments:
        ThrowBounceTangle(backend="mesh", segments=seg).kernel_arguments(p, r_ex)  # build the mesh off the clock
        mesh, wall = batch_estimates(ThrowBounceTangle(backend="mesh", segments=seg))
        diff = mesh - cap
        mean = np.nanmean(diff, axis=0)
        se = np.nanstd(diff, axis=0, ddof=1) / np.sqrt(batches)
        cells = [f"{m:+.2e} ({m / s:+.1f})" if s > 0 else f"{m:+.2e} (exact)" for m, s in zip(mean, se)]
        print(f"| {seg} | " + " | ".join(cells) + f" | {wall / cap_wall:.0f} |")


if __name__ == "__main__":
    import sys

    if "--mesh" in sys.argv:
        mesh_against_capsule()
        mesh_convergence()
    else:
        main()
