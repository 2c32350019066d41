"""How a kernel is compiled: cached on disk, with a Python entry point only where Python calls it.

Beside each kernel's machine code, numba compiles by default a CPython
wrapper (which unboxes the arguments and boxes the result) and a C wrapper.
Kernels calling each other use neither, and on the first run of the standard
staple the wrappers were 3.4 MB of the 10.3 MB of LLVM IR compiled
(docs/performance.md, "First run"). So a kernel is declared one of two ways:

- :func:`entry`, for the few kernels that Python code of the package calls
  (the stage blocks, the chunk sums, the V_ex scores): numba's usual
  compile, wrappers and all;
- :func:`kernel`, for everything kernels call: compiled without wrappers,
  into a code library that keeps its IR for the callers and is never made
  machine code on its own (:mod:`meshstaple._kernels.linking`).

A kernel without a wrapper has no machine-code entry point for Python, and
numba would call a null pointer. :class:`Kernel` keeps a Python call working
(tests call geometry primitives one at a time) by compiling, once per process
and argument types, an uncached one-line kernel that calls it. That costs a
compile on every run, so the package's own Python code calls only entries:
``tests/test_jit.py`` reads every call in it, and the first-run tests
(``tests/test_aside.py``, ``tests/test_compiling.py``) check that a run
compiles no such caller.
"""

from __future__ import annotations

import inspect
from collections.abc import Callable
from functools import cached_property
from typing import Any

import numba as nb
from numba import extending
from numba.core import config
from numba.core.registry import CPUDispatcher

from meshstaple._kernels.linking import KernelCache, KernelPipeline

__all__ = ["PYTHON_CALLER", "Kernel", "entry", "kernel"]

# The name of the one-line kernels through which Python calls a :class:`Kernel`.
PYTHON_CALLER = "python_call"


class Kernel(CPUDispatcher):
    """A numba dispatcher compiled without the CPython and C wrappers, into a linked library.

    Cached on disk when :func:`kernel` makes it. Kernels call it natively,
    as any dispatcher. A call from Python binds the arguments to the
    function's signature (defaults included) and goes through an uncached
    kernel compiled for this dispatcher on the first such call; numba then
    specialises that caller on the argument types as usual.
    """

    def __init__(self, py_func: Callable, locals: dict[str, Any] | None = None,
                 targetoptions: dict[str, Any] | None = None):
        targetoptions = {"nopython": True, "boundscheck": None, **(targetoptions or {}),
                         "no_cpython_wrapper": True, "no_cfunc_wrapper": True}  # as nb.njit sets them, wrappers off
        super().__init__(py_func, locals=locals or {}, targetoptions=targetoptions, pipeline_class=KernelPipeline)

    def enable_caching(self) -> None:
        self._cache = KernelCache(self.py_func)

    def __call__(self, *args: Any, **kwargs: Any) -> Any:
        bound = self._py_signature.bind(*args, **kwargs)
        bound.apply_defaults()
        return self._caller(*bound.args)

    @cached_property
    def _py_signature(self) -> inspect.Signature:
        return inspect.signature(self.py_func)

    @cached_property
    def _caller(self) -> CPUDispatcher:
        return _caller_of(self)


def _caller_of(target: Kernel) -> CPUDispatcher:
    """An uncached kernel, with wrappers, that calls ``target`` with its arguments (releasing the GIL if it does)."""

    def python_call(*args):
        return target(*args)

    return nb.njit(nogil=bool(target.targetoptions.get("nogil", False)))(python_call)


def kernel(function: Callable | None = None, /, *, locals: dict[str, Any] | None = None, **options: Any) -> Any:
    """Compile ``function`` for other kernels: cached, without Python or C wrappers.

    Used bare (``@kernel``) or with numba's options (``@kernel(nogil=True)``,
    ``@kernel(locals={"n": nb.int64})``). A Python call still works, through
    :class:`Kernel`, at the cost of a compile per process (and the function's
    defaults are passed as values, so a kernel with defaults gets a
    specialisation of its own for Python callers).
    """

    def decorate(function: Callable) -> Any:
        if config.DISABLE_JIT:
            return function
        if extending.is_jitted(function) or not inspect.isfunction(function):
            raise TypeError(f"kernel: expected a Python function, got {function!r}")
        dispatcher = Kernel(py_func=function, locals=dict(locals or {}), targetoptions=options)
        dispatcher.enable_caching()
        return dispatcher

    return decorate if function is None else decorate(function)


def entry(function: Callable | None = None, /, **options: Any) -> Any:
    """Compile ``function`` for Python callers (and kernels): cached, numba's usual wrappers.

    Used bare (``@entry``) or with numba's options (``@entry(nogil=True)``).
    """
    decorate = nb.njit(cache=True, **options)
    return decorate if function is None else decorate(function)
