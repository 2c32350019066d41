"""Configs: YAML (or a mapping) -> a validated :class:`Config` of frozen sections.

A config has the sections ``particle``, ``model``, ``sampling`` and
optionally ``sweep``, ``optimize`` and ``pickup``. Every key is declared once, with its default, rule and
meaning (:class:`~meshstaple.particle.spec.ParticleSpec`,
:class:`ModelSpec`, :class:`SamplingSpec`, :class:`~meshstaple.config.pickup.PickupSpec`); docs/config.md
lists them all.
Errors raise :class:`meshstaple.errors.InputError` naming the dotted key,
the value and the rule. Command-line overrides (``--set particle.angle=60``)
are merged before validation.

Modules: :mod:`~meshstaple.config.reader` (the YAML reader and its limits),
:mod:`~meshstaple.config.sections` (model and sampling keys),
:mod:`~meshstaple.config.sweep` (grids and filters),
:mod:`~meshstaple.config.optimize` (the design search),
:mod:`~meshstaple.config.pickup` (the virtual pick-up test),
:mod:`~meshstaple.config.parse` (the whole config and its hash),
:mod:`~meshstaple.config.reference` (the generated key reference).
"""

from meshstaple.config.parse import Config, apply_overrides, load_config, parse_config, section
from meshstaple.config.optimize import OptimizeSpec
from meshstaple.config.sections import ModelSpec, SamplingSpec
from meshstaple.config.sweep import FILTERS, SweepSpec
from meshstaple.model.outputs import OUTPUTS
from meshstaple.particle.kinds import KINDS, build_particle
from meshstaple.particle.spec import ParticleSpec

__all__ = [
    "Config",
    "ParticleSpec",
    "ModelSpec",
    "SamplingSpec",
    "SweepSpec",
    "OptimizeSpec",
    "FILTERS",
    "KINDS",
    "OUTPUTS",
    "load_config",
    "parse_config",
    "apply_overrides",
    "build_particle",
    "section",
]
