"""Excluded-volume performance: figure of merit of each estimator against a yardstick, same run.

For the standard staple (theta = 90 degrees) and theta = 60 degrees on the
capsule backend, each estimator runs to a target relative standard error and
its figure of merit FoM = 1 / (rse^2 x wall time) is given as a ratio to the
yardstick measured in the same process just before and after it: the plain
estimator of Eq. (1) (uniform points in the ball R1 + R2, Haar rotations,
segment-distance tests per point). Ratios measured this way hold on a shared
machine; absolute times do not. It also reports the cold compile time of the
rqmc estimator (a fresh numba cache, in a subprocess) and, with
``--points``, the figure of merit against the points per rotation P.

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
import time

import numba
import numpy as np

from meshstaple.model.excluded_volume import ExcludedVolume
from meshstaple.model.montecarlo import Budget
from meshstaple.particle import staple

YARDSTICK_SAMPLES = 2_000_000
RUNS = (("rqmc", 2e-4), ("union", 2e-4), ("plain", 2e-3))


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


def measured(p, estimator, budget, seed, **kwargs):
    """(result, FoM ratio to the mean of the yardsticks just before and after)."""
    before = yardstick(p, seed + 1000)
    r = ExcludedVolume(estimator=estimator, **kwargs).run(p, seed=seed, budget=budget)
    after = yardstick(p, seed + 2000)
    return r, fom(r) / (0.5 * (before + after)), 0.5 * (before + after)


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


def cold_compile(estimator: str) -> tuple[float, float]:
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
    for angle in (90.0, 60.0):
        p = staple(angle=angle)
        for est, target in RUNS:
            r, ratio, ref = measured(p, est, Budget(target_rse=target, time_budget=60.0), 1)
            print(f"| {angle:.0f}° | {est} | {target:.2%} | {r.v_ex.rse:.4%} | {r.stats.samples:,} | "
                  f"{r.stats.wall_s:.2f} | {fom(r):.3g} | {ratio:.0f}× |", flush=True)
        print(f"| {angle:.0f}° | yardstick: plain, {YARDSTICK_SAMPLES:,} samples | | | | | {ref:.3g} | 1× |")
    print(f"\nload average at end: {os.getloadavg()[0]:.1f}")
    for est in ("rqmc", "union", "plain"):
        imp, compile_s = cold_compile(est)
        print(f"cold compile, {est} estimator (empty numba cache, everything it calls): {compile_s:.1f} s "
              f"(import {imp:.1f} s)")
    if args.points:
        print("\nrqmc points per rotation P, standard staple, 2^20 points (R = 16), 3 seeds each:\n")
        print("| P | rse | sd per point (rse √n) | wall [s] | FoM / yardstick |")
        print("|---|---|---|---|---|")
        p = staple()
        for points in (1, 2, 4, 8, 16, 32, 64, 128):
            ratios, rses, walls = [], [], []
            for seed in (11, 12, 13):
                r, ratio, _ = measured(p, "rqmc", Budget(samples=2**20), seed, rotation_points=points)
                ratios.append(ratio)
                rses.append(r.v_ex.rse)
                walls.append(r.stats.wall_s)
            rse = math.sqrt(np.mean(np.square(rses)))
            print(f"| {points} | {rse:.2e} | {rse * math.sqrt(2**20):.3f} | {np.mean(walls):.3f} | "
                  f"{np.mean(ratios):.0f}× |", flush=True)


if __name__ == "__main__":
    main()
