"""Rule families: a call of an operation in compiled code is a call of the rule's kernel, nothing in between."""

from typing import NamedTuple

import numba as nb
import pytest
from numba.core import errors, event

from meshstaple._kernels.rules import Family
from tests.compile_log import CompileNames


def scale(rule, x):
    """The operation: the parameters every rule's kernel takes."""


class Double(NamedTuple):
    factor: float


class Shift(NamedTuple):
    by: float


class Unregistered(NamedTuple):
    factor: float


SCALES = Family("test.scale", scale)


@SCALES.rule("double", Double)
@nb.njit
def double(rule, x):
    return 2.0 * rule.factor * x


# compiled for float64 only: a call with an integer is typed against this signature and its argument cast
@SCALES.rule("shift", Shift)
@nb.njit(nb.float64(nb.typeof(Shift(0.0)), nb.float64))
def shift(rule, x):
    return x + rule.by


@nb.njit
def apply(rule, x):
    return scale(rule, x)


def test_each_rule_runs_its_own_kernel():
    assert apply(Double(1.5), 2.0) == 6.0
    assert apply(Shift(1.0), 2.0) == 3.0


def test_arguments_are_cast_to_the_kernels_signature():
    assert apply(Shift(0.5), 2) == 2.5  # int64 argument, the float64 kernel


def test_a_call_compiles_the_caller_and_the_rule_kernel_only():
    class Triple(NamedTuple):
        factor: float

    @SCALES.rule("triple", Triple)
    @nb.njit
    def triple(rule, x):
        return 3.0 * rule.factor * x

    @nb.njit
    def caller(rule, x):
        return scale(rule, x) + 1.0

    listener = CompileNames()
    event.register("numba:compile", listener)
    try:
        assert caller(Triple(0.5), 4.0) == 7.0
    finally:
        event.unregister("numba:compile", listener)
    # the caller, and the kernel inside its compile: no forwarding function between them
    assert [name.split(".")[-1] for name in listener.names] == ["caller", "triple"]


def test_a_rule_without_a_kernel_is_a_typing_error():
    with pytest.raises(errors.TypingError):
        apply(Unregistered(1.0), 1.0)


def test_family_kernel_names_the_dispatched_kernel():
    assert SCALES.kernel(scale, Double(1.0)) is double
    assert SCALES.get("shift").kernel is shift
