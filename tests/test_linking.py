"""A kernel's code library keeps its IR for its callers: no machine code of its own, bitcode in the cache."""

import os
import subprocess
import sys
import textwrap

import numba as nb
import numpy as np
import pytest
from numba import float64

from meshstaple._kernels import sampling, vex
from meshstaple._kernels.jit import Kernel
from meshstaple._kernels.linking import LinkedLibrary
from tests.compile_log import RECORD_COMPILES


def test_a_kernel_is_ir_for_its_callers_and_has_no_machine_code_of_its_own():
    def cube(x):
        if x < 0.0:
            raise ValueError("negative side", x)  # its exception boxes x through the kernel's environment
        return x * x * x

    cubed = Kernel(cube)  # uncached: compiled in this process whatever the cache holds
    cubed.compile((float64,))
    compiled = cubed.overloads[(float64,)]
    library = compiled.library
    assert isinstance(library, LinkedLibrary)
    name = compiled.fndesc.llvm_func_name
    assert library.get_function(name) is not None  # the IR is there, for linking
    assert not library._codegen._engine.is_symbol_defined(name)  # and was never made machine code

    @nb.njit
    def plus_one(x):
        return cubed(x) + 1.0

    assert plus_one(2.0) == 9.0  # the caller's library holds the kernel's code
    assert cubed(3.0) == 27.0  # and so does the caller through which Python calls it
    with pytest.raises(ValueError) as raised:
        plus_one(-2.0)
    assert raised.value.args == ("negative side", -2.0)


def test_a_kernel_from_the_cache_is_linked_into_a_new_caller_without_compiling(tmp_path):
    (tmp_path / "linked_module.py").write_text(textwrap.dedent("""
        from meshstaple._kernels.jit import kernel

        @kernel
        def affine(x):
            if x < 0.0:
                raise ValueError("negative", x)
            return 3.0 * x + 1.0
    """))
    script = RECORD_COMPILES + textwrap.dedent("""
        import numba as nb
        import linked_module
        from meshstaple._kernels.linking import LinkedLibrary

        @nb.njit
        def caller(x):
            return linked_module.affine(x) - 1.0

        value = caller(2.0)
        try:
            caller(-1.0)
        except ValueError as e:
            raised = e.args
        library = next(iter(linked_module.affine.overloads.values())).library
        print(value, raised, type(library) is LinkedLibrary, ",".join(compiles))
    """)
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path / "cache"),
           "PYTHONPATH": os.pathsep.join([str(tmp_path), *sys.path])}
    runs = [subprocess.run([sys.executable, "-c", script], env=env, capture_output=True, text=True, check=True)
            for _ in range(2)]
    assert runs[0].stdout.split() == ["6.0", "('negative',", "-1.0)", "True", "caller,affine"]  # both compiled
    assert runs[1].stdout.split() == ["6.0", "('negative',", "-1.0)", "True", "caller"]  # the kernel from the cache


def test_a_kernel_linked_into_its_caller_gives_the_bits_of_numbas_usual_compile():
    rng = np.random.default_rng(20261225)
    usual_point = nb.njit(vex.piece_point.py_func)  # numba's own library: module passes and machine code
    for k in range(300):
        v0, a, b = rng.normal(size=(3, 3))
        if k % 10 == 0:
            b = 0.5 * a  # parallel sides: the capsule branch and the kernel it calls
        rho = rng.uniform(1e-3, 1.0)
        u = rng.uniform(size=4)
        assert vex.piece_point(v0, a, b, rho, *u) == usual_point(v0, a, b, rho, *u)
    usual_rotation = nb.njit(sampling.relative_rotation.py_func)
    bases = np.linalg.qr(rng.normal(size=(3, 3, 3)))[0]
    for mode in (sampling.ISOTROPIC, sampling.PANCAKE, sampling.FIXED, sampling.EULER):
        for _ in range(50):
            u = rng.uniform(size=3)
            linked, usual = np.empty((3, 3)), np.empty((3, 3))
            sampling.relative_rotation(mode, *u, bases, linked, np.empty((3, 3)))
            usual_rotation(mode, *u, bases, usual, np.empty((3, 3)))
            assert np.array_equal(linked, usual)
