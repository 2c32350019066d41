"""A cached kernel is recompiled when any kernel source changes, not only its own file."""

import importlib
import os
import pkgutil
import subprocess
import sys
import textwrap
from pathlib import Path

from numba.core.registry import CPUDispatcher

import meshstaple._kernels as kernels
from meshstaple._kernels.cache import sources_digest

KERNELS = Path(kernels.__file__).resolve().parent


def test_every_cached_kernel_is_stamped_with_the_digest_of_all_kernel_sources():
    digest = sources_digest(KERNELS)
    stamped = 0
    for info in pkgutil.iter_modules([str(KERNELS)]):
        module = importlib.import_module(f"meshstaple._kernels.{info.name}")
        for obj in vars(module).values():
            if isinstance(obj, CPUDispatcher) and obj._cache.__class__.__name__ != "NullCache":
                locator = obj._cache._impl._locator
                assert locator.get_source_stamp() == digest, obj.py_func.__qualname__
                stamped += 1
    assert stamped > 100  # the package's cache=True kernels (some 150)


def test_digest_changes_with_any_file_and_only_with_the_sources(tmp_path):
    (tmp_path / "a.py").write_text("x = 1\n")
    (tmp_path / "b.py").write_text("y = 2\n")
    before = sources_digest(tmp_path)
    (tmp_path / "notes.txt").write_text("not a source")
    assert sources_digest(tmp_path) == before
    (tmp_path / "b.py").write_text("y = 3\n")
    assert sources_digest(tmp_path) != before


# Two cached kernels in two files, the caller in a.py, the callee in b.py. numba on its own
# checks only a.py before loading f, so after b.py changes it would still run the old g.
_CALLER = """
import numba as nb
from pkg.b import g

@nb.njit(cache=True)
def f(x):
    return g(x) * 10
"""
_CALLEE = """
import numba as nb

@nb.njit(cache=True)
def g(x):
    return x + {step}
"""
_RUN = """
import sys
from pathlib import Path
from meshstaple._kernels.cache import stamp_package
stamp_package(Path(sys.argv[1]))
from pkg.a import f
print(f(1))
"""


def test_a_changed_callee_in_another_file_recompiles_its_cached_caller(tmp_path):
    pkg = tmp_path / "pkg"
    pkg.mkdir()
    (pkg / "__init__.py").write_text("")
    (pkg / "a.py").write_text(textwrap.dedent(_CALLER))

    def run(step: int) -> int:
        (pkg / "b.py").write_text(textwrap.dedent(_CALLEE.format(step=step)))
        env = {k: v for k, v in os.environ.items() if k != "NUMBA_CACHE_DIR"}  # numba's in-tree cache
        out = subprocess.run([sys.executable, "-c", _RUN, str(pkg)], cwd=tmp_path, env=env, check=True,
                             capture_output=True, text=True).stdout
        return int(out.split()[-1])

    assert run(1) == 20
    assert list((pkg / "__pycache__").glob("a.f-*.nbi"))  # f was cached
    assert run(2) == 30  # a.py unchanged, its cache entry stale all the same
    assert run(2) == 30


def test_a_kernel_that_cannot_be_cached_warns_instead_of_failing(tmp_path):
    # numba's "cannot cache" warning reads the locator's file; the stamped locator once lacked it
    # (an internal error on any uncachable kernel, e.g. under NUMBA_OPT=0)
    package = tmp_path / "pkg"
    package.mkdir()
    (package / "__init__.py").write_text("")
    (package / "k.py").write_text(textwrap.dedent("""
        import numba as nb
        import numpy as np

        from meshstaple._kernels.cache import stamp_package
        from pathlib import Path

        stamp_package(Path(__file__).parent)
        TABLE = np.arange(2_000_000.0)  # a large global array: numba refuses to cache the kernel

        @nb.njit(cache=True)
        def f(i):
            return TABLE[i]
    """))
    code = ("import warnings\nwarnings.simplefilter('error')\nimport pkg.k\n"
            "try:\n    pkg.k.f(3)\nexcept Warning as w:\n    print('warned', type(w).__name__)\n")
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path / "cache"), PYTHONPATH=str(tmp_path))
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "warned NumbaWarning"
