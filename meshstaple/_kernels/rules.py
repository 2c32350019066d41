"""Registries of interchangeable model rules (bounce sectors, trap tests), compiled on demand.

A rule is a ``NamedTuple`` class holding its parameters and a compiled kernel
whose first argument is an instance of that class::

    class NormalCone(NamedTuple):
        cos_half: float

    @BOUNCES.rule("normal_cone", NormalCone, uniforms=2)
    @kernel
    def normal_cone(rule, key, counter, ...): ...

Kernels call the family's operation (``bounce_direction(rule, ...)``), which
numba resolves at compile time from the type of ``rule``: a run compiles only
the rules it uses, and the on-disk cache keeps working (each rule is a distinct
argument type, not a function object). The call is typed as a call of the
rule's kernel and lowered as one, so no forwarding function is compiled in
between. Adding a rule is its parameter class, its kernel with the decorator,
and its test.
"""

from __future__ import annotations

import inspect
from dataclasses import dataclass

from numba.core import types
from numba.extending import lower_builtin, type_callable

__all__ = ["Family", "Rule", "UnknownRule"]


class UnknownRule(LookupError):
    """A rule name the family does not have; ``key`` is the config key that chose it."""

    def __init__(self, key: str, message: str):
        super().__init__(f"{key}: {message}")
        self.key = key
        self.message = message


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
        The compiled rule (of the family's first operation); its first
        argument is a ``params`` instance.
    uniforms : int
        Random numbers one call may consume (its width in the counter layout).
    """

    name: str
    params: type
    kernel: object
    uniforms: int = 0


class Family:
    """A named set of rules, with operations that compiled code calls on any of them.

    Parameters
    ----------
    key : str
        The config key that chooses among them (for error messages).
    *operations : callable
        Plain Python functions with the kernels' signatures (a family may
        have several, e.g. a test and its interval); calls to them in
        compiled code dispatch on the rule's type.
    """

    def __init__(self, key: str, *operations):
        self.key = key
        self.rules: dict[str, Rule] = {}
        self.operations = operations
        self._kernels: dict[tuple, object] = {}
        for op in operations:
            self._install(op)

    def _install(self, op):
        """Make calls of ``op`` in compiled code calls of the kernel registered for the rule's type."""
        kernels = self._kernels

        def kernel_call(typing, rule, args):
            """The rule's kernel as a numba function type, and the signature of its call on ``args``."""
            if not isinstance(rule, (types.NamedTuple, types.NamedUniTuple)):
                return None, None
            kernel = kernels.get((op, rule.instance_class))
            if kernel is None:
                return None, None
            function = types.Dispatcher(kernel)
            return function, typing.resolve_function_type(function, (rule, *args), {})

        @type_callable(op)
        def type_call(typing):
            def typer(rule, *args):
                _, signature = kernel_call(typing, rule, args)
                return None if signature is None else signature.return_type

            typer.pysig = inspect.signature(op)  # the call's parameters are the operation's, not *args
            return typer

        @lower_builtin(op, types.VarArg(types.Any))
        def lower_call(context, builder, signature, args):
            function, called = kernel_call(context.typing_context, signature.args[0], signature.args[1:])
            args = [context.cast(builder, v, a, b) for v, a, b in zip(args, signature.args, called.args)]
            return context.get_function(function, called)(builder, args)

    def rule(self, name: str, params: type, uniforms: int = 0, operation=None):
        """Decorator registering a compiled rule under ``name`` (for ``operation``, by default the first)."""
        op = operation if operation is not None else self.operations[0]

        def register(kernel):
            if name not in self.rules:
                self.rules[name] = Rule(name, params, kernel, uniforms)
            self._kernels[(op, params)] = kernel
            return kernel

        return register

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(self.rules)

    def kernel(self, operation, rule):
        """The compiled kernel that ``operation`` dispatches to for the rule instance ``rule``."""
        return self._kernels[(operation, type(rule))]

    def get(self, name: str) -> Rule:
        """The rule ``name``; :class:`UnknownRule` naming the family's key otherwise."""
        try:
            return self.rules[name]
        except (KeyError, TypeError):
            raise UnknownRule(self.key, f"{name!r} is not one of {', '.join(self.rules)}") from None
