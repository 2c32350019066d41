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
(capsules) to the same target, and their throughput ratio. With
``--convergence``, the round staple on meshes of n = 4 ... 128 sides against
the capsules on common random numbers: first-contact deficit, outcome flip
rates and paired differences of p_v ... p_t, with their log-log slopes (the
1/n^2 tables of docs/performance.md; :func:`convergence`). ``--only`` skips
the capsule stage and full-model tables.

    python benchmarks/tbt.py [--cold] [--mesh] [--convergence] [--only]
"""

from __future__ import annotations

import argparse
import math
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
from meshstaple.model.tbt import MESH_NORMALS, ThrowBounceTangle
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
    parser.add_argument("--convergence", action="store_true",
                        help="also the round staple on meshes of n sides against the capsules (the 1/n^2 law)")
    parser.add_argument("--mesh-normals", choices=MESH_NORMALS, default="wire",
                        help="sampling.mesh_normals of the convergence run (default: wire)")
    parser.add_argument("--only", action="store_true", help="skip the capsule stage and full-model tables")
    args = parser.parse_args()
    yardstick_time()  # compile
    print(f"machine: {os.cpu_count()} cores, numba {numba.__version__} with {numba.get_num_threads()} threads, "
          f"numpy {np.__version__}; load average (1/5/15 min) at start {load()}")
    t_yard = yardstick_time()
    print(f"yardstick: plain V_ex, {YARDSTICK_SAMPLES:,} samples, {t_yard:.3f} s "
          f"({YARDSTICK_SAMPLES / t_yard:,.0f} samples/s)")
    if not args.only:
        stage_table()
        full_model()
    if args.cold:
        cold_table()
    if args.mesh:
        mesh_against_capsule()
    if args.convergence:
        convergence(normals=args.mesh_normals)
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


# -- the round staple on meshes of n sides against the exact capsules: the 1/n^2 law ---------------

# placements per number of sides n, in CONVERGENCE_BATCHES chunks of the same keys on both engines
CONVERGENCE_PLACEMENTS = {4: 65536, 8: 65536, 16: 32768, 32: 8192, 64: 4096}
CONVERGENCE_BATCHES = 32
CONVERGENCE_SEED = 7
DEFICIT_ONLY = {128: 1024}  # too few placements for flips: the first-contact deficit only


def convergence(placements=None, deficit_only=None, batches: int = CONVERGENCE_BATCHES, normals: str = "wire") -> None:
    """Round staple, d/l = 0.067: meshes of n sides against the exact capsules, on common random numbers.

    The same seed gives both engines the same placements, throws and bounce draws (counter-based streams),
    so every difference is the mesh's. Three measures, each per placement or per throw of the model itself
    (``kt.tbt_detail``: its rows are ``kt.COLUMNS``, 0/1 with one throw per placement; its detail rows
    carry each throw's first-contact distance):

    * the first-contact deficit s_mesh - s_capsule along the throws that hit on both (the inscribed
      meshes meet later), mean with its standard error, and max, beside r (1 - cos(pi/n));
    * the flip rate: the fraction of placements whose outcome differs (hit: p_v; engaged: p_e; trapped:
      p_t; trapped among placements engaged on both: p_et), binomial errors;
    * the differences of the estimates p_v ... p_t with paired standard errors from ``batches`` batch
      means, and their z-scores.

    ``normals``: the meshes' contact normals (``sampling.mesh_normals``: the round wire's, or the facets').

    Slopes are weighted least-squares fits of log(measure) on log(n) (weights from the errors), with their
    standard errors, over all n and between neighbouring n.
    """
    from meshstaple._kernels import tbt as kt
    from meshstaple._kernels.sampling import chunk_key
    from meshstaple.model.montecarlo import Accumulator
    from meshstaple.model.outputs import REGISTRY
    from meshstaple.model.tbt import STREAM, ratio_product

    placements = dict(CONVERGENCE_PLACEMENTS if placements is None else placements)
    deficit_only = dict(DEFICIT_ONLY if deficit_only is None else deficit_only)
    p = staple(**MESH_DESIGN)
    r = 0.5 * MESH_DESIGN["diameter"]
    r_ex = 0.45
    names = ("p_v", "p_e", "p_et", "p_t")
    col = {c: k for k, c in enumerate(kt.COLUMNS)}
    dist = kt.DETAIL.index("distance")

    def detail(model, count):
        """(rows, distances, wall s) of the first count / batches placements of chunks 0 .. batches - 1."""
        args = model.kernel_arguments(p, r_ex, names)  # the detail rows hold distances when engagement runs
        rows, dists = [], []
        t0 = time.perf_counter()
        for b in range(batches):
            got, det = kt.tbt_detail(*args, chunk_key(CONVERGENCE_SEED, b, STREAM), 0, count // batches)
            rows.append(got)
            dists.append(det[:, dist])
        return np.concatenate(rows), np.concatenate(dists), time.perf_counter() - t0

    def estimates(rows):
        acc = Accumulator(len(kt.COLUMNS))
        acc.add(rows)
        return [ratio_product(acc, REGISTRY[o].ratios).value for o in names]

    print(f"\n## round staple d/l = 0.067 on meshes of n sides against the capsules, common random numbers "
          f"(seed {CONVERGENCE_SEED}, mesh_normals {normals}, {numba.get_num_threads()} numba thread(s), "
          f"load average {load()})")
    deficit, flips, diffs, walls = {}, {}, {}, {}
    for n in sorted(set(placements) | set(deficit_only)):
        count = placements.get(n, deficit_only.get(n))
        model = ThrowBounceTangle(backend="mesh", segments=n, mesh_normals=normals)
        t0 = time.perf_counter()
        model.pair(p)
        build = time.perf_counter() - t0
        rows, s, wall = detail(model, count)
        cap, cap_s, cap_wall = detail(ThrowBounceTangle(backend="capsule"), count)
        walls[n] = (count, build, wall, wall / cap_wall)
        both = np.isfinite(s) & np.isfinite(cap_s)
        gap = np.sort(s[both] - cap_s[both])
        k = len(gap)
        # the median's 68 % interval from the order statistics: ranks k/2 -+ sqrt(k)/2
        lo, hi = gap[max(int(k / 2 - math.sqrt(k) / 2), 0)], gap[min(int(k / 2 + math.sqrt(k) / 2), k - 1)]
        deficit[n] = dict(throws=k, mean=gap.mean(), se=gap.std(ddof=1) / math.sqrt(k), median=np.median(gap),
                          median_se=0.5 * (hi - lo), max=gap[-1], min=gap[0], jumps=int((gap > r).sum()))
        if n not in placements:
            continue
        hit, eng, trap = (col["hit"], col["engaged"], col["trapped"])
        engaged_both = (rows[:, eng] > 0) & (cap[:, eng] > 0)
        flips[n] = {
            "p_v": ((rows[:, hit] != cap[:, hit]).sum(), count),
            "p_e": ((rows[:, eng] != cap[:, eng]).sum(), count),
            "p_et": ((rows[engaged_both, trap] != cap[engaged_both, trap]).sum(), int(engaged_both.sum())),
            "p_t": ((rows[:, trap] != cap[:, trap]).sum(), count),
            "accepted": ((rows[:, col["accepted"]] != cap[:, col["accepted"]]).sum(), count),
        }
        per = count // batches
        d = np.array([np.subtract(estimates(rows[b * per:(b + 1) * per]), estimates(cap[b * per:(b + 1) * per]))
                      for b in range(batches)])
        diffs[n] = (np.nanmean(d, axis=0), np.nanstd(d, axis=0, ddof=1) / np.sqrt(batches), per,
                    np.array(estimates(cap)))
        print(f"  n = {n}: {count} placements, pair built in {build:.1f} s, run {wall:.0f} s", flush=True)

    print(f"\nFirst-contact deficit Δs = s_mesh - s_capsule along the model's throws that hit on both "
          f"(r = d/2 = {r}; median stderr: half its 68 % order-statistics interval; 'beyond r': throws whose "
          f"contact moved by more than r, to another part of the particle):\n")
    print("| n | throws | mean Δs / r | median Δs / r | max Δs / r | min Δs / r | beyond r | 1 - cos(π/n) | "
          "median / (r(1 - cos(π/n))) |")
    print("|---|---:|---:|---:|---:|---:|---:|---:|---:|")
    for n, g in deficit.items():
        ref = 1.0 - math.cos(math.pi / n)
        print(f"| {n} | {g['throws']} | {g['mean'] / r:.3e} ± {g['se'] / r:.1e} | {g['median'] / r:.3e} ± "
              f"{g['median_se'] / r:.1e} | {g['max'] / r:.3e} | {g['min'] / r:.1e} | {g['jumps']} | {ref:.3e} | "
              f"{g['median'] / r / ref:.3f} |")
    ns = list(deficit)
    for what in ("mean", "median"):
        err = "se" if what == "mean" else "median_se"
        print(("\n" if what == "mean" else "") + slope_line(f"{what} deficit", ns, [deficit[n][what] for n in ns],
                                                           [deficit[n][err] for n in ns]))
    print(slope_line("max deficit", ns, [deficit[n]["max"] for n in ns], None))
    print(slope_line("yardstick 1 - cos(pi/n)", ns, [1.0 - math.cos(math.pi / n) for n in ns], None))

    print("\nFlip rate: fraction of the same placements whose outcome differs (binomial stderr):\n")
    keys = ("accepted", "p_v", "p_e", "p_et", "p_t")
    print("| n | placements | " + " | ".join(f"{o} flips" for o in keys) + " |")
    print("|---|---:|" + "---:|" * len(keys))
    for n, f in flips.items():
        cells = [f"{c}/{m} = {c / m:.2e} ± {math.sqrt(max(c, 1) * (1 - c / m)) / m:.1e}" for c, m in
                 (f[o] for o in keys)]
        print(f"| {n} | {f['p_v'][1]} | " + " | ".join(cells) + " |")
    ns = list(flips)
    for o in keys[1:]:
        rate = [flips[n][o][0] / flips[n][o][1] for n in ns]
        err = [math.sqrt(max(flips[n][o][0], 1) * (1 - rate[i])) / flips[n][o][1] for i, n in enumerate(ns)]
        print(slope_line(f"{o} flip rate", ns, rate, err))

    print(f"\nEstimates on meshes minus capsules, paired stderr from {batches} batch means (z):\n")
    print("| n | placements per batch | " + " | ".join(f"Δ{o} (z)" for o in names) + " | capsule " + ", ".join(names) + " |")
    print("|---|---:|" + "---|" * (len(names) + 1))
    for n, (mean, se, k, cap) in diffs.items():
        cells = [f"{m:+.2e} ({m / s:+.1f})" if s > 0 else f"{m:+.2e} (all batches equal)" for m, s in zip(mean, se)]
        print(f"| {n} | {k} | " + " | ".join(cells) + " | " + ", ".join(f"{c:.4f}" for c in cap) + " |")
    ns = list(diffs)
    for i, o in enumerate(names):
        print(slope_line(f"|Δ{o}|", ns, [abs(diffs[n][0][i]) for n in ns], [diffs[n][1][i] for n in ns]))
    print("\nwall:")
    for n, (count, build, wall, ratio) in walls.items():
        print(f"  n = {n}: pair built in {build:.1f} s, {count} placements in {wall:.0f} s "
              f"({ratio:.0f}x the capsules per placement)")


def slope_line(what: str, ns, values, errors) -> str:
    """The log-log slope of ``values`` against n, over all n and between neighbours, with standard errors.

    Weighted least squares on log(value) with sigma = error / value; with ``errors`` None, unweighted
    and without errors. Zero values (no flip seen) are left out of the fit.
    """
    ns = np.asarray(ns, dtype=float)
    v = np.asarray(values, dtype=float)
    sig = None if errors is None else np.asarray(errors, dtype=float) / np.where(v > 0, v, 1.0)
    keep = v > 0
    x, y = np.log(ns[keep]), np.log(v[keep])
    w = np.ones(keep.sum()) if sig is None else 1.0 / sig[keep] ** 2

    def fit(x, y, w):
        a = np.column_stack([np.ones_like(x), x])
        cov = np.linalg.inv(a.T @ (w[:, None] * a))
        beta = cov @ a.T @ (w * y)
        chi2 = float(w @ (y - a @ beta) ** 2)
        return beta[1], math.sqrt(cov[1, 1]), chi2

    if len(x) < 2:
        return f"{what}: too few nonzero points for a slope"
    b, e, chi2 = fit(x, y, w)
    overall = (f"{what}: slope {b:+.2f}" if sig is None else
               f"{what}: slope {b:+.2f} ± {e:.2f} (chi2 {chi2:.1f} on {len(x) - 2} dof)")
    local = []
    for i in range(len(x) - 1):
        bi, ei, _ = fit(x[i:i + 2], y[i:i + 2], w[i:i + 2])
        local.append(f"{int(ns[keep][i])}-{int(ns[keep][i + 1])}: {bi:+.2f}" + ("" if sig is None else f" ± {ei:.2f}"))
    return overall + "; between neighbours " + ", ".join(local)


if __name__ == "__main__":
    main()
