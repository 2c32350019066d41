"""meshstaple optimize end to end: a trial equals meshstaple run, same trials with 1 or 2 workers,
resume after SIGKILL, the written design, the figures, the samplers."""

import csv
import json
import math
import os
import signal
import socket
import sqlite3
import subprocess
import sys
import time

import pytest
import yaml

from meshstaple.cli import main
from meshstaple.config import load_config, parse_config
from meshstaple.model.pipeline import run_config
from meshstaple.optimize.run import DRIVERS, _orphans, _requeue, run_optimize
from meshstaple.optimize.space import Infeasible, Space
from meshstaple.optimize.study import load_problem, records
from meshstaple.plots.optimize import plot_store
from meshstaple.sweep.grid import crossing_legs

CONFIG = {
    "particle": {"kind": "staple", "crown": 1.0, "diameter": 0.035},
    "model": {"outputs": ["v_ex", "phi", "p_v", "p_e", "p_et", "p_t", "phi_t"]},
    "sampling": {"samples": 3000, "seed": 5},
    "optimize": {"objective": "phi_t", "space": {"particle.angle": [30, 110], "particle.leg": [0.2, 1.2]},
                 "constraints": ["crossing_legs"], "trials": 16, "batch": 4, "startup": 6,
                 "refine": {"candidates": 2, "target_rse": 0.03, "rounds": 2}},
}


def write_config(folder, raw, name="opt"):
    path = folder / f"{name}.yaml"
    path.write_text(yaml.safe_dump(raw))
    return path


def trial_table(store):
    """(number, state, params, value, stderr) of every trial, in order."""
    study, _ = load_problem(store)
    return [(t.number, t.state.name, dict(t.params), t.value, t.user_attrs.get("result", {}).get("stderr"))
            for t in study.get_trials(deepcopy=False)]


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    """An uninterrupted run, in this process."""
    folder = tmp_path_factory.mktemp("ref")
    path = write_config(folder, CONFIG)
    report = run_optimize(load_config(path), folder / "ref.optuna.sqlite", folder / "out", workers=1, progress=False)
    plot_store(report.store, folder / "out")  # as meshstaple optimize does
    return path, report


def test_reference_run(reference):
    _, report = reference
    trials = CONFIG["optimize"]["trials"]
    assert report.explored == trials and report.ran >= trials and report.failed == 0
    assert report.explore_stop == "trials"
    assert report.race.rounds and report.race.stop in ("separated", "rounds", "max_samples")
    w = report.race.winner
    assert w.stage == "refine" and w.samples > CONFIG["sampling"]["samples"]
    assert "optimum: phi_t = " in report.describe()


def test_a_trial_equals_meshstaple_run_of_its_design(reference):
    _, report = reference
    study, _ = load_problem(report.store)
    recs = records(study, ("particle.angle", "particle.leg"))
    for rec in (next(r for r in recs if r.stage == "explore"), next(r for r in recs if r.stage == "refine")):
        again = run_config(parse_config(rec.config))
        assert again.seed == rec.seed
        for name, (value, stderr, n) in rec.results.items():
            est = again.results[name]
            assert (est.value, est.stderr, est.n_samples) == (value, stderr, n), name


def test_the_seed_comes_from_the_design(reference):
    path, report = reference
    space = Space(load_config(path))
    study, _ = load_problem(report.store)
    rec = records(study, space.spec.keys)[3]
    design = space.design(rec.values)
    assert design.seed == rec.seed and design.key == rec.design
    # the sweep's policy: the same design in a sweep grid gets the same seed
    from meshstaple.sweep.grid import design_config, design_seed
    assert design_seed(5, design_config(space.config, rec.values)) == rec.seed


def test_best_design_runs_and_exports(reference, tmp_path):
    _, report = reference
    out = report.store.parent / "out"
    best = out / "opt-best.yaml"
    assert best.is_file() and (out / "opt-best.stl").stat().st_size > 0
    js = tmp_path / "best.json"
    assert main(["run", str(best), "--json", str(js)]) == 0
    ran = json.loads(js.read_text())["results"]
    w = report.race.winner
    for name, (value, stderr, n) in w.results.items():
        assert (ran[name]["value"], ran[name]["stderr"], ran[name]["n_samples"]) == (value, stderr, n)
    assert main(["export", str(best), "-o", str(tmp_path / "best.3mf"), "--scale", "12.7"]) == 0
    rows = (out / "opt-trials.csv").read_text().strip().splitlines()
    study, _ = load_problem(report.store)
    assert len(rows) == 1 + len(study.trials)
    assert rows[0].startswith("number,state,stage,infeasible,particle.angle,particle.leg,phi_t,phi_t_stderr")
    optimum = json.loads((out / "opt-optimum.json").read_text())
    assert optimum["winner"]["value"] == w.value and optimum["refinement"]["stop"] == report.race.stop
    # the winner and the runner-up carry their wall time, the trials CSV's
    wall = {row["number"]: float(row["wall_s"]) for row in csv.DictReader(rows) if row["wall_s"]}
    for place in ("winner", "runner_up"):
        e = optimum[place]
        assert e["wall_s"] > 0 and e["wall_s"] == wall[str(e["trial"])], place
    for fig in ("history", "parallel", "slices", "map"):
        assert (out / f"opt-{fig}.png").stat().st_size > 10000


def test_constraints_apply_before_evaluation(reference):
    path, report = reference
    study, _ = load_problem(report.store)
    space = Space(load_config(path))
    pruned = [t for t in study.trials if t.state.name == "PRUNED"]
    assert pruned and sum(report.infeasible.values()) == len(pruned)
    for t in study.trials:
        legs_cross = crossing_legs(parse_config({"particle": {"angle": t.params["particle.angle"],
                                                              "leg": t.params["particle.leg"]}}))
        assert legs_cross == (t.state.name == "PRUNED")
        assert ("result" in t.user_attrs) == (not legs_cross)
        assert t.constraints == ({"crossing_legs": 1.0} if legs_cross else {})
    assert space.spec.constraints == ("crossing_legs",)


def test_rerun_resumes_with_nothing_to_do(reference):
    path, report = reference
    again = run_optimize(load_config(path), report.store, report.store.parent / "again", workers=1, progress=False)
    assert again.ran == 0 and again.explored == CONFIG["optimize"]["trials"]
    assert again.race.winner == report.race.winner
    assert again.fit == report.fit


def test_same_trials_with_two_workers(reference, tmp_path):
    """Local processes and a Dask cluster ask the same trials and get the same numbers."""
    path, report = reference
    two = run_optimize(load_config(path), tmp_path / "two.optuna.sqlite", tmp_path / "two", workers=2,
                       progress=False, write=False)
    assert two.executor == "2 local processes"
    assert trial_table(two.store) == trial_table(report.store)
    assert two.race.winner.value == report.race.winner.value
    dask = run_optimize(load_config(path), tmp_path / "dask.optuna.sqlite", tmp_path / "dask", dask_local=2,
                        dask_processes=False, progress=False, write=False)
    assert trial_table(dask.store) == trial_table(report.store)


def test_store_of_another_search_is_refused(reference, tmp_path, capsys):
    path, report = reference
    other = dict(CONFIG, optimize={**CONFIG["optimize"], "objective": "p_t"})
    code = main(["optimize", str(write_config(tmp_path, other)), "--store", str(report.store)])
    err = capsys.readouterr().err
    assert code == 2 and err.startswith("meshstaple: error: --store:") and "objective" in err


def test_plot_recognises_an_optuna_store(reference, tmp_path, capsys):
    _, report = reference
    assert main(["plot", str(report.store), "-o", str(tmp_path / "figs")]) == 0
    assert sorted(p.name for p in (tmp_path / "figs").iterdir()) == [
        "opt-history.png", "opt-map.png", "opt-parallel.png", "opt-slices.png"]


def count_complete(store):
    if not store.exists():
        return 0
    try:
        db = sqlite3.connect(f"file:{store}?mode=ro", uri=True, timeout=5)
        try:
            return db.execute("SELECT COUNT(*) FROM trials WHERE state = 'COMPLETE'").fetchone()[0]
        finally:
            db.close()
    except sqlite3.DatabaseError:
        return 0


def _as_from_a_terminal():
    # a job started in the background by a non-interactive shell inherits SIGINT ignored;
    # a terminal's Ctrl-C reaches a process whose SIGINT has its default action
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def _start_and_stop(cmd, store, at_least: int, sig):
    """Start the command, send ``sig`` to its process group once ``at_least`` trials are finished."""
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True,
                            preexec_fn=_as_from_a_terminal)
    t0 = time.monotonic()
    while count_complete(store) < at_least:
        assert proc.poll() is None, proc.communicate()
        assert time.monotonic() - t0 < 120, "no trial finished"
        time.sleep(0.02)
    os.killpg(proc.pid, sig)
    out, err = proc.communicate(timeout=120)
    return proc.returncode, err


def test_ctrl_c_then_sigkill_then_resume_keeps_every_finished_trial(tmp_path):
    raw = dict(CONFIG, sampling={"samples": 20000, "seed": 8},
               optimize={**CONFIG["optimize"], "trials": 24, "refine": {"rounds": 0}})
    path = write_config(tmp_path, raw, "kill")
    store = tmp_path / "kill.optuna.sqlite"
    cmd = [sys.executable, "-m", "meshstaple.cli", "optimize", str(path), "--store", str(store),
           "-o", str(tmp_path / "out"), "--workers", "1"]
    # Ctrl-C: exit 130, the running trials failed and their points queued again, nothing left running
    code, err = _start_and_stop(cmd, store, 4, signal.SIGINT)
    assert code == 130 and "interrupted; finished results are kept" in err, err
    table = trial_table(store)
    assert not [t for t in table if t[1] == "RUNNING"]
    assert [t for t in table if t[1] == "FAIL"] and [t for t in table if t[1] == "WAITING"]
    # SIGKILL mid-batch: the trials it was running stay RUNNING in the store
    code, _ = _start_and_stop(cmd, store, len([t for t in table if t[1] == "COMPLETE"]) + 8, signal.SIGKILL)
    assert code == -signal.SIGKILL
    before = [t for t in trial_table(store) if t[1] == "COMPLETE"]
    assert 12 <= len(before) < 24
    assert any(t[1] == "RUNNING" for t in trial_table(store)), "the kill should land mid-batch"
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    assert "unfinished trials asked again" in done.stdout
    for name in ("kill-best.yaml", "kill-best.stl", "kill-trials.csv", "kill-history.png", "kill-map.png"):
        assert (tmp_path / "out" / name).is_file(), name
    after = trial_table(store)
    assert [t for t in after if t[0] in {b[0] for b in before}] == before
    assert not [t for t in after if t[1] in ("RUNNING", "WAITING")]
    study, _ = load_problem(store)
    explored = [t for t in study.trials if t.user_attrs.get("meshstaple", {}).get("stage") == "explore"
                and "result" in t.user_attrs]
    assert len(explored) == 24
    # the points left running by the interrupt and the kill were asked again: each has a finished twin
    # (a trial the kill stopped inside the sampler, before its point was drawn, has no point to ask again)
    finished = {tuple(sorted(t[2].items())) for t in after if t[1] == "COMPLETE"}
    drawn = set(raw["optimize"]["space"])
    unmatched = [t for t in after if t[1] == "FAIL" and set(t[2]) == drawn and tuple(sorted(t[2].items())) not in finished]
    assert not unmatched, after
    assert len([t for t in after if t[1] == "FAIL" and set(t[2]) != drawn]) <= 1, after


def test_a_ctrl_c_just_after_a_trial_is_created_leaves_nothing_running(tmp_path, monkeypatch):
    # the window of the Ctrl-C test above, hit on purpose: the signal arrives as study.ask returns
    import optuna

    config = load_config(write_config(tmp_path, CONFIG))
    space = Space(config)
    real_ask = optuna.study.Study.ask
    asked = []

    def ask(self, *args, **kwargs):
        trial = real_ask(self, *args, **kwargs)
        asked.append(trial.number)
        if len(asked) >= 6 and not isinstance(space.design(dict(trial.params)), Infeasible):
            signal.raise_signal(signal.SIGINT)  # a feasible trial, the sixth asked or later
        return trial

    monkeypatch.setattr(optuna.study.Study, "ask", ask)
    store = tmp_path / "s.optuna.sqlite"
    with pytest.raises(KeyboardInterrupt):
        run_optimize(config, store, tmp_path / "out", workers=1, progress=False, write=False)
    table = {t[0]: t for t in trial_table(store)}
    assert not [t for t in table.values() if t[1] == "RUNNING"]
    assert table[asked[-1]][1] == "FAIL" and table[asked[-1]][2], "the trial being asked is failed, its point kept"
    waiting = [t for t in table.values() if t[1] == "WAITING"]
    assert len(waiting) == len([t for t in table.values() if t[1] == "FAIL"])


def _running_trial(tmp_path, drivers: dict):
    """A study with one running trial that names no driver, and ``drivers`` registered on it."""
    import optuna

    tmp_path.mkdir()
    study = optuna.create_study(storage=f"sqlite:///{tmp_path / 'o.sqlite'}")
    study.ask()
    for driver, started in drivers.items():
        study.set_user_attr(DRIVERS + driver, started)
    return study


def test_a_trial_without_its_driver_is_an_orphan_once_no_other_driver_runs(tmp_path):
    gone = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"], capture_output=True,
                          text=True, check=True).stdout.strip()
    host = socket.gethostname()
    assert len(_orphans(_running_trial(tmp_path / "a", {}))) == 1
    assert len(_orphans(_running_trial(tmp_path / "b", {f"{host}:{gone}": 1.0}))) == 1
    assert len(_orphans(_running_trial(tmp_path / "c", {f"{host}:{os.getppid()}": None}))) == 1  # stopped
    # another driver may still be running: the trial may be its own, for ORPHAN_AGE_S
    assert _orphans(_running_trial(tmp_path / "d", {f"{host}:{os.getppid()}": 1.0})) == []
    assert _orphans(_running_trial(tmp_path / "e", {f"elsewhere.invalid:{gone}": 1.0})) == []


def test_requeue_asks_a_drawn_point_again_and_only_fails_an_undrawn_one(tmp_path):
    import optuna

    study = _running_trial(tmp_path / "s", {})  # a trial whose point was never drawn
    drawn = study.ask({"particle.angle": optuna.distributions.FloatDistribution(30, 110)})
    assert _requeue(study, _orphans(study), ("particle.angle",)) == 2
    table = [(t.state.name, t.params) for t in study.get_trials()]
    assert table[:2] == [("FAIL", {}), ("FAIL", drawn.params)]
    assert [t.system_attrs.get("fixed_params") for t in study.get_trials(states=(optuna.trial.TrialState.WAITING,))] \
        == [drawn.params]


SAMPLER_CASE = {
    "particle": {"kind": "staple", "crown": 1.0, "diameter": 0.035},
    "model": {"outputs": ["v_ex", "phi", "p_v", "phi_t"]},
    "sampling": {"samples": 2000, "seed": 2},
    "optimize": {"objective": "v_ex", "direction": "minimize", "trials": 12, "batch": 3, "startup": 4,
                 "space": {"particle.angle": [30, 120], "particle.leg": [0.2, 0.8], "particle.twist": [0, 90]},
                 "refine": {"rounds": 1, "candidates": 2, "target_rse": 0.005}},
}


@pytest.mark.parametrize("sampler", ["tpe", "cmaes", "random", "gp"])
def test_samplers_minimize(tmp_path, sampler, capsys):
    raw = dict(SAMPLER_CASE, optimize={**SAMPLER_CASE["optimize"], "sampler": sampler})
    path = write_config(tmp_path, raw)
    if sampler == "gp":
        try:
            import torch  # noqa: F401
        except ImportError:
            assert main(["optimize", str(path), "--store", str(tmp_path / "s.sqlite"), "--workers", "1"]) == 2
            assert "optimize.sampler: gp needs PyTorch: pip install 'meshstaple[gp]'" in capsys.readouterr().err
            return
    report = run_optimize(load_config(path), tmp_path / "s.optuna.sqlite", tmp_path / "out", workers=1,
                          progress=False, write=False)
    assert report.explored == 12
    study, _ = load_problem(report.store)
    explored = records(study, report.config.optimize.keys)
    # an objective of the V_ex stage: the outputs of that stage only, no throw-bounce-tangle run
    assert all(set(r.results) == {"v_ex", "phi"} for r in explored)
    # minimizing: the winner is at or below every exploration trial within the noise
    w = report.race.winner
    assert all(w.value <= r.value + 3 * math.hypot(w.stderr, r.stderr) for r in explored)
