"""Excluded-volume performance: time to a target precision, per estimator.

Prints, for the standard staple (capsule backend): the wall time the union
estimator needs for 0.02% relative standard error, the time the plain
estimator (Eq. 1) needs for 0.2%, and each estimator's figure of merit
1 / (RSE^2 x time).

    python benchmarks/vex.py
"""

from __future__ import annotations

import os
import platform

from meshstaple.model.excluded_volume import ExcludedVolume
from meshstaple.model.montecarlo import Budget
from meshstaple.particle import staple


def cpu_model() -> str:
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


def main() -> None:
    p = staple()
    for est in ("union", "plain"):
        ExcludedVolume(estimator=est).run(p, seed=0, budget=Budget(samples=70000))  # compile
    print(f"machine: {os.cpu_count()} cores, {cpu_model()}")
    print("| estimator | target rse | reached rse | samples | wall [s] | samples/s | FOM 1/(rse^2 t) |")
    print("|---|---|---|---|---|---|---|")
    for est, target, cap in (("union", 2e-4, 60.0), ("plain", 2e-3, 60.0)):
        r = ExcludedVolume(estimator=est).run(p, seed=1, budget=Budget(target_rse=target, time_budget=cap))
        fom = 1.0 / (r.v_ex.rse**2 * r.stats.wall_s)
        print(f"| {est} | {target:.2%} | {r.v_ex.rse:.4%} | {r.stats.samples} | {r.stats.wall_s:.2f} | "
              f"{r.stats.rate:.3g} | {fom:.3g} |")
        if est == "plain":
            print(f"\nplain estimator, extrapolated time to 0.02%: {fom ** -1 / 2e-4**2:.0f} s")
        else:
            print(f"\nunion V_ex = {r.v_ex.value:.6f} ± {r.v_ex.stderr:.2g}")


if __name__ == "__main__":
    main()
