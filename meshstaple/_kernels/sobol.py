"""Scrambled Sobol points, generated inside kernels from their index.

A Sobol sequence in base 2 with ``DIGITS`` binary digits: coordinate d of
point n is the XOR of the generator columns V_{d,k} over the set bits k of
the Gray code of n (the order of scipy.stats.qmc.Sobol, whose unscrambled
points these are; ``test_sobol_matches_scipy``). Direction numbers of
Joe & Kuo (2008, file new-joe-kuo-6.21201) for the first ``MAX_DIMS``
dimensions.

Randomisation (Matoušek's linear matrix scramble plus a digital shift, as in
scipy): each dimension's generator matrix C_d is replaced by L_d C_d, with
L_d a random lower-triangular binary matrix with unit diagonal, and every
point is XORed with a random shift e_d. Each scrambled point is uniform on
the grid of cells of side 2^-DIGITS; the kernels read it at the middle of its
cell, ``(x + 1/2) 2^-DIGITS``. Scrambles are drawn from numpy Generators, so
a SeedSequence fixes them.

References
----------
S. Joe and F. Y. Kuo, "Constructing Sobol sequences with better
two-dimensional projections", SIAM J. Sci. Comput. 30, 2635 (2008).
J. Matoušek, "On the L2-discrepancy for anchored boxes", J. Complexity 14,
527 (1998).
"""

from __future__ import annotations

import numba as nb
import numpy as np

from meshstaple._kernels.jit import entry, kernel

DIGITS = 30  # at most 32 (the parity fold of scramble)
# (primitive polynomial as bits, initial direction integers m_1..m_s); dimension 0 is van der Corput's
_DIRECTIONS = ((1, ()), (3, (1,)), (7, (1, 3)), (11, (1, 3, 1)), (13, (1, 1, 1)), (19, (1, 1, 3, 3)),
               (25, (1, 3, 5, 13)), (37, (1, 1, 5, 5, 17)))
MAX_DIMS = len(_DIRECTIONS)
_INV = 1.0 / float(2**DIGITS)


def generator_columns(dims: int) -> np.ndarray:
    """(dims, DIGITS) int64: column k of C_d as an integer, most significant bit = first digit."""
    if not 1 <= dims <= MAX_DIMS:
        raise ValueError(f"dims must be in [1, {MAX_DIMS}], got {dims}")
    cols = np.zeros((dims, DIGITS), dtype=np.int64)
    for d in range(dims):
        poly, init = _DIRECTIONS[d]
        s = poly.bit_length() - 1
        m = list(init) if d else [1] * DIGITS
        for k in range(len(m), DIGITS):
            new = m[k - s] ^ (m[k - s] << s)
            for j in range(1, s):
                if (poly >> (s - j)) & 1:
                    new ^= m[k - j] << j
            m.append(new)
        for k in range(DIGITS):
            cols[d, k] = m[k] << (DIGITS - 1 - k)
    return cols


def scramble(columns: np.ndarray, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """Linear matrix scramble and digital shift of generator columns.

    Row i of L_d is a DIGITS-bit integer (bit DIGITS-1-i set, random bits to
    its left: the earlier digits); digit i of L_d v is the parity of
    ``row_i & v``. Returns the scrambled columns (dims, DIGITS) int64 and the
    shift (dims,) int64.
    """
    dims = columns.shape[0]
    place = np.int64(1) << (DIGITS - 1 - np.arange(DIGITS, dtype=np.int64))  # bit of digit i
    earlier = rng.integers(0, 2**DIGITS, size=(dims, DIGITS), dtype=np.int64) & ~(2 * place - 1)
    rows = earlier | place  # (dims, digit i)
    parity = rows[:, :, None] & columns[:, None, :]  # (dims, digit i, column k)
    for step in (16, 8, 4, 2, 1):  # fold the DIGITS <= 32 bits onto the lowest
        parity ^= parity >> step
    cols = ((parity & 1) * place[None, :, None]).sum(axis=1)
    shift = rng.integers(0, 2**DIGITS, size=dims, dtype=np.int64)
    return np.ascontiguousarray(cols), shift


@nb.njit(inline="always")
def sobol_digits(columns, shift, n, d):
    """Coordinate d of point n as a DIGITS-bit integer (before reading it as a number)."""
    g = n ^ (n >> 1)
    x = shift[d]
    k = 0
    while g:
        if g & 1:
            x ^= columns[d, k]
        g >>= 1
        k += 1
    return x


@kernel
def to_unit(x):
    """A DIGITS-bit integer read at the middle of its cell in [0, 1)."""
    return (x + 0.5) * _INV


@entry
def digit_block(columns, shift, start, count):
    """(count, dims) int64: points start..start+count-1 of one sequence as DIGITS-bit integers."""
    dims = columns.shape[0]
    out = np.empty((count, dims), dtype=np.int64)
    for i in range(count):
        for d in range(dims):
            out[i, d] = sobol_digits(columns, shift, np.int64(start + i), d)
    return out
