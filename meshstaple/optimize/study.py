"""The Optuna study of an optimization: its SQLite store, its sampler, its trial records.

Store
-----
One SQLite file (``results/<config name>.optuna.sqlite`` by default) holds one
Optuna study named :data:`STUDY_NAME`, in Optuna's RDB schema, in WAL mode
(``synchronous=NORMAL``: a committed trial survives the death of the process,
even by SIGKILL). Study user attributes record what the study searches:

``meshstaple.problem``
    The objective, direction, space and constraints, and the base design
    (particle and model sections, less ``model.outputs``, with the space's
    keys left out) with the base seed. A rerun with another problem is
    refused, so a store never mixes two searches.
``meshstaple.name``, ``meshstaple.config``
    The config's name and its sections, for ``meshstaple plot STORE``.
``meshstaple.optimum``
    The last report (:func:`meshstaple.optimize.report.optimum_dict`).
``meshstaple.staged:<config hash>``
    A refinement run's result, kept as it arrives; it becomes a trial when
    its round is done (:mod:`meshstaple.optimize.run`).

Trials
------
Each trial carries two user attributes:

``meshstaple``
    ``{"stage": "explore" | "refine", "driver": "host:pid", "design": config hash}``
    (plus ``"infeasible": rule, "reason"`` for a point never evaluated).
``result``
    What the evaluation gave: ``value``, ``stderr``, ``n`` of the objective,
    every output's ``[value, stderr, n]``, ``samples``, ``seed``,
    ``wall_s``, ``notes`` and the design's ``config`` (particle, model and
    sampling sections as run: ``meshstaple run`` on them gives the same
    numbers).

Infeasible points are PRUNED trials with a positive constraint value
(``Trial.set_constraint``), so that TPE ranks them below every feasible
trial. A trial whose objective is undefined or whose run failed is FAIL.
Refinement evaluations are added as finished trials (``Study.add_trial``).
"""

from __future__ import annotations

import json
import os
import socket
import warnings
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from meshstaple.errors import InputError

__all__ = ["STUDY_NAME", "TrialRecord", "store_errors", "default_store", "open_study", "make_sampler", "records", "driver_id",
           "is_optuna_store", "load_problem"]

STUDY_NAME = "meshstaple"
PROBLEM = "meshstaple.problem"


def default_store(config) -> Path:
    """``results/<config name>.optuna.sqlite``."""
    return Path("results") / f"{config.name}.optuna.sqlite"


def driver_id() -> str:
    """``host:pid`` of this process, written on the trials it asks."""
    return f"{socket.gethostname()}:{os.getpid()}"


def _quiet_optuna():
    import optuna

    # ERROR: Optuna's warnings are log lines, not Python warnings (a broken store logs SQL before failing)
    optuna.logging.set_verbosity(optuna.logging.ERROR)
    warnings.filterwarnings("ignore", category=optuna.exceptions.ExperimentalWarning)
    return optuna


def _storage(path: Path):
    optuna = _quiet_optuna()
    from sqlalchemy import event

    def pragmas(dbapi_connection, _record):
        cur = dbapi_connection.cursor()
        cur.execute("PRAGMA journal_mode=WAL")
        cur.execute("PRAGMA synchronous=NORMAL")
        cur.close()

    storage = optuna.storages.RDBStorage(f"sqlite:///{path.resolve()}",
                                         engine_kwargs={"connect_args": {"timeout": 60}})
    event.listen(storage.engine, "connect", pragmas)
    storage.engine.dispose()  # later connections get the pragmas
    return storage


@contextmanager
def store_errors(path):
    """The errors of a foreign or corrupt Optuna store as one :class:`InputError` naming it.

    Optuna reads its SQLite file through SQLAlchemy, lazily: a broken table
    may surface at any read, so the commands that read a store run inside
    this guard.
    """
    import sqlite3

    from optuna.exceptions import StorageInternalError
    from sqlalchemy.exc import SQLAlchemyError

    try:
        yield
    except (SQLAlchemyError, sqlite3.DatabaseError, StorageInternalError) as exc:
        cause = getattr(exc, "orig", None) or exc.__cause__ or exc.__context__ or exc
        first = str(getattr(cause, "orig", None) or cause).splitlines()[0]
        raise InputError(str(path), f"not a meshstaple Optuna store, or a corrupt one: {first}") from None
    except RuntimeError as exc:  # Optuna's check of its table schema's version
        if "schema" not in str(exc):
            raise
        raise InputError(str(path), f"an Optuna store of another schema: {str(exc).splitlines()[0]}") from None


def is_optuna_store(path) -> bool:
    """Whether a file is an SQLite database with Optuna's ``studies`` table."""
    import sqlite3

    path = Path(path)
    if not path.is_file():
        return False
    try:
        db = sqlite3.connect(f"file:{path}?mode=ro", uri=True)
        try:
            return db.execute("SELECT 1 FROM sqlite_master WHERE type='table' AND name='studies'").fetchone() is not None
        finally:
            db.close()
    except sqlite3.DatabaseError:
        return False


def _problem(config) -> dict:
    spec = config.optimize
    raw = config.to_dict()
    base = {"particle": dict(raw["particle"]), "model": dict(raw["model"])}
    base["model"].pop("outputs", None)
    for key in spec.keys:
        section, _, leaf = key.partition(".")
        base[section].pop(leaf, None)
    return json.loads(json.dumps({**spec.fingerprint(), "base": base, "seed": config.sampling.seed}, default=list))


def open_study(config, path: str | Path):
    """Create or load the study of a config's optimization in an SQLite store.

    Raises
    ------
    InputError
        The store holds a study of another problem (named ``--store``), or
        is not an Optuna store.
    """
    optuna = _quiet_optuna()
    path = Path(path)
    if path.exists() and not is_optuna_store(path):
        raise InputError(str(path), "is not an Optuna store (a sweep store? pass another --store)")
    if path.is_dir():
        raise InputError(str(path), "is a folder; a store is one SQLite file")
    path.parent.mkdir(parents=True, exist_ok=True)
    spec = config.optimize
    with store_errors(path):
        study = optuna.create_study(storage=_storage(path), study_name=STUDY_NAME, load_if_exists=True,
                                    direction=spec.direction)
        problem = _problem(config)
        stored = study.user_attrs.get(PROBLEM)
        if stored is None:
            study.set_user_attr(PROBLEM, problem)
            study.set_user_attr("meshstaple.name", config.name)
        elif stored != problem:
            changed = sorted(k for k in set(stored) | set(problem) if stored.get(k) != problem.get(k))
            differ = "differs" if len(changed) == 1 else "differ"
            raise InputError("--store", f"{path} holds another search (its {' and '.join(changed)} {differ}); "
                                        "pass another --store or delete it")
        study.set_user_attr("meshstaple.config", json.loads(json.dumps(
            {**config.to_raw(), "optimize": _spec_raw(spec)}, default=list)))
    return study


def _spec_raw(spec) -> dict:
    space = {d.key: {"range": [d.low, d.high], "log": d.log} if d.log else [d.low, d.high] for d in spec.space}
    return {"objective": spec.objective, "direction": spec.direction, "space": space,
            "constraints": list(spec.constraints), "trials": spec.trials, "time_budget": spec.time_budget,
            "sampler": spec.sampler, "batch": spec.batch, "startup": spec.startup,
            "refine": dict(spec.refine.__dict__)}


def load_problem(path: str | Path) -> tuple:
    """(study, stored config mapping) of an existing store, for plots and reports."""
    optuna = _quiet_optuna()
    if not is_optuna_store(path):
        raise InputError(str(path), "is not an Optuna store")
    with store_errors(path):
        try:
            study = optuna.load_study(study_name=STUDY_NAME, storage=_storage(Path(path)))
        except KeyError:
            raise InputError(str(path), f"holds no meshstaple study ({STUDY_NAME!r})") from None
        return study, study.user_attrs.get("meshstaple.config", {})


def sampler_seed(base_seed: int, n_trials: int) -> int:
    """The sampler's seed for the batch asked after ``n_trials`` trials: a ``SeedSequence`` child."""
    return int(np.random.SeedSequence(int(base_seed), spawn_key=(0x6F7074, int(n_trials))).generate_state(1)[0])


def make_sampler(spec, seed: int):
    """The Optuna sampler ``optimize.sampler`` names, seeded.

    ``tpe``: multivariate TPE with the constant liar (the running trials of a
    batch count as bad, so a batch spreads out); ``cmaes``: CMA-ES;
    ``gp``: Gaussian-process Bayesian optimization (needs PyTorch);
    ``random``: uniform sampling.
    """
    optuna = _quiet_optuna()
    s = optuna.samplers
    if spec.sampler == "tpe":
        return s.TPESampler(seed=seed, n_startup_trials=spec.startup, multivariate=True, constant_liar=True)
    if spec.sampler == "cmaes":
        try:
            import cmaes  # noqa: F401
        except ImportError:
            raise InputError("optimize.sampler", "cmaes needs the cmaes package: pip install cmaes") from None
        return s.CmaEsSampler(seed=seed, n_startup_trials=spec.startup, independent_sampler=s.RandomSampler(seed=seed))
    if spec.sampler == "gp":
        try:
            import torch  # noqa: F401
        except ImportError:
            raise InputError("optimize.sampler", "gp needs PyTorch: pip install 'meshstaple[gp]'") from None
        return s.GPSampler(seed=seed, n_startup_trials=spec.startup)
    return s.RandomSampler(seed=seed)


@dataclass(frozen=True)
class TrialRecord:
    """One evaluated trial, as stored.

    Attributes
    ----------
    number : int
        Optuna's trial number.
    stage : str
        ``explore`` or ``refine``.
    values : dict
        The space's values.
    value, stderr : float
        The objective and its standard error (NaN if undefined).
    n : int
        Samples behind the objective.
    samples : int
        ``sampling.samples`` of the run.
    seed : int
    wall_s : float
    design : str
        Config hash of the design as run.
    results : dict
        Every output: ``[value, stderr, n]``.
    config : dict
        The design's sections as run.
    """

    number: int
    stage: str
    values: dict
    value: float
    stderr: float
    n: int
    samples: int
    seed: int
    wall_s: float
    design: str
    results: dict
    config: dict

    @property
    def physical(self) -> tuple:
        """The design without its sampling settings (same point of the space)."""
        return tuple(sorted(self.values.items()))


def records(study, keys) -> list[TrialRecord]:
    """Every evaluated trial of a study (finished with a result), in trial order."""
    out = []
    for t in study.get_trials(deepcopy=False):
        res = t.user_attrs.get("result")
        if res is None or res.get("value") is None:
            continue
        meta = t.user_attrs.get("meshstaple", {})
        out.append(TrialRecord(t.number, meta.get("stage", "explore"), {k: t.params[k] for k in keys},
                               float(res["value"]), float(res["stderr"]), int(res["n"]), int(res["samples"]),
                               int(res["seed"]), float(res["wall_s"]), meta.get("design", ""), res["results"],
                               res["config"]))
    return out
