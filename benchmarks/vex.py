"""Excluded-volume performance: figure of merit of each estimator against a yardstick, same run.

For the standard staple (theta = 90 degrees) and theta = 60 degrees on the
capsule backend, the rqmc and union estimators run to 0.02% relative standard error and
its figure of merit FoM = 1 / (rse^2 x wall time) is given as a ratio to the
yardstick measured in the same process just before and after it: the plain
estimator of Eq. (1) (uniform points in the ball R1 + R2, Haar rotations,
segment-distance tests per point). Ratios measured this way hold on a shared
machine; absolute times do not. It also reports the cold compile time of the
rqmc estimator (a fresh numba cache, in a subprocess) and, with
``--points``, the figure of merit against the points per rotation P. About
40 s on an idle 2-core machine (--points: 30 s more).

    python benchmarks/vex.py [--points]
"""

from __future__ import annotations

import argparse
import math
import os
import platform
import subprocess
import sys
import tempfile

import numba
import numpy as np

from meshstaple.model.excluded_volume import ExcludedVolume
from meshstaple.model.montecarlo import Budget
from meshstaple.particle import staple

YARDSTICK_SAMPLES = 2_000_000
TARGET = 2e-4
POINTS = (1, 2, 4, 8, 16, 32, 64)


def cpu_model() -> str:
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


def fom(result) -> float:
    return 1.0 / (result.v_ex.rse**2 * result.stats.wall_s)


def yardstick(p, seed) -> float:
    return fom(ExcludedVolume(estimator="plain").run(p, seed=seed, budget=Budget(samples=YARDSTICK_SAMPLES)))


def bracketed(p, runs, seed):
    """Run the callables in ``runs`` between two yardsticks; (results, mean yardstick FoM)."""
    before = yardstick(p, seed + 1000)
    results = [run() for run in runs]
    after = yardstick(p, seed + 2000)
    return results, 0.5 * (before + after)


COLD = """
import time
t0 = time.perf_counter()
from meshstaple.model.excluded_volume import ExcludedVolume
from meshstaple.model.montecarlo import Budget
from meshstaple.particle import staple
t1 = time.perf_counter()
ExcludedVolume(estimator={est!r}).run(staple(), seed=1, budget=Budget(samples=4096))
t2 = time.perf_counter()
ExcludedVolume(estimator={est!r}).run(staple(), seed=1, budget=Budget(samples=4096))
print(t1 - t0, t2 - t1, time.perf_counter() - t2)
"""


def cold_compile(estimator: str = "rqmc") -> tuple[float, float]:
    """(import, first run - second run) seconds in a fresh process with an empty numba cache."""
    with tempfile.TemporaryDirectory() as cache:
        env = dict(os.environ, NUMBA_CACHE_DIR=cache)
        out = subprocess.run([sys.executable, "-c", COLD.format(est=estimator)], env=env, check=True,
                             capture_output=True, text=True).stdout.split()
    imp, first, second = map(float, out)
    return imp, first - second


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--points", action="store_true", help="also sweep the rqmc points per rotation P")
    args = parser.parse_args()
    for est in ("rqmc", "union", "plain"):
        ExcludedVolume(estimator=est).run(staple(), seed=0, budget=Budget(samples=70000))  # compile
    print(f"machine: {os.cpu_count()} cores, {cpu_model()}; numba {numba.__version__} with "
          f"{numba.get_num_threads()} threads, numpy {np.__version__}, Python {platform.python_version()}")
    print(f"load average at start: {os.getloadavg()[0]:.1f}\n")
    print("| θ | estimator | target rse | reached rse | samples | wall [s] | FoM 1/(rse² t) | FoM / yardstick |")
    print("|---|---|---|---|---|---|---|---|")
    budget = Budget(target_rse=TARGET, time_budget=60.0)
    for angle in (90.0, 60.0):
        p = staple(angle=angle)
        for est in ("rqmc", "union"):
            (r,), ref = bracketed(p, [lambda: ExcludedVolume(estimator=est).run(p, seed=1, budget=budget)], 1)
            print(f"| {angle:.0f}° | {est} | {TARGET:.2%} | {r.v_ex.rse:.4%} | {r.stats.samples:,} | "
                  f"{r.stats.wall_s:.2f} | {fom(r):.3g} | {fom(r) / ref:.0f}× |", flush=True)
        print(f"| {angle:.0f}° | plain (yardstick), {YARDSTICK_SAMPLES:,} samples | | | | "
              f"{1 / (ref * TARGET**2):.0f} (extrapolated to {TARGET:.2%}) | {ref:.3g} | 1× |")
    print(f"\nload average at end: {os.getloadavg()[0]:.1f}")
    imp, compile_s = cold_compile()
    print(f"cold compile of the rqmc estimator (empty numba cache, with everything it calls): {compile_s:.1f} s "
          f"(import {imp:.1f} s)")
    if args.points:
        print("\nrqmc points per rotation P, standard staple, 2^20 points (R = 16), 3 seeds:\n")
        print("| P | rse | sd per point (rse √n) | wall [s] | FoM / yardstick |")
        print("|---|---|---|---|---|")
        p = staple()
        for points in POINTS:
            runs = [lambda s=s: ExcludedVolume(rotation_points=points).run(p, seed=s, budget=Budget(samples=2**20))
                    for s in (11, 12, 13)]
            results, ref = bracketed(p, runs, 11)
            rse = math.sqrt(np.mean([r.v_ex.rse**2 for r in results]))
            wall = np.mean([r.stats.wall_s for r in results])
            print(f"| {points} | {rse:.2e} | {rse * math.sqrt(2**20):.3f} | {wall:.3f} | "
                  f"{1 / (rse**2 * wall) / ref:.0f}× |", flush=True)


if __name__ == "__main__":
    main()
