"""Rotations and random poses built inside kernels from quaternions and uniforms.

Scalar kernels return tuples (a rotation is the row-major 9-tuple
``(r00, r01, r02, r10, ..., r22)``), so that fused loops allocate nothing.
Batched kernels take arrays and return arrays. Uniforms come from the
caller, so results depend only on the caller's generator and seed.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from meshstaple._kernels.jit import entry, kernel


@kernel
def quat_to_matrix(w, x, y, z):
    """Rotation of the quaternion (w, x, y, z), normalised, as a row-major 9-tuple."""
    s = 2.0 / (w * w + x * x + y * y + z * z)
    return (1.0 - s * (y * y + z * z), s * (x * y - z * w), s * (x * z + y * w),
            s * (x * y + z * w), 1.0 - s * (x * x + z * z), s * (y * z - x * w),
            s * (x * z - y * w), s * (y * z + x * w), 1.0 - s * (x * x + y * y))


@kernel
def uniform_quaternion(u1, u2, u3):
    """Haar-uniform unit quaternion (w, x, y, z) from three uniforms in [0, 1).

    Shoemake (1992): with a = sqrt(1 - u1), b = sqrt(u1),
    q = (b cos 2 pi u3, a sin 2 pi u2, a cos 2 pi u2, b sin 2 pi u3).
    """
    a = math.sqrt(1.0 - u1)
    b = math.sqrt(u1)
    t2 = 2.0 * math.pi * u2
    t3 = 2.0 * math.pi * u3
    return b * math.cos(t3), a * math.sin(t2), a * math.cos(t2), b * math.sin(t3)


@kernel
def uniform_rotation(u1, u2, u3):
    """Haar-uniform rotation from three uniforms, as a row-major 9-tuple."""
    w, x, y, z = uniform_quaternion(u1, u2, u3)
    return quat_to_matrix(w, x, y, z)


@kernel
def ball_point(u1, u2, u3, radius):
    """Uniform point in the ball of ``radius`` about the origin from three uniforms.

    Radius ``radius * u1**(1/3)``, polar cosine ``2 u2 - 1``, azimuth ``2 pi u3``.
    """
    r = radius * u1 ** (1.0 / 3.0)
    c = 2.0 * u2 - 1.0
    s = math.sqrt(max(0.0, 1.0 - c * c))
    phi = 2.0 * math.pi * u3
    return r * s * math.cos(phi), r * s * math.sin(phi), r * c


@kernel
def store_matrix(m, out):
    """Write the row-major 9-tuple m into out (3, 3)."""
    for a in range(3):
        for b in range(3):
            out[a, b] = m[3 * a + b]


@kernel(parallel=True)
def uniform_rotations(u):
    """(k, 3) uniforms -> (k, 3, 3) Haar-uniform rotations (see :func:`uniform_quaternion`)."""
    out = np.empty((u.shape[0], 3, 3))
    for i in nb.prange(u.shape[0]):
        store_matrix(uniform_rotation(u[i, 0], u[i, 1], u[i, 2]), out[i])
    return out


@entry(parallel=True)
def rotation_errors(rotations):
    """(k,) largest of |R^T R - I| (entrywise) and |det R - 1| for (k, 3, 3) matrices."""
    k = rotations.shape[0]
    out = np.empty(k)
    for i in nb.prange(k):
        r = rotations[i]
        worst = 0.0
        for a in range(3):
            for b in range(3):
                g = r[0, a] * r[0, b] + r[1, a] * r[1, b] + r[2, a] * r[2, b]
                worst = max(worst, abs(g - (1.0 if a == b else 0.0)))
        det = (r[0, 0] * (r[1, 1] * r[2, 2] - r[1, 2] * r[2, 1])
               - r[0, 1] * (r[1, 0] * r[2, 2] - r[1, 2] * r[2, 0])
               + r[0, 2] * (r[1, 0] * r[2, 1] - r[1, 1] * r[2, 0]))
        out[i] = max(worst, abs(det - 1.0))
    return out
