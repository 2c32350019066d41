"""Hostile-input attacks on the command line (issue 15): each run in a subprocess, each outcome classified.

Usage::

    python benchmarks/attacks.py [--timeout 60] [--only SUBSTRING] [--json out.json]

Every attack is one ``python -m meshstaple.cli ...`` command (some with a
setup: a file written, a store corrupted, a second process started) run
under a timeout with one numba thread and a small sample count, so the
whole set costs a few CPU minutes. Each outcome is one of:

``refused``       exit 2 and one line ``meshstaple: error: ...``
``ran``           exit 0 and every non-finite output named by a note
``internal``      exit 1 and one line ``meshstaple: internal error: ...``
``traceback``     a Python traceback reached stderr
``signal``        the process died of a signal (segfault, kill)
``hang``          still running after the timeout
``silent-nan``    exit 0 with a non-finite output (or stderr) that no note names
``extra-lines``   an error, or a run, printed more than its one line of stderr
``lost-row``      (concurrent sweeps) a design missing or stored twice
``other``         anything else (printed in full)

``ran`` and ``refused`` are the good outcomes; the others are defects.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import signal
import sqlite3
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
GOOD = ("ran", "refused")

STAPLE = """particle: {kind: staple, crown: %(crown)s, leg: %(leg)s, angle: 90, diameter: %(d)s}
model: {outputs: %(outputs)s}
sampling: {samples: %(samples)s, seed: 1%(sampling)s}
"""
FAST = "[v_ex, phi, r_ex, p_v, p_e, p_et, p_t, phi_t]"


def staple(crown=1.0, leg=0.5, d=0.035, outputs=FAST, samples=2000, sampling="", extra=""):
    return STAPLE % dict(crown=crown, leg=leg, d=d, outputs=outputs, samples=samples,
                         sampling=sampling) + extra


def config_with(particle: str, model: str = "", sampling: str = "samples: 2000, seed: 1", extra: str = "") -> str:
    return f"particle: {particle}\nmodel: {{{model}}}\nsampling: {{{sampling}}}\n{extra}"


SWEEP = """particle: {kind: staple, crown: 1.0, leg: 0.5, diameter: 0.035}
model: {outputs: [v_ex, phi]}
sampling: {samples: 2000, seed: 1, chunk: 1024}
sweep:
  grid:
    particle.angle: {linspace: [10, 170, 6]}
"""


# -- the attacks ----------------------------------------------------------------------------------------------------
# (name, class, argv after "meshstaple", files {name: text or bytes}, setup(tmp) or None)

def attacks():
    a = []

    def add(name, cls, argv, files=None, setup=None, check=None):
        a.append(dict(name=name, cls=cls, argv=argv, files=files or {}, setup=setup, check=check))

    good = staple()
    # encodings
    add("latin-1 file", "encoding", ["run", "c.yaml"], {"c.yaml": "# caf\xe9\n".encode("latin-1") + good.encode()})
    add("utf-16 file", "encoding", ["run", "c.yaml"], {"c.yaml": good.encode("utf-16")})
    add("binary file", "encoding", ["run", "c.yaml"], {"c.yaml": bytes(range(256)) * 4})
    add("empty file", "encoding", ["run", "c.yaml"], {"c.yaml": b""})
    # YAML structure
    add("deep nesting file", "nesting", ["run", "c.yaml"], {"c.yaml": good + "x: " + "[" * 5000 + "]" * 5000})
    add("deep nesting --set", "nesting", ["run", "c.yaml", "--set", "particle.angle=" + "[" * 3000 + "]" * 3000],
        {"c.yaml": good})
    add("deep mapping", "nesting", ["run", "c.yaml"], {"c.yaml": good + "x: " + "{a: " * 2000 + "1" + "}" * 2000})
    bomb = "a: &a [" + ",".join(["x"] * 9) + "]\n"
    for i in range(1, 9):
        bomb += f"{chr(97 + i)}: &{chr(97 + i)} [" + ",".join([f"*{chr(96 + i)}"] * 9) + "]\n"
    add("alias bomb 9x9", "alias", ["run", "c.yaml"], {"c.yaml": bomb + "particle: *i\n"})
    bomb7 = "a: &a [" + ",".join(["x"] * 10) + "]\n"
    for i in range(1, 7):
        bomb7 += f"{chr(97 + i)}: &{chr(97 + i)} [" + ",".join([f"*{chr(96 + i)}"] * 10) + "]\n"
    add("alias bomb 1e7 in a key", "alias", ["run", "c.yaml"],
        {"c.yaml": bomb7 + good.replace("angle: 90", "angle: *g")})
    add("duplicate key", "yaml", ["run", "c.yaml"], {"c.yaml": good.replace("angle: 90", "angle: 500, angle: 60")})
    add("sexagesimal angle", "yaml", ["run", "c.yaml"], {"c.yaml": good.replace("angle: 90", "angle: 1:30")})
    add("malformed yaml", "yaml", ["run", "c.yaml"], {"c.yaml": "particle: {kind: [\n"})
    # magnitudes
    for key, value in (("crown", "1e308"), ("crown", "1e-300"), ("leg", "1e-300"), ("d", "1e-300"),
                       ("d", "1e-308"), ("d", "1e308"), ("crown", "1e30"), ("crown", "1e-30")):
        add(f"{key} {value}", "length", ["run", "c.yaml"], {"c.yaml": staple(**{key: value})})
    add("leg 1e-13 of crown", "length", ["run", "c.yaml"], {"c.yaml": staple(leg="1e-13")})
    add("packing_constant 1e308", "length", ["run", "c.yaml", "--set", "model.packing_constant=1e308"],
        {"c.yaml": good})
    add("packing_constant 1e30", "non-finite", ["run", "c.yaml", "--json", "o.json", "--set",
                                                 "model.packing_constant=1e30"], {"c.yaml": good})
    add("target_rse 1e308", "target", ["run", "c.yaml", "--set", "sampling.target_rse=1e308"], {"c.yaml": good})
    add("target_rse 1e-308", "target", ["run", "c.yaml", "--set", "sampling.target_rse=1e-308"], {"c.yaml": good})
    add("target_rse 1e-9 with samples", "target", ["run", "c.yaml", "--json", "o.json", "--set",
                                                    "sampling.target_rse=1e-9"], {"c.yaml": good})
    add("samples 1", "non-finite", ["run", "c.yaml", "--json", "o.json", "--set", "sampling.samples=1"],
        {"c.yaml": good})
    add("samples 2", "non-finite", ["run", "c.yaml", "--json", "o.json", "--set", "sampling.samples=2"],
        {"c.yaml": good})
    add("samples 1 plain", "non-finite", ["run", "c.yaml", "--json", "o.json", "--set", "sampling.samples=1",
                                          "--set", "sampling.estimator=plain"], {"c.yaml": good})
    add("samples 2^60", "size", ["run", "c.yaml", "--set", "sampling.samples=1152921504606846976"], {"c.yaml": good})
    add("directions 1e308", "size", ["run", "c.yaml", "--set", "sampling.directions=1e308"], {"c.yaml": good})
    add("directions 100000", "size", ["run", "c.yaml", "--set", "sampling.directions=100000"], {"c.yaml": good})
    add("chunk 1e9", "size", ["run", "c.yaml", "--set", "sampling.chunk=1000000000"], {"c.yaml": good})
    add("time_budget 1e308", "size", ["run", "c.yaml", "--set", "sampling.time_budget=1e308"], {"c.yaml": good})
    add("seed 2^64", "size", ["run", "c.yaml", "--set", "sampling.seed=18446744073709551616"], {"c.yaml": good})
    add("seed -1", "size", ["run", "c.yaml", "--set", "sampling.seed=-1"], {"c.yaml": good})
    # star and backbone sizes
    add("star arms 1e8", "size", ["run", "c.yaml"], {"c.yaml": config_with("{kind: star, arms: 100000000}")})
    add("star arms 1000", "size", ["run", "c.yaml"], {"c.yaml": config_with("{kind: star, arms: 1000}")})
    add("star arms 64", "size", ["run", "c.yaml", "--json", "o.json"],
        {"c.yaml": config_with("{kind: star, arms: 64}", "outputs: [v_ex, phi, p_v]",
                               "samples: 200, seed: 1, chunk: 64, tbt_chunk: 64")})
    add("backbone index 1e20", "backbone", ["run", "c.yaml"], {"c.yaml": config_with(
        "{kind: backbone, nodes: [[0,0,0],[1,0,0]], edges: [[0, 99999999999999999999]]}")})
    add("backbone mixed net", "backbone", ["run", "c.yaml"], {"c.yaml": config_with(
        "{kind: backbone, nodes: [[0,0,0],[1,0,0],[1,1,0]], edges: [[0,1],[1,2]], nets: [[0, 1, [1, 1, 0]]]}")})
    add("backbone node 1e300", "backbone", ["run", "c.yaml", "--json", "o.json"], {"c.yaml": config_with(
        "{kind: backbone, nodes: [[0,0,0],[1,0,0],[1e300,1,0]], edges: [[0,1],[1,2]]}")})
    add("backbone node nan", "backbone", ["run", "c.yaml"], {"c.yaml": config_with(
        "{kind: backbone, nodes: [[0,0,0],[1,0,0],[.nan,1,0]], edges: [[0,1],[1,2]]}")})
    add("backbone coincident nodes", "backbone", ["run", "c.yaml", "--json", "o.json"], {"c.yaml": config_with(
        "{kind: backbone, nodes: [[0,0,0],[0,0,0],[1,0,0]], edges: [[0,1],[1,2]]}")})
    chain = "[" + ",".join(f"[{i * 0.01},{(i % 2) * 0.01},0]" for i in range(2000)) + "]"
    edges = "[" + ",".join(f"[{i},{i + 1}]" for i in range(1999)) + "]"
    add("backbone chain 2000", "size", ["run", "c.yaml"],
        {"c.yaml": config_with(f"{{kind: backbone, diameter: 0.001, nodes: {chain}, edges: {edges}}}")})
    chain = "[" + ",".join(f"[{i * 0.01},{(i % 2) * 0.01},0]" for i in range(1000)) + "]"
    edges = "[" + ",".join(f"[{i},{i + 1}]" for i in range(999)) + "]"
    add("backbone chain 1000", "size", ["run", "c.yaml", "--json", "o.json"],
        {"c.yaml": config_with(f"{{kind: backbone, diameter: 0.001, nodes: {chain}, edges: {edges}}}",
                               "outputs: [v_ex]", "samples: 64, seed: 1, chunk: 16")})
    # sweep grids inside a run config
    add("run config with 1e9 grid", "size", ["run", "c.yaml"],
        {"c.yaml": good + "sweep: {grid: {particle.angle: {linspace: [0, 180, 1000000000]}}}\n"})
    add("run config with bad grid values", "sweep", ["run", "c.yaml"],
        {"c.yaml": good + "sweep: {grid: {particle.angle: [500, 'x']}}\n"})
    add("sweep grid 1e9", "size", ["sweep", "c.yaml", "--dry-run"],
        {"c.yaml": good + "sweep: {grid: {particle.angle: {linspace: [0, 180, 1000000000]}}}\n"})
    add("sweep grid product 1e12", "size", ["sweep", "c.yaml", "--dry-run"],
        {"c.yaml": good + "sweep: {grid: {particle.angle: {linspace: [0, 180, 1000000]}, "
                          "particle.leg: {linspace: [0.1, 1, 1000000]}}}\n"})
    # targets that cannot be met and non-finite outputs
    add("sphere target_rse 0.05", "target", ["run", "c.yaml", "--json", "o.json"], {"c.yaml": config_with(
        "{kind: sphere, diameter: 0.2}", "", "samples: 100000000, seed: 1, target_rse: 0.05")})
    add("sphere capsule", "non-finite", ["run", "c.yaml", "--json", "o.json"], {"c.yaml": config_with(
        "{kind: sphere, diameter: 0.2}", "", "samples: 4000, seed: 1")})
    add("sphere mesh backend", "non-finite", ["run", "c.yaml", "--json", "o.json"], {"c.yaml": config_with(
        "{kind: sphere, diameter: 0.2}", "", "samples: 2000, seed: 1, backend: mesh, segments: 8")})
    add("staple target_rse 0.05", "target", ["run", "c.yaml", "--json", "o.json"], {"c.yaml": config_with(
        "{kind: staple}", "", "samples: 100000, seed: 1, target_rse: 0.05")})
    add("near-rod target", "target", ["run", "c.yaml", "--json", "o.json"], {"c.yaml": config_with(
        "{kind: staple, leg: 1e-6, diameter: 0.01}", "", "samples: 1000000, seed: 1, target_rse: 0.05")})
    # mesh engine sizes
    add("mesh segments 1000", "size", ["run", "c.yaml", "--set", "sampling.backend=mesh",
                                       "--set", "sampling.segments=1000"], {"c.yaml": good})
    add("mesh segments 256", "size", ["run", "c.yaml", "--json", "o.json"], {"c.yaml": config_with(
        "{kind: staple}", "outputs: [v_ex]", "samples: 16, seed: 1, backend: mesh, segments: 256, chunk: 16")})
    add("flat mesh file", "mesh", ["run", "c.yaml"], {"c.yaml": config_with("{kind: mesh, file: flat.stl}"),
                                                     "flat.stl": FLAT_STL})
    add("missing mesh file", "mesh", ["run", "c.yaml"], {"c.yaml": config_with("{kind: mesh, file: none.stl}")})
    add("garbage mesh file", "mesh", ["run", "c.yaml"], {"c.yaml": config_with("{kind: mesh, file: g.stl}"),
                                                        "g.stl": b"solid x\n" + bytes(range(256)) * 8})
    # export
    add("export scale 1e-7", "export", ["export", "c.yaml", "-o", "o.stl", "--scale", "1e-7"], {"c.yaml": good})
    add("export scale 1e15", "export", ["export", "c.yaml", "-o", "o.stl", "--scale", "1e15"], {"c.yaml": good})
    add("export scale 1e-30", "export", ["export", "c.yaml", "-o", "o.stl", "--scale", "1e-30"], {"c.yaml": good})
    add("export segments 2000", "export", ["export", "c.yaml", "-o", "o.stl", "--segments", "2000"], {"c.yaml": good})
    add("export copies 100000", "export", ["export", "c.yaml", "-o", "o.stl", "--copies", "100000"], {"c.yaml": good})
    add("export copies 1000", "export", ["export", "c.yaml", "-o", "o.3mf", "--copies", "1000", "--segments", "8"],
        {"c.yaml": good})
    add("export bad extension", "export", ["export", "c.yaml", "-o", "o.xyz"], {"c.yaml": good})
    add("export into missing dir", "export", ["export", "c.yaml", "-o", "no/such/o.stl"], {"c.yaml": good})
    add("export argparse error", "export", ["export", "c.yaml", "--segments", "many"], {"c.yaml": good})
    add("export star 64 segments 256", "export", ["export", "c.yaml", "-o", "o.stl", "--segments", "256"],
        {"c.yaml": config_with("{kind: star, arms: 64}")})
    # stores
    add("two concurrent sweeps", "store", ["sweep", "c.yaml", "--store", "s.sqlite", "--workers", "1"],
        {"c.yaml": SWEEP}, setup="concurrent", check="concurrent")
    add("corrupt store results --csv", "store", ["results", "s.sqlite", "--csv", "o.csv"], {"c.yaml": SWEEP},
        setup="corrupt")
    add("corrupt store sweep", "store", ["sweep", "c.yaml", "--store", "s.sqlite", "--workers", "1"],
        {"c.yaml": SWEEP}, setup="corrupt")
    add("corrupt store plot", "store", ["plot", "s.sqlite", "-o", "figs"], {"c.yaml": SWEEP}, setup="corrupt")
    add("truncated store results", "store", ["results", "s.sqlite"], {"c.yaml": SWEEP}, setup="truncate")
    for cmd in (["results", "f.sqlite"], ["results", "f.sqlite", "--optimum"], ["results", "f.sqlite", "--csv", "o.csv"],
                ["sweep", "c.yaml", "--store", "f.sqlite", "--workers", "1"], ["plot", "f.sqlite", "-o", "figs"],
                ["optimize", "o.yaml", "--store", "f.sqlite"]):
        add(f"foreign sqlite: {' '.join(cmd[:1] + cmd[2:3])}", "store", cmd,
            {"c.yaml": SWEEP, "o.yaml": OPTIMIZE}, setup="foreign")
    for cmd in (["results", "t.sqlite"], ["plot", "t.sqlite", "-o", "figs"], ["sweep", "c.yaml", "--store", "t.sqlite"],
                ["optimize", "o.yaml", "--store", "t.sqlite"]):
        add(f"text file as store: {cmd[0]}", "store", cmd, {"c.yaml": SWEEP, "o.yaml": OPTIMIZE,
                                                            "t.sqlite": "not a database\n" * 100})
    add("corrupt optuna store: plot", "store", ["plot", "s.optuna.sqlite", "-o", "figs"], {}, setup="optuna-corrupt")
    add("corrupt optuna store: optimize", "store", ["optimize", "o.yaml", "--store", "s.optuna.sqlite"],
        {"o.yaml": OPTIMIZE}, setup="optuna-corrupt")
    add("sweep store optimize", "store", ["optimize", "o.yaml", "--store", "s.sqlite"], {"o.yaml": OPTIMIZE,
                                                                                         "c.yaml": SWEEP},
        setup="sweep-store")
    add("results --csv into dir", "store", ["results", "s.sqlite", "--csv", "d"], {"c.yaml": SWEEP},
        setup="sweep-store-dir")
    add("results --csv into missing dir", "store", ["results", "s.sqlite", "--csv", "no/such/o.csv"],
        {"c.yaml": SWEEP}, setup="sweep-store")
    add("plot -o onto existing file", "store", ["plot", "s.sqlite", "-o", "c.yaml"], {"c.yaml": SWEEP},
        setup="sweep-store")
    add("sweep --scheduler not a url", "store", ["sweep", "c.yaml", "--store", "s.sqlite", "--scheduler",
                                                 "not a url"], {"c.yaml": SWEEP})
    add("sweep --store DIR", "store", ["sweep", "c.yaml", "--store", "d", "--workers", "1"], {"c.yaml": SWEEP},
        setup="dir")
    add("results STORE is DIR", "store", ["results", "d"], {}, setup="dir")
    add("results missing store", "store", ["results", "none.sqlite"], {})
    return a


FLAT_STL = b"""solid flat
facet normal 0 0 1
outer loop
vertex 0 0 0
vertex 1 0 0
vertex 0 1 0
endloop
endfacet
endsolid flat
"""

OPTIMIZE = """particle: {kind: staple, crown: 1.0, leg: 0.5, diameter: 0.035}
model: {outputs: [v_ex, phi]}
sampling: {samples: 2000, seed: 1}
optimize:
  space: {particle.angle: [30, 150]}
  objective: phi
  trials: 2
  batch: 1
  refine: {candidates: 2, rounds: 1}
"""


# -- running --------------------------------------------------------------------------------------------------------

def _env():
    env = dict(os.environ, NUMBA_NUM_THREADS="1", OMP_NUM_THREADS="1", PYTHONPATH=str(ROOT))
    env.pop("PYTHONWARNINGS", None)
    return env


def _command(argv):
    return [sys.executable, "-m", "meshstaple.cli", *argv]


def _sweep_store(tmp: Path, name="s.sqlite"):
    subprocess.run(_command(["sweep", "c.yaml", "--store", name, "--workers", "1"]), cwd=tmp, env=_env(),
                   capture_output=True, timeout=300)


def setup(kind, tmp: Path):
    if kind in ("corrupt", "truncate"):
        _sweep_store(tmp)
        path = tmp / "s.sqlite"
        data = bytearray(path.read_bytes())
        if kind == "truncate":
            path.write_bytes(bytes(data[: len(data) // 2 + 17]))
        else:  # scribble over the last page and the middle of the others
            page = 4096
            for start in (len(data) - page, len(data) // 2):
                data[start + 8: start + page - 8] = bytes((i * 37) & 0xFF for i in range(page - 16))
            path.write_bytes(bytes(data))
        for extra in ("s.sqlite-wal", "s.sqlite-shm"):
            (tmp / extra).unlink(missing_ok=True)
    elif kind == "foreign":
        db = sqlite3.connect(tmp / "f.sqlite")
        db.execute("CREATE TABLE designs (id INTEGER, name TEXT)")
        db.execute("CREATE TABLE trials (x REAL)")
        db.executemany("INSERT INTO designs VALUES (?, ?)", [(i, f"n{i}") for i in range(10)])
        db.commit()
        db.close()
    elif kind == "optuna-corrupt":
        db = sqlite3.connect(tmp / "s.optuna.sqlite")
        db.execute("CREATE TABLE studies (study_id INTEGER PRIMARY KEY, study_name TEXT)")
        db.execute("CREATE TABLE version_info (version_info_id INTEGER, schema_version INTEGER, library_version TEXT)")
        db.execute("CREATE TABLE trials (nonsense TEXT)")
        db.commit()
        db.close()
    elif kind == "sweep-store":
        _sweep_store(tmp)
    elif kind == "sweep-store-dir":
        _sweep_store(tmp)
        (tmp / "d").mkdir()
    elif kind == "dir":
        (tmp / "d").mkdir()


def classify(rc, err: str, tmp: Path, check=None) -> tuple[str, str]:
    lines = [ln for ln in err.strip().splitlines() if ln.strip()]
    first = lines[0] if lines else ""
    if "Traceback (most recent call last)" in err:
        return "traceback", lines[-1] if lines else ""
    if rc is None:
        return "hang", ""
    if rc < 0:
        return "signal", signal.Signals(-rc).name
    if rc == 2:
        if len(lines) == 1 and first.startswith("meshstaple: error: "):
            return "refused", first
        return "extra-lines", " | ".join(lines)[:300]
    if rc == 1 and len(lines) == 1 and "internal error" in first:
        return "internal", first
    if rc == 0:
        if check == "concurrent":
            return check_concurrent(tmp)
        result = tmp / "o.json"
        if result.exists():
            silent = silent_non_finite(json.loads(result.read_text()))
            if silent:
                return "silent-nan", ", ".join(silent)
        warn = [ln for ln in lines if "warning" in ln.lower() and "meshstaple: warning" not in ln]
        if warn:
            return "extra-lines", " | ".join(warn)[:300]
        return "ran", (lines[-1] if lines else "")[:200]
    return "other", f"rc={rc} " + " | ".join(lines)[:300]


def silent_non_finite(result: dict) -> list[str]:
    """Outputs whose value or stderr is not finite and that no note names."""
    notes = " ".join(result.get("notes", ()))
    out = []
    for name, est in result["results"].items():
        for part in ("value", "stderr"):
            v = est.get(part)
            if v is None or not math.isfinite(v):
                if name not in notes:
                    out.append(f"{name}.{part}={v}")
                break
    return out


def check_concurrent(tmp: Path) -> tuple[str, str]:
    db = sqlite3.connect(tmp / "s.sqlite")
    hashes = [r[0] for r in db.execute("SELECT config_hash FROM designs")]
    db.close()
    if len(hashes) != 6 or len(set(hashes)) != 6:
        return "lost-row", f"{len(hashes)} rows, {len(set(hashes))} designs"
    return "ran", "both sweeps exit 0; 6 designs stored once each"


def run_attack(attack, timeout: float) -> dict:
    with tempfile.TemporaryDirectory(prefix="attack-") as name:
        tmp = Path(name)
        for fname, body in attack["files"].items():
            (tmp / fname).write_bytes(body if isinstance(body, bytes) else body.encode())
        if attack["setup"] and attack["setup"] != "concurrent":
            setup(attack["setup"], tmp)
        t0 = time.perf_counter()
        procs = [subprocess.Popen(_command(attack["argv"]), cwd=tmp, env=_env(), stdout=subprocess.PIPE,
                                  stderr=subprocess.PIPE, text=True, errors="replace")
                 for _ in range(2 if attack["setup"] == "concurrent" else 1)]
        outcomes = []
        for proc in procs:
            try:
                _, err = proc.communicate(timeout=max(timeout - (time.perf_counter() - t0), 1))
                rc = proc.returncode
            except subprocess.TimeoutExpired:
                proc.kill()
                _, err = proc.communicate()
                rc = None
            outcomes.append(classify(rc, err, tmp, attack["check"]))
        wall = time.perf_counter() - t0
    bad = [o for o in outcomes if o[0] not in GOOD]
    outcome, detail = bad[0] if bad else outcomes[0]
    return dict(name=attack["name"], cls=attack["cls"], outcome=outcome, detail=detail, wall_s=round(wall, 1))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--timeout", type=float, default=60.0, help="seconds before an attack counts as a hang")
    ap.add_argument("--only", help="run the attacks whose name contains this, or of this class")
    ap.add_argument("--json", help="write every outcome to this file")
    ap.add_argument("--root", help="the meshstaple checkout to attack (default this one), e.g. an older commit's")
    args = ap.parse_args(argv)
    if args.root:
        global ROOT
        ROOT = Path(args.root).resolve()
    chosen = [a for a in attacks() if not args.only or args.only in a["name"] or args.only == a["cls"]]
    results = []
    for attack in chosen:
        r = run_attack(attack, args.timeout)
        results.append(r)
        print(f"{r['outcome']:<12} {r['wall_s']:>6.1f}s  {r['name']:<40} {r['detail'][:150]}", flush=True)
    counts: dict[str, int] = {}
    for r in results:
        counts[r["outcome"]] = counts.get(r["outcome"], 0) + 1
    print("\n| outcome | count |\n|---|---|")
    for outcome, n in sorted(counts.items(), key=lambda kv: (kv[0] not in GOOD, kv[0])):
        print(f"| {outcome} | {n} |")
    if args.json:
        Path(args.json).write_text(json.dumps(results, indent=1))
    return 0 if all(r["outcome"] in GOOD for r in results) else 1


if __name__ == "__main__":
    sys.exit(main())
