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

    Once the block ends, the process's own handler is put back and called,
    so the signal acts as it would have (``KeyboardInterrupt`` by default,
    raised from the ``with`` statement). An ignored SIGINT stays ignored.
    Outside the main thread, where Python cannot handle signals, the block
    runs as is.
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
            # called here, not re-sent: a re-sent signal's handler runs wherever Python checks next,
            # perhaps in a garbage-collection callback, which would swallow its KeyboardInterrupt
            if callable(previous):
                previous(signal.SIGINT, None)
            else:
                signal.raise_signal(signal.SIGINT)  # SIG_DFL: the default action, ending the process
