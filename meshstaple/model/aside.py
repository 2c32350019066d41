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
a second core is there and never from a daemonic process (a pool's
worker); if it fails or is interrupted, this process compiles whatever is
missing itself, as it would without it. It is a fresh interpreter that
reads its pickled job on stdin (not a ``multiprocessing`` child, which would
import the calling script again and run an unguarded one twice); its output
is discarded, and it is ended with the run if the run ends first.
"""

from __future__ import annotations

import multiprocessing
import os
import pickle
import subprocess
import sys
import time
from collections.abc import Callable

from numba.core import event

from meshstaple._kernels.compiling import count_waiting
from meshstaple.interrupts import held_interrupts

__all__ = ["CompileAside", "spare_core"]


def spare_core() -> bool:
    """Is there a second core for a helper? Not in a pool's worker (a daemonic process): the pool has the cores."""
    try:
        cores = len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        cores = os.cpu_count() or 1
    return cores > 1 and not multiprocessing.current_process().daemon


def _helper() -> None:
    """The helper's body (``python -c``): the pickled ``(job, args)`` from stdin, run with no output.

    It ends at once when the job returns: numba has written each kernel to
    its cache as it compiled it, and the interpreter's teardown after a
    compile (0.7-0.85 s, measured) would only delay the run that waits.
    """
    job, args = pickle.loads(sys.stdin.buffer.read())
    devnull = os.open(os.devnull, os.O_WRONLY)
    os.dup2(devnull, 1)
    os.dup2(devnull, 2)
    try:
        job(*args)
    except BaseException:  # noqa: BLE001  (Ctrl-C included: the run compiles what is missing)
        os._exit(1)
    os._exit(0)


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
        env = dict(os.environ, PYTHONPATH=os.pathsep.join(p for p in sys.path if p))
        # any failure to start (a job that does not pickle, no interpreter, a helper that cannot take its
        # job): no helper, and this process compiles everything, as it would without one
        try:
            job = pickle.dumps((self._job, self._args))
        except Exception:  # noqa: BLE001
            return
        with held_interrupts():  # a helper that is started is known, so that close() ends it
            try:
                self._process = subprocess.Popen(
                    [sys.executable, "-c", "from meshstaple.model.aside import _helper; _helper()"],
                    stdin=subprocess.PIPE, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=env)
            except Exception:  # noqa: BLE001
                return
        try:
            # a job longer than a pipe holds waits here for the helper, still starting, to read it
            self._process.stdin.write(job)
            self._process.stdin.close()
        except BaseException as exc:  # noqa: BLE001  (a Ctrl-C meanwhile included: it goes on after the helper)
            self._end()
            if not isinstance(exc, Exception):
                raise

    def _disarm(self) -> None:
        if self._listener is not None:
            event.unregister("numba:compile", self._listener)
            self._listener = None

    def close(self) -> None:
        """Disarm; end a helper still running (the run ended before it waited for it)."""
        self._disarm()
        self._end()

    def _end(self) -> None:
        if self._process is not None:
            self._process.kill()
            self._process.wait()
            self._process = None

    def wait(self) -> float:
        """Disarm; wait for a started helper to finish. Returns the seconds waited (counted as compiling)."""
        self._disarm()
        if self._process is None:
            return 0.0
        t = time.perf_counter()
        self._process.wait()
        self._process = None
        waited = time.perf_counter() - t
        count_waiting(waited)
        return waited
