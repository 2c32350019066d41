r"""Bounce sectors :math:`\Omega_b` of Eq. 7: a uniform direction of the sector per call.

Each rule draws from the counter-based stream: ``uniform(key, counter + k)``
for k below its registered width. n is the unit contact normal from particle
1 to particle 2, u the throw direction. See docs/model.md, "Eq. 7".

``hemisphere``
    :math:`\{b : b\cdot n \ge 0\}`, the directions leaving the contact.
``reflection_cone``
    The cone of half-angle ``bounce_cone`` about the mirror reflection of u,
    within that hemisphere (rejection, at most 64 tries, then the reflection).
``normal_cone``
    The cone of half-angle ``bounce_cone`` about n.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from meshstaple._kernels.geometry import dot, orthonormal_pair
from meshstaple._kernels.jit import kernel
from meshstaple._kernels.rules import Family
from meshstaple._kernels.sampling import uniform, unit_vector

__all__ = ["BOUNCES", "Hemisphere", "ReflectionCone", "NormalCone", "bounce_direction", "cone_direction"]

REFLECTION_TRIES = 64


def bounce_direction(rule, key, counter, nx, ny, nz, ux, uy, uz):
    """Dispatcher (compiled code only): a direction of the sector ``rule``, as (bx, by, bz)."""
    raise NotImplementedError("bounce_direction is called from compiled kernels")


BOUNCES = Family("model.bounce", bounce_direction)


@kernel
def cone_direction(ax, ay, az, cos_half, u1, u2):
    """Uniform direction in the cone of half-angle acos(cos_half) about unit a, from two uniforms.

    The polar cosine is uniform in [cos_half, 1] (equal solid angle), the
    azimuth uniform about a.
    """
    px, py, pz, qx, qy, qz = orthonormal_pair(ax, ay, az)
    ca = 1.0 - u1 * (1.0 - cos_half)
    sa = math.sqrt(max(0.0, 1.0 - ca * ca))
    ph = 2.0 * math.pi * u2
    return (ca * ax + sa * (math.cos(ph) * px + math.sin(ph) * qx),
            ca * ay + sa * (math.cos(ph) * py + math.sin(ph) * qy),
            ca * az + sa * (math.cos(ph) * pz + math.sin(ph) * qz))


class Hemisphere(NamedTuple):
    """Omega_b = the hemisphere b . n >= 0 (no parameters)."""


class ReflectionCone(NamedTuple):
    """Omega_b = the cone about the mirror reflection of the throw, within the hemisphere."""

    cos_half: float


class NormalCone(NamedTuple):
    """Omega_b = the cone about the contact normal."""

    cos_half: float


@BOUNCES.rule("hemisphere", Hemisphere, uniforms=2)
@kernel
def hemisphere(rule, key, counter, nx, ny, nz, ux, uy, uz):
    """A uniform direction, flipped into the hemisphere b . n >= 0."""
    bx, by, bz = unit_vector(uniform(key, counter), uniform(key, counter + np.uint64(1)))
    if dot(bx, by, bz, nx, ny, nz) < 0.0:
        return -bx, -by, -bz
    return bx, by, bz


@BOUNCES.rule("reflection_cone", ReflectionCone, uniforms=2 * REFLECTION_TRIES)
@kernel
def reflection_cone(rule, key, counter, nx, ny, nz, ux, uy, uz):
    """Uniform in the cone about the reflection of u, restricted to b . n >= 0 by rejection."""
    un = dot(ux, uy, uz, nx, ny, nz)
    rx = ux - 2.0 * un * nx
    ry = uy - 2.0 * un * ny
    rz = uz - 2.0 * un * nz
    for attempt in range(REFLECTION_TRIES):
        bx, by, bz = cone_direction(rx, ry, rz, rule.cos_half, uniform(key, counter + np.uint64(2 * attempt)),
                                    uniform(key, counter + np.uint64(2 * attempt + 1)))
        if dot(bx, by, bz, nx, ny, nz) >= 0.0:
            return bx, by, bz
    return rx, ry, rz


@BOUNCES.rule("normal_cone", NormalCone, uniforms=2)
@kernel
def normal_cone(rule, key, counter, nx, ny, nz, ux, uy, uz):
    """Uniform in the cone about the contact normal n."""
    return cone_direction(nx, ny, nz, rule.cos_half, uniform(key, counter), uniform(key, counter + np.uint64(1)))
