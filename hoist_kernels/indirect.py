"""Reaching compiled kernels and buffers by address: how one generic loop kernel runs any law.

The loop's tick kernel is compiled once (and cached); the control law and the
actuator it drives are chosen at run time.  Each of those is a numba function
compiled for one fixed signature; :func:`jit_address` gives the address of its
compiled body, and an intrinsic made by :func:`indirect_caller` calls that
address with numba's own calling convention (so an exception raised inside the
law still propagates).  The call is indirect: the law's code is not copied
into the loop's cache entry, so a changed law never leaves a stale loop behind.

Passing the function itself as an argument would also work in numba, but
typing and unboxing a function argument costs 5-70 µs per call from Python
(measured here), against ~1 µs for the whole tick kernel with an integer.
For the same reason a per-tick kernel can be given the addresses of the
buffers it works on (:data:`float64_pointer`), which numba does not need to
unbox from Python objects on each call.

A compiled loop can also call a C library's functions by address
(:data:`call_c_md`, :data:`call_c_mdii`: ``void f(void*, void*[, int, int])``,
MuJoCo's ``mj_step1(m, d)`` or ``mj_forwardSkip(m, d, stage, skipsensor)``).
The addresses are arguments, not constants, so the kernel still caches (numba
refuses to cache code holding a ctypes function as a global).  The callee runs
as it would from C: a MuJoCo error (``mju_error``) there is MuJoCo's default,
which prints the message and ends the process, not the bindings' exception.
"""

from __future__ import annotations

from llvmlite import ir
from numba import types
from numba.core import cgutils
from numba.extending import intrinsic

_ADDRESSES: dict = {}


def jit_address(dispatcher, signature) -> int:
    """Address of ``dispatcher``'s compiled body for ``signature`` (it must have been compiled for it).

    Kept per (function, signature) for the process: a compiled body does not move,
    and the lookup costs tens of µs, which every run would pay for every part.
    """
    key = (id(dispatcher), signature)
    hit = _ADDRESSES.get(key)
    if hit is not None and hit[0] is dispatcher:
        return hit[1]
    try:
        cres = dispatcher.overloads[signature.args]
    except (AttributeError, KeyError, TypeError):
        raise TypeError(f"{getattr(dispatcher, '__name__', dispatcher)!r} is not a numba function compiled "
                        f"for the kernel signature {signature}") from None
    address = cres.library.get_pointer_to_function(cres.fndesc.llvm_func_name)
    _ADDRESSES[key] = (dispatcher, address)  # the dispatcher held: its id cannot be reused for another
    return address


def indirect_caller(signature):
    """An intrinsic ``call(address, a, b, c, d)`` calling a kernel of ``signature`` (four arguments) at ``address``."""
    arg_types = tuple(signature.args)
    if len(arg_types) != 4:
        raise TypeError(f"kernel signatures here take four arguments: got {signature}")

    @intrinsic
    def call(typingctx, address, a, b, c, d):
        if (a, b, c, d) != arg_types or not isinstance(address, types.Integer):
            return None  # typing fails: the caller passed arguments of other types
        sig = signature.return_type(types.intp, *arg_types)

        def codegen(context, builder, call_sig, llargs):
            fnty = context.call_conv.get_function_type(signature.return_type, arg_types)
            fn = builder.inttoptr(llargs[0], fnty.as_pointer())
            status, result = context.call_conv.call_function(builder, fn, signature.return_type, arg_types,
                                                             llargs[1:])
            with cgutils.if_unlikely(builder, status.is_error):
                context.call_conv.return_status_propagate(builder, status)
            return result

        return sig, codegen

    return call


def _array_at(dtype):
    @intrinsic
    def pointer(typingctx, address):
        if not isinstance(address, types.Integer):
            return None
        sig = types.CPointer(dtype)(address)

        def codegen(context, builder, call_sig, llargs):
            return builder.inttoptr(llargs[0], context.get_value_type(types.CPointer(dtype)))

        return sig, codegen

    return pointer


#: ``float64_pointer(address)``, ``int32_pointer(address)``, ``int64_pointer(address)``: typed
#: pointers for ``numba.carray(pointer, n)``, a view of a buffer the caller keeps alive (an
#: ``MjData`` array, say) that costs nothing to pass: it carries no reference count, so
#: slicing it or passing it to another compiled function makes no atomic operation (an
#: array numba owns costs two per slice or call, ~10 ns, which a per-tick path notices).
float64_pointer = _array_at(types.float64)
int32_pointer = _array_at(types.int32)
int64_pointer = _array_at(types.int64)


def _c_codegen(n_ints: int):
    def codegen(context, builder, call_sig, llargs):
        ptr = ir.IntType(8).as_pointer()
        int32 = ir.IntType(32)
        fnty = ir.FunctionType(ir.VoidType(), [ptr, ptr] + [int32] * n_ints)
        fn = builder.inttoptr(llargs[0], fnty.as_pointer())
        values = [builder.inttoptr(llargs[1], ptr), builder.inttoptr(llargs[2], ptr)]
        values += [builder.trunc(v, int32) for v in llargs[3:]]
        builder.call(fn, values)
        return context.get_dummy_value()

    return codegen


@intrinsic
def call_c_md(typingctx, address, p, q):
    """``call_c_md(address, p, q)``: call ``void f(void* p, void* q)`` at ``address`` (three int64)."""
    if not all(a == types.int64 for a in (address, p, q)):
        return None
    return types.void(address, p, q), _c_codegen(0)


@intrinsic
def call_c_mdii(typingctx, address, p, q, i, j):
    """``call_c_mdii(address, p, q, i, j)``: call ``void f(void* p, void* q, int i, int j)`` at ``address``
    (five int64; ``i`` and ``j`` truncated to C ints)."""
    if not all(a == types.int64 for a in (address, p, q, i, j)):
        return None
    return types.void(address, p, q, i, j), _c_codegen(2)
