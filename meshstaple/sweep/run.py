"""Run a sweep: every unfinished design, locally or on Dask, into the store.

Execution
---------
``workers=1``
    In the calling process, one design after the other.
``workers=N`` (default: all cores)
    A ``concurrent.futures.ProcessPoolExecutor`` of N spawned processes,
    each limited to one numba thread (each runs its own design). At most
    2N designs are queued at a time, so an interrupt has little to cancel.
``scheduler="tcp://host:port"`` or ``dask_local=N``
    A Dask distributed cluster (an existing scheduler, or a LocalCluster of
    N one-thread worker processes). Dask is imported only here.

Every executor runs the same :func:`run_design` on the same design
configs, whose seeds come from the designs themselves
(:mod:`meshstaple.sweep.grid`), and the Monte Carlo kernels give the same
numbers for a seed whatever the threads: the stored rows are identical
whichever executor ran them, in whatever order.

The driver alone writes the store, one transaction per finished design, as
results arrive. Designs already in the store (same config hash) are not run
again, so a killed sweep resumes where it stopped; a design is looked up
again just before it is queued, so two sweeps on one store share the work
(a design both started is stored once). On Ctrl-C the queued
designs are cancelled, the workers are stopped (the designs they were
running are lost, nothing partial is written) and ``KeyboardInterrupt``
propagates with every finished row kept.
"""

from __future__ import annotations

import json
import os
import time
import traceback
from dataclasses import dataclass, field, replace
from pathlib import Path

from meshstaple.config import Config
from meshstaple.errors import InputError, counted
from meshstaple.model.outputs import PICKUP_OUTPUTS
from meshstaple.sweep.grid import Grid, expand
from meshstaple.sweep.store import Store, design_row

__all__ = ["SweepReport", "run_sweep", "run_design", "default_store", "plan_sweep", "make_executor", "results"]

WORKER_ENV = {"NUMBA_NUM_THREADS": "1", "OMP_NUM_THREADS": "1"}


def default_store(config: Config) -> Path:
    """``results/<config name>.sqlite``."""
    return Path("results") / f"{config.name}.sqlite"


def _limit_threads() -> None:
    import numba

    numba.set_num_threads(1)


def run_design(config: Config, one_thread: bool = True) -> dict:
    """Run one design; never raises for a design's own failure.

    The ``pickup_*`` outputs come from the pick-up test
    (:func:`meshstaple.bundle.run.pickup_estimates`, the config's
    ``pickup:`` section, its seed for every design), the others from
    :func:`meshstaple.model.pipeline.run_config`; a design asks for either
    or both.

    Returns
    -------
    dict
        ``{"results": {name: (value, stderr, n)}, "samples", "seed", "wall_s",
        "backend", "version", "notes"}``; or ``{"rejected": message}`` when
        the design is an invalid input; or ``{"error": traceback}``.
    """
    from meshstaple import __version__
    from meshstaple.model.pipeline import run_config

    if one_thread:
        _limit_threads()
    picked = [o for o in config.model.outputs if o in PICKUP_OUTPUTS]
    rest = tuple(o for o in config.model.outputs if o not in PICKUP_OUTPUTS)
    out = {"results": {}, "samples": 0, "seed": config.sampling.seed, "wall_s": 0.0, "backend": "capsule",
           "version": __version__, "notes": []}
    try:
        if rest:
            result = run_config(replace(config, model=replace(config.model, outputs=rest)))
            out.update(results={k: (e.value, e.stderr, e.n_samples) for k, e in result.results.items()},
                       samples=result.samples, seed=result.seed, wall_s=result.wall_s, backend=result.backend,
                       version=result.version, notes=list(result.notes))
        if picked:
            from meshstaple.bundle.run import pickup_estimates
            from meshstaple.particle.kinds import build_particle

            t0 = time.perf_counter()
            found = pickup_estimates(build_particle(config.particle, config.base_dir), config.pickup, picked,
                                     config.model.crossing)
            out["results"].update({k: (e.value, e.stderr, e.n_samples) for k, e in found.items()})
            out["samples"] += config.pickup.bundles * config.pickup.particles
            out["wall_s"] += time.perf_counter() - t0
            if not rest:
                out["seed"] = config.pickup.seed
    except InputError as exc:
        return {"rejected": str(exc)}
    except Exception:  # a bug or a numerical failure: reported, the sweep goes on
        return {"error": traceback.format_exc(limit=-3)}
    return out


def _exit_with_parent() -> None:
    """Exit as soon as the driver process dies (even by SIGKILL)."""
    import multiprocessing
    import threading
    from multiprocessing.connection import wait

    parent = multiprocessing.parent_process()
    if parent is None:
        return

    def watch():
        wait([parent.sentinel])
        os._exit(1)

    threading.Thread(target=watch, name="meshstaple-parent-watch", daemon=True).start()


def _init_worker() -> None:
    import signal
    import sys

    from meshstaple._kernels.compiling import MESSAGE, announce_compiles

    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the driver handles Ctrl-C
    # numba is imported by now: a changed NUMBA_NUM_THREADS would make its next compile (numba
    # re-reads the environment then) fail, as it did on a fresh install; set_num_threads does the job
    os.environ.update({k: v for k, v in WORKER_ENV.items() if k != "NUMBA_NUM_THREADS"})
    _limit_threads()
    _exit_with_parent()
    # a first sweep compiles in its workers, each once: say so there (stderr is the driver's)
    announce_compiles(lambda: print(f"meshstaple: worker {os.getpid()}: {MESSAGE}", file=sys.stderr, flush=True))


# -- executors ------------------------------------------------------------------
#
# Every executor offers submit(config, key) -> future (key: unique among the
# futures in flight), wait(futures) -> the finished ones (at least one) and
# close(abort); ``workers`` is how many designs run at once, ``window`` how
# many to keep queued. The sweep and
# the optimizer drive them alike.


class _Serial:
    name = "in-process"
    workers = 1
    window = 1

    def submit(self, config: Config, key: str):
        from concurrent.futures import Future

        fut = Future()
        fut.set_result(run_design(config, one_thread=False))
        return fut

    def wait(self, futures):
        return set(futures)

    def close(self, abort: bool) -> None:
        pass


class _Processes:
    def __init__(self, workers: int):
        import multiprocessing
        from concurrent.futures import ProcessPoolExecutor

        self.name = f"{workers} local processes"
        self.workers = workers
        self.window = 2 * workers
        self._pending = set()
        self._executor = ProcessPoolExecutor(max_workers=workers, mp_context=multiprocessing.get_context("spawn"),
                                             initializer=_init_worker)

    def submit(self, config: Config, key: str):
        fut = self._executor.submit(run_design, config)
        self._pending.add(fut)
        return fut

    def wait(self, futures):
        from concurrent.futures import FIRST_COMPLETED, wait

        done, _ = wait(futures, return_when=FIRST_COMPLETED)
        self._pending -= done
        return done

    def close(self, abort: bool) -> None:
        if abort:
            for fut in self._pending:
                fut.cancel()
            terminate = getattr(self._executor, "terminate_workers", None)  # Python >= 3.14
            if terminate is not None:
                terminate()
            else:
                for proc in list((getattr(self._executor, "_processes", None) or {}).values()):
                    proc.terminate()
        self._executor.shutdown(wait=True, cancel_futures=True)


class _Dask:
    def __init__(self, scheduler: str | None = None, n_local: int | None = None, processes: bool = True):
        try:
            from dask.distributed import Client, LocalCluster
        except ImportError:
            raise InputError("--scheduler" if scheduler else "--dask-local",
                             "needs Dask: pip install 'dask[distributed]'") from None
        self.cluster = None
        self._futures = []
        if scheduler:
            try:
                self.client = Client(scheduler, timeout="20s")
            except (OSError, TimeoutError, ValueError, TypeError) as exc:  # unreachable, or not an address
                raise InputError("--scheduler", f"cannot reach {scheduler}: {exc}") from None
            self.name = f"Dask scheduler {scheduler}"
        else:
            extra = {"env": dict(WORKER_ENV)} if processes else {}
            self.cluster = LocalCluster(n_workers=n_local, threads_per_worker=1, processes=processes,
                                        dashboard_address=None, **extra)
            self.client = Client(self.cluster)
            self.name = f"Dask LocalCluster of {n_local} workers"
        self.workers = max(1, sum(w.get("nthreads", 1)
                                  for w in self.client.scheduler_info().get("workers", {}).values()))
        self.window = max(64, 4 * self.workers)

    def submit(self, config: Config, key: str):
        fut = self.client.submit(run_design, config, key=f"meshstaple-design-{key}")
        self._futures.append(fut)
        return fut

    def wait(self, futures):
        from dask.distributed import wait

        return wait(list(futures), return_when="FIRST_COMPLETED").done

    def close(self, abort: bool) -> None:
        if abort and self._futures:
            self.client.cancel(self._futures)
        self.client.close()
        if self.cluster is not None:
            self.cluster.close()


def results(pool, designs, skip=None):
    """Run designs on an executor: yields (design, outcome) as they finish,
    keeping at most ``pool.window`` designs queued.

    ``skip(design) -> bool``, asked just before a design is queued, drops it
    (a design another sweep has stored meanwhile)."""
    todo = iter(designs)
    pending = {}
    while True:
        while len(pending) < pool.window:
            d = next(todo, None)
            if d is None:
                break
            if skip is not None and skip(d):
                continue
            pending[pool.submit(d.config, d.key)] = d
        if not pending:
            return
        for fut in pool.wait(pending):
            yield pending.pop(fut), fut.result()


# -- the sweep ----------------------------------------------------------------


@dataclass
class SweepReport:
    """What a sweep did.

    Attributes
    ----------
    store : Path
    grid : Grid
        The expanded sweep (designs, skipped, rejected).
    already : int
        Designs found finished in the store.
    ran : int
        Designs run and stored now.
    rejected : list of (dict, str)
        Designs rejected as invalid input while running.
    failed : list of (dict, str)
        Designs whose run raised (values, traceback).
    executor : str
    wall_s : float
    stored : int, optional
        Designs of the grid in the store when the sweep ended (with those
        another sweep on the same store wrote).
    """

    store: Path
    grid: Grid
    already: int = 0
    ran: int = 0
    rejected: list = field(default_factory=list)
    failed: list = field(default_factory=list)
    executor: str = ""
    wall_s: float = 0.0
    stored: int | None = None

    @property
    def todo(self) -> int:
        return len(self.grid.designs) - self.already

    def plan(self) -> str:
        g = self.grid
        skipped = ", ".join(f"{n} {name}" for name, n in g.skipped.items()) or "none"
        if not self.todo:
            running = "nothing to run"
        else:
            running = f"running {self.todo} on {self.executor}" if self.executor else f"{self.todo} to run (dry run)"
        return (f"{counted(g.total, 'grid design')}: skipped {skipped}; "
                f"{len(g.rejected)} rejected by the particle factory; "
                f"{len(g.designs)} to store, {self.already} already in {self.store}; {running}")

    def summary(self) -> str:
        rate = self.ran / self.wall_s if self.wall_s > 0 else 0.0
        lines = [f"stored {counted(self.ran, 'design')} in {self.wall_s:.1f} s ({rate:.3g}/s); "
                 f"{self.already + self.ran if self.stored is None else self.stored} of {len(self.grid.designs)} "
                 f"in {self.store}"]
        for title, items in (("rejected by the particle factory", list(self.grid.rejected) + self.rejected),
                             ("failed", self.failed)):
            if items:
                values, why = items[0]
                lines.append(f"{counted(len(items), 'design')} {title}; first {values}: {why.strip().splitlines()[-1]}")
        return "\n".join(lines)


def plan_sweep(config: Config, store: str | Path | None = None) -> SweepReport:
    """Expand the sweep and count what the store already holds, without running."""
    path = Path(store) if store is not None else default_store(config)
    grid = expand(config)
    done = set()
    if path.exists():
        with Store(path, create=False) as st:
            done = st.finished()
    already = sum(1 for d in grid.designs if d.key in done)
    return SweepReport(path, grid, already=already)


def make_executor(workers: int | None = None, scheduler: str | None = None, dask_local: int | None = None,
                  dask_processes: bool = True, todo: int = 1):
    """The executor the flags ask for: in-process, local processes or Dask.

    ``todo`` caps the local processes (and 0 means nothing runs: in-process).

    Raises
    ------
    InputError
        Conflicting or out-of-range flags (named ``--workers``, ``--dask-local``).
    """
    dask = scheduler is not None or dask_local is not None
    if dask and workers is not None:
        raise InputError("--workers", "applies to local processes; with Dask size the cluster instead")
    if dask_local is not None and dask_local < 1:
        raise InputError("--dask-local", f"must be >= 1 workers, got {dask_local}")
    if workers is not None and workers < 1:
        raise InputError("--workers", f"must be >= 1, got {workers}")
    if not todo:
        return _Serial()
    if dask:
        return _Dask(scheduler, dask_local, dask_processes)
    if workers is None:
        workers = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)
    workers = min(workers, todo)
    return _Serial() if workers == 1 else _Processes(workers)


def run_sweep(
    config: Config,
    store: str | Path | None = None,
    *,
    workers: int | None = None,
    scheduler: str | None = None,
    dask_local: int | None = None,
    dask_processes: bool = True,
    progress: bool = True,
    log=None,
) -> SweepReport:
    """Run every design of ``config.sweep`` not yet in the store.

    Parameters
    ----------
    config : Config
        With a ``sweep`` section.
    store : str or Path, optional
        Default ``results/<config name>.sqlite``.
    workers : int, optional
        Local processes (default all cores; 1 runs in this process).
    scheduler : str, optional
        Address of a Dask scheduler, ``tcp://host:port``.
    dask_local : int, optional
        Run on a Dask LocalCluster of this many workers.
    dask_processes : bool
        LocalCluster workers as processes (False: threads of this process).
    progress : bool
        Show a progress bar with ETA on a terminal.
    log : callable, optional
        Receives the plan line before running.

    Returns
    -------
    SweepReport

    Raises
    ------
    InputError
        A bad sweep spec or executor option.
    KeyboardInterrupt
        After stopping the workers; finished rows are kept.
    """
    from tqdm import tqdm

    path = Path(store) if store is not None else default_store(config)
    grid = expand(config)
    with Store(path) as st:  # made (or found) before anything is read: another sweep may be making it
        done = st.finished()
        todo = [d for d in grid.designs if d.key not in done]
        report = SweepReport(path, grid, already=len(grid.designs) - len(todo))
        st.set_meta(
            name=config.name,
            grid=json.dumps([k for k, _ in report.grid.axes]),
            sweep_config=json.dumps({**config.to_dict(), "sweep": {
                "grid": {k: list(v) for k, v in report.grid.axes}, "skip": list(config.sweep.skip)}},
                default=list),
        )
        pool = make_executor(workers, scheduler, dask_local, dask_processes, len(todo))
        report.executor = pool.name
        if log is not None:
            log(report.plan())
        t0 = time.perf_counter()
        bar = tqdm(total=len(todo), desc=config.name, unit="design", disable=None if progress else True,
                   smoothing=0.05)
        abort = True
        try:
            for design, outcome in results(pool, todo, skip=lambda d: st.has(d.key)):
                values = dict(design.values)
                if "rejected" in outcome:
                    report.rejected.append((values, outcome["rejected"]))
                elif "error" in outcome:
                    report.failed.append((values, outcome["error"]))
                else:
                    st.add(design_row(design, config.sampling.seed, outcome))
                    report.ran += 1
                bar.update(1)
                if report.failed or report.rejected:
                    bar.set_postfix(failed=len(report.failed), rejected=len(report.rejected), refresh=False)
            abort = False
        finally:
            bar.close()
            pool.close(abort)
            report.wall_s = time.perf_counter() - t0
        report.stored = len({d.key for d in report.grid.designs} & st.finished())
    return report
