"""A whole config: its sections, how a raw mapping becomes a :class:`Config`, and its hash.

:class:`Config` declares the top-level sections, one field each
(:func:`section`); adding a section is one field. Each section's reader
checks its raw mapping against the section's declaration.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any, Callable

from meshstaple.config.optimize import OptimizeSpec, read_optimize
from meshstaple.config.pickup import PickupSpec
from meshstaple.config.reader import parse_yaml, read_text
from meshstaple.config.sections import ModelSpec, SamplingSpec
from meshstaple.config.sweep import SweepSpec, read_sweep
from meshstaple.errors import InputError, shown
from meshstaple.model.outputs import PICKUP_OUTPUTS
from meshstaple.particle.kinds import kind_of
from meshstaple.particle.spec import ParticleSpec
from meshstaple.schema import suggestion

__all__ = ["Config", "section", "plain", "parse_config", "apply_overrides", "load_config", "read_particle"]


def read_particle(raw: Any, sections: dict) -> ParticleSpec:
    """The particle section: known keys, a registered kind, only the keys that kind takes, valid values.

    Raises
    ------
    InputError
        In this order: an unknown key (with a suggestion), an unknown kind,
        a key the kind does not take, a value its rule refuses, a key the
        kind requires and the config leaves out.
    """
    values = ParticleSpec.check_mapping(raw)
    kind = kind_of(values.get("kind", ParticleSpec.default("kind")))
    for name in values:
        if name != "kind" and name not in kind.keys:
            raise InputError(f"particle.{name}", f"does not apply to kind {kind.name}; "
                                                 f"its keys are {', '.join(kind.keys)}")
    spec = ParticleSpec(**values)
    for name in kind.required:
        if getattr(spec, name) is None:
            raise InputError(f"particle.{name}", f"required for kind {kind.name}")
    return spec


read_particle.declaration = ParticleSpec


def section(read: Callable[[Any, dict], Any], default: Callable[[], Any] = lambda: None, design: bool = False,
            doc: str = ""):
    """Declare a top-level section of :class:`Config`.

    Parameters
    ----------
    read : callable
        ``read(raw, sections) -> value``: the section from its raw mapping
        (``None`` when absent), given the sections declared before it. Its
        ``declaration`` attribute, if any, is the :class:`~meshstaple.schema.Section`
        whose keys docs/config.md lists.
    default : callable
        The value of an absent section, for configs built in Python.
    design : bool
        Whether the section is part of the design's identity: its keys are
        hashed (:meth:`Config.hash`), seeded and stored as columns.
    """
    return field(default_factory=default, metadata={"read": read, "design": design, "doc": doc})


def plain(declaration, optional: bool = False):
    """The reader of a section that is one :class:`~meshstaple.schema.Section`.

    Unknown keys are refused and values checked; an absent section is the
    declaration's defaults, or ``None`` if ``optional``.
    """

    def read(raw: Any, sections: dict):
        return None if raw is None and optional else declaration.from_mapping(raw)

    read.declaration = declaration
    return read


@dataclass(frozen=True)
class Config:
    """A validated config: the design sections, the sweep, and where it came from.

    Attributes
    ----------
    particle : ParticleSpec
    model : ModelSpec
    sampling : SamplingSpec
    sweep : SweepSpec or None
    optimize : OptimizeSpec or None
    pickup : PickupSpec
    name : str
        The config file's stem (names the default sweep store).
    base_dir : str
        The config file's folder (relative ``particle.file`` paths).
    """

    particle: ParticleSpec = section(read_particle, ParticleSpec, design=True, doc="the design")
    model: ModelSpec = section(plain(ModelSpec), ModelSpec, design=True, doc="model options")
    sampling: SamplingSpec = section(plain(SamplingSpec), SamplingSpec, design=True,
                                     doc="samples, seed, engine")
    sweep: SweepSpec | None = section(read_sweep, doc="grid axes (meshstaple sweep)")
    optimize: OptimizeSpec | None = section(read_optimize, doc="design search (meshstaple optimize)")
    pickup: PickupSpec = section(plain(PickupSpec), PickupSpec, doc="virtual pick-up test (meshstaple pickup)")
    name: str = "config"
    base_dir: str = "."

    @classmethod
    def sections(cls) -> tuple[str, ...]:
        """The top-level section names, in order."""
        return tuple(f.name for f in fields(cls) if "read" in f.metadata)

    @classmethod
    def design_sections(cls) -> tuple[str, ...]:
        """The sections that make up a design's identity."""
        return tuple(f.name for f in fields(cls) if f.metadata.get("design"))

    def to_dict(self) -> dict:
        """Plain dict of the design sections (particle, model, sampling), for storage and hashing.

        With a ``pickup_*`` output among ``model.outputs``, the ``pickup``
        section too.

        Every key of every design section is present, keys a kind does not
        take with their defaults.
        """
        out = {name: getattr(self, name).values() for name in self.design_sections()}
        out["model"]["outputs"] = list(self.model.outputs)
        if any(o in PICKUP_OUTPUTS for o in self.model.outputs):
            out["pickup"] = self.pickup.values()  # the pick-up keys make the design only when it asks for them
        return out

    def hash(self) -> str:
        """Stable hash of the design, model and sampling settings (sha256 of the sorted JSON of :meth:`to_dict`)."""
        blob = json.dumps(self.to_dict(), sort_keys=True, default=list)
        return hashlib.sha256(blob.encode()).hexdigest()[:16]

    def to_raw(self) -> dict:
        """The design as a YAML-style mapping that :func:`parse_config` accepts again.

        Only the keys the design sets away from their defaults (and always
        ``particle.kind``): reading it back gives an equal config.
        """
        raw = json.loads(json.dumps(self.to_dict(), default=list))
        for name, body in raw.items():
            declaration = type(getattr(self, name))
            defaults = json.loads(json.dumps({k: declaration.default(k) for k in body}, default=list))
            for k in [k for k, v in body.items() if v == defaults[k] and k != "kind"]:
                del body[k]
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


def parse_config(raw: Any, name: str = "config", base_dir: str = ".") -> Config:
    """Validate a config mapping and return a :class:`Config`.

    Raises
    ------
    InputError
        Unknown sections or keys (with a suggestion), keys the particle's
        kind does not take, wrong types, values out of range or beyond the
        stated limits. Geometry rules (crossing legs, nets over missing
        nodes, lengths too far apart) are checked when the particle is
        built, see :func:`~meshstaple.particle.kinds.build_particle`.
    """
    if raw is None:
        raise InputError(name, "the config is empty")
    if not isinstance(raw, dict):
        raise InputError(name, "expected a mapping with sections particle, model, sampling; "
                               f"got {type(raw).__name__}")
    known = Config.sections()
    for key in raw:
        if key not in known:
            extra = suggestion(key, known) or f"; sections are {', '.join(known)}"
            raise InputError(key if isinstance(key, str) else shown(key), f"unknown section{extra}")
    sections: dict[str, Any] = {}
    for f in fields(Config):
        if "read" in f.metadata:
            sections[f.name] = f.metadata["read"](raw.get(f.name), sections)
    return Config(**sections, name=name, base_dir=base_dir)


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
    """Merge ``KEY=VALUE`` overrides (VALUE read as YAML, :mod:`meshstaple.config.reader`) into a raw config."""
    if raw is None:
        raw = {}
    for item in overrides:
        key, sep, text = item.partition("=")
        if not sep or not key or "." not in key:
            raise InputError("--set", f"expected SECTION.KEY=VALUE, got {shown(item)}")
        value = parse_yaml(text, key)
        if isinstance(raw, dict):
            _set_dotted(raw, key, value)
    return raw


def load_config(path: str | Path, overrides: list[str] | None = None) -> Config:
    """Read, override and validate a YAML config file (limits: :mod:`meshstaple.config.reader`)."""
    path = Path(path)
    raw = parse_yaml(read_text(path), str(path))
    if raw is None and not overrides:
        raise InputError(str(path), "the config file is empty")
    raw = apply_overrides(raw, overrides or [])
    return parse_config(raw, name=path.stem, base_dir=str(path.parent))
