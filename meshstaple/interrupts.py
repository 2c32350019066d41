"""Hold Ctrl-C for the length of a store update, so that it lands between updates, never inside one."""

from __future__ import annotations

import signal
import threading
from collections.abc import Iterator
from contextlib import contextmanager

__all__ = ["held_interrupts"]


@contextmanager
def held_interrupts() -> Iterator[None]:
    """Run the block with SIGINT held back; a Ctrl-C that arrived meanwhile is raised when it ends.

    The signal is delivered again once the process's own handler is back, so
    it acts as it would have (``KeyboardInterrupt`` by default, nothing if
    SIGINT is ignored). Outside the main thread, where Python cannot handle
    signals, the block runs as is.
    """
    if threading.current_thread() is not threading.main_thread() or \
            signal.getsignal(signal.SIGINT) in (signal.SIG_IGN, None):
        yield
        return
    caught = []
    previous = signal.signal(signal.SIGINT, lambda signum, frame: caught.append(signum))
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)
        if caught:
            signal.raise_signal(signal.SIGINT)
