"""Arrays without reference counts, for the hot loops.

Numba counts references to every array it binds: passing a NamedTuple to an inlined
kernel, or to a call, increments and later decrements the count of each array in it, an
atomic operation apiece (some fifty a RK4 step of the vehicle, a third of the truth loop's
time). :func:`borrowed` returns the same value with every array in it, nested tuples
included, marked as owning nothing (a null ``meminfo``): numba's count on such an array is
a test of that null and no atomic. The data and its Python object are those of the
argument, so a borrowed value must not outlive it: take it at a kernel's start from the
arguments the caller holds, and never return it or store it anywhere that outlives the
call.
"""

from typing import Any, TypeVar

import numpy as np
from llvmlite import ir
from numba import config, types
from numba.core import cgutils
from numba.extending import intrinsic
from numba.np.arrayobj import populate_array

T = TypeVar("T")


def _borrow(context: Any, builder: ir.IRBuilder, ty: types.Type, value: ir.Value) -> ir.Value:
    if isinstance(ty, types.Array):
        array = context.make_array(ty)(context, builder, value=value)
        array.meminfo = cgutils.get_null_value(array.meminfo.type)
        return array._getvalue()
    if isinstance(ty, types.BaseTuple):
        out = value
        items: tuple[types.Type, ...] = ty.types  # type: ignore[attr-defined]
        for i, item in enumerate(items):
            part = _borrow(context, builder, item, builder.extract_value(value, i))
            out = builder.insert_value(out, part, i)
        return out
    # anything else counted (a string, a list) is shared: the result owns one more count
    context.nrt.incref(builder, ty, value)
    return value


@intrinsic
def _borrowed(typingctx: Any, value: types.Type) -> Any:
    def codegen(context: Any, builder: ir.IRBuilder, signature: Any, args: Any) -> ir.Value:
        return _borrow(context, builder, signature.args[0], args[0])

    return value(value), codegen


def borrowed(value: T) -> T:
    """``value`` with its arrays uncounted (compiled code calls the intrinsic instead)."""
    return value


if not getattr(config, "DISABLE_JIT"):  # noqa: B009 (numba's config has no stubs)
    borrowed = _borrowed  # type: ignore[assignment]  # the same call, compiled


@intrinsic
def _stack_array(typingctx: Any, size: types.Type, dtype: types.Type) -> Any:
    if not isinstance(size, types.IntegerLiteral) or not isinstance(dtype, types.NumberClass):
        return None
    array_type = types.Array(dtype.instance_type, 1, "C")

    def codegen(context: Any, builder: ir.IRBuilder, signature: Any, args: Any) -> ir.Value:
        n = size.literal_value
        element = context.get_data_type(array_type.dtype)
        data = cgutils.alloca_once(builder, element, size=n)  # in the entry block
        itemsize = context.get_abi_sizeof(element)
        array = context.make_array(array_type)(context, builder)
        intp = context.get_value_type(types.intp)
        populate_array(
            array,
            data=data,
            shape=[ir.Constant(intp, n)],
            strides=[ir.Constant(intp, itemsize)],
            itemsize=ir.Constant(intp, itemsize),
            meminfo=None,
        )
        return array._getvalue()

    return array_type(size, dtype), codegen


def stack_array(size: int, dtype: type) -> np.ndarray:
    """(size,) uninitialised scratch of dtype on the compiled kernel's own stack: no
    allocation and no reference count. ``size`` must be a constant (a literal, or a module's
    int), and the array, like :func:`borrowed`'s, must not outlive the kernel's call; it is
    made once per call, so in a loop it keeps what the last pass wrote. In plain Python,
    ``np.empty``."""
    return np.empty(size, dtype)


if not getattr(config, "DISABLE_JIT"):  # noqa: B009
    stack_array = _stack_array  # type: ignore[assignment]  # the same call, compiled
