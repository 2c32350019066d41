"""Sums of Monte Carlo samples in one fixed order, whatever the machine's BLAS threads.

A BLAS matrix product (``values.T @ values``) splits its reduction over as
many threads as the library is given, so the last digits of a covariance,
hence of a standard error, changed with ``OPENBLAS_NUM_THREADS``: a Dask
worker (one thread) stored other stderrs than the local sweep. These sums
run sample by sample in one thread, so the same samples give the same bits,
and each is compensated, so their rounding does not grow with the samples.
"""

from __future__ import annotations

import numba as nb
import numpy as np

from meshstaple._kernels.jit import entry


@nb.njit(inline="always")
def _add(total, comp, x):
    """Neumaier's compensated step: (total, compensation) after adding x."""
    t = total + x
    if abs(total) >= abs(x):
        comp += (total - t) + x
    else:
        comp += (x - t) + total
    return t, comp


@entry
def moment_sums(values: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Column sums and the sums of products of columns of (n, w) ``values``, in sample order.

    Each sum is compensated (Neumaier), so its rounding error stays near one
    unit in the last place whatever n: a naive running sum of 2e6 equal
    samples is off by about 1e-11 of its value, which showed as a nonzero
    error of the exact union estimator (docs/validation.md).

    Returns
    -------
    s1 : (w,) float
        :math:`\\sum_i v_{ij}`.
    s2 : (w, w) float
        :math:`\\sum_i v_{ij} v_{ik}`.
    """
    n, w = values.shape
    s1 = np.zeros(w)
    c1 = np.zeros(w)
    s2 = np.zeros((w, w))
    c2 = np.zeros((w, w))
    for i in range(n):
        for j in range(w):
            x = values[i, j]
            if x == 0.0:
                continue
            s1[j], c1[j] = _add(s1[j], c1[j], x)
            for k in range(w):
                s2[j, k], c2[j, k] = _add(s2[j, k], c2[j, k], x * values[i, k])
    return s1 + c1, s2 + c2
