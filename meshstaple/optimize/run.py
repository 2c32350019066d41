"""Run an optimization: explore with an Optuna sampler, refine the best, report the optimum.

Exploration
-----------
Trials are asked from the sampler in batches of ``optimize.batch`` and run
on the sweep's executors (in-process, local processes or Dask,
:func:`meshstaple.sweep.run.make_executor`), each with the config's
``sampling`` section (the cheap precision) and the design's own seed.
Batch :math:`j+1` is asked while batch :math:`j` runs, and the results of
batch :math:`j` are told before batch :math:`j+2` is asked. So when a
batch is asked, the study holds exactly the trials of the batches before
the previous one as finished and the previous batch as running, whatever
the number of workers and whatever order the results arrive in. The
sampler of each batch is seeded from ``sampling.seed`` and the number of
trials in the study (:func:`meshstaple.optimize.study.sampler_seed`).
With the same store contents, seed and batch size, the same trials are
therefore asked with 1, 2 or N workers, and they give the same numbers.

Exploration stops after ``optimize.trials`` evaluated trials, when
``(1 - refine.share) * time_budget`` seconds are spent (the running
batches finish), or after :data:`MAX_INFEASIBLE_STREAK` infeasible draws in
a row. Infeasible draws are not evaluated and not counted.

Resume
------
Every trial is written to the store when it finishes (one transaction). A
Ctrl-C is held while the store is updated (a trial asked and registered, a
result told), so it lands between updates; the driver then marks the trials
it was running failed and queues their points again. A rerun of the same
command loads the study and goes on. Trials left running by a driver on
this host that no longer exists (killed, even by SIGKILL) are marked failed
and their points asked again first; so is a trial the kill left without a
driver's name, when no other driver of the study may be running. Refinement runs
already stored (same design, same samples, same seed) are reused, so a
rerun of a finished optimization only rewrites its report.

Refinement and report: :mod:`meshstaple.optimize.refine`,
:mod:`meshstaple.optimize.surface`, :mod:`meshstaple.optimize.report`.
"""

from __future__ import annotations

import math
import os
import resource
import socket
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from meshstaple.config import Config
from meshstaple.errors import InputError, counted
from meshstaple.interrupts import held_interrupts
from meshstaple.optimize.refine import RaceOutcome, race
from meshstaple.optimize.space import Infeasible, Space
from meshstaple.optimize.study import (TrialRecord, default_store, driver_id, make_sampler, open_study, records,
                                       sampler_seed)
from meshstaple.optimize.surface import SurfaceFit, local_fit
from meshstaple.sweep.run import make_executor

__all__ = ["OptimizeReport", "run_optimize", "default_output"]

MAX_INFEASIBLE_STREAK = 500
ORPHAN_AGE_S = 60.0
STAGED = "meshstaple.staged:"
DRIVERS = "meshstaple.driver:"  # + host:pid: a driver running on the study (None once it has stopped)


def default_output(config: Config) -> Path:
    """``results/<config name>/``."""
    return Path("results") / config.name


@dataclass
class OptimizeReport:
    """What an optimization found, and how.

    Attributes
    ----------
    config : Config
    store : Path
    explored : int
        Evaluated exploration trials in the store.
    ran : int
        Trials evaluated by this run (exploration and refinement).
    infeasible : dict of str to int
        Infeasible draws in the store, by rule.
    failed : int
        Trials whose run failed or whose objective is undefined.
    explore_stop : str
        ``trials``, ``time budget`` or ``constraints``.
    race : RaceOutcome
    fit : SurfaceFit or None
        The local fit over every evaluated design, about the winner.
    best_trial : TrialRecord
        The best exploration trial (biased by the selection; for comparison).
    executor : str
    wall_s, cpu_s : float
        Wall and CPU time of this run (CPU: this process and its local
        worker processes) [s].
    driver_cpu_s : float
        CPU time of this process alone (the sampler, the store, the fits,
        and the trials when they run in-process) [s].
    trial_core_s : float
        Summed wall time of the trials this run evaluated [s].
    written : list of Path
    """

    config: Config
    store: Path
    explored: int = 0
    ran: int = 0
    infeasible: dict = field(default_factory=dict)
    failed: int = 0
    explore_stop: str = "trials"
    race: RaceOutcome = field(default_factory=RaceOutcome)
    fit: SurfaceFit | None = None
    best_trial: TrialRecord | None = None
    executor: str = ""
    wall_s: float = 0.0
    cpu_s: float = 0.0
    driver_cpu_s: float = 0.0
    trial_core_s: float = 0.0
    written: list = field(default_factory=list)

    @property
    def winner(self) -> TrialRecord | None:
        return self.race.winner

    def describe(self) -> str:
        from meshstaple.optimize.report import describe

        return describe(self)


# -- bookkeeping of the study ---------------------------------------------------------

def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def _requeue(study, trials, keys) -> int:
    """Mark running trials failed and ask their points again first.

    A trial stopped before its point was drawn (not every key of ``keys`` in
    its parameters; a kill inside the sampler) is only marked failed.
    """
    from optuna.trial import TrialState

    for t in trials:
        if set(t.params) >= set(keys):
            study.enqueue_trial(dict(t.params), skip_if_exists=False)
        study.tell(t.number, state=TrialState.FAIL)
    return len(trials)


def _driver_alive(driver: str) -> bool:
    """Whether the driver ``host:pid`` may still run (one on another host may: it cannot be checked)."""
    host, _, pid = driver.rpartition(":")
    return host != socket.gethostname() or not pid.isdigit() or _alive(int(pid))


def _orphans(study) -> list:
    """Running trials whose driver is gone.

    A trial names its driver (``host:pid``); one killed between creating a
    trial and naming itself on it leaves a trial without a driver, which is
    an orphan when no other driver registered on the study
    (:data:`DRIVERS`) may still be running, or once it is
    :data:`ORPHAN_AGE_S` old.
    """
    from datetime import datetime

    from optuna.trial import TrialState

    me = driver_id()
    running = [k[len(DRIVERS):] for k, v in study.user_attrs.items() if k.startswith(DRIVERS) and v is not None]
    others = any(_driver_alive(d) for d in running if d != me)
    out = []
    for t in study.get_trials(deepcopy=False, states=(TrialState.RUNNING,)):
        drv = t.user_attrs.get("meshstaple", {}).get("driver")
        if drv is None:
            start = t.datetime_start
            if not others or (start is not None and (datetime.now() - start).total_seconds() > ORPHAN_AGE_S):
                out.append(t)
        elif drv != me and not _driver_alive(drv):
            out.append(t)
    return out


def _counts(study) -> tuple[int, dict, int]:
    """(evaluated exploration trials, infeasible draws by rule, failed evaluations) in the store."""
    explored, failed, infeasible = 0, 0, {}
    for t in study.get_trials(deepcopy=False):
        meta = t.user_attrs.get("meshstaple", {})
        if "infeasible" in meta:
            infeasible[meta["infeasible"]] = infeasible.get(meta["infeasible"], 0) + 1
        if "result" in t.user_attrs:
            explored += meta.get("stage") == "explore"
            failed += t.user_attrs["result"].get("value") is None
    return explored, infeasible, failed


def _result(design, outcome: dict, objective: str) -> dict:
    value, stderr, n = outcome["results"][objective]
    defined = value is not None and math.isfinite(value)
    return {
        "value": float(value) if defined else None,
        "stderr": float(stderr) if defined else None,
        "n": int(n),
        "results": {k: [None if not math.isfinite(v) else v, None if not math.isfinite(s) else s, c]
                    for k, (v, s, c) in outcome["results"].items()},
        "samples": design.config.sampling.samples,
        "seed": design.seed,
        "wall_s": outcome["wall_s"],
        "notes": outcome["notes"],
        "config": design.config.to_raw(),
    }


def _rejected(message: str) -> InputError | None:
    """A run rejected as bad input: None if the design's particle is at fault (infeasible),
    else the config error to stop on."""
    key, _, rule = message.partition(": ")
    return None if key.startswith("particle") else InputError(key, rule)


# -- exploration -------------------------------------------------------------------------

class _Explorer:
    def __init__(self, study, space: Space, pool, report: OptimizeReport, bar, deadline: float):
        self.study, self.space, self.pool, self.report, self.bar = study, space, pool, report, bar
        self.spec = space.spec
        self.dists = space.distributions()
        self.deadline = deadline
        self.streak = 0
        self.untold = {}  # number -> trial: asked by this driver, not yet told
        self.best = None

    def _infeasible(self, trial, rule: str, reason: str) -> None:
        """Tell an infeasible point: pruned, with a positive constraint value (never evaluated)."""
        from optuna.trial import TrialState

        trial.set_user_attr("meshstaple", {"stage": "explore", "infeasible": rule, "reason": reason})
        trial.set_constraint(rule, 1.0)
        self.study.tell(trial, state=TrialState.PRUNED)
        self.report.infeasible[rule] = self.report.infeasible.get(rule, 0) + 1

    def _progress(self) -> None:
        """One more trial on the bar, with the best value so far ± its error and the time budget left."""
        parts = []
        if self.best is not None:
            parts.append(f"best {self.spec.objective} {self.best[0]:.4g} ± {self.best[1]:.2g}")
        if math.isfinite(self.deadline):
            parts.append(f"{max(self.deadline - time.monotonic(), 0):.0f} s of exploration budget left")
        self.bar.set_postfix_str("; ".join(parts), refresh=False)
        self.bar.update(1)

    def room(self) -> int:
        """How many more trials to ask (0: stop asking)."""
        if self.report.explore_stop == "constraints":
            return 0
        if time.monotonic() >= self.deadline:
            self.report.explore_stop = "time budget"
            return 0
        return max(0, self.spec.trials - self.report.explored - len(self.untold))

    def ask(self, size: int) -> list:
        study = self.study
        study.sampler = make_sampler(self.spec, sampler_seed(self.space.config.sampling.seed,
                                                             len(study.get_trials(deepcopy=False))))
        batch = []
        while len(batch) < size:
            if self.streak >= MAX_INFEASIBLE_STREAK:
                self.report.explore_stop = "constraints"
                break
            with held_interrupts():  # a trial is created and registered, or not at all
                trial = study.ask(self.dists)
                d = self.space.design(dict(trial.params))
                if isinstance(d, Infeasible):
                    self._infeasible(trial, d.rule, d.reason)
                    self.streak += 1
                    continue
                self.streak = 0
                trial.set_user_attr("meshstaple", {"stage": "explore", "driver": driver_id(), "design": d.key})
                self.untold[trial.number] = trial
            batch.append((trial, d, self.pool.submit(d.config, f"{d.key}-{trial.number}")))
        return batch

    def collect(self, batch: list) -> None:
        futures = {fut: (trial, d) for trial, d, fut in batch}
        while futures:
            for fut in self.pool.wait(list(futures)):
                trial, d = futures.pop(fut)
                outcome = fut.result()
                with held_interrupts():  # told and unregistered together
                    self._tell(trial, d, outcome)
                    del self.untold[trial.number]

    def _tell(self, trial, d, outcome: dict) -> None:
        from optuna.trial import TrialState

        if "rejected" in outcome:
            err = _rejected(outcome["rejected"])
            if err is not None:
                raise err
            self._infeasible(trial, "particle", outcome["rejected"])
            return
        self.report.explored += 1
        if "error" in outcome:
            trial.set_user_attr("result", {"value": None, "error": outcome["error"].strip().splitlines()[-1]})
            self.study.tell(trial, state=TrialState.FAIL)
            self.report.failed += 1
        else:
            res = _result(d, outcome, self.spec.objective)
            trial.set_user_attr("result", res)
            self.report.ran += 1
            self.report.trial_core_s += res["wall_s"]
            if res["value"] is None:
                self.report.failed += 1
                self.study.tell(trial, state=TrialState.FAIL)
            else:
                self.study.tell(trial, res["value"])
                if self.best is None or self.spec.sign * (res["value"] - self.best[0]) > 0:
                    self.best = (res["value"], res["stderr"])
        self._progress()

    def run(self) -> None:
        current = self.ask(min(self.spec.batch, self.room())) if self.room() else []
        try:
            while current:
                room = self.room()
                nxt = self.ask(min(self.spec.batch, room)) if room else []
                self.collect(current)
                current = nxt
        except BaseException:
            with held_interrupts():
                _requeue(self.study, list(self.untold.values()), self.spec.keys)
            raise


# -- refinement ----------------------------------------------------------------------

def _distinct(recs: list, sign: float) -> list:
    """One record per design (its most precise), best first."""
    best = {}
    for r in recs:
        old = best.get(r.physical)
        if old is None or (r.samples, -r.number) > (old.samples, -old.number):
            best[r.physical] = r
    return sorted(best.values(), key=lambda r: (-sign * r.value, r.physical))


def _fit(space: Space, recs: list, start_values: dict, sign: float, seed: int) -> SurfaceFit | None:
    if not recs:
        return None
    u = np.array([space.to_unit(r.values) for r in recs])
    return local_fit(space, u, [r.value for r in recs], [r.stderr for r in recs], space.to_unit(start_values),
                     sign=sign, seed=seed)


class _Refiner:
    def __init__(self, study, space: Space, pool, report: OptimizeReport, t0: float, log):
        self.study, self.space, self.pool, self.report, self.t0, self.log = study, space, pool, report, t0, log
        self.dists = space.distributions()
        self.stored = {r.design: r for r in records(study, space.spec.keys)}

    def evaluate(self, plan: list) -> list:
        """Run a round's designs; each result is kept as it arrives (``meshstaple.staged:<design>``)
        and added as a trial in plan order once the round is done, so that the trials do not depend
        on the order the workers finish in, and a killed round keeps its finished runs."""
        import optuna

        designs = [self.space.design(values, samples) for values, samples in plan]
        staged = {k[len(STAGED):]: v for k, v in self.study.user_attrs.items() if k.startswith(STAGED)}
        futures = {}
        for (values, _), d in zip(plan, designs):
            if d.key not in self.stored and d.key not in staged:
                futures[self.pool.submit(d.config, f"{d.key}-refine")] = d
        self.log(f"refine: {counted(len(plan), 'candidate')} at {', '.join(str(n) for _, n in plan)} samples per stage "
                 f"({len(futures)} to run, the others are in the store)")
        while futures:
            for fut in self.pool.wait(list(futures)):
                d = futures.pop(fut)
                outcome = fut.result()
                if "results" not in outcome:
                    raise InputError("optimize.refine", f"a candidate failed to run again: "
                                     f"{outcome.get('rejected') or outcome.get('error', '').strip().splitlines()[-1]}")
                staged[d.key] = _result(d, outcome, self.space.spec.objective)
                self.study.set_user_attr(STAGED + d.key, staged[d.key])
                self.report.ran += 1
                self.report.trial_core_s += staged[d.key]["wall_s"]
        for (values, _), d in zip(plan, designs):
            if d.key in self.stored:
                continue
            res = staged[d.key]
            meta = {"stage": "refine", "driver": driver_id(), "design": d.key}
            state = optuna.trial.TrialState.COMPLETE if res["value"] is not None else optuna.trial.TrialState.FAIL
            self.study.add_trial(optuna.trial.create_trial(
                state=state, value=res["value"], params=dict(values), distributions=self.dists,
                user_attrs={"meshstaple": meta, "result": res}))
        self.stored = {r.design: r for r in records(self.study, self.space.spec.keys)}
        return [self.stored[d.key] for d in designs]

    def affordable(self, explore: list):
        budget = self.space.spec.time_budget
        if budget is None:
            return lambda total: True
        per_sample = sum(r.wall_s for r in explore) / max(sum(r.samples for r in explore), 1)

        def check(total: int) -> bool:
            need = total * per_sample / max(getattr(self.pool, "workers", 1), 1)
            return time.monotonic() - self.t0 + need <= budget

        return check


# -- the command ---------------------------------------------------------------------

def _cpu_s() -> tuple[float, float]:
    """(CPU of this process, CPU of this process and its finished children) [s]."""
    own = resource.getrusage(resource.RUSAGE_SELF)
    kids = resource.getrusage(resource.RUSAGE_CHILDREN)
    mine = own.ru_utime + own.ru_stime
    return mine, mine + kids.ru_utime + kids.ru_stime


def run_optimize(
    config: Config,
    store: str | Path | None = None,
    output: str | Path | None = None,
    *,
    workers: int | None = None,
    scheduler: str | None = None,
    dask_local: int | None = None,
    dask_processes: bool = True,
    progress: bool = True,
    write: bool = True,
    scale: float = 1.0,
    log=None,
) -> OptimizeReport:
    """Optimize a config's objective over its ``optimize.space``, resumably.

    Parameters
    ----------
    config : Config
        With an ``optimize`` section.
    store : str or Path, optional
        The Optuna SQLite store; default ``results/<config name>.optuna.sqlite``.
    output : str or Path, optional
        Folder for the best design (YAML, STL), the trials CSV, the figures
        and the optimum as JSON; default ``results/<config name>/``.
    workers, scheduler, dask_local, dask_processes
        The executor, as for :func:`meshstaple.sweep.run.run_sweep`.
    progress : bool
        A progress bar (on a terminal) with the best value ± its error and an ETA.
    write : bool
        Write the outputs (False: only the store).
    scale : float
        Millimetres per config length unit of the exported STL.
    log : callable, optional
        Receives progress lines (plan, refinement rounds).

    Returns
    -------
    OptimizeReport

    Raises
    ------
    InputError
        A bad section or flag, or a store holding another search.
    KeyboardInterrupt
        After stopping the workers; finished trials are kept.
    """
    from tqdm import tqdm

    log = log or (lambda line: None)
    t0, cpu0 = time.monotonic(), _cpu_s()
    space = Space(config)
    spec = space.spec
    make_sampler(spec, 0)  # a sampler whose package is missing fails here, before the store is made
    path = Path(store) if store is not None else default_store(config)
    study = open_study(config, path)
    report = OptimizeReport(config, path)
    study.set_user_attr(DRIVERS + driver_id(), time.time())
    requeued = _requeue(study, _orphans(study), spec.keys)
    report.explored, report.infeasible, report.failed = _counts(study)
    pool = make_executor(workers, scheduler, dask_local, dask_processes, todo=spec.batch)
    report.executor = pool.name
    log(f"optimize {config.name}: {spec.objective} ({spec.direction}) over {', '.join(spec.keys)} with "
        f"{spec.sampler}; {report.explored} of {spec.trials} trials in {path}"
        + (f" ({requeued} unfinished trials asked again)" if requeued else "") + f"; running on {pool.name}")
    explore_time = math.inf if spec.time_budget is None else spec.time_budget * (1.0 - spec.refine.share)
    bar = tqdm(total=spec.trials, initial=min(report.explored, spec.trials), desc=config.name, unit="trial",
               disable=None if progress else True, smoothing=0.1)
    abort = True
    try:
        _Explorer(study, space, pool, report, bar, t0 + explore_time).run()
        bar.close()
        sign = spec.sign
        recs = records(study, spec.keys)
        explore = _distinct([r for r in recs if r.stage == "explore"], sign)
        if not explore:
            raise InputError("optimize.space", "no trial could be evaluated: every point drawn was infeasible "
                                               f"({report.infeasible})")
        report.best_trial = explore[0]
        seed = config.sampling.seed
        candidates = [(dict(r.values), r) for r in explore[:spec.refine.candidates]]
        first_fit = _fit(space, explore, explore[0].values, sign, seed) if spec.refine.rounds else None
        if first_fit is not None:
            values = space.from_unit(space.to_unit(first_fit.location))
            known = {tuple(sorted(v.items())) for v, _ in candidates}
            if tuple(sorted(values.items())) not in known and not isinstance(space.design(values), Infeasible):
                match = next((r for r in explore if r.physical == tuple(sorted(values.items()))), None)
                candidates.insert(0, (values, match))
        refiner = _Refiner(study, space, pool, report, t0, log)
        report.race = race(candidates, refiner.evaluate, spec.refine, sign, refiner.affordable(explore))
        everything = _distinct(records(study, spec.keys), sign)
        report.fit = _fit(space, everything, report.race.winner.values, sign, seed)
        abort = False
    finally:
        bar.close()
        pool.close(abort)
        with held_interrupts():
            study.set_user_attr(DRIVERS + driver_id(), None)
        report.wall_s = time.monotonic() - t0
        cpu1 = _cpu_s()
        report.driver_cpu_s, report.cpu_s = cpu1[0] - cpu0[0], cpu1[1] - cpu0[1]
    from meshstaple.optimize.report import json_ready, optimum_dict, write_outputs

    study.set_user_attr("meshstaple.optimum", json_ready(optimum_dict(report)))
    if write:
        report.written = write_outputs(report, study, Path(output) if output is not None else default_output(config),
                                       scale=scale)
    return report

