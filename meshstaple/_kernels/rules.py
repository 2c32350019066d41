"""Registries of interchangeable model rules (bounce sectors, trap tests), compiled on demand.

A rule is a ``NamedTuple`` class holding its parameters and a compiled kernel
whose first argument is an instance of that class::

    class NormalCone(NamedTuple):
        cos_half: float

    @BOUNCES.rule("normal_cone", NormalCone, uniforms=2)
    @nb.njit(cache=True)
    def normal_cone(rule, key, counter, ...): ...

Kernels call the family's dispatcher (``bounce_direction(rule, ...)``), which
numba resolves at compile time from the type of ``rule``: a run compiles only
the rules it uses, and ``cache=True`` keeps working (each rule is a distinct
argument type, not a function object). Adding a rule is its parameter class,
its kernel with the decorator, and its test.
"""

from __future__ import annotations

from dataclasses import dataclass

from numba.core import types
from numba.extending import overload

from meshstaple.errors import InputError

__all__ = ["Family", "Rule"]


@dataclass(frozen=True)
class Rule:
    """One registered rule.

    Attributes
    ----------
    name : str
        The config's word for it.
    params : type
        Its NamedTuple of parameters.
    kernel : numba dispatcher
        The compiled rule; its first argument is a ``params`` instance.
    uniforms : int
        Random numbers one call may consume (its width in the counter layout).
    """

    name: str
    params: type
    kernel: object
    uniforms: int = 0


class Family:
    """A named set of rules, with a dispatcher usable inside compiled code.

    Parameters
    ----------
    key : str
        The config key that chooses among them (for error messages).
    stub : callable
        A plain Python function with the kernels' signature; calls to it in
        compiled code dispatch on the rule's type.
    """

    def __init__(self, key: str, stub):
        self.key = key
        self.rules: dict[str, Rule] = {}
        self._by_params: dict[type, Rule] = {}
        family = self

        @overload(stub)
        def _dispatch(rule, *args):
            if not isinstance(rule, (types.NamedTuple, types.NamedUniTuple)):
                return None
            entry = family._by_params.get(rule.instance_class)
            if entry is None:
                return None
            kernel = entry.kernel

            def impl(rule, *args):
                return kernel(rule, *args)

            return impl

    def rule(self, name: str, params: type, uniforms: int = 0):
        """Decorator registering a compiled rule under ``name``."""

        def register(kernel):
            entry = Rule(name, params, kernel, uniforms)
            self.rules[name] = entry
            self._by_params[params] = entry
            return kernel

        return register

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(self.rules)

    def get(self, name: str) -> Rule:
        """The rule ``name``; InputError naming the family's key otherwise."""
        try:
            return self.rules[name]
        except KeyError:
            raise InputError(self.key, f"{name!r} is not one of {', '.join(self.rules)}") from None
