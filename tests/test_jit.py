"""Kernels compiled without Python wrappers: kernels call them natively, Python still can, the package does not."""

import ast
import importlib
import importlib.util
import pkgutil
from pathlib import Path

import numba as nb
import numpy as np
import pytest
from numba import float64
from numba.core import config, event

import meshstaple
from meshstaple._kernels import geometry
from meshstaple._kernels.jit import Kernel, entry, kernel
from tests.compile_log import CompileNames


@kernel
def scaled(x, factor=2.0):
    return x * factor


@kernel(fastmath=True)
def fill(out, value):
    out[:] = value


@kernel(nogil=True)
def summed(values):
    total = 0.0
    for v in values:
        total += v
    return total


def _halved(x):
    return 0.5 * x


# uncached, so that their compiles happen in every run of the test, whatever the cache holds
halved = Kernel(_halved)


@nb.njit
def twice_halved(x):
    return 2.0 * halved(x)


def test_a_python_call_of_a_kernel_binds_its_arguments_as_the_function_does():
    assert scaled(3.0) == 6.0
    assert scaled(3.0, factor=0.5) == 1.5
    assert scaled(x=1, factor=3) == 3
    out = np.zeros(3)
    fill(out, 7.0)  # arrays reach the kernel by reference, through the caller
    assert out.tolist() == [7.0, 7.0, 7.0]
    with pytest.raises(TypeError):
        scaled(1.0, 2.0, 3.0)


def test_a_python_call_of_a_nogil_kernel_releases_the_gil_as_the_kernel_does():
    assert summed(np.ones(4)) == 4.0
    assert summed._caller.targetoptions["nogil"] is True
    assert scaled._caller.targetoptions.get("nogil", False) is False


def test_kernel_takes_numba_locals_and_refuses_what_is_not_a_python_function():
    def count(n):
        k = 0
        for _ in range(n):
            k += 1
        return k

    counted = kernel(locals={"k": nb.int64})(count)
    assert counted.locals == {"k": nb.int64}
    with pytest.raises(TypeError, match="expected a Python function"):
        kernel(counted)


def test_a_kernel_has_no_python_or_c_entry_point_and_an_entry_has_both():
    geometry.dot.compile((float64,) * 6)
    geometry.point_segment_dist2.compile((float64,) * 9)
    inner = geometry.dot.overloads[(float64,) * 6]
    outer = geometry.point_segment_dist2.overloads[(float64,) * 9]
    for name in (inner.fndesc.llvm_cpython_wrapper_name, inner.fndesc.llvm_cfunc_wrapper_name):
        assert inner.library.get_pointer_to_function(name) == 0
    for name in (outer.fndesc.llvm_cpython_wrapper_name, outer.fndesc.llvm_cfunc_wrapper_name):
        assert outer.library.get_pointer_to_function(name) != 0
    assert geometry.dot(1.0, 2.0, 3.0, 4.0, 5.0, 6.0) == 32.0


def test_a_kernel_called_from_a_kernel_is_compiled_natively_with_no_python_caller():
    listener = CompileNames()
    with event.install_listener("numba:compile", listener):
        assert twice_halved(np.float32(1.5)) == 1.5
    assert listener.names == ["twice_halved", "_halved"]  # the caller, then the kernel inside its compile
    assert [str(sig) for sig in halved.signatures] == ["(float32,)"]
    assert halved(np.float32(3.0)) == 1.5  # and Python can still call it, through a caller of its own
    assert [str(sig) for sig in halved._caller.signatures] == ["(UniTuple(float32, 1),)"]


def test_with_jit_disabled_both_decorators_return_the_function(monkeypatch):
    monkeypatch.setattr(config, "DISABLE_JIT", True)

    def f(x):
        return x

    assert kernel(f) is f
    assert kernel(nogil=True)(f) is f
    assert entry(f) is f


def _kernel_calls(path: Path, module) -> list[str]:
    """Calls written in ``module``'s Python code of a :class:`Kernel`: by name, or as an attribute of a kernels module.

    Names are resolved through the file's imports (those inside functions too) and its module's globals,
    attribute chains followed. Inside the kernels package only functions that are not themselves compiled
    count (a kernel calling a kernel is a native call). Calls through a variable are not seen here; the
    first-run tests catch those on the paths they run (test_aside, test_compiling).
    """
    tree = ast.parse(path.read_text())
    found = []
    imported = {}  # names bound by an import anywhere in the file, inside functions too

    def load(name, package=None):
        try:
            return importlib.import_module(name, package)
        except ImportError:  # an optional dependency this machine lacks holds no kernel of ours
            return None

    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for alias in node.names:
                whole = load(alias.name)
                imported[alias.asname or alias.name.split(".")[0]] = whole if alias.asname else load(
                    alias.name.split(".")[0])
        elif isinstance(node, ast.ImportFrom):
            source = load("." * node.level + (node.module or ""), module.__package__)
            for alias in node.names:
                imported[alias.asname or alias.name] = getattr(source, alias.name, None)

    def target(node):
        if isinstance(node, ast.Name):
            return imported.get(node.id, getattr(module, node.id, None))
        if isinstance(node, ast.Attribute):
            return getattr(target(node.value), node.attr, None)
        return None

    def visit(node, compiled):
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
            compiled = compiled or any(_is_jit_decorator(d) for d in node.decorator_list)
        if isinstance(node, ast.Call) and not compiled and isinstance(target(node.func), Kernel):
            found.append(f"{module.__name__}:{node.lineno} {ast.unparse(node.func)}")
        for child in ast.iter_child_nodes(node):
            visit(child, compiled)

    visit(tree, False)
    return found


def _is_jit_decorator(decorator) -> bool:
    """A decorator that compiles the function: ``kernel``, ``entry``, ``nb.njit``, a rule family's ``rule``."""
    text = ast.unparse(decorator.func if isinstance(decorator, ast.Call) else decorator)
    return text in {"kernel", "entry", "nb.njit", "njit"} or text.endswith(".rule")


_PLANTED = """
import meshstaple._kernels.geometry
from meshstaple._kernels import geometry
from meshstaple._kernels.geometry import dot, point_segment_dist2
from meshstaple._kernels.jit import kernel

def python_side(x):
    return geometry.dot(x, x, x, 1.0, 1.0, 1.0) + dot(x, 0.0, 0.0, 1.0, 0.0, 0.0) + point_segment_dist2(*[x] * 9)

def local_import(x):
    from meshstaple._kernels.geometry import cross as across
    return across(x, x, x, 1.0, 1.0, 1.0), meshstaple._kernels.geometry.dot(x, x, x, x, x, x)

@kernel
def compiled_side(x):
    return dot(x, x, x, 1.0, 1.0, 1.0)
"""


def test_the_call_finder_sees_python_calls_of_kernels_and_not_calls_inside_kernels(tmp_path):
    path = tmp_path / "planted.py"
    path.write_text(_PLANTED)
    spec = importlib.util.spec_from_file_location("planted", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    assert _kernel_calls(path, module) == ["planted:8 geometry.dot", "planted:8 dot", "planted:12 across",
                                           "planted:12 meshstaple._kernels.geometry.dot"]  # an entry is not reported


def test_the_package_calls_only_entries_from_python():
    root = Path(meshstaple.__file__).parent
    found = []
    for info in pkgutil.walk_packages([str(root)], prefix="meshstaple."):
        if info.name.endswith("__main__"):  # importing it runs the command line
            continue
        module = importlib.import_module(info.name)
        path = Path(module.__file__)
        found += _kernel_calls(path, module)
    assert found == []  # declare each with @entry: a Python call of a kernel compiles a caller on every run
