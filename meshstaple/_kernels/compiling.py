"""Say so, once, when numba is about to compile a kernel.

Kernels are compiled on their first call and kept in numba's on-disk cache
(``cache=True``), so only the first run after an install (or after a source
change) compiles. numba fires its ``numba:compile`` event only after the
cache has missed, so a listener on that event speaks exactly when a compile
will happen, and a run that loads everything from the cache stays silent.
"""

from __future__ import annotations

from collections.abc import Callable

from numba.core import event

__all__ = ["MESSAGE", "announce_compiles"]

MESSAGE = "compiling kernels, first run only"


class _Announcer(event.Listener):
    """Calls ``say`` at the start of the first compile, then never again."""

    def __init__(self, say: Callable[[], None]):
        self.say = say
        self.done = False

    def on_start(self, ev) -> None:
        if not self.done:
            self.done = True
            self.say()

    def on_end(self, ev) -> None:
        pass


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
