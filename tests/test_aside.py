"""A first run's compile on two cores (meshstaple.model.aside): the helper starts exactly when a compile does."""

import json
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import numba
import pytest

from meshstaple.model import aside
from meshstaple.model.aside import CompileAside
from meshstaple.model.tbt import ThrowBounceTangle
from tests.compile_log import RECORD_COMPILES, compiled_twice, python_callers

ROOT = Path(__file__).resolve().parents[1]


def _touch(path):
    Path(path).write_text("done")


def test_no_compile_starts_no_helper(tmp_path):
    helper = CompileAside(_touch, str(tmp_path / "mark"))
    assert helper.wait() == 0.0
    assert not helper.started
    assert not (tmp_path / "mark").exists()


def test_the_first_compile_starts_the_helper_and_wait_joins_it(tmp_path):
    helper = CompileAside(_touch, str(tmp_path / "mark"))
    assert numba.njit(lambda x: x + 3)(1) == 4  # a compile
    assert helper.started
    helper.wait()
    assert (tmp_path / "mark").read_text() == "done"
    assert not helper.started  # joined
    numba.njit(lambda x: x + 4)(1)  # disarmed: a later compile starts nothing
    assert not helper.started


def test_a_failing_helper_leaves_the_work_to_this_process(tmp_path):
    helper = CompileAside(os.rmdir, str(tmp_path / "missing"))  # raises in the helper
    numba.njit(lambda x: x + 5)(1)
    helper.wait()  # returns; nothing raised here


def test_one_core_starts_no_helper(tmp_path, monkeypatch):
    monkeypatch.setattr(os, "sched_getaffinity", lambda pid: {0})
    assert not aside.spare_core()
    helper = CompileAside(_touch, str(tmp_path / "mark"))
    numba.njit(lambda x: x + 6)(1)
    assert not helper.started


# A first run in a fresh process and an empty cache: which kernels did this process compile itself?
_FIRST_RUN = RECORD_COMPILES + """
from meshstaple.cli import main
table = io.StringIO()
with contextlib.redirect_stdout(table), contextlib.redirect_stderr(io.StringIO()):
    code = main(["run", sys.argv[1], "--set", "sampling.samples=4096", "--json", sys.argv[2]])
print(json.dumps({"code": code, "compiles": compiles}))
"""


def test_on_a_first_run_the_helper_compiles_the_trap_stage_and_this_process_loads_it(tmp_path):
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path / "cache"))
    runs = []
    for k in range(2):  # cold, then warm
        out = subprocess.run([sys.executable, "-c", _FIRST_RUN, str(ROOT / "configs/standard_staple.yaml"),
                              str(tmp_path / f"run{k}.json")], capture_output=True, text=True, env=env, cwd=ROOT)
        assert out.returncode == 0, out.stderr
        runs.append(json.loads(out.stdout.strip().splitlines()[-1]))
    cold, warm = runs
    assert cold["code"] == warm["code"] == 0
    # this process compiled V_ex and the placement stages; the trap stage and the sums came from the helper's cache
    assert {"stage_block", "sample_placement", "_throws", "piece_point"} <= set(cold["compiles"])
    assert not {"trap_block", "sector", "crossing_escape", "moment_sums"} & set(cold["compiles"])
    assert warm["compiles"] == []
    assert python_callers(cold["compiles"]) == []  # Python called entries only (jit.py)
    results = [json.loads((tmp_path / f"run{k}.json").read_text())["results"] for k in range(2)]
    assert results[0] == results[1]


# compile_ahead compiles the kernels both stages call, and the contact frame, with the stages' signatures
_SHARED_FIRST = RECORD_COMPILES + """
import meshstaple as ms
from meshstaple._kernels import tbt as kt
from meshstaple.model.tbt import ThrowBounceTangle
args = ThrowBounceTangle().kernel_arguments(ms.staple(), 0.4)
kt.compile_ahead(args[0])
shared = list(compiles)
compiles.clear()
kt.compile_stages(*args)
print(json.dumps({"shared": shared, "stages": compiles}))
"""


def test_the_kernels_both_stages_call_are_compiled_first_and_the_stages_reuse_them(tmp_path):
    # the capsule engine; the mesh engine's contact has the same operation's signature (engines.py)
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path / "cache"))
    out = subprocess.run([sys.executable, "-c", _SHARED_FIRST], capture_output=True, text=True, env=env,
                         cwd=ROOT)
    assert out.returncode == 0, out.stderr
    got = json.loads(out.stdout.strip().splitlines()[-1])
    assert {"capsule_contact", "apart_impact", "centreline_meets", "_orient3d_exact",
            "capsule_contact_frame"} <= set(got["shared"])
    assert "stage_block" in got["stages"] and "trap_block" in got["stages"]
    ours = {name for name in got["shared"] if "<locals>" not in name}  # numba's own helpers compile per caller
    assert not ours & set(got["stages"])  # nothing of theirs compiled again for the stages
    # and no kernel of ours twice: a literal argument (count = 0 before a loop) compiles a second specialization
    assert compiled_twice(got["shared"] + got["stages"]) == []


@pytest.mark.parametrize("outputs, stages", [(("p_v", "p_e", "p_et", "p_t", "phi_t"), ("trap",)),
                                             (("phi_t",), ("trap",)), (("p_v", "p_e"), ("placement",)),
                                             (("v_ex", "p_v"), ("placement",))])
def test_the_helper_takes_the_trap_stage_where_the_outputs_need_it(outputs, stages):
    assert ThrowBounceTangle.aside_stages(outputs) == stages


def _children(pid):
    kids = []
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        if int(fields[1]) == pid:
            kids.append(int(stat.parent.name))
    return kids


def test_ctrl_c_during_a_first_run_ends_the_run_and_its_helper(tmp_path):
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path / "cache"))
    proc = subprocess.Popen([sys.executable, "-m", "meshstaple", "run", str(ROOT / "configs/standard_staple.yaml")],
                            env=env, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True, preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    t0 = time.monotonic()
    while not (helpers := _children(proc.pid)):
        assert proc.poll() is None and time.monotonic() - t0 < 60, "no helper started"
        time.sleep(0.05)
    os.killpg(proc.pid, signal.SIGINT)  # a terminal's Ctrl-C reaches the whole group
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130 and "interrupted" in err, err
    assert not [pid for pid in helpers if Path(f"/proc/{pid}").exists()]


def test_a_job_that_cannot_be_sent_starts_no_helper_and_breaks_nothing(tmp_path):
    helper = CompileAside(_touch, lambda: None)  # a lambda does not pickle
    assert numba.njit(lambda x: x + 7)(1) == 8  # the compile goes on
    assert not helper.started
    assert helper.wait() == 0.0


def _mark_size(path, payload):
    Path(path).write_text(str(len(payload)))


def test_a_ctrl_c_while_the_helper_takes_its_job_ends_the_helper(tmp_path):
    # a job larger than a pipe holds: handing it over waits for the helper, which reads it only once it has
    # started its interpreter; a Ctrl-C in that wait (to this process only) must not leave the helper running
    helper = CompileAside(_mark_size, str(tmp_path / "mark"), b"x" * (8 << 20))
    before = set(_children(os.getpid()))
    threading.Timer(0.2, os.kill, (os.getpid(), signal.SIGINT)).start()
    with pytest.raises(KeyboardInterrupt):  # it arrived while the job was handed over
        numba.njit(lambda x: x + 8)(1)
    assert not helper.started
    assert set(_children(os.getpid())) <= before, "the helper is left running"
    helper.close()
    time.sleep(1.0)
    assert not (tmp_path / "mark").exists()


def test_a_ctrl_c_as_the_helper_starts_ends_the_helper(tmp_path, monkeypatch):
    # a Ctrl-C that lands while the helper's process is being started (Popen waits for its exec)
    real = subprocess.Popen
    started = []

    def popen(*args, **kwargs):
        process = real(*args, **kwargs)
        started.append(process)
        signal.raise_signal(signal.SIGINT)
        return process

    monkeypatch.setattr(subprocess, "Popen", popen)
    helper = CompileAside(_touch, str(tmp_path / "mark"))
    with pytest.raises(KeyboardInterrupt):  # the Ctrl-C reaches the run
        numba.njit(lambda x: x + 9)(1)
    helper.close()  # as the run does on its way out
    assert len(started) == 1 and started[0].poll() is not None, "the helper is left running"
