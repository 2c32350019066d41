"""Running sweeps: resume after SIGKILL, Ctrl-C, local processes against Dask, failures."""

import os
import signal
import subprocess
import sys
import time

import pytest
import yaml

from meshstaple.config import load_config
from meshstaple.sweep.run import run_sweep
from meshstaple.sweep.store import Store

N_DESIGNS = 24
SWEEP = {
    "particle": {"kind": "staple", "crown": 1.0, "leg": 0.5},
    "model": {"outputs": ["v_ex", "phi"]},
    # the union estimator (a third of the default rqmc's speed per sample) keeps each design slow
    # enough for the interrupts below to land mid-sweep
    "sampling": {"samples": 200000, "seed": 11, "estimator": "union"},
    "sweep": {"grid": {"particle.angle": {"linspace": [20, 120, N_DESIGNS // 2]}, "particle.leg": [0.3, 0.5]},
              "skip": ["crossing_legs"]},
}
VOLATILE = {"wall_s", "finished_at"}


@pytest.fixture(scope="module")
def config_path(tmp_path_factory):
    path = tmp_path_factory.mktemp("cfg") / "sweep.yaml"
    path.write_text(yaml.safe_dump(SWEEP))
    return path


@pytest.fixture(scope="module")
def reference(config_path, tmp_path_factory):
    """An uninterrupted run, in this process."""
    store = tmp_path_factory.mktemp("ref") / "ref.sqlite"
    report = run_sweep(load_config(config_path), store, workers=1, progress=False)
    assert report.ran == len(report.grid.designs) == N_DESIGNS and not report.failed
    return stable_rows(store)


def stable_rows(store):
    with Store(store, create=False) as st:
        rows = st.rows()
    return {r["config_hash"]: {k: v for k, v in r.items() if k not in VOLATILE} for r in rows}


def _as_from_a_terminal():
    # a job started in the background by a non-interactive shell (as CI may run
    # the suite) inherits SIGINT ignored; a terminal's Ctrl-C reaches a process
    # whose SIGINT has its default action
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def cli(config_path, store, *flags):
    return subprocess.Popen([sys.executable, "-m", "meshstaple.cli", "sweep", str(config_path), "--store", str(store),
                             *flags], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True, preexec_fn=_as_from_a_terminal)


def count_rows(store):
    if not store.exists():
        return 0
    try:
        with Store(store, create=False) as st:
            return len(st)
    except Exception:
        return 0


def wait_for_rows(proc, store, n, timeout=120.0):
    t0 = time.monotonic()
    while count_rows(store) < n:
        assert proc.poll() is None, proc.communicate()
        assert time.monotonic() - t0 < timeout, "the sweep wrote no rows"
        time.sleep(0.02)


def group_alive(pgid):
    try:
        os.killpg(pgid, 0)
    except ProcessLookupError:
        return False
    return True


def wait_group_gone(pgid, timeout=20.0):
    t0 = time.monotonic()
    while group_alive(pgid):
        assert time.monotonic() - t0 < timeout, "worker processes outlived the sweep"
        time.sleep(0.05)


def test_resume_after_sigkill_gives_the_uninterrupted_store(config_path, reference, tmp_path):
    store = tmp_path / "killed.sqlite"
    proc = cli(config_path, store, "--workers", "2")
    wait_for_rows(proc, store, 3)
    os.kill(proc.pid, signal.SIGKILL)  # the driver only, as kill -9 PID would
    proc.wait()
    wait_group_gone(proc.pid)  # its workers notice and exit
    kept = stable_rows(store)
    assert 3 <= len(kept) < N_DESIGNS
    assert all(reference[k] == row for k, row in kept.items())

    proc = cli(config_path, store, "--workers", "2")
    out, err = proc.communicate(timeout=300)
    assert proc.returncode == 0, err
    assert f"{len(kept)} already in" in out
    assert f"stored {N_DESIGNS - len(kept)} designs" in out
    assert stable_rows(store) == reference


def test_ctrl_c_stops_cleanly_and_keeps_rows(tmp_path):
    # designs slow enough (about 0.2 s each) that the sweep is still running when Ctrl-C comes
    slow = {**SWEEP, "sampling": {"samples": 600000, "seed": 11, "estimator": "union"}}
    config_path = tmp_path / "slow.yaml"
    config_path.write_text(yaml.safe_dump(slow))
    store = tmp_path / "interrupted.sqlite"
    proc = cli(config_path, store, "--workers", "2")
    wait_for_rows(proc, store, 2)
    os.killpg(proc.pid, signal.SIGINT)  # a terminal's Ctrl-C reaches the whole group
    out, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err
    assert "interrupted; finished results are kept" in err
    wait_group_gone(proc.pid)
    kept = stable_rows(store)
    assert 2 <= len(kept) < N_DESIGNS
    # every kept row is a finished design: all outputs and their errors are there
    assert all(row["v_ex"] > 0 and row["v_ex_stderr"] > 0 and row["samples"] >= 600000 for row in kept.values())


def test_dask_local_cluster_gives_identical_rows(config_path, reference, tmp_path):
    pytest.importorskip("dask.distributed")
    store = tmp_path / "dask.sqlite"
    report = run_sweep(load_config(config_path), store, dask_local=2, dask_processes=False, progress=False)
    assert report.ran == N_DESIGNS and "Dask" in report.executor
    assert stable_rows(store) == reference


def test_failed_design_is_reported_and_the_sweep_goes_on(config_path, tmp_path, monkeypatch):
    import meshstaple.model.pipeline as pipeline

    real = pipeline.run_config

    def flaky(config, progress=None):
        if config.particle.angle == 20.0:
            raise ZeroDivisionError("boom")
        return real(config, progress)

    monkeypatch.setattr(pipeline, "run_config", flaky)
    cfg = load_config(config_path, ["sampling.samples=2000"])
    report = run_sweep(cfg, tmp_path / "f.sqlite", workers=1, progress=False)
    assert len(report.failed) == 2 and report.ran == N_DESIGNS - 2
    assert "ZeroDivisionError: boom" in report.summary()
