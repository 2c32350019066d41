"""Where the first run's compile time goes, beside the yardstick measured in the same run.

Two measurements of ``meshstaple run configs/standard_staple.yaml`` in a
fresh process with an empty numba cache:

1. **As a user gets it** (the target of issue 12): the default config
   (200,000 samples of each stage), the default threads, both cores. On a
   first run a helper process compiles the TBT trap stage and the chunks'
   sums while the run compiles and runs V_ex and compiles the placement
   stages (:mod:`meshstaple.model.aside`). Wall time, CPU of the run and its
   helper, and the run table's ``of which compiling kernels`` line.
2. **The breakdown, on one core** (the process pinned to one CPU, so that no
   helper starts and every compile happens in one process, one after
   another, with one numba thread), the full model at 4096 samples. The
   child records

   * numba's ``numba:compile`` events: each compiled function and signature,
     with the time spent in the function itself (its callees' compiles,
     which start inside it, taken out);
   * the time spent in LLVM, by wrapping numba's code-library steps: adding
     a function's IR to its library (printing, parsing and verifying the IR
     text, then the per-function passes) and finalising a library (linking
     the callees' modules in, the module passes, machine code);
   * the size of the LLVM IR text numba generates, functions and wrappers
     (CPython and C entry points) apart.

   What is left of the compile time after LLVM is numba's own front end
   (bytecode analysis, type inference, inlining, lowering to LLVM IR),
   which is Python code. The wrappers are measurement only: they read
   numba's internal ``CPUCodeLibrary`` methods of numba 0.68 and change
   nothing they wrap.

    python benchmarks/compilation.py [--top N]
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numba

from tbt import bracketed, load, yardstick_time  # noqa: E402  (the same yardstick as benchmarks/tbt.py)

ROOT = Path(__file__).resolve().parents[1]
# The child's LLVM steps, each "of which" inside the step above it.
LLVM_STEPS = ("add IR (print, parse, verify, function passes)", "  of which function passes",
              "finalize (link callees, module passes, machine code)", "  of which module passes",
              "  of which machine code")

CHILD = r'''
import json, os, sys, time
from collections import defaultdict
os.sched_setaffinity(0, {min(os.sched_getaffinity(0))})  # one core: no compile helper, one compile at a time
from numba.core import codegen, event

compiles = []     # (function, signature, own s)
open_ = []        # [start, time in nested compiles]
llvm = defaultdict(float)
ir = defaultdict(int)


class Compiles(event.Listener):
    def on_start(self, ev):
        open_.append([time.perf_counter(), 0.0])

    def on_end(self, ev):
        start, nested = open_.pop()
        total = time.perf_counter() - start
        if open_:
            open_[-1][1] += total
        f = getattr(ev.data["dispatcher"], "py_func", None)
        name = f"{f.__module__.split('.')[-1]}.{f.__qualname__.split('.<locals>')[0]}" if f else "?"
        compiles.append((name, str(ev.data["args"]), total - nested))


event.register("numba:compile", Compiles())


def timed(name, method):
    def wrapper(self, *args):
        t = time.perf_counter()
        try:
            return method(self, *args)
        finally:
            llvm[name] += time.perf_counter() - t
    return wrapper


lib = codegen.CPUCodeLibrary
add_ir_module = lib.add_ir_module


def add_ir_module_sized(self, module):
    kind = "wrappers" if "wrapper" in module.name or "cpython" in module.name else "functions"
    ir[kind] += len(str(module))
    ir[kind + " modules"] += 1
    return add_ir_module(self, module)


lib.add_ir_module = timed(STEPS[0], add_ir_module_sized)
lib._optimize_functions = timed(STEPS[1], lib._optimize_functions)
lib.finalize = timed(STEPS[2], lib.finalize)
lib._optimize_final_module = timed(STEPS[3], lib._optimize_final_module)
codegen.JITCodeLibrary._finalize_specific = timed(STEPS[4], codegen.JITCodeLibrary._finalize_specific)

from meshstaple.cli import main
t0 = time.perf_counter()
try:
    main(["run", CONFIG, "--set", "sampling.samples=4096"])
except SystemExit:
    pass
wall = time.perf_counter() - t0
print("BREAKDOWN " + json.dumps(dict(wall=wall, compiles=compiles, llvm=llvm, ir=ir)), file=sys.stderr)
'''


def first_run() -> tuple[dict, float]:
    """The child's record and its user + system CPU time."""
    with tempfile.TemporaryDirectory() as cache:
        env = dict(os.environ, NUMBA_CACHE_DIR=cache, NUMBA_NUM_THREADS="1")
        code = f"CONFIG = {str(ROOT / 'configs/standard_staple.yaml')!r}\nSTEPS = {LLVM_STEPS!r}\n" + CHILD
        before = resource.getrusage(resource.RUSAGE_CHILDREN)
        err = subprocess.run([sys.executable, "-c", code], env=env, check=True, capture_output=True,
                             text=True).stderr
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = after.ru_utime + after.ru_stime - before.ru_utime - before.ru_stime
    line = [ln for ln in err.splitlines() if ln.startswith("BREAKDOWN ")][-1]
    return json.loads(line.removeprefix("BREAKDOWN ")), cpu


def as_installed() -> tuple[float, float, str]:
    """A first run of the default config as a user runs it: (wall, CPU of the run and its helper, compile line)."""
    with tempfile.TemporaryDirectory() as cache:
        env = dict(os.environ, NUMBA_CACHE_DIR=cache)
        before = resource.getrusage(resource.RUSAGE_CHILDREN)
        t0 = time.perf_counter()
        out = subprocess.run([sys.executable, "-m", "meshstaple", "run", str(ROOT / "configs/standard_staple.yaml")],
                             env=env, check=True, capture_output=True, text=True)
        wall = time.perf_counter() - t0
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = after.ru_utime + after.ru_stime - before.ru_utime - before.ru_stime
    line = next((ln.strip() for ln in out.stdout.splitlines() if "of which compiling kernels" in ln), "none")
    return wall, cpu, line


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--top", type=int, default=12, help="functions to list by own compile time")
    args = parser.parse_args()
    yardstick_time()  # compile
    print(f"machine: {os.cpu_count()} cores, numba {numba.__version__}; load average (1/5/15 min) at start "
          f"{load()}")
    (user_wall, user_cpu, line), _, user_ref = bracketed(as_installed)
    print(f"\nFirst run of configs/standard_staple.yaml as installed (200,000 samples per stage, both cores, "
          f"empty cache): {user_wall:.1f} s wall, {user_cpu:.1f} s CPU in the run and its compile helper; "
          f"yardstick {user_ref:.3f} s in the same run, run / t_yard = {user_wall / user_ref:.1f}; the table's "
          f"line: '{line}'")
    (rec, cpu), wall, ref = bracketed(first_run)
    own = sum(c[2] for c in rec["compiles"])
    names = {c[0] for c in rec["compiles"]}
    print(f"\nThe breakdown: first run of configs/standard_staple.yaml (full model, 4096 samples), empty numba "
          f"cache, one core, one thread: {rec['wall']:.1f} s wall in the run, {cpu:.1f} s CPU in the process; yardstick "
          f"{ref:.3f} s in the same run, run / t_yard = {rec['wall'] / ref:.1f}\n")
    print(f"numba compiled {len(names)} functions {len(rec['compiles'])} times, {own:.1f} s in all.\n")
    print("| where | s | share of the compile time |")
    print("|---|---:|---:|")
    llvm = rec["llvm"]
    in_llvm = sum(v for k, v in llvm.items() if not k.startswith(" "))
    for k in LLVM_STEPS:
        print(f"| LLVM: {k} | {llvm[k]:.1f} | {llvm[k] / own:.0%} |")
    print(f"| numba's front end (the rest) | {own - in_llvm:.1f} | {(own - in_llvm) / own:.0%} |")
    ir = rec["ir"]
    print(f"\nLLVM IR generated: {ir['functions'] / 1e6:.1f} MB in {ir['functions modules']} function modules, "
          f"{ir['wrappers'] / 1e6:.1f} MB in {ir['wrappers modules']} wrapper modules.\n")
    per = {}
    for name, _, s in rec["compiles"]:
        n, t = per.get(name, (0, 0.0))
        per[name] = (n + 1, t + s)
    print("| function | compiles | own s |")
    print("|---|---:|---:|")
    for name, (n, t) in sorted(per.items(), key=lambda kv: -kv[1][1])[:args.top]:
        print(f"| `{name}` | {n} | {t:.2f} |")
    print(f"\nload average at end: {load()}; yardstick mean {ref:.3f} s around a {wall:.1f} s measurement")


if __name__ == "__main__":
    main()
