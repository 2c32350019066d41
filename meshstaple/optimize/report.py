"""What an optimization writes: the optimum in words, the best design, the trials, the figures.

Into the output folder (``-o DIR``, default ``results/<config name>/``):

``<name>-best.yaml``
    The winning design as a ready config (particle, model and sampling
    sections as it was last run, its derived seed included):
    ``meshstaple run`` on it gives the reported numbers again, and
    ``meshstaple export`` prints it.
``<name>-best.stl``
    Its watertight mesh (``--scale`` millimetres per length unit).
``<name>-trials.csv``
    Every trial of the store: state, stage, parameters, every output with
    its standard error and sample count, seed, samples, wall time.
``<name>-optimum.json``
    The optimum, its uncertainty and how it was found; each design in it
    (winner, runner-up, the tied, the best trial) with its seed, samples
    and wall time, as in the trials.

The figures (:mod:`meshstaple.plots.optimize`, a higher layer) are drawn
from the store by ``meshstaple optimize`` and ``meshstaple plot``.
"""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path

import yaml

from meshstaple.errors import counted
from meshstaple.optimize.refine import separation

__all__ = ["describe", "write_outputs", "write_trials_csv", "optimum_dict", "json_ready"]


def _where(values: dict) -> str:
    return ", ".join(f"{k} = {v:.5g}" for k, v in values.items())


def _eval(e, objective: str) -> str:
    return (f"{objective} = {e.value:.5g} ± {e.stderr:.2g} at {_where(e.values)} "
            f"(trial {e.number}, {e.samples} samples per stage, seed {e.seed})")


def describe(report) -> str:
    """The report of :func:`meshstaple.optimize.run.run_optimize` as lines of text."""
    spec = report.config.optimize
    obj = spec.objective
    infeasible = ", ".join(f"{rule} {n}" for rule, n in sorted(report.infeasible.items())) or "none"
    lines = [f"optimize {report.config.name}: {report.explored} evaluated exploration trials in {report.store}; "
             f"this run evaluated {report.ran} in {report.wall_s:.1f} s wall, {report.cpu_s:.1f} s CPU "
             f"({report.driver_cpu_s:.1f} s in the driver; {report.trial_core_s:.1f} core-s in trials) on "
             f"{report.executor}; exploration stopped on "
             f"{report.explore_stop}",
             f"  infeasible draws (not evaluated): {infeasible}; failed or undefined: {report.failed}",
             f"  {report.race.describe()}"]
    w, r = report.race.winner, report.race.runner_up
    lines.append(f"optimum: {_eval(w, obj)}" + ("" if report.race.rounds else " (not refined)"))
    if r is not None:
        lines.append(f"  runner-up: {_eval(r, obj)}; {separation(w, r):.2f} combined s.e. apart")
    if report.race.tied:
        spread = []
        group = [w, *report.race.tied]
        for key in spec.keys:
            vals = [e.values[key] for e in group]
            spread.append(f"{key} {min(vals):.5g}..{max(vals):.5g}")
        lines.append(f"  within 2 combined s.e. of the winner: {counted(len(report.race.tied), 'other design')}, "
                     "spanning " + ", ".join(spread))
    if report.fit is not None:
        lines.append(f"  location: {report.fit.describe(obj)}")
    else:
        lines.append("  location: too few trials for a local fit")
    b = report.best_trial
    lines.append(f"  best exploration trial (biased by the selection): {_eval(b, obj)}")
    return "\n".join(lines)


def optimum_dict(report) -> dict:
    """The optimum as JSON-ready data."""
    def ev(e):
        return None if e is None else {"trial": e.number, "values": e.values, "value": e.value, "stderr": e.stderr,
                                       "n": e.n, "samples": e.samples, "seed": e.seed, "wall_s": e.wall_s,
                                       "design": e.design, "results": e.results}

    fit = report.fit
    return {
        "name": report.config.name,
        "objective": report.config.optimize.objective,
        "direction": report.config.optimize.direction,
        "winner": ev(report.race.winner),
        "runner_up": ev(report.race.runner_up),
        "separation": (separation(report.race.winner, report.race.runner_up)
                       if report.race.runner_up is not None else None),
        "refinement": {"stop": report.race.stop, "rounds": report.race.rounds,
                       "tied": [ev(e) for e in report.race.tied]},
        "fit": None if fit is None else {
            "location": fit.location, "location_err": fit.location_err, "location_sys": fit.location_sys,
            "value": fit.value, "value_err": fit.value_err, "interior": fit.interior, "cells": fit.cells,
            "chi2_dof": fit.chi2_dof, "radius": fit.radius, "bootstrap": fit.bootstrap},
        "best_trial": ev(report.best_trial),
        "explored": report.explored, "ran": report.ran, "infeasible": report.infeasible, "failed": report.failed,
        "explore_stop": report.explore_stop, "executor": report.executor,
        "wall_s": report.wall_s, "cpu_s": report.cpu_s, "driver_cpu_s": report.driver_cpu_s,
        "trial_core_s": report.trial_core_s,
    }


def write_best_yaml(report, path: Path) -> Path:
    w = report.race.winner
    obj = report.config.optimize.objective
    header = (f"# Best design of `meshstaple optimize` on {report.config.name} ({report.store}):\n"
              f"# {obj} = {w.value:.6g} ± {w.stderr:.3g} (trial {w.number}, {w.samples} samples per stage, "
              f"seed {w.seed}).\n"
              f"# `meshstaple run` on this file gives these numbers again; `meshstaple export` prints it.\n")
    path.write_text(header + yaml.safe_dump(w.config, sort_keys=False))
    return path


def write_trials_csv(study, keys, objective: str, path: Path) -> int:
    """Every trial of the study as CSV; returns the row count."""
    trials = study.get_trials(deepcopy=False)
    outputs = []
    for t in trials:
        for name in t.user_attrs.get("result", {}).get("results", {}):
            if name not in outputs:
                outputs.append(name)
    head = ["number", "state", "stage", "infeasible", *keys, objective, f"{objective}_stderr", f"{objective}_n"]
    for name in outputs:
        if name != objective:
            head += [name, f"{name}_stderr", f"{name}_n"]
    head += ["samples", "seed", "wall_s", "design", "notes", "error", "started", "finished"]
    with open(path, "w", newline="") as fh:
        out = csv.writer(fh)
        out.writerow(head)
        for t in trials:
            meta, res = t.user_attrs.get("meshstaple", {}), t.user_attrs.get("result", {})
            row = [t.number, t.state.name, meta.get("stage", ""), meta.get("infeasible", "")]
            row += [t.params.get(k, "") for k in keys]
            results = res.get("results", {})
            for name in [objective] + [o for o in outputs if o != objective]:
                triple = results.get(name, ["", "", ""])
                row += ["" if x is None else x for x in triple]
            row += [res.get("samples", ""), res.get("seed", ""), res.get("wall_s", ""), meta.get("design", ""),
                    "; ".join(res.get("notes", [])), res.get("error", meta.get("reason", "")),
                    t.datetime_start or "", t.datetime_complete or ""]
            out.writerow(row)
    return len(trials)


def write_outputs(report, study, folder: Path, scale: float = 1.0) -> list[Path]:
    """Write the best design, its STL, the trials and the optimum; returns the paths."""
    from meshstaple.config import build_particle, parse_config
    from meshstaple.mesh.export import export_particle

    folder.mkdir(parents=True, exist_ok=True)
    name = report.config.name
    spec = report.config.optimize
    written = [write_best_yaml(report, folder / f"{name}-best.yaml")]
    best = parse_config(report.race.winner.config, name=f"{name}-best", base_dir=report.config.base_dir)
    stl = folder / f"{name}-best.stl"
    export_particle(build_particle(best.particle, best.base_dir), stl, scale=scale)
    written.append(stl)
    csv_path = folder / f"{name}-trials.csv"
    write_trials_csv(study, spec.keys, spec.objective, csv_path)
    written.append(csv_path)
    js = folder / f"{name}-optimum.json"
    js.write_text(json.dumps(json_ready(optimum_dict(report)), indent=2))
    written.append(js)
    return written


def json_ready(x):
    """``x`` with NaN and infinities as None, tuples as lists and numpy scalars as Python numbers."""
    if isinstance(x, dict):
        return {str(k): json_ready(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [json_ready(v) for v in x]
    if hasattr(x, "item"):
        x = x.item()
    if isinstance(x, float) and not math.isfinite(x):
        return None
    return x
