"""The ``particle`` section: the one declaration of every design key.

:class:`ParticleSpec` declares each key once (default, rule, meaning). The
config reads it, and the Python factories check their arguments against it
through :func:`declared`, so ``ms.staple(angle=200)`` and
``particle: {angle: 200}`` fail with the same message. Which keys a kind
takes is the signature of its factory (:mod:`meshstaple.particle.kinds`).

Limits (see :mod:`meshstaple.schema`): at most :data:`MAX_NODES` nodes,
:data:`MAX_EDGES` edges, :data:`MAX_NETS` nets of at most
:data:`MAX_NET_VERTICES` vertices in all, and :data:`MAX_ARMS` arms; node
coordinates within 1e30 of the origin; lengths of one design within 1e12 of
its reference length.
"""

from __future__ import annotations

import functools
import inspect
import numbers
from dataclasses import dataclass
from typing import Any

from meshstaple.errors import InputError, shown
from meshstaple.schema import (
    LENGTH_RANGE, Angle, Choice, Count, FilePath, Fraction, Length, Maybe, Real, Rule, Section, Text, check_ratios,
    key,
)

__all__ = ["ParticleSpec", "DEFAULTS", "declared", "MAX_NODES", "MAX_EDGES", "MAX_NETS", "MAX_NET_VERTICES",
           "MAX_ARMS"]

MAX_NODES = 1000
MAX_EDGES = 1000
MAX_NETS = 1000
MAX_NET_VERTICES = 10000
MAX_ARMS = 64

#: Factory parameters whose config key has another name.
ARGUMENT_KEYS = {"section": "cross_section", "path": "file"}


def _plain(value: Any) -> Any:
    """Arrays as nested lists (the Python API may pass numpy arrays)."""
    return value.tolist() if hasattr(value, "tolist") and not isinstance(value, (str, bytes)) else value


def _is_coordinate(c: Any) -> bool:
    return isinstance(c, numbers.Real) and not isinstance(c, bool) and abs(c) <= LENGTH_RANGE[1]


def _is_point(p: Any) -> bool:
    return isinstance(p, (list, tuple)) and len(p) == 3 and all(_is_coordinate(c) for c in p)


def _is_index(i: Any) -> bool:
    return isinstance(i, numbers.Integral) and not isinstance(i, bool)


@dataclass(frozen=True)
class CrossSectionRule(Rule):
    """``round``, ``square`` or ``{rectangle: [a, b]}``; returned as the word or ``("rectangle", (a, b))``."""

    def __call__(self, key: str, value: Any):
        if value in ("round", "square"):
            return value
        if isinstance(value, dict) and list(value) == ["rectangle"]:
            ab = _plain(value["rectangle"])
        elif isinstance(value, (list, tuple)) and len(value) == 2 and value[0] == "rectangle":
            ab = _plain(value[1])
        else:
            raise InputError(key, f"{shown(value)} is not one of round, square, {{rectangle: [a, b]}}")
        if not (isinstance(ab, (list, tuple)) and len(ab) == 2):
            raise InputError(f"{key}.rectangle", f"expected [a, b], got {shown(ab)}")
        side = Length()
        return ("rectangle", (side(f"{key}.rectangle[0]", ab[0]), side(f"{key}.rectangle[1]", ab[1])))

    def describe(self) -> str:
        return "`round`, `square` or `{rectangle: [a, b]}`"


@dataclass(frozen=True)
class Points(Rule):
    """A non-empty list of at most ``hi`` [x, y, z] points, coordinates within 1e30."""

    hi: int = MAX_NODES

    def __call__(self, key: str, value: Any) -> tuple:
        value = _plain(value)
        if not isinstance(value, (list, tuple)) or not value:
            raise InputError(key, "expected a non-empty list of [x, y, z] points")
        if len(value) > self.hi:
            raise InputError(key, f"{len(value)} points; at most {self.hi} are allowed")
        for k, p in enumerate(value):
            if not _is_point(p):
                raise InputError(f"{key}[{k}]", f"expected [x, y, z] numbers within {LENGTH_RANGE[1]:g}, "
                                                f"got {shown(p)}")
        return tuple(tuple(p) for p in value)

    def describe(self) -> str:
        return f"list of [x, y, z], at most {self.hi}"


@dataclass(frozen=True)
class Edges(Rule):
    """A list of at most ``hi`` [i, j] node index pairs (indices below :data:`MAX_NODES`)."""

    hi: int = MAX_EDGES

    def __call__(self, key: str, value: Any) -> tuple:
        value = _plain(value)
        if not isinstance(value, (list, tuple)):
            raise InputError(key, "expected a list of [i, j] node index pairs")
        if len(value) > self.hi:
            raise InputError(key, f"{len(value)} edges; at most {self.hi} are allowed")
        for k, e in enumerate(value):
            if not (isinstance(e, (list, tuple)) and len(e) == 2 and all(_is_index(i) for i in e)):
                raise InputError(f"{key}[{k}]", f"expected [i, j] node indices, got {shown(e)}")
            if not all(0 <= i < MAX_NODES for i in e):
                raise InputError(f"{key}[{k}]", f"node indices run from 0 to at most {MAX_NODES - 1}, "
                                                f"got {shown(e)}")
        return tuple((int(i), int(j)) for i, j in value)

    def describe(self) -> str:
        return f"list of [i, j], at most {self.hi}"


@dataclass(frozen=True)
class Nets(Rule):
    """A list of nets, each at least 3 node indices (backbones) or 3 [x, y, z] points (meshes)."""

    hi: int = MAX_NETS
    vertices: int = MAX_NET_VERTICES

    def __call__(self, key: str, value: Any) -> tuple:
        value = _plain(value)
        if not isinstance(value, (list, tuple)):
            raise InputError(key, "expected a list of nets")
        if len(value) > self.hi:
            raise InputError(key, f"{len(value)} nets; at most {self.hi} are allowed")
        total = 0
        for k, net in enumerate(value):
            net = _plain(net)
            ok = isinstance(net, (list, tuple)) and len(net) >= 3
            if ok and not (all(_is_index(i) and 0 <= i < MAX_NODES for i in net) or all(_is_point(p) for p in net)):
                ok = False
            if not ok:
                raise InputError(f"{key}[{k}]", f"a net is a list of at least 3 node indices (or points), "
                                                f"got {shown(net)}")
            total += len(net)
            if total > self.vertices:
                raise InputError(key, f"more than {self.vertices} net vertices in all")
        return tuple(tuple(tuple(p) if isinstance(p, (list, tuple)) else int(p) for p in _plain(net))
                     for net in value)

    def describe(self) -> str:
        return f"list of nets (node indices, or [x, y, z] for meshes), at most {self.hi}"


@dataclass(frozen=True)
class ParticleSpec(Section):
    """The design: one field per ``particle`` key (see docs/config.md).

    Keys that a kind does not take keep their defaults (and are refused in
    a config); :attr:`kind`'s words are the kinds of
    :data:`meshstaple.particle.kinds.KINDS`.
    """

    SECTION = "particle"

    kind: str = key("staple", Text("a particle kind"), "the design's factory (meshstaple.particle.kinds)")
    crown: float = key(1.0, Length(), "crown length l")
    leg: float = key(0.5, Length(), "leg length w")
    angle: float = key(90.0, Angle(), "crown-leg angle theta")
    twist: float = key(0.0, Real(unit="degrees"), "twist beta: the legs turn by +beta/2 and -beta/2 about the crown")
    diameter: float = key(0.035, Length(), "backbone thickness d (side of a square section)")
    cross_section: Any = key("round", CrossSectionRule(), "section swept along the backbone")
    catch_net: str = key("span", Choice(("span", "legs", "planar")),
                         "staple nets: the fanned quadrilateral, one triangle per leg, or the quadrilateral "
                         "on its best-fit plane (docs/model.md)")
    barb_length: float = key(0.15, Length(), "barb length")
    barb_angle: float = key(30.0, Angle(open_lo=True, open_hi=True), "barb-leg angle, the barb pointing back")
    barb_position: float = key(1.0, Fraction(), "where the barb starts, as a fraction of the leg from the crown")
    arms: int = key(3, Count(1, MAX_ARMS, "a star's arms"), "number of star arms k")
    arm: float = key(0.5, Length(), "star arm length")
    layout: str = key("planar", Choice(("planar", "spatial")), "star arms in a plane or spread over the sphere")
    nodes: Any = key(None, Maybe(Points()), "backbone nodes [x, y, z]")
    edges: Any = key((), Edges(), "backbone edges as node index pairs")
    nets: Any = key((), Nets(), "catch nets: node indices (backbone) or points (mesh)")
    file: str | None = key(None, Maybe(FilePath()), "surface file of kind mesh, relative to the config")
    reference_length: float | None = key(None, Maybe(Length()),
                                         "l of Eqs. 3 and 9; default the crown, 2 arm, or the largest span")


#: The declared defaults, for the factories' signatures.
DEFAULTS = ParticleSpec()


def _lengths(keys, values: dict) -> dict[str, float]:
    """The length-valued arguments, as dotted key -> length."""
    out = {}
    for k in keys:
        rule, value = ParticleSpec.rule(k), values[k]
        if isinstance(rule, Length) or (isinstance(rule, Maybe) and isinstance(rule.rule, Length)):
            out[f"particle.{k}"] = value
        elif isinstance(rule, CrossSectionRule) and isinstance(value, tuple):
            out[f"particle.{k}.rectangle[0]"], out[f"particle.{k}.rectangle[1]"] = value[1]
    return out


def declared(reference: str | None = None):
    """Check a factory's arguments against :class:`ParticleSpec`.

    Each parameter is the key of the same name (``section`` is
    ``cross_section``, ``path`` is ``file``). The wrapped factory checks
    every argument with its key's rule, then, if ``reference`` names one of
    them, that every other length is within 1e12 of it
    (:func:`~meshstaple.schema.check_ratios`), and calls the factory with
    the normalised values. ``factory.keys`` lists the keys it takes;
    ``factory.from_checked(values)`` builds from values a
    :class:`ParticleSpec` already checked (only the ratio rule runs).
    """

    def wrap(factory):
        signature = inspect.signature(factory)
        names = tuple(signature.parameters)
        keys = tuple(ARGUMENT_KEYS.get(n, n) for n in names)
        missing = set(keys) - set(ParticleSpec.keys())
        if missing:
            raise TypeError(f"{factory.__name__} takes undeclared keys {sorted(missing)}")

        def from_checked(values: dict):
            if reference is not None:
                lengths = _lengths([k for k in keys if k != reference], values)
                check_ratios(f"particle.{reference}", values[reference], lengths)
            return factory(**{n: values[k] for n, k in zip(names, keys)})

        @functools.wraps(factory)
        def checked(*args, **kwargs):
            bound = signature.bind(*args, **kwargs)
            bound.apply_defaults()
            return from_checked({k: ParticleSpec.check(k, bound.arguments[n]) for n, k in zip(names, keys)})

        checked.keys = keys
        checked.from_checked = from_checked
        return checked

    return wrap
