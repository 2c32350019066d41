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

:func:`parse_optimize` checks every key and raises
:class:`~meshstaple.errors.InputError` naming the dotted key
(``optimize.space.particle.angle``) and the rule.
"""

from __future__ import annotations

import difflib
import math
from dataclasses import dataclass, field
from typing import Any

from meshstaple.errors import InputError

__all__ = ["Dimension", "RefineSpec", "OptimizeSpec", "parse_optimize", "SAMPLERS", "DIRECTIONS"]

SAMPLERS = ("tpe", "cmaes", "gp", "random")
DIRECTIONS = ("maximize", "minimize")
SPACE_SECTIONS = ("particle", "model")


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

def _unknown(key: str, known) -> InputError:
    hint = difflib.get_close_matches(key.rpartition(".")[2], list(known), n=1)
    prefix = key.rpartition(".")[0]
    extra = f"; did you mean {prefix}.{hint[0]}?" if hint else f"; known keys: {', '.join(known)}"
    return InputError(key, f"unknown key{extra}")


def _number(key: str, v: Any) -> float:
    if not isinstance(v, (int, float)) or isinstance(v, bool) or not math.isfinite(v):
        raise InputError(key, f"expected a finite number, got {v!r}")
    return float(v)


def _whole(key: str, v: Any, minimum: int) -> int:
    if isinstance(v, float) and v.is_integer():
        v = int(v)
    if not isinstance(v, int) or isinstance(v, bool):
        raise InputError(key, f"expected a whole number, got {v!r}")
    if v < minimum:
        raise InputError(key, f"must be >= {minimum}, got {v}")
    return v


def _choice(key: str, v: Any, options) -> str:
    if v not in options:
        hint = difflib.get_close_matches(str(v), list(options), n=1)
        extra = f"; did you mean {hint[0]!r}?" if hint else ""
        raise InputError(key, f"{v!r} is not one of {', '.join(options)}{extra}")
    return v


def _numeric_keys() -> dict[str, str]:
    """``{dotted key: "float" | "int"}`` of the numeric particle and model keys."""
    from meshstaple.config import parse_config

    defaults = parse_config({}).to_dict()
    out = {}
    for section in SPACE_SECTIONS:
        for leaf, value in defaults[section].items():
            key = f"{section}.{leaf}"
            if isinstance(value, bool):
                continue
            if isinstance(value, int):
                out[key] = "int"
            elif isinstance(value, float):
                out[key] = "float"
            elif value is None:  # an optional number (reference_length, sampling_radius)
                try:
                    parse_config({section: {leaf: 1.0}})
                    out[key] = "float"
                except InputError:
                    pass
    return out


def _all_keys() -> list[str]:
    from meshstaple.config import parse_config

    defaults = parse_config({}).to_dict()
    return [f"{s}.{k}" for s in SPACE_SECTIONS for k in defaults[s]]


def _flatten_space(raw: dict) -> dict:
    """Accept ``particle.angle: [..]`` and ``particle: {angle: [..]}`` (what ``--set`` makes)."""
    out = {}
    for key, spec in raw.items():
        key = str(key)
        if "." not in key and isinstance(spec, dict) and key in SPACE_SECTIONS:
            for leaf, sub in spec.items():
                out[f"{key}.{leaf}"] = sub
        else:
            out[key] = spec
    return out


def _dimension(config, key: str, spec: Any, kinds: dict) -> Dimension:
    from meshstaple.sweep.grid import design_config

    name = f"optimize.space.{key}"
    if key not in kinds:
        known = _all_keys()
        if key in known:
            raise InputError(name, "is not a numeric key; the space takes numeric particle and model keys")
        hint = difflib.get_close_matches(key, known, n=1)
        extra = f"; did you mean {hint[0]}?" if hint else ""
        raise InputError(name, f"is not a particle or model key{extra}")
    log = False
    if isinstance(spec, dict):
        for k in spec:
            if k not in ("range", "log"):
                raise _unknown(f"{name}.{k}", ("range", "log"))
        if "range" not in spec:
            raise InputError(name, "expected [low, high] or {range: [low, high], log: true}")
        log = spec.get("log", False)
        if not isinstance(log, bool):
            raise InputError(f"{name}.log", f"expected true or false, got {log!r}")
        spec = spec["range"]
    if not (isinstance(spec, (list, tuple)) and len(spec) == 2):
        raise InputError(name, f"expected [low, high] or {{range: [low, high], log: true}}, got {spec!r}")
    low, high = _number(f"{name}[0]", spec[0]), _number(f"{name}[1]", spec[1])
    if low == high:
        raise InputError(name, f"the range [{spec[0]}, {spec[1]}] is empty: the low bound must be below the high one")
    if low > high:
        raise InputError(name, f"the range [{spec[0]}, {spec[1]}] is reversed: the low bound must be below the high one")
    integer = kinds[key] == "int"
    if integer and not (low.is_integer() and high.is_integer()):
        raise InputError(name, f"{key} takes whole numbers; got bounds [{spec[0]}, {spec[1]}]")
    if log and low <= 0:
        raise InputError(name, f"a log range needs a positive low bound, got {spec[0]}")
    for bound in (low, high):
        value = int(bound) if integer else bound
        try:
            design_config(config, {key: value})
        except InputError as exc:
            if exc.key == key:
                raise InputError(name, f"bound {spec[0] if bound == low else spec[1]!r} is invalid: {exc}") from None
    return Dimension(key, low, high, log, integer)


def _refine(raw: Any) -> RefineSpec:
    if raw is None:
        return RefineSpec()
    if not isinstance(raw, dict):
        raise InputError("optimize.refine", f"expected a mapping, got {raw!r}")
    known = ("candidates", "target_rse", "rounds", "share", "max_samples")
    for k in raw:
        if k not in known:
            raise _unknown(f"optimize.refine.{k}", known)
    out = {}
    if "candidates" in raw:
        out["candidates"] = _whole("optimize.refine.candidates", raw["candidates"], 2)
    if "rounds" in raw:
        out["rounds"] = _whole("optimize.refine.rounds", raw["rounds"], 0)
    if "max_samples" in raw:
        out["max_samples"] = _whole("optimize.refine.max_samples", raw["max_samples"], 1)
    if "target_rse" in raw:
        t = _number("optimize.refine.target_rse", raw["target_rse"])
        if not 0 < t < 1:
            raise InputError("optimize.refine.target_rse", f"must be in (0, 1), got {raw['target_rse']!r}")
        out["target_rse"] = t
    if "share" in raw:
        s = _number("optimize.refine.share", raw["share"])
        if not 0 <= s < 1:
            raise InputError("optimize.refine.share", f"must be in [0, 1), got {raw['share']!r}")
        out["share"] = s
    return RefineSpec(**out)


def parse_optimize(raw: Any, config) -> OptimizeSpec:
    """Validate an ``optimize:`` mapping against the config it belongs to.

    Parameters
    ----------
    raw : dict
        The section as read from YAML.
    config : meshstaple.config.Config
        The rest of the config: the base design every trial starts from.

    Returns
    -------
    OptimizeSpec

    Raises
    ------
    InputError
        Naming the dotted key: an unknown key, a space key that is not a
        numeric particle or model key, a bound pair that is empty, reversed
        or invalid for its key, an objective that is not an output, an
        unknown constraint or sampler.
    """
    from meshstaple.model.outputs import OUTPUTS
    from meshstaple.sweep.grid import FILTERS

    if not isinstance(raw, dict):
        raise InputError("optimize", f"expected a mapping with objective and space, got {type(raw).__name__}")
    known = ("objective", "direction", "space", "constraints", "trials", "time_budget", "sampler", "batch",
             "startup", "refine")
    for k in raw:
        if k not in known:
            raise _unknown(f"optimize.{k}", known)
    objective = raw.get("objective", "phi_t")
    if objective not in OUTPUTS:
        hint = difflib.get_close_matches(str(objective), OUTPUTS, n=1)
        extra = f"; did you mean {hint[0]!r}?" if hint else ""
        raise InputError("optimize.objective", f"{objective!r} is not an output (outputs: {', '.join(OUTPUTS)}){extra}")
    direction = _choice("optimize.direction", raw.get("direction", "maximize"), DIRECTIONS)
    space = raw.get("space")
    if not isinstance(space, dict) or not space:
        raise InputError("optimize.space", "expected a mapping of numeric particle or model keys to [low, high]")
    kinds = _numeric_keys()
    dims = tuple(_dimension(config, key, spec, kinds) for key, spec in _flatten_space(space).items())
    constraints = raw.get("constraints", [])
    if isinstance(constraints, str):
        constraints = [constraints]
    if not isinstance(constraints, list):
        raise InputError("optimize.constraints", f"expected a list of skip rules ({', '.join(FILTERS)}), got {constraints!r}")
    for c in constraints:
        _choice("optimize.constraints", c, tuple(FILTERS))
    out = dict(objective=objective, direction=direction, space=dims, constraints=tuple(dict.fromkeys(constraints)))
    if "trials" in raw:
        out["trials"] = _whole("optimize.trials", raw["trials"], 1)
    if raw.get("time_budget") is not None:
        tb = _number("optimize.time_budget", raw["time_budget"])
        if tb <= 0:
            raise InputError("optimize.time_budget", f"must be positive seconds, got {raw['time_budget']!r}")
        out["time_budget"] = tb
    out["sampler"] = _choice("optimize.sampler", raw.get("sampler", "tpe"), SAMPLERS)
    if "batch" in raw:
        out["batch"] = _whole("optimize.batch", raw["batch"], 1)
    out["startup"] = (_whole("optimize.startup", raw["startup"], 1) if "startup" in raw
                      else max(10, 4 * len(dims)))
    out["refine"] = _refine(raw.get("refine"))
    return OptimizeSpec(**out)
