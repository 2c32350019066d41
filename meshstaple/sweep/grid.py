r"""The designs of a sweep: Cartesian product of the grid, filters, derived seeds.

A config's ``sweep:`` section lists axes, each a dotted particle or model
key with its values (``{linspace: [start, stop, count]}`` or a list). The
designs are the Cartesian product of the axes, in row-major order (the last
axis varies fastest); ``Design.index`` is the position in that product.

Filters (``sweep.skip``, :data:`meshstaple.config.sweep.FILTERS`) drop
designs before anything runs:

``crossing_legs``
    Designs whose kind says their legs cross (untwisted staples and barbed
    staples with :math:`2 w \cos\theta > l`, paper, Sec. 7). The particle
    factory would reject them anyway; the filter says so by name and count.

Designs that pass the filters but that the particle factory rejects (an
impossible geometry) are counted and reported, not run.

Seeds
-----
Each design runs with its own seed, derived from the base seed
(``sampling.seed``) and the design's physical identity, never from its
position or from the order in which designs run:

.. math:: k = \mathrm{sha256}(\mathrm{json}(\mathrm{particle}, \mathrm{model} \setminus \mathrm{outputs}))_{0..15}

split into four 32-bit words :math:`k_0..k_3`; the seed is the 63-bit
integer made of the first two 32-bit words of the state of the
``SeedSequence`` child ``SeedSequence(base_seed, spawn_key=(k_0, k_1, k_2, k_3))``
(the same mechanism as ``SeedSequence(base_seed).spawn``, with the child's
key taken from the design instead of a counter). The same design therefore
gets the same seed in every sweep, whatever the grid, its order, the number
of workers or the executor, and whatever outputs or sample counts are asked.
"""

from __future__ import annotations

import hashlib
import itertools
import json
from dataclasses import dataclass, field, replace

import numpy as np

from meshstaple.config import Config, build_particle, parse_config
from meshstaple.config.sweep import FILTERS, crossing_legs
from meshstaple.errors import InputError

__all__ = ["Design", "Grid", "expand", "design_seed", "crossing_legs", "design_config"]


@dataclass(frozen=True)
class Design:
    """One point of a sweep.

    Attributes
    ----------
    index : int
        Position in the Cartesian product of the grid (row-major).
    values : tuple of (str, value)
        The grid values of this design, in grid order.
    config : Config
        The full design, with ``sampling.seed`` set to :attr:`seed`.
    seed : int
        The derived seed (see the module docstring).
    key : str
        ``config.hash()``: the store's primary key.
    """

    index: int
    values: tuple
    config: Config
    seed: int
    key: str


@dataclass(frozen=True)
class Grid:
    """An expanded sweep.

    Attributes
    ----------
    axes : tuple of (str, tuple)
        The grid axes, in config order.
    designs : tuple of Design
        The designs to store, in index order (duplicates removed).
    total : int
        Size of the Cartesian product.
    skipped : dict of str to int
        Designs dropped by each ``sweep.skip`` filter.
    rejected : tuple of (dict, str)
        Designs the particle factory rejected: their grid values and the
        reason.
    duplicates : int
        Designs identical to an earlier one (repeated grid values).
    """

    axes: tuple
    designs: tuple
    total: int
    skipped: dict = field(default_factory=dict)
    rejected: tuple = ()
    duplicates: int = 0


def _identity(config: Config) -> dict:
    raw = config.to_dict()
    raw["model"].pop("outputs", None)
    return {"particle": raw["particle"], "model": raw["model"]}


def _seed_from_identity(base_seed: int, identity: dict) -> int:
    blob = json.dumps(identity, sort_keys=True, default=list).encode()
    digest = hashlib.sha256(blob).digest()
    words = tuple(int.from_bytes(digest[i:i + 4], "little") for i in range(0, 16, 4))
    lo, hi = np.random.SeedSequence(int(base_seed), spawn_key=words).generate_state(2, dtype=np.uint32)
    return ((int(hi) << 32) | int(lo)) >> 1


def design_seed(base_seed: int, config: Config) -> int:
    """The seed of a design: a ``SeedSequence`` child keyed by the design's hash.

    Parameters
    ----------
    base_seed : int
        The sweep's ``sampling.seed``.
    config : Config
        The design; only its particle and model sections (less
        ``model.outputs``) enter the key.

    Returns
    -------
    int
        A seed in [0, 2**63), so that it fits an SQLite integer.
    """
    return _seed_from_identity(base_seed, _identity(config))


def _with(raw: dict, values: dict) -> dict:
    out = {section: dict(body) for section, body in raw.items()}
    for key, value in values.items():
        section, _, leaf = key.partition(".")
        out[section][leaf] = value
    return out


def design_config(base: Config, values: dict) -> Config:
    """``base`` with the dotted ``values`` set, validated again."""
    return parse_config(_with(base.to_raw(), values), name=base.name, base_dir=base.base_dir)


def expand(config: Config, check_particles: bool = True) -> Grid:
    """Expand a config's sweep into designs.

    Parameters
    ----------
    config : Config
        With a ``sweep`` section.
    check_particles : bool
        Build each distinct particle once to find the designs the factory
        rejects (cheap for staples).

    Returns
    -------
    Grid

    Raises
    ------
    InputError
        No sweep section. (Grid values were checked against their keys when
        the config was read, :mod:`meshstaple.config.sweep`.)
    """
    if config.sweep is None:
        raise InputError("sweep", "the config has no sweep section (sweep: {grid: {particle.angle: [...]}})")
    axes = tuple(config.sweep.grid)
    base_raw, base_identity = config.to_raw(), _identity(config)
    filters = [(name, FILTERS[name]) for name in config.sweep.skip]
    skipped = {name: 0 for name, _ in filters}
    rejected, designs, seen = [], [], set()
    built: dict[str, str | None] = {}
    keys = [k for k, _ in axes]
    total = 0
    for index, combo in enumerate(itertools.product(*(v for _, v in axes))):
        total += 1
        values = dict(zip(keys, combo))
        try:
            plain = parse_config(_with(base_raw, values), name=config.name, base_dir=config.base_dir)
        except InputError as exc:
            rejected.append((values, str(exc)))
            continue
        hit = next((name for name, rule in filters if rule(plain)), None)
        if hit is not None:
            skipped[hit] += 1
            continue
        # the validated grid values on top of the base identity == _identity(plain)
        identity = {section: dict(body) for section, body in base_identity.items()}
        for key in keys:
            section, _, leaf = key.partition(".")
            if key == "model.outputs":
                continue
            identity[section][leaf] = getattr(getattr(plain, section), leaf)
        if check_particles:
            pkey = json.dumps(identity["particle"], sort_keys=True, default=list)
            if pkey not in built:
                try:
                    build_particle(plain.particle, plain.base_dir)
                    built[pkey] = None
                except InputError as exc:
                    built[pkey] = str(exc)
            if built[pkey] is not None:
                rejected.append((values, built[pkey]))
                continue
        seed = _seed_from_identity(config.sampling.seed, identity)
        final = replace(plain, sampling=replace(plain.sampling, seed=seed))
        key = final.hash()
        if key in seen:
            continue
        seen.add(key)
        designs.append(Design(index, tuple(values.items()), final, seed, key))
    duplicates = total - len(designs) - sum(skipped.values()) - len(rejected)
    return Grid(axes, tuple(designs), total, skipped, tuple(rejected), duplicates)
