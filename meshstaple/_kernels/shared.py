"""Kernel arguments passed by reference: a :class:`~meshstaple._kernels.tbt.Pair` as one pointer.

A NamedTuple of arrays is passed by value: numba spreads each array into its
pointer, shape, strides and reference count at every call, so a pair of two
bodies (fifteen arrays) costs each compiled callee some 170 arguments, and
most of the first run's compile time. :func:`by_reference` copies such a
tuple once, at the kernel's entry, into a reference-counted struct with the
same fields (its bodies too, recursively), so that every callee takes one
pointer. Compiled code reads it as it reads the tuple (``pair.one.segs``);
the arrays are shared, not copied.
"""

from __future__ import annotations

from numba.core import cgutils, types
from numba.experimental import structref
from numba.experimental.jitclass.base import imp_dtor
from numba.extending import intrinsic

__all__ = ["Shared", "by_reference", "reference_type", "share"]

# NamedTuple classes that by_reference turns into structs (registered by share()).
_SHARED: set[type] = set()


@structref.register
class Shared(types.StructRef):
    """The struct type of a shared NamedTuple: its fields, with shared fields shared in turn."""


def share(cls: type) -> type:
    """Class decorator: instances of the NamedTuple ``cls`` are shared by :func:`by_reference`."""
    _SHARED.add(cls)
    return cls


def _is_shared(t) -> bool:
    return isinstance(t, types.BaseNamedTuple) and t.instance_class in _SHARED


def reference_type(t) -> Shared:
    """The struct type :func:`by_reference` makes of the numba type ``t`` of a shared NamedTuple."""
    return Shared([(name, reference_type(f) if _is_shared(f) else f) for name, f in zip(t.fields, t.types)])


def _build(context, builder, t, value):
    """Allocate the struct of NamedTuple type ``t`` and fill it from ``value`` (a new reference)."""
    inst = reference_type(t)
    data_type = inst.get_data_type()
    alloc_type = context.data_model_manager[data_type].get_value_type()
    size = context.get_constant(types.uintp, context.get_abi_sizeof(alloc_type))
    meminfo = context.nrt.meminfo_alloc_dtor(builder, size, imp_dtor(context, builder.module, inst))
    pointer = builder.bitcast(context.nrt.meminfo_data(builder, meminfo), alloc_type.as_pointer())
    builder.store(cgutils.get_null_value(alloc_type), pointer)
    data = cgutils.create_struct_proxy(data_type)(context, builder, ref=pointer)
    for k, (name, f) in enumerate(zip(t.fields, t.types)):
        field = builder.extract_value(value, k)
        if _is_shared(f):
            field = _build(context, builder, f, field)
        else:
            context.nrt.incref(builder, f, field)
        setattr(data, name, field)
    ref = cgutils.create_struct_proxy(inst)(context, builder)
    ref.meminfo = meminfo
    return ref._getvalue()


@intrinsic
def by_reference(typingctx, values):
    """The struct of a shared NamedTuple (compiled code only); its arrays are the tuple's."""
    if not _is_shared(values):
        return None

    def codegen(context, builder, signature, args):
        return _build(context, builder, values, args[0])

    return reference_type(values)(values), codegen
