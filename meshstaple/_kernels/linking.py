"""Code libraries of the kernels only kernels call: LLVM IR kept for linking, never made machine code.

numba gives every compiled function a code library and finalises it: it
links the callees' IR in, runs LLVM's module passes over the whole, and
emits machine code for all of it. A caller then links that IR into its own
library and does the same again, so a kernel deep in the call tree is
optimised and emitted once for itself and once more for every kernel above
it. A kernel declared with :func:`meshstaple._kernels.jit.kernel` has no
entry point for Python and is only ever run as part of a caller's code, so
its own module passes and machine code are never used: on the first run of
the standard staple they were 4.2 s of the 25 s a one-core compile takes
(docs/performance.md, "First run").

:class:`LinkedLibrary` is that library without them. It keeps the IR numba
produced, with its per-function passes, links its callees in as usual and
hands the whole to its callers; the library of the entry (a kernel with
wrappers, which Python calls) runs the module passes and emits the machine
code once for its whole tree. The on-disk cache keeps the IR as bitcode
(:class:`KernelCacheImpl`), so a kernel loaded from the cache to be linked
into a new caller costs a parse, not a code generation.
"""

from __future__ import annotations

from typing import Any

import llvmlite.binding as ll
from numba.core import compiler
from numba.core.caching import CompileResultCacheImpl, FunctionCache
from numba.core.codegen import JITCodeLibrary

__all__ = ["KernelCache", "KernelPipeline", "LinkedLibrary"]

# The cache's name for a library kept as IR only.
_KIND = "meshstaple-linked-bitcode"
# numba's prefix of a function's environment pointer.
_ENVIRONMENT = "_ZN08NumbaEnv"


class LinkedLibrary(JITCodeLibrary):
    """A code library whose IR is linked into its callers' libraries and never emitted on its own."""

    def _optimize_final_module(self) -> None:
        """No module passes: the entry's library runs them once over the linked whole."""

    def _finalize_final_module(self) -> None:
        """Checked and sealed; only its environment pointers go into the execution engine, no code."""
        self._finalize_dynamic_globals()
        self._verify_declare_only_symbols()
        self._add_environments()
        self._finalized = True

    def _add_environments(self) -> None:
        """Define this library's environment pointers (numba's ``NumbaEnv`` globals) in the engine.

        numba sets a function's environment (the Python objects its exceptions with runtime
        arguments box, for one) through the engine's copy of the pointer, and a caller's code
        that holds this kernel's resolves the symbol to it. Only the pointers are emitted.
        """
        names = [gv.name for gv in self._final_module.global_variables
                 if gv.name.startswith(_ENVIRONMENT) and not gv.is_declaration]
        if not names:
            return
        text = "\n".join(f'@"{name}" = common global i8* null' for name in names)
        module = ll.parse_assembly(text)
        module.triple = self._final_module.triple
        module.data_layout = self._final_module.data_layout
        self._codegen._add_module(module)
        self._codegen._engine.finalize_object()

    def get_pointer_to_function(self, name: str) -> int:
        """No function of this library has an address of its own (numba treats 0 as absent)."""
        self._ensure_finalized()
        return 0

    def serialize_using_object_code(self) -> tuple[str, str, bytes]:
        """The cache's record: the IR for linking, as bitcode."""
        return (self.name, _KIND, self._get_module_for_linking().as_bitcode())

    @classmethod
    def from_record(cls, codegen: Any, record: tuple[str, str, bytes]) -> LinkedLibrary:
        """The library of a cache record written by :meth:`serialize_using_object_code`."""
        name, kind, bitcode = record
        if kind != _KIND:
            raise ValueError(f"not a linked kernel's record: {kind!r}")
        library = cls(codegen, name)
        library._final_module = ll.parse_bitcode(bitcode)
        library._shared_module = library._final_module
        library._finalize_final_module()
        return library


class KernelPipeline(compiler.Compiler):
    """numba's compiler, lowering the kernel into a :class:`LinkedLibrary`."""

    def compile_extra(self, func: Any) -> Any:
        if self.state.library is None:
            self.state.library = LinkedLibrary(self.state.targetctx.codegen(), func.__qualname__)
        return super().compile_extra(func)


class KernelCacheImpl(CompileResultCacheImpl):
    """numba's cache of compile results, for results whose library is a :class:`LinkedLibrary`."""

    def rebuild(self, target_context: Any, payload: tuple) -> compiler.CompileResult:
        record, fndesc, env, signature, objectmode, lifted, typeann, reload_init, referenced_envs = payload
        for init in reload_init:
            init()
        library = LinkedLibrary.from_record(target_context.codegen(), record)
        result = compiler.CompileResult(
            target_context=target_context, typing_context=target_context.typing_context, library=library,
            environment=env, entry_point=target_context.get_executable(library, fndesc, env), fndesc=fndesc,
            type_annotation=typeann, signature=signature, objectmode=objectmode, lifted=lifted, typing_error=None,
            call_helper=None, metadata=None, reload_init=reload_init, referenced_envs=referenced_envs)
        for environment in referenced_envs:
            library.codegen.set_env(environment.env_name, environment)
        return result


class KernelCache(FunctionCache):
    """The on-disk cache of a kernel's compile results, with their libraries kept as IR."""

    _impl_class = KernelCacheImpl
