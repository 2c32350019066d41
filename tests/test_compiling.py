"""Compile only what the outputs need, and say so exactly when a compile happens."""

import json
import subprocess
import sys
import time
from pathlib import Path

import numba
from numba.core import event

from meshstaple._kernels.compiling import MESSAGE, _Announcer
from tests.compile_log import RECORD_COMPILES, compiled_twice, python_callers

ROOT = Path(__file__).resolve().parents[1]


def test_announcer_speaks_once_at_the_first_compile():
    said = []
    listener = _Announcer(lambda: said.append(1))
    event.register("numba:compile", listener)
    try:
        f = numba.njit(lambda x: x + 1)
        assert said == []  # defining a kernel compiles nothing
        assert f(1) == 2
        assert said == [1]
        assert f(2) == 3  # compiled already
        g = numba.njit(lambda x: x * 2)
        assert g(2.0) == 4.0  # a second compile: still one line
        assert said == [1]
    finally:
        event.unregister("numba:compile", listener)


def test_announcer_sums_each_outermost_compile_once():
    listener = _Announcer(lambda: None)
    event.register("numba:compile", listener)
    try:
        h = numba.njit(lambda x: x + 1)
        g = numba.njit(lambda x: h(x) * 2)
        t0 = time.perf_counter()
        assert g(1) == 4  # compiles g, and h inside g's compile
        wall = time.perf_counter() - t0
        assert listener.depth == 0
        # h's compile lies inside g's: counted twice, the sum would exceed the call's wall time
        assert 0 < listener.seconds <= wall
    finally:
        event.unregister("numba:compile", listener)


# A V_ex-only run in a fresh process: which kernels exist afterwards, and was the line printed exactly
# when numba compiled something (cold or warm cache, whichever the suite left)?
_VEX_ONLY = RECORD_COMPILES + """
from numba.core.registry import CPUDispatcher
from meshstaple.cli import main
err, table = io.StringIO(), io.StringIO()
with contextlib.redirect_stderr(err), contextlib.redirect_stdout(table):
    code = main(["run", sys.argv[1], "--set", "model.outputs=[v_ex, phi]", "--set", "sampling.samples=4096"])
import importlib
compiled = []
for name in ("tbt", "traps", "bounces", "toi", "nets", "crossings"):
    mod = importlib.import_module("meshstaple._kernels." + name)
    for attr, obj in vars(mod).items():
        if isinstance(obj, CPUDispatcher) and obj.signatures and obj.py_func.__module__ == mod.__name__:
            compiled.append(name + "." + attr)
print(json.dumps({"code": code, "stderr": err.getvalue(), "table": table.getvalue(), "compiles": compiles,
                  "tbt_compiled": compiled}))
"""


def test_vex_alone_compiles_no_tbt_kernel_and_announces_exactly_its_compiles():
    out = subprocess.run([sys.executable, "-c", _VEX_ONLY, str(ROOT / "configs/standard_staple.yaml")],
                         capture_output=True, text=True, check=True, cwd=ROOT)
    res = json.loads(out.stdout.strip().splitlines()[-1])
    assert res["code"] == 0
    assert res["tbt_compiled"] == []
    assert compiled_twice(res["compiles"]) == []  # no kernel compiled a second time, e.g. for a literal argument
    assert python_callers(res["compiles"]) == []  # Python called entries only (jit.py)
    lines = [ln for ln in res["stderr"].splitlines() if MESSAGE in ln]
    assert len(lines) == (1 if res["compiles"] else 0)
    # the table says how much of the wall time went to compiling, exactly when there was a compile
    assert ("of which compiling kernels" in res["table"]) == bool(res["compiles"])

