"""Counter-based random numbers and random poses, generated inside kernels.

Each chunk of samples has a 64-bit key drawn from numpy's SeedSequence; the
d-th uniform of sample i is ``mix(key + (i * D + d + 1) * gamma)`` (the
SplitMix64 output function on a Weyl sequence). Every number depends only on
(seed, chunk, i, d), never on the thread that computes it, so results are
identical for any number of threads, processes or workers.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from meshstaple._kernels.jit import entry, kernel
from meshstaple._kernels.rotations import store_matrix, uniform_rotation

_GAMMA = np.uint64(0x9E3779B97F4A7C15)
_M1 = np.uint64(0xBF58476D1CE4E5B9)
_M2 = np.uint64(0x94D049BB133111EB)
_INV53 = 1.0 / 9007199254740992.0

# Orientation modes of the relative rotation (the only definition; Python code imports these).
ISOTROPIC = 0
PANCAKE = 1
FIXED = 2
EULER = 3
# Placement modes of a point on a sphere (:func:`sphere_direction`).
AREA = 0
POLAR = 1


def chunk_key(seed: int, chunk: int, stream: int = 0) -> np.uint64:
    """The 64-bit key of one chunk: SeedSequence(seed) child (stream, chunk)."""
    ss = np.random.SeedSequence(entropy=int(seed), spawn_key=(int(stream), int(chunk)))
    return ss.generate_state(1, dtype=np.uint64)[0]


@kernel
def uniform(key, counter):
    """Uniform double in [0, 1) for a (key, counter) pair."""
    z = key + (np.uint64(counter) + np.uint64(1)) * _GAMMA
    z = (z ^ (z >> np.uint64(30))) * _M1
    z = (z ^ (z >> np.uint64(27))) * _M2
    z = z ^ (z >> np.uint64(31))
    return float(z >> np.uint64(11)) * _INV53


@nb.njit(inline="always")
def haar_rotation(u1, u2, u3, out):
    """Haar-uniform rotation from three uniforms, written into out (3, 3)."""
    store_matrix(uniform_rotation(u1, u2, u3), out)


@nb.njit(inline="always")
def _yaw_base(yaw, base, out):
    """out = Rz(yaw) @ base."""
    c = math.cos(yaw)
    s = math.sin(yaw)
    for j in range(3):
        out[0, j] = c * base[0, j] - s * base[1, j]
        out[1, j] = s * base[0, j] + c * base[1, j]
        out[2, j] = base[2, j]


@nb.njit(inline="always")
def euler_zyz(u1, u2, u3, out):
    """R = Rz(2 pi u1) Ry(pi u2) Rz(2 pi u3): Euler angles uniform in their ranges (not Haar), into out."""
    a = 2.0 * math.pi * u1
    b = math.pi * u2
    g = 2.0 * math.pi * u3
    ca, sa = math.cos(a), math.sin(a)
    cb, sb = math.cos(b), math.sin(b)
    cg, sg = math.cos(g), math.sin(g)
    out[0, 0] = ca * cb * cg - sa * sg
    out[0, 1] = -ca * cb * sg - sa * cg
    out[0, 2] = ca * sb
    out[1, 0] = sa * cb * cg + ca * sg
    out[1, 1] = -sa * cb * sg + ca * cg
    out[1, 2] = sa * sb
    out[2, 0] = -sb * cg
    out[2, 1] = sb * sg
    out[2, 2] = cb


@kernel
def relative_rotation(mode, u1, u2, u3, bases, out, tmp):
    """Orientation of particle 2 in particle 1's body frame.

    Isotropic: Haar-uniform. Pancake: both particles rest in one of their
    pancake orientations ``bases`` (picked with u1 for particle 1 and u2 for
    particle 2) under an independent uniform yaw about the vertical; the
    relative orientation is R1^T R2, and since yaws commute only their
    difference (u3) matters. Fixed: ``bases[0]`` (validation against
    closed forms at a given relative angle). Euler: the implementation
    hypothesis of uniform ZYZ Euler angles (:func:`euler_zyz`), which
    over-weights the poles of the middle angle compared with Haar.
    """
    if mode == ISOTROPIC:
        haar_rotation(u1, u2, u3, out)
        return
    if mode == EULER:
        euler_zyz(u1, u2, u3, out)
        return
    if mode == FIXED:
        for i in range(3):
            for j in range(3):
                out[i, j] = bases[0, i, j]
        return
    nb_ = bases.shape[0]
    i1 = min(int(u1 * nb_), nb_ - 1)
    i2 = min(int(u2 * nb_), nb_ - 1)
    _yaw_base(2.0 * math.pi * u3, bases[i2], tmp)
    b1 = bases[i1]
    for i in range(3):
        for j in range(3):
            out[i, j] = b1[0, i] * tmp[0, j] + b1[1, i] * tmp[1, j] + b1[2, i] * tmp[2, j]


@kernel
def unit_vector(u1, u2):
    """Uniform unit vector from two uniforms."""
    z = 2.0 * u1 - 1.0
    s = math.sqrt(max(0.0, 1.0 - z * z))
    phi = 2.0 * math.pi * u2
    return s * math.cos(phi), s * math.sin(phi), z


@nb.njit(inline="always")
def sphere_direction(mode, u1, u2):
    """Unit vector from two uniforms: area-uniform (AREA, :func:`unit_vector`) or
    uniform in the spherical angles (POLAR: polar angle pi u1, azimuth 2 pi u2)."""
    if mode == POLAR:
        t = math.pi * u1
        s = math.sin(t)
        phi = 2.0 * math.pi * u2
        return s * math.cos(phi), s * math.sin(phi), math.cos(t)
    return unit_vector(u1, u2)


@entry(parallel=True)
def rotations(key, n, ndim, offset, mode, bases):
    """(n, 3, 3) relative rotations from uniforms offset..offset+2 of each sample."""
    out = np.empty((n, 3, 3))
    for i in nb.prange(n):
        base = np.uint64(i) * np.uint64(ndim) + np.uint64(offset)
        tmp = np.empty((3, 3))
        relative_rotation(mode, uniform(key, base), uniform(key, base + np.uint64(1)),
                          uniform(key, base + np.uint64(2)), bases, out[i], tmp)
    return out


@entry(parallel=True)
def uniforms(key, n, ndim):
    """(n, ndim) uniforms of the chunk, as the kernels see them."""
    out = np.empty((n, ndim))
    for i in nb.prange(n):
        for d in range(ndim):
            out[i, d] = uniform(key, np.uint64(i) * np.uint64(ndim) + np.uint64(d))
    return out
