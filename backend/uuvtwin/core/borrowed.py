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

from llvmlite import ir
from numba import config, types
from numba.core import cgutils
from numba.extending import intrinsic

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
