"""The ``sweep`` section: grid axes over design keys, and the filters that skip designs.

Each axis is a dotted ``particle`` or ``model`` key with its values,
``{linspace: [start, stop, count]}`` or a list. Every value is checked by
its key's rule when the config is read, and every key must apply to the
config's kind (unless ``particle.kind`` is swept too). At most
:data:`MAX_DESIGNS` grid points.

Filters (``skip``) are registered in :data:`FILTERS`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from meshstaple.config.sections import ModelSpec
from meshstaple.errors import InputError, shown
from meshstaple.particle.kinds import kind_of
from meshstaple.particle.spec import ParticleSpec
from meshstaple.schema import Choice, Count, Real, suggestion

__all__ = ["SweepSpec", "FILTERS", "MAX_DESIGNS", "read_sweep", "crossing_legs", "dotted_keys"]

MAX_DESIGNS = 1_000_000



def crossing_legs(config) -> bool:
    r"""Whether a design's legs cross (:attr:`~meshstaple.particle.kinds.Kind.crossing_leg` of its kind):
    untwisted and :math:`2 w \cos\theta > l` for staples and barbed staples (paper, Sec. 7)."""
    return kind_of(config.particle.kind).legs_cross(config.particle)


#: Design filters of ``sweep.skip``: name -> predicate on a Config.
FILTERS = {"crossing_legs": crossing_legs}

GRID_SECTIONS = {"particle": ParticleSpec, "model": ModelSpec}


def dotted_keys(raw: dict, sections: dict) -> dict:
    """A grid's or a search space's keys, all dotted: ``particle: {angle: ..}`` (what ``--set``
    makes of ``sweep.grid.particle.angle=..``) read as ``particle.angle: ..``, in order.

    Parameters
    ----------
    raw : dict
        The mapping as read; keys that name no section of ``sections`` are kept as they are.
    sections : dict
        Section name -> its declaration, the sections whose keys may be nested.
    """
    out = {}
    for key, spec in raw.items():
        if isinstance(key, str) and key in sections and isinstance(spec, dict):
            for leaf, sub in spec.items():
                out[f"{key}.{leaf}"] = sub
        else:
            out[key] = spec
    return out


@dataclass(frozen=True)
class SweepSpec:
    """Cartesian grid over dotted config keys; ``skip`` names design filters."""

    grid: tuple[tuple[str, tuple], ...] = ()
    skip: tuple[str, ...] = ()

    @property
    def size(self) -> int:
        """The number of grid points (the product of the axes' lengths)."""
        return math.prod(len(values) for _, values in self.grid)


def _axis(gkey: str, spec):
    """The length of one axis and a function that makes its values (not yet checked against their key),
    so that the grid's size is known before any value is made."""
    if isinstance(spec, dict):
        if list(spec) != ["linspace"]:
            raise InputError(gkey, f"expected {{linspace: [start, stop, count]}} or a list, got {shown(spec)}")
        ls = spec["linspace"]
        if not (isinstance(ls, list) and len(ls) == 3):
            raise InputError(f"{gkey}.linspace", f"expected [start, stop, count], got {shown(ls)}")
        a, b = Real()(f"{gkey}.linspace[0]", ls[0]), Real()(f"{gkey}.linspace[1]", ls[1])
        n = Count(1, MAX_DESIGNS, "grid points of a sweep")(f"{gkey}.linspace[2]", ls[2])
        if n == 1 and a != b:
            raise InputError(f"{gkey}.linspace[2]", f"1 grid point cannot span {shown(a)} to {shown(b)}: "
                                                   "give a count of at least 2, or start = stop")
        return n, lambda: tuple(a + (b - a) * i / (n - 1) for i in range(n)) if n > 1 else (a,)
    if isinstance(spec, list) and spec:
        return len(spec), lambda: tuple(spec)
    raise InputError(gkey, f"expected {{linspace: [start, stop, count]}} or a non-empty list, got {shown(spec)}")


def read_sweep(raw, sections: dict) -> SweepSpec | None:
    """The sweep section of a raw config; ``sections`` holds the particle spec read before it.

    Raises
    ------
    InputError
        Unknown keys, a malformed axis, a value its key's rule refuses
        (``sweep.grid.<key>: value ... is invalid: ...``), a key the kind
        does not take, more than :data:`MAX_DESIGNS` grid points, or an
        unknown filter.
    """
    if raw is None:
        return None
    if not isinstance(raw, dict):
        raise InputError("sweep", "expected a mapping with grid (and optional skip)")
    for name in raw:
        if name not in ("grid", "skip"):
            extra = suggestion(name, ["grid", "skip"], prefix="sweep.") or "; known keys: grid, skip"
            raise InputError(f"sweep.{name if isinstance(name, str) else shown(name)}", f"unknown key{extra}")
    grid = raw.get("grid")
    if isinstance(grid, dict):
        grid = dotted_keys(grid, GRID_SECTIONS)
    if not isinstance(grid, dict) or not grid:
        raise InputError("sweep.grid", "expected a mapping of dotted keys to {linspace: [start, stop, count]} or a list")
    kind = kind_of(sections["particle"].kind)
    kind_swept = "particle.kind" in grid
    planned, size = [], 1
    for name, spec in grid.items():
        gkey = f"sweep.grid.{name if isinstance(name, str) else shown(name)}"
        section, _, leaf = str(name).partition(".")
        declaration = GRID_SECTIONS.get(section)
        if declaration is None or leaf not in declaration.keys():
            known = [f"{s}.{k}" for s, d in GRID_SECTIONS.items() for k in d.keys()]
            raise InputError(gkey, f"is not a particle or model key{suggestion(name, known)}")
        if section == "particle" and leaf != "kind" and not kind_swept and leaf not in kind.keys:
            raise InputError(gkey, f"does not apply to kind {kind.name}; its keys are {', '.join(kind.keys)}")
        count, make = _axis(gkey, spec)
        size *= count
        if size > MAX_DESIGNS:
            raise InputError(gkey, f"the grid has more than {MAX_DESIGNS} points")
        planned.append((name, gkey, section, leaf, declaration, make))
    axes = []
    for name, gkey, section, leaf, declaration, make in planned:  # values made once the size is known to fit
        values = make()
        for value in values:
            try:
                kind_of(value) if (section, leaf) == ("particle", "kind") else declaration.check(leaf, value)
            except InputError as exc:
                raise InputError(gkey, f"value {shown(value)} is invalid: {exc}") from None
        axes.append((str(name), values))
    skip = raw.get("skip", [])
    if isinstance(skip, str):
        skip = [skip]
    if not isinstance(skip, list):
        raise InputError("sweep.skip", f"expected a list of filters ({', '.join(FILTERS)}), got {shown(skip)}")
    for s in skip:
        Choice(tuple(FILTERS))("sweep.skip", s)
    return SweepSpec(grid=tuple(axes), skip=tuple(skip))
