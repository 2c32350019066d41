"""The opening of a test's child-process script: it records numba's compiles, by function, in ``compiles``."""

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
