"""The registry of particle kinds: what every layer needs to know about a kind.

Each :class:`Kind` names its factory; the factory's parameters are the
``particle`` keys the kind takes (:func:`~meshstaple.particle.spec.declared`),
and its parameters without a default are the keys it requires. The config
refuses every other key, the sweep's ``crossing_legs`` filter and the design
map's boundary read :attr:`Kind.crossing_leg`, and pancaking reads
:attr:`Kind.crown_edge` through :func:`meshstaple.particle.orient.crown_edge`.

Adding a kind is one factory (in :mod:`meshstaple.particle.factories`) and
one entry in :data:`KINDS`.

The ``mesh`` kind's factory lives in the mesh layer, above this one; it is
named by its import path and imported when a mesh particle is built (the
one upward reference of the particle layer, see docs/architecture.md).
"""

from __future__ import annotations

import importlib
import inspect
from collections.abc import Callable
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path

import numpy as np

from meshstaple.errors import InputError
from meshstaple.particle import factories
from meshstaple.particle.particle import Particle
from meshstaple.particle.spec import ARGUMENT_KEYS, ParticleSpec
from meshstaple.schema import Choice, FilePath, Maybe

__all__ = ["Kind", "KINDS", "kind_of", "build_particle", "longest_edge", "joint_crown"]


def longest_edge(particle: Particle) -> int:
    """The crown of a generic backbone: its longest edge."""
    return int(np.argmax(particle.segment_lengths))


def joint_crown(particle: Particle) -> int:
    """The crown of staple-like factories: the edge joining nodes 1 and 2."""
    for e, (i, j) in enumerate(particle.edges):
        if {int(i), int(j)} == {1, 2}:
            return e
    return longest_edge(particle)


@dataclass(frozen=True)
class Kind:
    """One particle kind.

    Attributes
    ----------
    name : str
        The config's word (``particle.kind``).
    factory : callable or str
        The :func:`~meshstaple.particle.spec.declared` factory, or its
        ``"module:function"`` import path.
    crown_edge : callable
        ``crown_edge(particle) -> int``: the edge pancaking lays along the
        horizontal plane (:mod:`meshstaple.particle.orient`).
    crossing_leg : callable, optional
        ``crossing_leg(crown, angle, twist) -> float``: the leg length above
        which the legs cross (``inf`` if they cannot); kinds without legs
        have none.
    """

    name: str
    factory: Callable | str
    crown_edge: Callable[[Particle], int] = longest_edge
    crossing_leg: Callable[[float, float, float], float] | None = None

    @cached_property
    def function(self) -> Callable:
        """The factory itself (imported on first use when given by path)."""
        if callable(self.factory):
            return self.factory
        module, _, name = self.factory.partition(":")
        return getattr(importlib.import_module(module), name)

    @cached_property
    def keys(self) -> tuple[str, ...]:
        """The ``particle`` keys this kind takes (besides ``kind``)."""
        return self.function.keys

    @cached_property
    def required(self) -> tuple[str, ...]:
        """The keys without a default: the factory's parameters without one."""
        params = inspect.signature(self.function).parameters.values()
        return tuple(ARGUMENT_KEYS.get(p.name, p.name) for p in params if p.default is inspect.Parameter.empty)

    def legs_cross(self, spec: ParticleSpec) -> bool:
        """Whether the design's legs cross (never for kinds without ``crossing_leg``)."""
        return self.crossing_leg is not None and factories.legs_cross(spec.crown, spec.leg, spec.angle, spec.twist)

    def build(self, spec: ParticleSpec, base_dir: str | Path = ".") -> Particle:
        """The particle a spec of this kind describes; file keys are relative to ``base_dir``.

        The spec's values are checked already: the factory runs its geometry
        rules only (``from_checked``).
        """
        values = {}
        for key in self.keys:
            value = getattr(spec, key)
            rule = ParticleSpec.rule(key)
            if isinstance(rule, Maybe) and isinstance(rule.rule, FilePath) and value is not None:
                path = Path(value)
                value = str(path if path.is_absolute() else Path(base_dir) / path)
            values[key] = value
        return self.function.from_checked(values)


KINDS: dict[str, Kind] = {k.name: k for k in (
    Kind("staple", factories.staple, joint_crown, factories.crossing_leg),
    Kind("zshape", factories.zshape, joint_crown),
    Kind("barbed_staple", factories.barbed_staple, joint_crown, factories.crossing_leg),
    Kind("star", factories.star),
    Kind("backbone", factories.backbone),
    Kind("mesh", "meshstaple.mesh.load:load_mesh_particle"),
    Kind("sphere", factories.sphere),
)}

_KIND = Choice(tuple(KINDS))


def kind_of(name: str, key: str = "particle.kind") -> Kind:
    """The registered kind of a name, or an :class:`InputError` with a suggestion."""
    return KINDS[_KIND(key, name)]


def build_particle(spec: ParticleSpec, base_dir: str | Path = ".") -> Particle:
    """Build the :class:`~meshstaple.particle.Particle` a spec describes.

    Relative file paths (``particle.file``) are taken from ``base_dir``.
    """
    kind = kind_of(spec.kind)
    missing = [k for k in kind.required if getattr(spec, k) is None]
    if missing:
        raise InputError(f"particle.{missing[0]}", f"required for kind {kind.name}")
    return kind.build(spec, base_dir)
