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
* with ``--cold``: compile time of the kernels a run needs, in a fresh
  process with an empty numba cache (V_ex alone, then the full model).

    python benchmarks/tbt.py [--cold]
"""

from __future__ import annotations

import argparse
import os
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


def cold(outputs: str) -> tuple[float, float, bool]:
    """(import s, run s, compile line shown) of a first run with an empty numba cache."""
    with tempfile.TemporaryDirectory() as cache:
        env = dict(os.environ, NUMBA_CACHE_DIR=cache)
        code = COLD.format(config=str(ROOT / "configs/standard_staple.yaml"), outputs=outputs)
        err = subprocess.run([sys.executable, "-c", code], env=env, check=True, capture_output=True,
                             text=True).stderr
    times = [ln for ln in err.splitlines() if ln.startswith("TIMES")][-1].split()
    return float(times[1]), float(times[2]), "compiling kernels, first run only" in err


def cold_table() -> None:
    print(f"\nFirst run with an empty numba cache (a fresh process; load {load()}):\n")
    print("| outputs | import [s] | run incl. compile [s] | compile line | t / t_yard |")
    print("|---|---:|---:|---|---:|")
    for outputs in ("[v_ex,phi]", "[" + ",".join(OUTPUTS) + "]"):
        (imp, run, shown), _, ref = bracketed(lambda o=outputs: cold(o))
        print(f"| {outputs} | {imp:.1f} | {run:.1f} | {'shown' if shown else 'MISSING'} | {run / ref:.1f} |",
              flush=True)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cold", action="store_true", help="also time first runs with an empty numba cache")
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
    print(f"\nload average at end: {load()}")


if __name__ == "__main__":
    main()
