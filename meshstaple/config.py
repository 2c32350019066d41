"""YAML configs: the sole reader of YAML, validated against a schema.

A config has the sections ``particle``, ``model``, ``sampling`` and
optionally ``sweep``. Every key is checked for its type and range; errors
raise :class:`meshstaple.errors.InputError` naming the dotted key, the value
and the rule. Command-line overrides (``--set particle.angle=60``) are merged
before validation.
"""

from __future__ import annotations

import difflib
import hashlib
import json
import math
from dataclasses import dataclass, field, asdict, replace
from pathlib import Path
from typing import Any

import yaml

from meshstaple.errors import InputError
from meshstaple.model.outputs import OUTPUTS

__all__ = [
    "Config",
    "ParticleSpec",
    "ModelSpec",
    "SamplingSpec",
    "SweepSpec",
    "OUTPUTS",
    "load_config",
    "parse_config",
    "apply_overrides",
    "build_particle",
]

KINDS = ("staple", "zshape", "barbed_staple", "star", "backbone", "mesh", "sphere")


# -- value checks -------------------------------------------------------------

def _is_number(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def _number(key: str, v: Any) -> float:
    if not _is_number(v):
        raise InputError(key, f"expected a number, got {type(v).__name__} {v!r}")
    if not math.isfinite(v):
        raise InputError(key, f"must be finite, got {v!r}")
    return float(v)


def _positive(key: str, v: Any) -> float:
    x = _number(key, v)
    if x <= 0:
        raise InputError(key, f"must be positive, got {v!r}")
    return x


def _nonneg(key: str, v: Any) -> float:
    x = _number(key, v)
    if x < 0:
        raise InputError(key, f"must be >= 0, got {v!r}")
    return x


def _angle(key: str, v: Any) -> float:
    x = _number(key, v)
    if not 0.0 <= x <= 180.0:
        raise InputError(key, f"{v!r} is outside [0, 180] degrees")
    return x


def _any_angle(key: str, v: Any) -> float:
    return _number(key, v)


def _count(key: str, v: Any, minimum: int = 1) -> int:
    if isinstance(v, float) and v.is_integer():
        v = int(v)
    if not isinstance(v, int) or isinstance(v, bool):
        raise InputError(key, f"expected a whole number, got {type(v).__name__} {v!r}")
    if v < minimum:
        raise InputError(key, f"must be >= {minimum}, got {v!r}")
    return v


def _choice(options: tuple[str, ...]):
    def check(key: str, v: Any) -> str:
        if v not in options:
            hint = difflib.get_close_matches(str(v), options, n=1)
            extra = f"; did you mean {hint[0]!r}?" if hint else ""
            raise InputError(key, f"{v!r} is not one of {', '.join(options)}{extra}")
        return v

    return check


def _optional(check):
    def wrapped(key: str, v: Any):
        return None if v is None else check(key, v)

    return wrapped


def _fraction(key: str, v: Any) -> float:
    x = _number(key, v)
    if not 0.0 < x <= 1.0:
        raise InputError(key, f"must be in (0, 1], got {v!r}")
    return x


def _cross_section(key: str, v: Any):
    if v in ("round", "square"):
        return v
    if isinstance(v, dict) and list(v) == ["rectangle"]:
        ab = v["rectangle"]
        if not (isinstance(ab, list) and len(ab) == 2):
            raise InputError(f"{key}.rectangle", f"expected [a, b], got {ab!r}")
        return ("rectangle", (_positive(f"{key}.rectangle[0]", ab[0]), _positive(f"{key}.rectangle[1]", ab[1])))
    raise InputError(key, f"{v!r} is not one of round, square, {{rectangle: [a, b]}}")


def _outputs(key: str, v: Any) -> tuple[str, ...]:
    if isinstance(v, str):
        v = [v]
    if not isinstance(v, list) or not v:
        raise InputError(key, f"expected a non-empty list of outputs, got {v!r}")
    for item in v:
        _choice(OUTPUTS)(key, item)
    return tuple(dict.fromkeys(v))


def _points(key: str, v: Any) -> list:
    if not isinstance(v, list) or not v:
        raise InputError(key, "expected a non-empty list of [x, y, z] points")
    for k, p in enumerate(v):
        if not (isinstance(p, list) and len(p) == 3 and all(_is_number(c) and math.isfinite(c) for c in p)):
            raise InputError(f"{key}[{k}]", f"expected [x, y, z] numbers, got {p!r}")
    return v


def _edges(key: str, v: Any) -> list:
    if not isinstance(v, list):
        raise InputError(key, "expected a list of [i, j] node index pairs")
    for k, e in enumerate(v):
        if not (isinstance(e, list) and len(e) == 2 and all(isinstance(i, int) and not isinstance(i, bool) for i in e)):
            raise InputError(f"{key}[{k}]", f"expected [i, j] node indices, got {e!r}")
    return v


def _nets(key: str, v: Any) -> list:
    if not isinstance(v, list):
        raise InputError(key, "expected a list of nets")
    for k, net in enumerate(v):
        if not isinstance(net, list) or len(net) < 3:
            raise InputError(f"{key}[{k}]", f"a net is a list of at least 3 node indices (or points), got {net!r}")
    return v


def _path(key: str, v: Any) -> str:
    if not isinstance(v, str) or not v:
        raise InputError(key, f"expected a file path, got {v!r}")
    return v


# -- the schema ---------------------------------------------------------------

_PARTICLE = {
    "kind": (_choice(KINDS), "staple"),
    "crown": (_positive, 1.0),
    "leg": (_positive, 0.5),
    "angle": (_angle, 90.0),
    "twist": (_any_angle, 0.0),
    "diameter": (_positive, 0.035),
    "cross_section": (_cross_section, "round"),
    "catch_net": (_choice(("span", "legs")), "span"),
    "barb_length": (_positive, 0.15),
    "barb_angle": (_angle, 30.0),
    "barb_position": (_fraction, 1.0),
    "arms": (_count, 3),
    "arm": (_positive, 0.5),
    "layout": (_choice(("planar", "spatial")), "planar"),
    "nodes": (_points, None),
    "edges": (_edges, []),
    "nets": (_nets, []),
    "file": (_path, None),
    "reference_length": (_optional(_positive), None),
}

_MODEL = {
    "orientation": (_choice(("isotropic", "pancake")), "isotropic"),
    "pancake_rule": (_choice(("symmetric", "minimum")), "symmetric"),
    "packing_constant": (_positive, 11.5),
    "outputs": (_outputs, list(OUTPUTS)),
    "sampling_radius": (_optional(_positive), None),
    "placement_centre": (_choice(("centroid", "box")), "centroid"),
    "bounce": (_choice(("hemisphere", "reflection_cone")), "hemisphere"),
    "bounce_cone": (_angle, 45.0),
    "trap": (_choice(("blocked", "corner")), "blocked"),
}

_SAMPLING = {
    "samples": (_count, 200000),
    "seed": (lambda k, v: _count(k, v, 0), 1),
    "backend": (_choice(("auto", "capsule", "mesh")), "auto"),
    "estimator": (_choice(("auto", "union", "plain")), "auto"),
    "target_rse": (_optional(_positive), None),
    "time_budget": (_optional(_positive), None),
    "directions": (_count, 1),
    "segments": (lambda k, v: _count(k, v, 3), 32),
    "chunk": (_count, 65536),
    "tbt_chunk": (_count, 4096),
}

_SECTIONS = {"particle": _PARTICLE, "model": _MODEL, "sampling": _SAMPLING}


@dataclass(frozen=True)
class ParticleSpec:
    kind: str = "staple"
    crown: float = 1.0
    leg: float = 0.5
    angle: float = 90.0
    twist: float = 0.0
    diameter: float = 0.035
    cross_section: Any = "round"
    catch_net: str = "span"
    barb_length: float = 0.15
    barb_angle: float = 30.0
    barb_position: float = 1.0
    arms: int = 3
    arm: float = 0.5
    layout: str = "planar"
    nodes: Any = None
    edges: Any = ()
    nets: Any = ()
    file: str | None = None
    reference_length: float | None = None


@dataclass(frozen=True)
class ModelSpec:
    """Model options. See docs/model.md for the choices behind each."""

    orientation: str = "isotropic"
    pancake_rule: str = "symmetric"
    packing_constant: float = 11.5
    outputs: tuple[str, ...] = OUTPUTS
    sampling_radius: float | None = None
    placement_centre: str = "centroid"
    bounce: str = "hemisphere"
    bounce_cone: float = 45.0
    trap: str = "blocked"


@dataclass(frozen=True)
class SamplingSpec:
    samples: int = 200000
    seed: int = 1
    backend: str = "auto"
    estimator: str = "auto"
    target_rse: float | None = None
    time_budget: float | None = None
    directions: int = 1
    segments: int = 32
    chunk: int = 65536
    tbt_chunk: int = 4096


@dataclass(frozen=True)
class SweepSpec:
    """Cartesian grid over dotted config keys; ``skip`` names design filters."""

    grid: tuple[tuple[str, tuple], ...] = ()
    skip: tuple[str, ...] = ()


@dataclass(frozen=True)
class Config:
    particle: ParticleSpec = field(default_factory=ParticleSpec)
    model: ModelSpec = field(default_factory=ModelSpec)
    sampling: SamplingSpec = field(default_factory=SamplingSpec)
    sweep: SweepSpec | None = None
    name: str = "config"
    base_dir: str = "."
    optimize: Any = None  # meshstaple.optimize.spec.OptimizeSpec

    def to_dict(self) -> dict:
        """Plain dict of the design (particle, model, sampling), for storage and hashing."""
        out = {"particle": asdict(self.particle), "model": asdict(self.model), "sampling": asdict(self.sampling)}
        out["model"]["outputs"] = list(self.model.outputs)
        return out

    def hash(self) -> str:
        """Stable hash of the design, model and sampling settings."""
        blob = json.dumps(self.to_dict(), sort_keys=True, default=list)
        return hashlib.sha256(blob.encode()).hexdigest()[:16]

    def to_raw(self) -> dict:
        """The config as a YAML-style mapping that :func:`parse_config` accepts again."""
        raw = json.loads(json.dumps(self.to_dict(), default=list))
        for section in raw.values():
            for key in [k for k, v in section.items() if v is None]:
                del section[key]
        cs = raw["particle"].get("cross_section")
        if isinstance(cs, list) and cs and cs[0] == "rectangle":
            raw["particle"]["cross_section"] = {"rectangle": list(cs[1])}
        return raw

    def with_values(self, values: dict[str, Any]) -> "Config":
        """A copy with dotted keys replaced, validated again."""
        raw = self.to_raw()
        for k, v in values.items():
            _set_dotted(raw, k, v)
        return parse_config(raw, name=self.name, base_dir=self.base_dir)


SKIPS = ("crossing_legs",)

# -- parsing ------------------------------------------------------------------


def _check_section(name: str, raw: Any, schema: dict) -> dict:
    if raw is None:
        raw = {}
    if not isinstance(raw, dict):
        raise InputError(name, f"expected a mapping of keys, got {type(raw).__name__}")
    out = {}
    for key in raw:
        if key not in schema:
            hint = difflib.get_close_matches(str(key), list(schema), n=1)
            extra = f"; did you mean {name}.{hint[0]}?" if hint else f"; known keys: {', '.join(schema)}"
            raise InputError(f"{name}.{key}", f"unknown key{extra}")
    for key, (check, default) in schema.items():
        if key in raw:
            out[key] = check(f"{name}.{key}", raw[key])
        elif default is not None:
            out[key] = default
    return out


def _check_sweep(raw: Any) -> SweepSpec:
    if not isinstance(raw, dict):
        raise InputError("sweep", "expected a mapping with grid (and optional skip)")
    for key in raw:
        if key not in ("grid", "skip"):
            hint = difflib.get_close_matches(str(key), ["grid", "skip"], n=1)
            extra = f"; did you mean sweep.{hint[0]}?" if hint else "; known keys: grid, skip"
            raise InputError(f"sweep.{key}", f"unknown key{extra}")
    grid = raw.get("grid")
    if not isinstance(grid, dict) or not grid:
        raise InputError("sweep.grid", "expected a mapping of dotted keys to {linspace: [start, stop, count]} or a list")
    axes = []
    for key, spec in grid.items():
        gkey = f"sweep.grid.{key}"
        section, _, leaf = str(key).partition(".")
        if section not in ("particle", "model") or leaf not in _SECTIONS[section]:
            known = [f"{s}.{k}" for s in ("particle", "model") for k in _SECTIONS[s]]
            hint = difflib.get_close_matches(str(key), known, n=1)
            extra = f"; did you mean {hint[0]}?" if hint else ""
            raise InputError(gkey, f"is not a particle or model key{extra}")
        if isinstance(spec, dict):
            if list(spec) != ["linspace"]:
                raise InputError(gkey, f"expected {{linspace: [start, stop, count]}} or a list, got {spec!r}")
            ls = spec["linspace"]
            if not (isinstance(ls, list) and len(ls) == 3):
                raise InputError(f"{gkey}.linspace", f"expected [start, stop, count], got {ls!r}")
            a, b = _number(f"{gkey}.linspace[0]", ls[0]), _number(f"{gkey}.linspace[1]", ls[1])
            n = _count(f"{gkey}.linspace[2]", ls[2])
            values = tuple(a + (b - a) * i / (n - 1) for i in range(n)) if n > 1 else (a,)
        elif isinstance(spec, list) and spec:
            values = tuple(spec)
        else:
            raise InputError(gkey, f"expected {{linspace: [start, stop, count]}} or a non-empty list, got {spec!r}")
        axes.append((str(key), values))
    skip = raw.get("skip", [])
    if isinstance(skip, str):
        skip = [skip]
    if not isinstance(skip, list):
        raise InputError("sweep.skip", f"expected a list of filters ({', '.join(SKIPS)}), got {skip!r}")
    for s in skip:
        _choice(SKIPS)("sweep.skip", s)
    return SweepSpec(grid=tuple(axes), skip=tuple(skip))


def parse_config(raw: Any, name: str = "config", base_dir: str = ".") -> Config:
    """Validate a config mapping and return a :class:`Config`.

    Raises
    ------
    InputError
        Unknown keys (with a suggestion), wrong types, values out of range.
        Geometry rules (crossing legs, nets over missing nodes) are checked
        when the particle is built, see :func:`build_particle`.
    """
    if raw is None:
        raise InputError(name, "the config is empty")
    if not isinstance(raw, dict):
        raise InputError(name, f"expected a mapping with sections particle, model, sampling; got {type(raw).__name__}")
    for key in raw:
        if key not in (*_SECTIONS, "sweep", "optimize"):
            hint = difflib.get_close_matches(str(key), [*_SECTIONS, "sweep", "optimize"], n=1)
            extra = f"; did you mean {hint[0]}?" if hint else "; sections are particle, model, sampling, sweep, optimize"
            raise InputError(str(key), f"unknown section{extra}")
    particle = _check_section("particle", raw.get("particle"), _PARTICLE)
    model = _check_section("model", raw.get("model"), _MODEL)
    sampling = _check_section("sampling", raw.get("sampling"), _SAMPLING)
    if isinstance(model.get("outputs"), list):
        model["outputs"] = tuple(model["outputs"])
    if particle["kind"] == "backbone" and "nodes" not in particle:
        raise InputError("particle.nodes", "required for kind backbone")
    if particle["kind"] == "mesh" and "file" not in particle:
        raise InputError("particle.file", "required for kind mesh")
    sweep = _check_sweep(raw["sweep"]) if raw.get("sweep") is not None else None
    config = Config(ParticleSpec(**particle), ModelSpec(**model), SamplingSpec(**sampling), sweep, name, base_dir)
    if raw.get("optimize") is not None:
        from meshstaple.optimize.spec import parse_optimize

        config = replace(config, optimize=parse_optimize(raw["optimize"], config))
    return config


def _set_dotted(raw: dict, key: str, value: Any) -> None:
    parts = key.split(".")
    node = raw
    for p in parts[:-1]:
        if node.get(p) is None:
            node[p] = {}
        if not isinstance(node[p], dict):
            raise InputError(key, f"cannot set a key inside {p}, which is not a mapping")
        node = node[p]
    node[parts[-1]] = value


def apply_overrides(raw: Any, overrides: list[str]) -> Any:
    """Merge ``KEY=VALUE`` overrides (VALUE parsed as YAML) into a raw config."""
    if raw is None:
        raw = {}
    for item in overrides:
        key, sep, text = item.partition("=")
        if not sep or not key or "." not in key:
            raise InputError("--set", f"expected SECTION.KEY=VALUE, got {item!r}")
        try:
            value = yaml.safe_load(text)
        except yaml.YAMLError:
            raise InputError(key, f"cannot parse value {text!r}") from None
        if isinstance(raw, dict):
            _set_dotted(raw, key, value)
    return raw


def load_config(path: str | Path, overrides: list[str] | None = None) -> Config:
    """Read, override and validate a YAML config file."""
    path = Path(path)
    try:
        text = path.read_text()
    except OSError as exc:
        raise InputError(str(path), f"cannot read the config: {exc.strerror}") from None
    try:
        raw = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark else ""
        problem = getattr(exc, "problem", None) or "malformed YAML"
        raise InputError(str(path), f"malformed YAML{where}: {problem}") from None
    if raw is None and not overrides:
        raise InputError(str(path), "the config file is empty")
    raw = apply_overrides(raw, overrides or [])
    return parse_config(raw, name=path.stem, base_dir=str(path.parent))


def build_particle(spec: ParticleSpec, base_dir: str = "."):
    """Build the :class:`~meshstaple.particle.Particle` a spec describes."""
    from meshstaple.particle import factories

    common = dict(diameter=spec.diameter, section=spec.cross_section)
    staple_args = dict(crown=spec.crown, leg=spec.leg, angle=spec.angle, twist=spec.twist, **common)
    if spec.kind == "staple":
        p = factories.staple(**staple_args, catch_net=spec.catch_net)
    elif spec.kind == "zshape":
        p = factories.zshape(**staple_args)
    elif spec.kind == "barbed_staple":
        p = factories.barbed_staple(**staple_args, barb_length=spec.barb_length, barb_angle=spec.barb_angle,
                                    barb_position=spec.barb_position, catch_net=spec.catch_net)
    elif spec.kind == "star":
        p = factories.star(arms=spec.arms, arm=spec.arm, layout=spec.layout,
                           reference_length=spec.reference_length, **common)
    elif spec.kind == "backbone":
        p = factories.backbone(spec.nodes, spec.edges, spec.nets, reference_length=spec.reference_length, **common)
    elif spec.kind == "sphere":
        p = factories.sphere(spec.diameter)
    else:
        from meshstaple.mesh.load import load_mesh_particle

        path = Path(spec.file)
        if not path.is_absolute():
            path = Path(base_dir) / path
        p = load_mesh_particle(path, nets=spec.nets, reference_length=spec.reference_length)
    if spec.reference_length is not None and spec.kind in ("staple", "zshape", "barbed_staple"):
        from dataclasses import replace

        p = replace(p, reference_length=spec.reference_length)
    return p
