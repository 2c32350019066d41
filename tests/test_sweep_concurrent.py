"""Two processes on one store: schema made and widened under a race, each design stored once."""

import multiprocessing
import os
import sqlite3
import subprocess
import sys
from pathlib import Path

from meshstaple.config import parse_config
from meshstaple.sweep.grid import expand
from meshstaple.sweep.store import Store, design_row

ROOT = Path(__file__).resolve().parents[1]


def designs():
    cfg = parse_config({"model": {"outputs": ["v_ex", "phi"]}, "sampling": {"samples": 64, "seed": 3},
                        "sweep": {"grid": {"particle.angle": [30, 60, 90, 120], "particle.leg": [0.3, 0.5]}}},
                       name="race")
    return expand(cfg).designs


def writer(path, barrier, reverse):
    """Open (and make) the store at the same moment as the other writer, then add every design, each
    with a new output column, in the opposite order to the other writer."""
    ds = designs()
    barrier.wait()
    with Store(path) as st:
        for k, d in enumerate(reversed(ds) if reverse else ds):
            extra = {f"o{k}": (1.0, 0.1, 64)}
            st.add(design_row(d, 3, {"results": {"v_ex": (0.1, 0.01, 64), **extra}, "samples": 64,
                                     "seed": d.seed, "wall_s": 0.0, "backend": "capsule", "version": "test",
                                     "notes": []}))


def test_two_writers_race_on_schema_and_rows(tmp_path):
    path = tmp_path / "race.sqlite"
    ctx = multiprocessing.get_context("spawn")
    barrier = ctx.Barrier(2)
    procs = [ctx.Process(target=writer, args=(path, barrier, rev)) for rev in (False, True)]
    for p in procs:
        p.start()
    for p in procs:
        p.join(120)
    assert [p.exitcode for p in procs] == [0, 0]
    with Store(path, create=False) as st:
        rows = st.rows()
        assert sorted(r["config_hash"] for r in rows) == sorted(d.key for d in designs())  # once each
        assert {f"o{k}" for k in range(8)} <= set(st.columns)


SWEEP = """particle: {kind: staple, crown: 1.0, leg: 0.5, diameter: 0.035}
model: {outputs: [v_ex]}
sampling: {samples: 256, seed: 1, estimator: plain, chunk: 256}
sweep:
  grid:
    particle.angle: {linspace: [10, 170, 8]}
"""


def test_two_sweeps_on_one_store(tmp_path):
    (tmp_path / "c.yaml").write_text(SWEEP)
    env = dict(os.environ, NUMBA_NUM_THREADS="1", PYTHONPATH=str(ROOT))
    cmd = [sys.executable, "-m", "meshstaple.cli", "sweep", "c.yaml", "--store", "s.sqlite", "--workers", "1"]
    procs = [subprocess.Popen(cmd, cwd=tmp_path, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
             for _ in range(2)]
    outs = [p.communicate(timeout=240) for p in procs]
    assert [p.returncode for p in procs] == [0, 0], outs
    assert all("Traceback" not in err for _, err in outs)
    db = sqlite3.connect(tmp_path / "s.sqlite")
    hashes = [r[0] for r in db.execute("SELECT config_hash FROM designs")]
    assert len(hashes) == 8 and len(set(hashes)) == 8
    assert all("8 of 8 in s.sqlite" in out for out, _ in outs)
