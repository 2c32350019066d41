"""Say so, once, when numba is about to compile a kernel, and count the time compiling takes.

Kernels are compiled on their first call and kept in numba's on-disk cache
(``cache=True``), so only the first run after an install (or after a source
change) compiles. numba fires its ``numba:compile`` event only after the
cache has missed, so a listener on that event speaks exactly when a compile
will happen, and a run that loads everything from the cache stays silent.
"""

from __future__ import annotations

import time
from collections.abc import Callable

from numba.core import event

__all__ = ["MESSAGE", "announce_compiles", "compile_seconds", "count_waiting"]

MESSAGE = "compiling kernels, first run only"


class _Announcer(event.Listener):
    """Calls ``say`` at the start of the first compile, then never again; sums the time compiles take.

    A kernel's compile starts the compiles of the kernels it calls inside
    its own (numba compiles one at a time), so only the outermost count.
    """

    def __init__(self, say: Callable[[], None]):
        self.say = say
        self.done = False
        self.depth = 0
        self.started = 0.0
        self.seconds = 0.0

    def on_start(self, ev) -> None:
        if not self.done:
            self.done = True
            self.say()
        if self.depth == 0:
            self.started = time.perf_counter()
        self.depth += 1

    def on_end(self, ev) -> None:
        self.depth -= 1
        if self.depth == 0:
            self.seconds += time.perf_counter() - self.started


_installed: list[_Announcer] = []


def announce_compiles(say: Callable[[], None]) -> None:
    """Call ``say()`` once, just before the first kernel compile of this process.

    Calling it again (a second command in the same process) changes what is
    said, not how often: at most once per process.
    """
    if _installed:
        _installed[0].say = say
        return
    listener = _Announcer(say)
    event.register("numba:compile", listener)
    _installed.append(listener)


def compile_seconds() -> float:
    """Wall time spent compiling kernels in this process since :func:`announce_compiles` (0 before it)."""
    return _installed[0].seconds if _installed else 0.0


def count_waiting(seconds: float) -> None:
    """Count ``seconds`` spent waiting for kernels another process compiles (:mod:`meshstaple.model.aside`)."""
    if _installed:
        _installed[0].seconds += seconds
