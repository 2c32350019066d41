"""meshstaple optimize against the brute-force design map, and beyond it (issue 13).

Run from the repository root, on an idle machine::

    python benchmarks/optimize.py map --run-map   # 2-D theta - w/l against the Fig. 13 map
    python benchmarks/optimize.py 4d              # theta, w/l, d/l, beta
    python benchmarks/optimize.py barbed          # six parameters of a barbed staple
    python benchmarks/optimize.py all --run-map

Each case runs a fresh optimization (``--resume`` keeps its store) on all
cores and prints a markdown table, the one docs/optimize.md quotes.

``map``
    Reads the design map of the *same model* from ``--map`` (default
    ``results/fig13_design_map.sqlite``, written by
    ``benchmarks/design_map.py``): the rows whose particle, model and
    sampling settings are those of ``--map-config`` today. ``--run-map``
    runs the missing designs first (resumable, about 14 min on 2 cores). Three
    cells near the map's optimum are run again with today's code and must
    give the stored numbers exactly, so a map made by other code is refused.
    The optimizer searches the map's own extent with the map's particle and
    model sections. It reports the optimum's value and location against the
    map's, and the CPU time against the target (<= 10 % of the map's CPU
    time; the wall time is printed with the load). The map's CPU time is
    ``--map-cpu``, the workers' CPU seconds that ``benchmarks/design_map.py``
    prints; without it the sum of the designs' wall times stands in, which
    on a loaded machine overstates the CPU (and is labelled so).

    Two references for "within 1 % of the map's optimum" are printed and
    judged apart: the map's fitted optimum (value ± its error, what the map
    reports), and the best designs of the map (``--top`` raw cells and the
    fitted optimum's design) run again at the winner's sample count with the
    same seed policy, which removes most of the raw cells' selection bias.
``4d``, ``barbed``
    The optimum with its uncertainty, and the standard staple and the
    paper's (43 deg, w/l 0.43) staple run at the winner's sample count with
    the same seed policy, so the gain is measured at the same precision.

``--trials``, ``--time-budget`` and ``--samples`` override the configs, for a
quick check of the plumbing while the machine is busy (the targets are then
not judged).
"""

from __future__ import annotations

import argparse
import math
import os
import platform
import sys
import time
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from meshstaple.config import load_config, parse_config  # noqa: E402
from meshstaple.model.pipeline import run_config  # noqa: E402
from meshstaple.optimize.run import run_optimize  # noqa: E402
from meshstaple.sweep.grid import design_seed, expand  # noqa: E402

sys.path.insert(0, str(ROOT / "benchmarks"))
from tbt import load  # noqa: E402  (the load average, as benchmarks/design_map.py prints it)

CASES = {"4d": ROOT / "configs/optimize/staple_4d.yaml", "barbed": ROOT / "configs/optimize/barbed_staple.yaml"}
MAP_OPTIMIZER = ROOT / "configs/optimize/theta_leg.yaml"
MAP_CONFIG = ROOT / "configs/paper/fig13_design_map.yaml"
TARGET_CPU_SHARE = 0.10
REFERENCES = {"standard staple (90°, w/l 0.5)": {"kind": "staple", "crown": 1.0, "leg": 0.5, "angle": 90.0,
                                                  "twist": 0.0, "diameter": 0.035},
              "paper's design (43°, w/l 0.43)": {"kind": "staple", "crown": 1.0, "leg": 0.43, "angle": 43.0,
                                                 "twist": 0.0, "diameter": 0.035}}
SYMBOL = {"particle.angle": "θ [°]", "particle.leg": "w/l", "particle.diameter": "d/l", "particle.twist": "β [°]",
          "particle.barb_length": "barb/l", "particle.barb_angle": "barb angle [°]",
          "particle.barb_position": "barb position"}


def overrides(args) -> list[str]:
    out = []
    if args.trials is not None:
        out.append(f"optimize.trials={args.trials}")
    if args.time_budget is not None:
        out.append(f"optimize.time_budget={args.time_budget}")
    if args.samples is not None:
        out.append(f"sampling.samples={args.samples}")
    return out


def fresh_store(path: Path, resume: bool) -> Path:
    if not resume:
        for suffix in ("", "-wal", "-shm"):
            Path(f"{path}{suffix}").unlink(missing_ok=True)
    return path


def at_same_precision(base_raw: dict, particles: list[dict], samples: int, seed: int, objective: str,
                      workers=None) -> list:
    """Objective estimates of designs at ``samples`` per stage, each seed from its design (sweep policy).

    The designs run on the sweep's executor (``workers`` local processes, default all cores).
    """
    from types import SimpleNamespace

    from meshstaple.sweep.grid import Design
    from meshstaple.sweep.run import make_executor, results

    designs = []
    for i, particle in enumerate(particles):
        raw = {"particle": particle, "model": base_raw["model"],
               "sampling": {**base_raw.get("sampling", {}), "samples": samples, "seed": seed}}
        raw["sampling"].pop("target_rse", None)
        raw["sampling"].pop("time_budget", None)
        plain = parse_config(raw)
        final = parse_config({**raw, "sampling": {**raw["sampling"], "seed": design_seed(seed, plain)}})
        designs.append(Design(i, (), final, final.sampling.seed, f"{i}-{final.hash()}"))
    pool = make_executor(workers, todo=len(designs))
    out = {}
    try:
        for design, outcome in results(pool, designs):
            if "results" not in outcome or objective not in outcome["results"]:
                sys.exit(f"design {design.config.particle} failed: {outcome.get('error') or outcome.get('rejected')}")
            value, stderr, n = outcome["results"][objective]
            out[design.index] = SimpleNamespace(value=value, stderr=stderr, n_samples=n)
    finally:
        pool.close(False)
    return [out[i] for i in range(len(designs))]


def pm(value, err, digits=4) -> str:
    if err is None or not math.isfinite(err):
        return f"{value:.{digits}g}"
    return f"{value:.{digits}g} ± {err:.2g}"


def describe_run(report) -> list[str]:
    race, fit = report.race, report.fit
    lines = [f"- {report.explored} exploration trials ({sum(report.infeasible.values())} infeasible draws not "
             f"evaluated), {len(race.rounds)} refinement rounds: {race.stop}; "
             f"{report.wall_s:.1f} s wall, {report.cpu_s:.1f} s CPU on {report.executor}"]
    if fit is not None:
        lines.append(f"- {fit.describe(report.config.optimize.objective)}")
    return lines


# -- map ------------------------------------------------------------------------------------

def _map_rows(map_cfg, store: Path, run_map: bool, workers):
    from meshstaple.sweep.run import run_sweep
    from meshstaple.sweep.store import Store, parameter_columns, unique_designs

    grid = expand(map_cfg)
    axes = {k for k, _ in grid.axes}
    want = {k: v for k, v in parameter_columns(map_cfg).items() if k not in axes}

    def rows():
        if not store.exists():
            return []
        with Store(store, create=False) as st:
            return [r for r in unique_designs(st.rows()) if all(r.get(k) == v for k, v in want.items())]

    found = rows()
    if len(found) < len(grid.designs):
        if not run_map:
            sys.exit(f"{store} holds {len(found)} of the {len(grid.designs)} designs of today's map "
                     f"({MAP_CONFIG.relative_to(ROOT)} with today's model); run it with --run-map "
                     f"or python benchmarks/design_map.py")
        report = run_sweep(map_cfg, store, workers=workers, log=print)
        print(report.summary())
        found = rows()
    return found


def _check_map_code(map_cfg, rows, opt) -> None:
    """Run the three cells nearest the optimum again: today's code must give the stored numbers."""
    from dataclasses import replace

    from meshstaple.sweep.grid import design_config

    near = sorted(rows, key=lambda r: ((r["particle.angle"] - opt.x) / 100) ** 2
                  + ((r["particle.leg"] / r["particle.crown"] - opt.y) / 1.5) ** 2)[:3]
    for r in near:
        cell = design_config(map_cfg, {"particle.angle": r["particle.angle"], "particle.leg": r["particle.leg"]})
        cell = replace(cell, sampling=replace(cell.sampling, seed=r["seed"]))
        again = run_config(cell).results["phi_t"]
        if cell.hash() != r["config_hash"] or (again.value, again.stderr) != (r["phi_t"], r["phi_t_stderr"]):
            sys.exit(f"the map cell theta = {r['particle.angle']}, w/l = {r['particle.leg']} gives "
                     f"{again.value} ± {again.stderr} today (config hash {cell.hash()}), {r['phi_t']} ± "
                     f"{r['phi_t_stderr']} in the store ({r['config_hash']}): the map was made by other code; "
                     "run it again (python benchmarks/design_map.py --fresh)")
    print(f"map check: {len(near)} cells near the optimum run again give the stored numbers exactly")


def _check_same_model(cfg, rows, samples: int) -> None:
    """The optimizer's design of the map's best cell, at the map's samples, must be that cell's design (same hash)."""
    from meshstaple.optimize.space import Space

    r = max((r for r in rows if r["phi_t"] is not None), key=lambda r: r["phi_t"])
    design = Space(cfg).design({"particle.angle": r["particle.angle"], "particle.leg": r["particle.leg"]}, samples)
    if design.key != r["config_hash"] or design.seed != r["seed"]:
        sys.exit(f"the optimizer's design of the map cell theta = {r['particle.angle']}, w/l = {r['particle.leg']} "
                 f"is {design.key} (seed {design.seed}), the map's {r['config_hash']} (seed {r['seed']}): "
                 "the optimizer would not run the map's model")
    print("model check: the optimizer's design of the map's best cell at the map's samples is the map's design "
          "(same config hash and seed)")


def case_map(args) -> None:
    from meshstaple.analysis.optimum import map_optimum

    map_cfg = load_config(args.map_config)
    map_raw = yaml.safe_load(Path(args.map_config).read_text())
    rows = _map_rows(map_cfg, Path(args.map), args.run_map, args.workers)
    opt_map = map_optimum(rows, "phi_t", bootstrap=args.bootstrap)
    _check_map_code(map_cfg, rows, opt_map)
    if args.map_cpu:
        map_cpu, map_cpu_what = args.map_cpu, "the map's measured CPU time, --map-cpu"
    else:
        map_cpu = sum(r["wall_s"] for r in rows)
        map_cpu_what = "sum of the designs' wall times: no --map-cpu given; above the CPU time on a loaded machine"
    print(opt_map.describe())
    load_start = load()

    raw = yaml.safe_load(MAP_OPTIMIZER.read_text())
    raw["particle"], raw["model"] = map_raw["particle"], map_raw["model"]
    raw["optimize"]["space"] = {k: [min(v), max(v)] for k, v in expand(map_cfg).axes}
    raw["optimize"]["constraints"] = list(map_cfg.sweep.skip)
    cfg_path = Path(args.out) / "theta_leg.yaml"
    cfg_path.parent.mkdir(parents=True, exist_ok=True)
    cfg_path.write_text(yaml.safe_dump(raw, sort_keys=False))
    cfg = load_config(cfg_path, overrides(args))
    _check_same_model(cfg, rows, map_cfg.sampling.samples)
    store = fresh_store(Path(args.out) / "theta_leg.optuna.sqlite", args.resume)
    report = run_optimize(cfg, store, Path(args.out) / "theta_leg", workers=args.workers, log=print)
    print(report.describe())

    w, fit = report.race.winner, report.fit
    crown = map_raw["particle"].get("crown", 1.0)
    best = sorted((r for r in rows if r["phi_t"] is not None), key=lambda r: -r["phi_t"])[:args.top]
    same, *again = at_same_precision(
        raw, [{**map_raw["particle"], "angle": opt_map.x, "leg": opt_map.y * crown}]
        + [{**map_raw["particle"], "angle": r["particle.angle"], "leg": r["particle.leg"]} for r in best],
        w.samples, cfg.sampling.seed, "phi_t", args.workers)
    rel = (w.value - opt_map.value) / opt_map.value
    z_map = (w.value - opt_map.value) / math.hypot(w.stderr, opt_map.value_err)
    z_tot = (w.value - opt_map.value) / math.sqrt(w.stderr**2 + opt_map.value_err**2 + opt_map.value_sys**2)
    z_same = (w.value - same.value) / math.hypot(w.stderr, same.stderr)
    print("\n| quantity | design map | optimize | difference |\n|---|---|---|---|")
    print(f"| φ_t at the optimum | {pm(opt_map.value, opt_map.value_err)} (fit sys {opt_map.value_sys:.2g}; "
          f"{len(rows)} designs) | {pm(w.value, w.stderr)} (winner, {w.samples} samples) | {100 * rel:+.2f} % "
          f"({z_map:+.1f} s.e.; {z_tot:+.1f} with the map's fit systematics) |")
    print(f"| φ_t of the map's optimum design at the winner's precision | {pm(same.value, same.stderr)} | "
          f"{pm(w.value, w.stderr)} | {100 * (w.value - same.value) / same.value:+.2f} % ({z_same:+.1f} s.e.) |")
    located = {}
    for key, (x, xe, xs) in (("particle.angle", (opt_map.x, opt_map.x_err, opt_map.x_sys)),
                             ("particle.leg", (opt_map.y, opt_map.y_err, opt_map.y_sys))):
        scale = crown if key == "particle.leg" else 1.0
        ours = w.values[key] / scale
        tot = math.hypot(xe, xs)
        fitted, both = "", tot
        if fit is not None:
            fe, fs = fit.location_err[key] / scale, fit.location_sys[key] / scale
            fitted = f"; fit {pm(fit.location[key] / scale, fe)} (sys {fs:.2g})"
            both = math.sqrt(tot**2 + fe**2 + fs**2)
        located[key] = (abs(ours - x) <= 2 * tot, abs(ours - x) <= 2 * both)
        print(f"| {SYMBOL[key]} | {pm(x, xe)} (sys {xs:.2g}) | {ours:.4g} (winner{fitted}) | {ours - x:+.3g} = "
              f"{(ours - x) / xe:+.1f} map stat s.e., {(ours - x) / tot:+.1f} with the map's fit systematics, "
              f"{(ours - x) / both:+.1f} with the optimizer's fit errors too |")
    share = report.cpu_s / map_cpu if map_cpu else math.nan
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    print(f"| CPU time | {map_cpu:.0f} s ({map_cpu_what}) | {report.cpu_s:.1f} s (driver and workers, "
          f"{report.driver_cpu_s:.1f} s in the driver) | {100 * share:.1f} % of the map (target ≤ "
          f"{100 * TARGET_CPU_SHARE:.0f} %) |")
    print(f"| wall time on {report.executor} | | {report.wall_s:.1f} s at load {load_start} → {load()} | "
          f"the CPU target on {cores} idle cores: ≤ {TARGET_CPU_SHARE * map_cpu / cores:.0f} s |")

    # the map's best designs against the winner, at the winner's precision (the raw cells are biased by selection)
    print(f"\nthe map's {len(best)} best cells (their {map_cfg.sampling.samples}-sample values are biased upward by the "
          f"selection) and the fitted optimum's design, run again at the winner's {w.samples} samples:\n\n| design | θ [°] | w/l | φ_t map cell "
          "| φ_t at the winner's precision | fitted map optimum / design |\n|---|---|---|---|---|---|")
    for i, (r, e) in enumerate(zip(best, again), 1):
        wl = r["particle.leg"] / r["particle.crown"]
        ratio = opt_map.value / e.value
        print(f"| map cell {i} | {r['particle.angle']:.4g} | {wl:.4g} | {pm(r['phi_t'], r['phi_t_stderr'])} | "
              f"{pm(e.value, e.stderr)} | {pm(ratio, ratio * math.hypot(opt_map.value_err / opt_map.value, e.stderr / e.value), 4)} |")
    ratio = opt_map.value / same.value
    print(f"| fitted map optimum | {opt_map.x:.4g} | {opt_map.y:.4g} | | {pm(same.value, same.stderr)} | "
          f"{pm(ratio, ratio * math.hypot(opt_map.value_err / opt_map.value, same.stderr / same.value), 4)} |")
    top = max(again + [same], key=lambda e: e.value)
    gap = (top.value - opt_map.value) / top.value
    rel_top = (w.value - top.value) / top.value
    z_top = (w.value - top.value) / math.hypot(w.stderr, top.stderr)
    print(f"\nthe fitted map optimum is {100 * gap:+.2f} % below the best of these designs at the winner's precision "
          f"({pm(top.value, top.stderr)}); the winner is {100 * rel_top:+.2f} % ({z_top:+.1f} s.e.) from it")

    within = abs(rel) <= 0.01
    print("\n".join(describe_run(report)))
    if overrides(args) or args.resume:
        print("targets not judged: --trials, --time-budget, --samples or --resume")
    else:
        print(f"targets: value within 1 % of the map's fitted optimum: {'met' if within else 'NOT met'} "
              f"({100 * rel:+.2f} %); within 1 % of the map's best design at the same precision: "
              f"{'met' if abs(rel_top) <= 0.01 else 'NOT met'} ({100 * rel_top:+.2f} %); location within 2 s.e. "
              f"of the map's (its stat and fit systematics): {'met' if all(a for a, _ in located.values()) else 'NOT met'}"
              f" (with the optimizer's fit errors too: {'met' if all(b for _, b in located.values()) else 'NOT met'})"
              f"; CPU <= 10 % of the map: {'met' if share <= TARGET_CPU_SHARE else 'NOT met'}"
              + ("" if args.map_cpu else " (against the designs' wall-time sum, not a measured CPU time)"))


# -- beyond the map --------------------------------------------------------------------------

def case_beyond(name: str, args) -> None:
    path = CASES[name]
    cfg = load_config(path, overrides(args))
    raw = yaml.safe_load(path.read_text())
    store = fresh_store(Path(args.out) / f"{cfg.name}.optuna.sqlite", args.resume)
    load_start = load()
    report = run_optimize(cfg, store, Path(args.out) / cfg.name, workers=args.workers, log=print)
    print(report.describe())
    print(f"load average {load_start} at the start, {load()} at the end")
    w, fit = report.race.winner, report.fit
    keys = cfg.optimize.keys
    objective = cfg.optimize.objective
    print(f"\n| design | {' | '.join(SYMBOL.get(k, k) for k in keys)} | {objective} at {w.samples} samples | "
          "optimum / design |\n|---|" + "---|" * (len(keys) + 2))
    loc = " | ".join(f"{w.values[k]:.4g}" + (f" (fit {pm(fit.location[k], fit.location_err[k], 3)})"
                                             if fit is not None else "") for k in keys)
    print(f"| optimum ({cfg.particle.kind}) | {loc} | {pm(w.value, w.stderr)} | 1 |")
    refs = at_same_precision(raw, list(REFERENCES.values()), w.samples, cfg.sampling.seed, objective, args.workers)
    for (label, particle), ref in zip(REFERENCES.items(), refs):
        ratio = w.value / ref.value
        err = ratio * math.hypot(w.stderr / w.value, ref.stderr / ref.value)
        cells = " | ".join(f"{particle.get(k.partition('.')[2], '—')}" for k in keys)
        print(f"| {label} | {cells} | {pm(ref.value, ref.stderr)} | {pm(ratio, err, 3)} "
              f"({100 * (ratio - 1):+.0f} %) |")
    print("\n".join(describe_run(report)))
    print(f"- exported: {', '.join(str(p) for p in report.written if p.suffix in ('.yaml', '.stl'))}")
    if not (overrides(args) or args.resume):
        print(f"target: <= 10 min on 2 cores: {'met' if report.wall_s <= 600 else 'NOT met'} ({report.wall_s:.0f} s)")


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("case", choices=["map", "4d", "barbed", "all"])
    parser.add_argument("--map", default=str(ROOT / "results/fig13_design_map.sqlite"), help="the design map's store")
    parser.add_argument("--map-config", default=str(MAP_CONFIG), help="the design map's sweep config")
    parser.add_argument("--run-map", action="store_true", help="run the map's missing designs first")
    parser.add_argument("--map-cpu", type=float,
                        help="the map's CPU seconds (the workers' CPU time benchmarks/design_map.py printed)")
    parser.add_argument("--top", type=int, default=5, help="the map's best cells run again at the winner's precision")
    parser.add_argument("--out", default=str(ROOT / "results/optimize_benchmark"), help="stores and outputs")
    parser.add_argument("--resume", action="store_true", help="keep the optimization stores (default: start fresh)")
    parser.add_argument("--workers", type=int, help="local processes (default all cores)")
    parser.add_argument("--bootstrap", type=int, default=200)
    parser.add_argument("--trials", type=int, help="override optimize.trials (quick check)")
    parser.add_argument("--time-budget", type=float, help="override optimize.time_budget (quick check)")
    parser.add_argument("--samples", type=int, help="override sampling.samples (quick check)")
    args = parser.parse_args(argv)
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    print(f"machine: {platform.processor() or platform.machine()}, {cores} cores, load "
          f"{', '.join(f'{x:.1f}' for x in os.getloadavg())}, Python {platform.python_version()}; {time.ctime()}")
    for case in (["map", "4d", "barbed"] if args.case == "all" else [args.case]):
        print(f"\n## {case}\n")
        case_map(args) if case == "map" else case_beyond(case, args)
    return 0


if __name__ == "__main__":
    sys.exit(main())
