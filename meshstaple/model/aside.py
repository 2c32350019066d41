"""Compile part of a run's kernels in a second process: a first run's compile on two cores.

numba compiles one kernel at a time, in the process that calls it, and a
first run (an empty cache) spends nearly all its time compiling. A
:class:`CompileAside` starts a helper process at the moment this process
begins its first compile (numba's ``numba:compile`` event fires only when
the cache has missed), and the helper compiles a share of the kernels while
this one compiles the rest; its kernels reach this process through numba's
on-disk cache, from which this process then loads them instead of compiling
them. Calling :meth:`CompileAside.wait` before the first call of those
kernels makes the split exact: nothing is compiled twice on purpose (the
kernels both shares call are compiled by whichever process gets there
first, or by both).

The helper changes no number: it only fills the cache. It starts only where
a second core is there and never from a daemonic process (a pool's workers
cannot have children); if it fails or is interrupted, this process compiles
whatever is missing itself, as it would without it. Its output is
discarded.
"""

from __future__ import annotations

import multiprocessing
import os
import time
from collections.abc import Callable

from numba.core import event

from meshstaple._kernels.compiling import count_waiting

__all__ = ["CompileAside", "spare_core"]


def spare_core() -> bool:
    """Is there a second core for a helper, and may this process start one?"""
    try:
        cores = len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        cores = os.cpu_count() or 1
    return cores > 1 and not multiprocessing.current_process().daemon


def _quietly(job: Callable, args: tuple) -> None:
    """The helper's body: ``job(*args)`` with its output discarded; any failure only ends it."""
    devnull = os.open(os.devnull, os.O_WRONLY)
    os.dup2(devnull, 1)
    os.dup2(devnull, 2)
    try:
        job(*args)
    except BaseException:  # noqa: BLE001  (Ctrl-C included: the parent compiles what is missing)
        os._exit(1)


class _FirstCompile(event.Listener):
    """Calls ``start`` at the first compile, then nothing (it stays registered: numba is iterating its listeners)."""

    def __init__(self, start: Callable[[], None]):
        self.start = start
        self.fired = False

    def on_start(self, ev) -> None:
        if not self.fired:
            self.fired = True
            self.start()

    def on_end(self, ev) -> None:
        pass


class CompileAside:
    """A helper process that runs ``job(*args)`` once this process starts compiling a kernel.

    Parameters
    ----------
    job : callable
        A module-level function (it is pickled to the helper) that calls, on
        its share of the work, the kernels to compile; it must change nothing
        but numba's cache.
    *args
        Its arguments (pickled).

    The helper is armed from construction to :meth:`wait`; a run that
    compiles nothing in between starts none.
    """

    def __init__(self, job: Callable, *args):
        self._job, self._args = job, args
        self._process = None
        self._listener = _FirstCompile(self._start) if spare_core() else None
        if self._listener is not None:
            event.register("numba:compile", self._listener)

    @property
    def started(self) -> bool:
        """Did a helper start?"""
        return self._process is not None

    def _start(self) -> None:
        try:
            process = multiprocessing.get_context("spawn").Process(target=_quietly, args=(self._job, self._args),
                                                                   daemon=True)
            process.start()
        except (OSError, RuntimeError):  # no process to be had: this one compiles everything
            return
        self._process = process

    def _disarm(self) -> None:
        if self._listener is not None:
            event.unregister("numba:compile", self._listener)
            self._listener = None

    def close(self) -> None:
        """Disarm without waiting (a started helper goes on filling the cache; it ends with this process)."""
        self._disarm()

    def wait(self) -> float:
        """Disarm; wait for a started helper to finish. Returns the seconds waited (counted as compiling)."""
        self._disarm()
        if self._process is None:
            return 0.0
        t = time.perf_counter()
        self._process.join()
        self._process = None
        waited = time.perf_counter() - t
        count_waiting(waited)
        return waited
