"""numba's compiles by function: in this process (``CompileNames``), or in a test's child-process script
(``RECORD_COMPILES``, its opening, which records them in ``compiles``)."""

from numba.core import event

RECORD_COMPILES = """
import contextlib, io, json, sys
from numba.core import event
compiles = []
class Count(event.Listener):
    def on_start(self, ev): compiles.append(ev.data["dispatcher"].py_func.__qualname__)
    def on_end(self, ev): pass
event.register("numba:compile", Count())
"""


def compiled_twice(names: list[str]) -> list[str]:
    """Our kernels among the recorded compiles that were compiled more than once (a literal argument, say).

    numba's own helpers (qualified names with ``<locals>``) compile once per caller and are left out.
    """
    ours = [name for name in names if "<locals>" not in name]
    return sorted(name for name in set(ours) if ours.count(name) > 1)


class CompileNames(event.Listener):
    """Records the qualified name of each function numba compiles while it is installed.

    Use as ``with event.install_listener("numba:compile", listener):``; a kernel loaded from the cache is no compile.
    """

    def __init__(self):
        self.names = []

    def on_start(self, ev):
        self.names.append(ev.data["dispatcher"].py_func.__qualname__)

    def on_end(self, ev):
        pass
