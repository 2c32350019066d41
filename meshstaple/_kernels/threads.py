"""Run a ``nogil`` kernel over disjoint ranges of samples on numba's thread count.

Kernels that take grouped arguments (NamedTuples of arrays) cannot run inside
``numba.prange`` loops, whose gufunc wrappers take only arrays and scalars.
They are compiled with ``nogil=True`` instead, and this driver calls them on
contiguous ranges from a pool of ``numba.get_num_threads()`` Python threads.
Each sample depends only on its own counters, so the result is the same for
any number of threads.
"""

from __future__ import annotations

from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor

import numba

__all__ = ["run_ranges"]

# Ranges per thread: enough to balance uneven samples, few enough to cost nothing.
RANGES_PER_THREAD = 4


def run_ranges(block: Callable[[int, int], None], n: int, minimum: int = 64) -> None:
    """Call ``block(start, stop)`` on ranges covering 0..n, in parallel threads.

    Parameters
    ----------
    block : callable
        Does samples start..stop-1 (a nogil compiled kernel, writing its own
        rows of a shared output).
    n : int
        Number of samples.
    minimum : int
        Smallest range worth a task.
    """
    threads = numba.get_num_threads()
    parts = max(1, min(threads * RANGES_PER_THREAD, -(-n // minimum)))
    if threads == 1 or parts == 1:
        block(0, n)
        return
    edges = [n * k // parts for k in range(parts + 1)]
    with ThreadPoolExecutor(max_workers=threads) as pool:
        for f in [pool.submit(block, a, b) for a, b in zip(edges[:-1], edges[1:]) if b > a]:
            f.result()
