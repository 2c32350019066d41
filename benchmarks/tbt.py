"""Throw-bounce-tangle performance, each figure beside a yardstick measured in the same run.

The yardstick is the plain numba Monte Carlo of V_ex (Eq. 1; uniform points
in the ball R1 + R2, Haar rotations, segment-distance tests per point;
``benchmarks/vex.py``), a fixed workload of 1,000,000 samples timed just
before and just after the figures it brackets. Its speed tracks the
machine's, so a time divided by the yardstick's (``t / t_yard``) can be
compared between runs on a shared machine, and between kernel versions
measured in different runs. The figures, standard staple, capsule engine,
warm caches:

* stage cost: placements per second at a fixed 60,000 placements with the
  outputs p_v (placement, overlap, first contact), p_e (+ engagement) and
  p_t (+ bounce and trap), best of 3, on numba's thread count;
* the full model (V_ex, then Eqs. 4-9) to phi_t rse <= 5 % (target 0.5 s);
* with ``--cold``: the first run with an empty numba cache in a fresh
  process, wall and CPU time, for V_ex alone, up to p_v (no trap stage)
  and the full model, and whether it printed the compile line.

With ``--mesh``, also the mesh engine against the capsules in the same run:
phi_t of the square thick staple (meshes, segments 32) beside the round one
(capsules) to the same target, their throughput ratio, and the round
staple on meshes of 16, 32 and 64 sides minus the capsules on common random
numbers (the 1/n^2 table of docs/performance.md).

    python benchmarks/tbt.py [--cold] [--mesh]
"""

from __future__ import annotations

import argparse
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numba
import numpy as np

from meshstaple.config import Config, ModelSpec, SamplingSpec
from meshstaple.model.excluded_volume import ExcludedVolume
from meshstaple.model.montecarlo import Budget
from meshstaple.model.pipeline import run_particle
from meshstaple.model.tbt import ThrowBounceTangle
from meshstaple.particle import staple

ROOT = Path(__file__).resolve().parents[1]
OUTPUTS = ("v_ex", "phi", "r_ex", "p_v", "p_e", "p_et", "p_t", "phi_t")
YARDSTICK_SAMPLES = 1_000_000
PLACEMENTS = 60_000
STAGES = (("p_v", "placement, overlap, first contact"), ("p_e", "+ engagement"), ("p_t", "+ bounce and trap"))


def load() -> str:
    return "/".join(f"{x:.1f}" for x in os.getloadavg())


def yardstick_time() -> float:
    """Wall time of the plain V_ex estimator at a fixed 1,000,000 samples (standard staple)."""
    t0 = time.perf_counter()
    ExcludedVolume(estimator="plain").run(staple(), seed=5, budget=Budget(samples=YARDSTICK_SAMPLES))
    return time.perf_counter() - t0


def bracketed(run):
    """(result of run(), its wall time, mean yardstick time around it)."""
    before = yardstick_time()
    t0 = time.perf_counter()
    out = run()
    wall = time.perf_counter() - t0
    return out, wall, 0.5 * (before + yardstick_time())


def stage_table() -> None:
    p = staple()
    r_ex = 0.378
    print(f"\nStage cost, {PLACEMENTS:,} placements, best of 3, "
          f"{numba.get_num_threads()} numba threads (load {load()}):\n")
    print("| outputs | stages | wall [s] | placements/s | µs per placement | t / t_yard |")
    print("|---|---|---:|---:|---:|---:|")
    for out, what in STAGES:
        model = ThrowBounceTangle()
        model.run(p, r_ex, budget=Budget(samples=4096, chunk=4096), outputs=(out,))  # compile / load

        def best():
            return min(_timed(lambda: model.run(p, r_ex, seed=3, budget=Budget(samples=PLACEMENTS, chunk=4096),
                                                outputs=(out,))) for _ in range(3))

        wall, _, ref = bracketed(best)
        print(f"| {out} | {what} | {wall:.3f} | {PLACEMENTS / wall:,.0f} | {wall / PLACEMENTS * 1e6:.1f} | "
              f"{wall / ref:.3f} |", flush=True)


def _timed(f) -> float:
    t0 = time.perf_counter()
    f()
    return time.perf_counter() - t0


def full_model() -> None:
    p = staple()
    run_particle(p, Config(model=ModelSpec(outputs=OUTPUTS), sampling=SamplingSpec(samples=5000, seed=0)))
    cfg = Config(model=ModelSpec(outputs=OUTPUTS), sampling=SamplingSpec(target_rse=0.05, seed=1, tbt_chunk=1024))
    res, wall, ref = bracketed(lambda: run_particle(p, cfg))
    print(f"\nFull model of the standard staple to phi_t rse <= 5 % (sampling.target_rse 0.05, tbt_chunk 1024), "
          f"warm (load {load()}):\n")
    print("| output | value | stderr | rse |")
    print("|---|---|---|---|")
    for k, e in res.results.items():
        print(f"| {k} | {e.value:.5g} | {e.stderr:.2g} | {e.rse:.2%} |")
    for stage, st in res.stages.items():
        print(f"\n{stage}: {st.samples:,} samples, {st.wall_s:.3f} s, stopped on {st.stop}")
    verdict = "met" if wall <= 0.5 else "NOT met"
    print(f"\nfull model: {wall:.3f} s warm wall time (target <= 0.5 s: {verdict}); yardstick "
          f"{ref:.3f} s in the same run, t / t_yard = {wall / ref:.3f}")


COLD = """
import sys, time
t0 = time.perf_counter()
from meshstaple.cli import main
t1 = time.perf_counter()
main(["run", {config!r}, "--set", "model.outputs={outputs}", "--set", "sampling.samples=4096"])
print("TIMES", t1 - t0, time.perf_counter() - t1, file=sys.stderr)
"""


def cold(outputs: str) -> tuple[float, float, float, bool]:
    """(import s, run s, CPU s of the whole process, compile line shown) of a first run with an empty numba cache."""
    with tempfile.TemporaryDirectory() as cache:
        env = dict(os.environ, NUMBA_CACHE_DIR=cache)
        code = COLD.format(config=str(ROOT / "configs/standard_staple.yaml"), outputs=outputs)
        before = resource.getrusage(resource.RUSAGE_CHILDREN)
        err = subprocess.run([sys.executable, "-c", code], env=env, check=True, capture_output=True,
                             text=True).stderr
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = after.ru_utime + after.ru_stime - before.ru_utime - before.ru_stime
    times = [ln for ln in err.splitlines() if ln.startswith("TIMES")][-1].split()
    return float(times[1]), float(times[2]), cpu, "compiling kernels, first run only" in err


def cold_table() -> None:
    print(f"\nFirst run of configs/standard_staple.yaml (4096 samples) with an empty numba cache, in a fresh "
          f"process (load {load()}). CPU is the process's user + system time, what the wall time is on an idle "
          f"core (compilation is serial):\n")
    print("| outputs | import [s] | run incl. compile, wall [s] | process CPU [s] | compile line | wall / t_yard |")
    print("|---|---:|---:|---:|---|---:|")
    for outputs in ("[v_ex,phi]", "[v_ex,phi,r_ex,p_v]", "[" + ",".join(OUTPUTS) + "]"):
        (imp, run, cpu, shown), _, ref = bracketed(lambda o=outputs: cold(o))
        print(f"| {outputs} | {imp:.1f} | {run:.1f} | {cpu:.1f} | {'shown' if shown else 'MISSING'} | "
              f"{run / ref:.1f} |", flush=True)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cold", action="store_true", help="also time first runs with an empty numba cache")
    parser.add_argument("--mesh", action="store_true", help="also the mesh engine against the capsule engine")
    args = parser.parse_args()
    yardstick_time()  # compile
    print(f"machine: {os.cpu_count()} cores, numba {numba.__version__} with {numba.get_num_threads()} threads, "
          f"numpy {np.__version__}; load average (1/5/15 min) at start {load()}")
    t_yard = yardstick_time()
    print(f"yardstick: plain V_ex, {YARDSTICK_SAMPLES:,} samples, {t_yard:.3f} s "
          f"({YARDSTICK_SAMPLES / t_yard:,.0f} samples/s)")
    stage_table()
    full_model()
    if args.cold:
        cold_table()
    if args.mesh:
        mesh_against_capsule()
        mesh_convergence()
    print(f"\nload average at end: {load()}")



# -- the mesh engine against the capsule engine, in the same run ------------------------------

MESH_DESIGN = dict(crown=1.0, leg=0.5, angle=60, diameter=0.067)  # configs/square_thick_staple.yaml


def mesh_against_capsule(target_rse: float = 0.05) -> None:
    """phi_t of the square thick staple on meshes (segments 32) and of the round one on capsules, same target."""
    print(f"\n## mesh TBT against capsule TBT (load average {load()})\n")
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
    print(f"\nthroughput ratio capsule / mesh: {rates['capsule'] / rates['mesh']:.1f} (load average {load()})")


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
          f"(load average {load()})\n")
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
    main()
