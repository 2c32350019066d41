"""Sums of Monte Carlo samples in one fixed order, whatever the machine's BLAS threads.

A BLAS matrix product (``values.T @ values``) splits its reduction over as
many threads as the library is given, so the last digits of a covariance,
hence of a standard error, changed with ``OPENBLAS_NUM_THREADS``: a Dask
worker (one thread) stored other stderrs than the local sweep. These sums
run sample by sample in one thread, so the same samples give the same bits.
"""

from __future__ import annotations

import numba as nb
import numpy as np


@nb.njit(cache=True)
def moment_sums(values: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Column sums and the sums of products of columns of (n, w) ``values``, in sample order.

    Returns
    -------
    s1 : (w,) float
        :math:`\\sum_i v_{ij}`.
    s2 : (w, w) float
        :math:`\\sum_i v_{ij} v_{ik}`.
    """
    n, w = values.shape
    s1 = np.zeros(w)
    s2 = np.zeros((w, w))
    for i in range(n):
        for j in range(w):
            x = values[i, j]
            if x == 0.0:
                continue
            s1[j] += x
            for k in range(w):
                s2[j, k] += x * values[i, k]
    return s1, s2
