"""Kernel arguments by reference (meshstaple._kernels.shared): same fields, same arrays, no leaks."""

import os
import subprocess
import sys
import textwrap
from pathlib import Path
from typing import NamedTuple

import numba as nb
import numpy as np
import pytest
from numba.core.errors import TypingError

from meshstaple._kernels.shared import by_reference, share


ROOT = Path(__file__).resolve().parents[1]


@share
class Inner(NamedTuple):
    a: np.ndarray
    x: float


@share
class Outer(NamedTuple):
    one: Inner
    two: Inner
    b: np.ndarray
    k: int
    rule: tuple


class Plain(NamedTuple):
    a: np.ndarray


@nb.njit
def _read(t):
    r = by_reference(t)
    return r.one.a[1], r.one.x, r.two.a[0], r.b[2, 1], r.k, r.rule[0]


@nb.njit
def _write(t, v):
    r = by_reference(t)
    r.one.a[0] = v


@nb.njit
def _many(t, n):
    s = 0.0
    for _ in range(n):
        s += by_reference(t).two.a[0]
    return s


@nb.njit
def _plain(t):
    return by_reference(t)


def _outer():
    return Outer(Inner(np.arange(3.0), 0.5), Inner(np.arange(4.0) + 10, 1.5), np.arange(6.0).reshape(3, 2), 7, (2.5,))


def test_fields_read_through_the_reference_are_the_tuples():
    t = _outer()
    assert _read(t) == (t.one.a[1], t.one.x, t.two.a[0], t.b[2, 1], t.k, t.rule[0])


def test_the_reference_shares_the_arrays_it_does_not_copy_them():
    t = _outer()
    _write(t, 42.0)
    assert t.one.a[0] == 42.0


def test_references_free_what_they_allocate():
    # numba counts allocations only when NUMBA_NRT_STATS is set before it starts: a child process
    code = textwrap.dedent("""
        from numba.core.runtime import rtsys
        from tests.test_shared import _many, _outer
        t = _outer()
        _many(t, 1)  # compile
        before = rtsys.get_allocation_stats()
        assert _many(t, 1000) == 1000 * t.two.a[0]
        after = rtsys.get_allocation_stats()
        print(after.alloc - before.alloc, after.free - before.free, after.mi_alloc - before.mi_alloc,
              after.mi_free - before.mi_free)
    """)
    env = dict(os.environ, NUMBA_NRT_STATS="1")
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, cwd=ROOT)
    assert out.returncode == 0, out.stderr
    alloc, free, mi_alloc, mi_free = map(int, out.stdout.split())
    assert alloc == free >= 2000  # two structs per call, every one freed
    assert mi_alloc == mi_free


def test_a_tuple_not_declared_shared_is_refused():
    with pytest.raises(TypingError):
        _plain(Plain(np.zeros(2)))


def test_references_leave_the_arrays_reference_counts_as_they_were():
    t = _outer()
    _many(t, 1)  # compile
    counts = [sys.getrefcount(a) for a in (t.one.a, t.two.a, t.b)]
    _many(t, 100)
    _read(t)
    assert [sys.getrefcount(a) for a in (t.one.a, t.two.a, t.b)] == counts
