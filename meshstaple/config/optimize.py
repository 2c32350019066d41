"""The ``optimize:`` section of a config: what to optimize, over which space, how.

.. code-block:: yaml

    optimize:
      objective: phi_t              # any output (meshstaple.model.outputs)
      direction: maximize           # or minimize
      space:                        # any numeric particle or model key
        particle.angle: [20, 120]   # [low, high], degrees
        particle.leg: [0.05, 1.5]
        particle.diameter: {range: [0.005, 0.1], log: true}
      constraints: [crossing_legs]  # the sweep's skip rules, applied before evaluation
      trials: 300                   # evaluated exploration trials
      time_budget: 600              # wall seconds per run of the command (optional)
      sampler: tpe                  # tpe | cmaes | gp | random
      batch: 8                      # trials asked together (the trials depend on it, not on the workers)
      startup: 20                   # random trials before the sampler models the objective
      refine:                       # noise-aware re-evaluation of the best candidates
        candidates: 4
        target_rse: 0.005           # relative standard error of the first round
        rounds: 3                   # each further round halves it
        share: 0.25                 # of time_budget kept for the refinement
        max_samples: 4000000        # per evaluation

:func:`read_optimize` (the reader of :class:`~meshstaple.config.parse.Config`'s
``optimize`` section) checks every key and raises
:class:`~meshstaple.errors.InputError` naming the dotted key
(``optimize.space.particle.angle``) and the rule. A space key is a numeric
``particle`` or ``model`` key (its declared rule is a :class:`~meshstaple.schema.Real`
or a :class:`~meshstaple.schema.Count`) that the config's kind takes; both
bounds must pass the key's rule.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

from meshstaple.config.sections import ModelSpec
from meshstaple.config.sweep import FILTERS, dotted_keys
from meshstaple.errors import InputError, shown
from meshstaple.model.outputs import MODEL_OUTPUTS
from meshstaple.particle.kinds import kind_of
from meshstaple.particle.spec import ParticleSpec
from meshstaple.schema import TIME_BUDGET, Choice, Count, Maybe, Real, suggestion, unknown_key

__all__ = ["Dimension", "RefineSpec", "OptimizeSpec", "read_optimize", "SAMPLERS", "DIRECTIONS"]

SAMPLERS = ("tpe", "cmaes", "gp", "random")
DIRECTIONS = ("maximize", "minimize")
SPACE_SECTIONS = {"particle": ParticleSpec, "model": ModelSpec}
MAX_TRIALS = 10**6
MAX_BATCH = 4096


@dataclass(frozen=True)
class Dimension:
    """One axis of the design space.

    Attributes
    ----------
    key : str
        Dotted config key, ``particle.angle``.
    low, high : float
        Bounds, both included [units of the key].
    log : bool
        Sample uniformly in log(value).
    integer : bool
        The key takes whole numbers (``particle.arms``).
    """

    key: str
    low: float
    high: float
    log: bool = False
    integer: bool = False

    def to_unit(self, value: float) -> float:
        """The value scaled to [0, 1] (in log for a log axis)."""
        if self.log:
            return (math.log(value) - math.log(self.low)) / (math.log(self.high) - math.log(self.low))
        return (value - self.low) / (self.high - self.low)

    def from_unit(self, u: float) -> float:
        if self.log:
            return math.exp(math.log(self.low) + u * (math.log(self.high) - math.log(self.low)))
        return self.low + u * (self.high - self.low)


@dataclass(frozen=True)
class RefineSpec:
    """Noise-aware re-evaluation of the best candidates (see :mod:`meshstaple.optimize.refine`).

    Attributes
    ----------
    candidates : int
        Best exploration trials re-evaluated (the local fit's optimum joins them).
    target_rse : float
        Relative standard error of the objective in the first round.
    rounds : int
        Rounds at most; each halves the target (4x the samples). 0: no refinement.
    share : float
        Fraction of ``time_budget`` kept for the refinement.
    max_samples : int
        Monte Carlo samples per evaluation at most.
    """

    candidates: int = 4
    target_rse: float = 0.005
    rounds: int = 3
    share: float = 0.25
    max_samples: int = 4_000_000


@dataclass(frozen=True)
class OptimizeSpec:
    """A validated ``optimize:`` section.

    Attributes
    ----------
    objective : str
        The output to optimize.
    direction : str
        ``maximize`` or ``minimize``.
    space : tuple of Dimension
    constraints : tuple of str
        Skip rules of :data:`meshstaple.sweep.grid.FILTERS`.
    trials : int
        Evaluated exploration trials (infeasible draws are not counted).
    time_budget : float or None
        Wall seconds per run of the command [s].
    sampler : str
    batch : int
        Trials asked from the sampler at a time.
    startup : int
        Random trials before the sampler's model takes over.
    refine : RefineSpec
    """

    objective: str
    space: tuple
    direction: str = "maximize"
    constraints: tuple = ()
    trials: int = 100
    time_budget: float | None = None
    sampler: str = "tpe"
    batch: int = 8
    startup: int = 10
    refine: RefineSpec = field(default_factory=RefineSpec)

    @property
    def keys(self) -> tuple:
        return tuple(d.key for d in self.space)

    @property
    def sign(self) -> float:
        """+1 to maximize, -1 to minimize: ``sign * value`` is to be maximized."""
        return 1.0 if self.direction == "maximize" else -1.0

    def fingerprint(self) -> dict:
        """What defines the search problem: a store holds one (see :mod:`meshstaple.optimize.study`)."""
        return {
            "objective": self.objective,
            "direction": self.direction,
            "space": [[d.key, d.low, d.high, d.log, d.integer] for d in self.space],
            "constraints": list(self.constraints),
        }


# -- checks -----------------------------------------------------------------------

def _number(key: str, v: Any) -> float:
    return Real()(key, v)


def _whole(key: str, v: Any, minimum: int, maximum: int = 2**63 - 1) -> int:
    return Count(minimum, maximum)(key, v)


def _numeric(section: str, leaf: str) -> str | None:
    """``"float"`` or ``"int"`` for a numeric declared key, else None."""
    rule = SPACE_SECTIONS[section].rule(leaf)
    if isinstance(rule, Maybe):
        rule = rule.rule
    if isinstance(rule, Count):
        return "int"
    if isinstance(rule, Real):
        return "float"
    return None


def _dimension(key: str, spec: Any, kind) -> Dimension:
    name = f"optimize.space.{key}"
    section, _, leaf = key.partition(".")
    declaration = SPACE_SECTIONS.get(section)
    if declaration is None or leaf not in declaration.keys():
        known = [f"{s}.{k}" for s, d in SPACE_SECTIONS.items() for k in d.keys()]
        raise InputError(name, f"is not a particle or model key{suggestion(key, known)}")
    number = _numeric(section, leaf)
    if number is None:
        raise InputError(name, "is not a numeric key; the space takes numeric particle and model keys")
    if section == "particle" and leaf not in kind.keys:
        raise InputError(name, f"does not apply to kind {kind.name}; its keys are {', '.join(kind.keys)}")
    log = False
    if isinstance(spec, dict):
        for k in spec:
            if k not in ("range", "log"):
                raise unknown_key(name, k, ("range", "log"))
        if "range" not in spec:
            raise InputError(name, "expected [low, high] or {range: [low, high], log: true}")
        log = spec.get("log", False)
        if not isinstance(log, bool):
            raise InputError(f"{name}.log", f"expected true or false, got {shown(log)}")
        spec = spec["range"]
    if not (isinstance(spec, (list, tuple)) and len(spec) == 2):
        raise InputError(name, f"expected [low, high] or {{range: [low, high], log: true}}, got {shown(spec)}")
    low, high = _number(f"{name}[0]", spec[0]), _number(f"{name}[1]", spec[1])
    bounds = f"[{shown(spec[0])}, {shown(spec[1])}]"
    if low == high:
        raise InputError(name, f"the range {bounds} is empty: the low bound must be below the high one")
    if low > high:
        raise InputError(name, f"the range {bounds} is reversed: the low bound must be below the high one")
    integer = number == "int"
    if integer and not (low.is_integer() and high.is_integer()):
        raise InputError(name, f"{key} takes whole numbers; got bounds {bounds}")
    if log and low <= 0:
        raise InputError(name, f"a log range needs a positive low bound, got {shown(spec[0])}")
    for bound, given in ((low, spec[0]), (high, spec[1])):
        try:
            declaration.check(leaf, int(bound) if integer else bound)
        except InputError as exc:
            raise InputError(name, f"bound {shown(given)} is invalid: {exc}") from None
    return Dimension(key, low, high, log, integer)


def _refine(raw: Any) -> RefineSpec:
    if raw is None:
        return RefineSpec()
    if not isinstance(raw, dict):
        raise InputError("optimize.refine", f"expected a mapping, got {shown(raw)}")
    known = ("candidates", "target_rse", "rounds", "share", "max_samples")
    for k in raw:
        if k not in known:
            raise unknown_key("optimize.refine", k, known)
    out = {}
    if "candidates" in raw:
        out["candidates"] = _whole("optimize.refine.candidates", raw["candidates"], 2, 1000)
    if "rounds" in raw:
        out["rounds"] = _whole("optimize.refine.rounds", raw["rounds"], 0, 20)
    if "max_samples" in raw:
        out["max_samples"] = _whole("optimize.refine.max_samples", raw["max_samples"], 1, 2**53)
    if "target_rse" in raw:
        out["target_rse"] = Real(0.0, 1.0, open_lo=True, open_hi=True)("optimize.refine.target_rse", raw["target_rse"])
    if "share" in raw:
        out["share"] = Real(0.0, 1.0, open_hi=True)("optimize.refine.share", raw["share"])
    return RefineSpec(**out)


KNOWN = ("objective", "direction", "space", "constraints", "trials", "time_budget", "sampler", "batch", "startup",
         "refine")


def read_optimize(raw: Any, sections: dict) -> OptimizeSpec | None:
    """The ``optimize`` section of a raw config; ``sections`` holds the particle spec read before it.

    Returns
    -------
    OptimizeSpec or None
        None when the config has no ``optimize`` section.

    Raises
    ------
    InputError
        Naming the dotted key: an unknown key, a space key that is not a
        numeric particle or model key (or one the kind does not take), a
        bound pair that is empty, reversed or invalid for its key, an
        objective that is not an output, an unknown constraint or sampler.
    """
    if raw is None:
        return None
    if not isinstance(raw, dict):
        raise InputError("optimize", f"expected a mapping with objective and space, got {type(raw).__name__}")
    for k in raw:
        if k not in KNOWN:
            raise unknown_key("optimize", k, KNOWN)
    objective = raw.get("objective", "phi_t")
    if objective not in MODEL_OUTPUTS:
        raise InputError("optimize.objective", f"{shown(objective)} is not an output of the model (outputs: "
                                               f"{', '.join(MODEL_OUTPUTS)}){suggestion(objective, MODEL_OUTPUTS)}")
    direction = Choice(DIRECTIONS)("optimize.direction", raw.get("direction", "maximize"))
    space = raw.get("space")
    if isinstance(space, dict):
        space = dotted_keys(space, SPACE_SECTIONS)
    if not isinstance(space, dict) or not space:
        raise InputError("optimize.space", "expected a mapping of numeric particle or model keys to [low, high]")
    kind = kind_of(sections["particle"].kind)
    dims = tuple(_dimension(str(key), spec, kind) for key, spec in space.items())
    constraints = raw.get("constraints", [])
    if isinstance(constraints, str):
        constraints = [constraints]
    if not isinstance(constraints, list):
        raise InputError("optimize.constraints", f"expected a list of skip rules ({', '.join(FILTERS)}), "
                                                 f"got {shown(constraints)}")
    for c in constraints:
        Choice(tuple(FILTERS))("optimize.constraints", c)
    out = dict(objective=objective, direction=direction, space=dims, constraints=tuple(dict.fromkeys(constraints)))
    if "trials" in raw:
        out["trials"] = _whole("optimize.trials", raw["trials"], 1, MAX_TRIALS)
    if raw.get("time_budget") is not None:
        out["time_budget"] = TIME_BUDGET("optimize.time_budget", raw["time_budget"])
    out["sampler"] = Choice(SAMPLERS)("optimize.sampler", raw.get("sampler", "tpe"))
    if "batch" in raw:
        out["batch"] = _whole("optimize.batch", raw["batch"], 1, MAX_BATCH)
    out["startup"] = (_whole("optimize.startup", raw["startup"], 1, MAX_TRIALS) if "startup" in raw
                      else max(10, 4 * len(dims)))
    out["refine"] = _refine(raw.get("refine"))
    return OptimizeSpec(**out)
