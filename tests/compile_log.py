"""numba's compiles by function: in this process (``CompileNames``), or in a test's child-process script
(``RECORD_COMPILES``, its opening, which records them in ``compiles``)."""

from numba.core import event

from meshstaple._kernels.jit import PYTHON_CALLER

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


def python_callers(names: list[str]) -> list[str]:
    """The recorded compiles that were Python callers of a wrapper-less kernel (:mod:`meshstaple._kernels.jit`)."""
    return [name for name in names if PYTHON_CALLER in name]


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
