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
