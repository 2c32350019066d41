r"""Value rules and limits: how every input key is declared and checked.

A section of the configuration (``particle``, ``model``, ``sampling``, ...)
is a frozen dataclass whose fields are declared with :func:`key`: the
default, the :class:`Rule` its values obey and a one-line meaning, all on
one line. The dataclass *is* the declaration: :class:`Section` applies every
field's rule when an instance is made, :meth:`Section.from_mapping` refuses
unknown keys with a suggestion, and the docs' config reference is generated
from the same fields (:mod:`meshstaple.config.reference`).

Rules raise :class:`~meshstaple.errors.InputError` naming the dotted key,
the value (cut by :func:`~meshstaple.errors.shown`) and the rule. A rule is
idempotent: checking a checked value returns it unchanged, so a value may be
checked at the config layer and again by a Python factory.

Limits
------
Sizes are capped so that no design or request can exhaust memory, and
lengths so that no length, product of lengths or ratio of two lengths leaves
double precision:

* every length is within :data:`LENGTH_RANGE` (1e-30 to 1e30): a product of
  up to ten lengths stays a normal double;
* within one design, every length is within :data:`RATIO` (1e12) of the
  design's reference length (the crown of staple-like kinds, the arm of a
  star, the span of a backbone), see :func:`check_ratios`.
"""

from __future__ import annotations

import difflib
import math
import numbers
import os
from dataclasses import MISSING, dataclass, field, fields
from typing import Any, ClassVar

from meshstaple.errors import InputError, shown

__all__ = [
    "Rule", "Real", "Length", "Angle", "Fraction", "Count", "Choice", "Choices", "Maybe", "Text", "FilePath",
    "Section", "key", "unknown_key", "check_ratios", "only",
    "LENGTH_RANGE", "RATIO", "MAX_SEED", "MAX_SEGMENTS", "SEGMENTS",
    "MAX_SAMPLES", "MAX_CHUNK", "SAMPLES", "CHUNK", "TARGET_RSE", "TIME_BUDGET",
]

LENGTH_RANGE = (1e-30, 1e30)
RATIO = 1e12
MAX_SEED = 2**63 - 1
MAX_SEGMENTS = 256
MAX_SAMPLES = 2**53
MAX_CHUNK = 2**20


def _is_number(v: Any) -> bool:
    if type(v) in (float, int):  # the common case, without the ABC check
        return True
    return isinstance(v, numbers.Real) and not isinstance(v, bool)


def _g(x: float) -> str:
    return f"{x:g}"


def suggestion(word: str, options, prefix: str = "") -> str:
    """``"; did you mean <prefix><option>?"`` for the closest option, or ``""``."""
    hint = difflib.get_close_matches(str(word)[:80], [str(o) for o in options], n=1)
    return f"; did you mean {prefix}{hint[0]}?" if hint else ""


class Rule:
    """A check of one value: ``rule(key, value)`` returns the value, normalised.

    Subclasses give ``__call__`` and ``describe()`` (the rule in words, for
    the config reference).
    """

    def __call__(self, key: str, value: Any) -> Any:  # pragma: no cover - abstract
        raise NotImplementedError

    def describe(self) -> str:  # pragma: no cover - abstract
        raise NotImplementedError


@dataclass(frozen=True)
class Real(Rule):
    """A finite number in [lo, hi] (``open_lo``: lo itself excluded), returned as float."""

    lo: float = -math.inf
    hi: float = math.inf
    open_lo: bool = False
    open_hi: bool = False
    unit: str = ""

    def number(self, key: str, v: Any) -> float:
        if not _is_number(v):
            raise InputError(key, f"expected a number, got {type(v).__name__} {shown(v)}")
        try:
            x = float(v)
        except OverflowError:  # a whole number beyond 1.8e308
            x = math.inf
        if not math.isfinite(x):
            raise InputError(key, f"must be finite, got {shown(v)}")
        return x

    def __call__(self, key: str, value: Any) -> float:
        x = self.number(key, value)
        if (x <= self.lo if self.open_lo else x < self.lo) or (x >= self.hi if self.open_hi else x > self.hi):
            raise InputError(key, self.out_of_range(shown(value)))
        return x

    def out_of_range(self, v: str) -> str:
        if self.lo == 0.0 and self.open_lo and math.isinf(self.hi):
            return f"must be positive, got {v}"
        return f"must be in {self.interval()}, got {v}"

    def interval(self) -> str:
        return f"{'(' if self.open_lo else '['}{_g(self.lo)}, {_g(self.hi)}{')' if self.open_hi else ']'}"

    def describe(self) -> str:
        if math.isinf(self.lo) and math.isinf(self.hi):
            return "finite number" + (f" [{self.unit}]" if self.unit else "")
        return f"number in {self.interval()}" + (f" {self.unit}" if self.unit else "")


@dataclass(frozen=True)
class Length(Real):
    """A positive length (or other positive magnitude) within :data:`LENGTH_RANGE`."""

    lo: float = 0.0
    hi: float = LENGTH_RANGE[1]
    open_lo: bool = True
    unit: str = "length"

    def __call__(self, key: str, value: Any) -> float:
        x = self.number(key, value)
        if x <= 0:
            raise InputError(key, f"must be positive, got {shown(value)}")
        if not LENGTH_RANGE[0] <= x <= LENGTH_RANGE[1]:
            raise InputError(key, f"{shown(value)} is outside {_g(LENGTH_RANGE[0])}..{_g(LENGTH_RANGE[1])}, "
                                  "the range in which their products stay in double precision")
        return x

    def describe(self) -> str:
        return f"positive, {_g(LENGTH_RANGE[0])} to {_g(LENGTH_RANGE[1])}"


@dataclass(frozen=True)
class Angle(Real):
    """An angle in [lo, hi] degrees."""

    lo: float = 0.0
    hi: float = 180.0
    unit: str = "degrees"

    def out_of_range(self, v: str) -> str:
        if self.open_lo or self.open_hi:
            return f"must be in {self.interval()} degrees, got {v}"
        return f"{v} is outside {self.interval()} degrees"


@dataclass(frozen=True)
class Fraction(Real):
    """A number in (0, 1]."""

    lo: float = 0.0
    hi: float = 1.0
    open_lo: bool = True


@dataclass(frozen=True)
class Count(Rule):
    """A whole number in [lo, hi]; ``why`` says where the upper limit comes from."""

    lo: int = 1
    hi: int = 2**63 - 1
    why: str = ""

    def __call__(self, key: str, value: Any) -> int:
        v = value
        if isinstance(v, float) and v.is_integer():
            v = int(v)
        if type(v) is not int and (not isinstance(v, numbers.Integral) or isinstance(v, bool)):
            raise InputError(key, f"expected a whole number, got {type(value).__name__} {shown(value)}")
        v = int(v)
        if v < self.lo:
            raise InputError(key, f"must be >= {self.lo}, got {shown(value)}")
        if v > self.hi:
            reason = f" ({self.why})" if self.why else ""
            raise InputError(key, f"must be <= {self.hi}{reason}, got {shown(value)}")
        return v

    def describe(self) -> str:
        return f"whole number, {self.lo} to {self.hi}"


@dataclass(frozen=True)
class PowerOfTwo(Count):
    """A whole number in [lo, hi] that is a power of two."""

    def __call__(self, key: str, value: Any) -> int:
        v = Count()(key, value)
        if v & (v - 1) or not self.lo <= v <= self.hi:
            raise InputError(key, f"must be a power of two from {self.lo} to {self.hi}, got {shown(value)}")
        return v

    def describe(self) -> str:
        return f"power of two, {self.lo} to {self.hi}"


@dataclass(frozen=True)
class Choice(Rule):
    """One of a fixed set of words."""

    options: tuple

    def __call__(self, key: str, value: Any) -> str:
        if not isinstance(value, str) or value not in self.options:
            raise InputError(key, f"{shown(value)} is not one of {', '.join(self.options)}"
                                  f"{_quoted_hint(value, self.options)}")
        return value

    def describe(self) -> str:
        return ", ".join(f"`{o}`" for o in self.options)


def _quoted_hint(value: Any, options) -> str:
    hint = difflib.get_close_matches(str(value)[:80], list(options), n=1)
    return f"; did you mean {hint[0]!r}?" if hint else ""


@dataclass(frozen=True)
class Choices(Rule):
    """A non-empty list of words from a fixed set (a single word is a list of one); duplicates dropped."""

    options: tuple
    what: str = "outputs"

    def __call__(self, key: str, value: Any) -> tuple:
        if isinstance(value, str):
            value = [value]
        if not isinstance(value, (list, tuple)) or not value:
            raise InputError(key, f"expected a non-empty list of {self.what}, got {shown(value)}")
        for item in value:
            Choice(self.options)(key, item)
        return tuple(dict.fromkeys(value))

    def describe(self) -> str:
        return "list of " + ", ".join(f"`{o}`" for o in self.options)


@dataclass(frozen=True)
class Maybe(Rule):
    """``None`` or a value of ``rule``."""

    rule: Rule

    def __call__(self, key: str, value: Any) -> Any:
        return None if value is None else self.rule(key, value)

    def describe(self) -> str:
        return self.rule.describe() + ", or unset"


@dataclass(frozen=True)
class Text(Rule):
    """A non-empty string of at most ``hi`` characters."""

    what: str = "a name"
    hi: int = 256

    def __call__(self, key: str, value: Any) -> str:
        if not isinstance(value, str) or not value or len(value) > self.hi:
            raise InputError(key, f"expected {self.what}, got {shown(value)}")
        return value

    def describe(self) -> str:
        return self.what


@dataclass(frozen=True)
class FilePath(Text):
    """A file path (a string or path object, returned as a string), relative to the config's folder."""

    what: str = "a file path"
    hi: int = 4096

    def __call__(self, key: str, value: Any) -> str:
        return super().__call__(key, os.fspath(value) if isinstance(value, os.PathLike) else value)


#: Circular segments of round meshes: ``sampling.segments``, ``export --segments``, ``build_mesh``.
SEGMENTS = Count(3, MAX_SEGMENTS, "finer than any engine or print needs")

# When sampling stops: the ``sampling`` keys and :class:`~meshstaple.model.montecarlo.Budget`, one rule each.
#: Samples of a stage (``sampling.samples``, ``Budget.samples``).
SAMPLES = Count(1, MAX_SAMPLES, "so that hit counts stay exact in double precision")
#: Samples held in memory at once (``sampling.chunk``, ``sampling.tbt_chunk``, ``Budget.chunk``).
CHUNK = Count(1, MAX_CHUNK, "samples held in memory at once")
#: Target relative standard error (``sampling.target_rse``, ``Budget.target_rse``).
TARGET_RSE = Real(1e-9, 1.0)
#: Wall seconds a run may take: ``sampling.time_budget``, ``Budget.time_budget``, ``optimize.time_budget``,
#: ``convergence --budget``.
TIME_BUDGET = Real(0.0, 1e9, open_lo=True, unit="s")


def key(default: Any, rule: Rule, doc: str, **meta: Any):
    """Declare one key of a :class:`Section`: its default, rule and meaning.

    Extra ``meta`` (``stream=True``: the key changes the random stream) is
    kept in the field's metadata for the config reference.
    """
    return field(default=default, metadata={"rule": rule, "doc": doc, **meta})


def unknown_key(section: str, name: Any, known) -> InputError:
    """The error for a key that ``section`` does not have, with a suggestion."""
    extra = suggestion(name, known, prefix=f"{section}.") or f"; known keys: {', '.join(known)}"
    return InputError(f"{section}.{name if isinstance(name, str) else shown(name)}", f"unknown key{extra}")


def only(where: str, **run: tuple) -> tuple[str, dict]:
    """Where a key acts: ``where`` in words (``"by the plain estimator"``) and the run properties it needs.

    ``run`` maps a property of the run (``estimator``, ``engine``,
    ``orientation``, ``section``) to the values under which the key is read;
    see :meth:`Section.unused`.
    """
    return where, run


def _this_run(prop: str, value: Any) -> str:
    """What the run has instead, for the note of a key that does not apply."""
    if prop == "engine":
        return f"this run uses the {value} engine"
    if prop == "section":
        return f"this design is {value}"
    return f"this run uses {value}"


class Section:
    """Base of the frozen dataclasses that declare a config section.

    Every field is declared with :func:`key`; making an instance checks and
    normalises every value with its field's rule, in declaration order, and
    names the first bad one as ``<SECTION>.<field>``.

    ``APPLIES`` is the table of the keys that act only in some runs (key
    name -> :func:`only`); :meth:`unused` names those a run sets in vain.
    """

    SECTION: ClassVar[str] = ""
    APPLIES: ClassVar[dict] = {}

    def __post_init__(self):
        for name, f in self.declared().items():
            object.__setattr__(self, name, f.metadata["rule"](f"{self.SECTION}.{name}", getattr(self, name)))

    @classmethod
    def declared(cls) -> dict:
        """Key name -> dataclass field, in declaration order (computed once per class)."""
        table = cls.__dict__.get("_declared")
        if table is None:
            table = {f.name: f for f in fields(cls)}
            setattr(cls, "_declared", table)
        return table

    @classmethod
    def keys(cls) -> tuple[str, ...]:
        """The section's keys, in declaration order."""
        return tuple(cls.declared())

    @classmethod
    def rule(cls, name: str) -> Rule:
        """The rule of one key."""
        return cls.declared()[name].metadata["rule"]

    @classmethod
    def default(cls, name: str) -> Any:
        """The default of one key."""
        f = cls.declared()[name]
        return f.default if f.default is not MISSING else f.default_factory()

    def values(self) -> dict:
        """Key -> value of every key (values are immutable: numbers, words, tuples)."""
        return {name: getattr(self, name) for name in self.declared()}

    def unused(self, run: dict) -> list[str]:
        """One note per key of ``APPLIES`` set away from its default that the run does not read.

        ``run`` gives the run's properties (``{"estimator": "rqmc", "engine":
        "capsule", ...}``, after ``auto`` is resolved). A key counts as set when
        its value differs from its default: the only thing a config built in
        Python, or rebuilt from a sweep's design, still knows. A note reads
        ``model.sampling_radius: used only by the plain estimator; this run uses rqmc``.
        """
        notes = []
        for name, (where, needs) in self.APPLIES.items():
            if getattr(self, name) == self.default(name):
                continue
            missed = [(prop, run[prop]) for prop, values in needs.items() if run[prop] not in values]
            if missed:
                notes.append(f"{self.SECTION}.{name}: used only {where}; {_this_run(*missed[0])}")
        return notes

    @classmethod
    def check(cls, name: str, value: Any, key: str | None = None) -> Any:
        """One value checked by its key's rule (named ``key``, default ``<SECTION>.<name>``)."""
        return cls.rule(name)(key or f"{cls.SECTION}.{name}", value)

    @classmethod
    def check_mapping(cls, raw: Any) -> dict:
        """A raw mapping, its keys checked against the declaration (values are not checked)."""
        if raw is None:
            return {}
        if not isinstance(raw, dict):
            raise InputError(cls.SECTION, f"expected a mapping of keys, got {type(raw).__name__}")
        known = cls.declared()
        for name in raw:
            if name not in known:
                raise unknown_key(cls.SECTION, name, tuple(known))
        return dict(raw)

    @classmethod
    def from_mapping(cls, raw: Any):
        """The section a raw mapping describes: unknown keys refused, missing keys defaulted."""
        return cls(**cls.check_mapping(raw))


def check_ratios(reference_key: str, reference: float, lengths: dict[str, float]) -> None:
    """Every length within :data:`RATIO` of the reference length.

    Parameters
    ----------
    reference_key : str
        The dotted key of the reference length (``particle.crown``).
    reference : float
    lengths : dict of str to float
        Dotted key to length [length]; ``None`` values are skipped.

    Raises
    ------
    InputError
        Keyed by the first length whose ratio to the reference is outside
        [1/RATIO, RATIO].
    """
    for name, value in lengths.items():
        if value is None:
            continue
        ratio = value / reference
        if not 1.0 / RATIO <= ratio <= RATIO:
            raise InputError(name, f"{_g(value)} is {_g(ratio)} times {reference_key} = {_g(reference)}; "
                                   f"lengths of one design must be within {_g(RATIO)} of each other")
