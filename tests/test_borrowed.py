"""borrowed: the same arrays, nested tuples included, with no reference count to move.

The same for :func:`stack_array`'s scratch. The property that makes the hot loops faster is
the null meminfo (numba's count on it is a
test, no atomic), read here by a small intrinsic; the rest is what must not change: the data
is the caller's, writes go through, and the Python objects' counts are as they were.
"""

import gc
import sys
from typing import Any, NamedTuple

import numba
import numpy as np
import pytest
from numba import types
from numba.extending import intrinsic

from uuvtwin.core.borrowed import borrowed, stack_array

pytestmark = pytest.mark.skipif(numba.config.DISABLE_JIT, reason="compiled code only")


class Inner(NamedTuple):
    table: np.ndarray
    scale: float


class Outer(NamedTuple):
    inner: Inner
    vector: np.ndarray
    name: str
    pair: tuple[np.ndarray, np.ndarray]


@intrinsic
def _meminfo_address(typingctx: Any, array: types.Type) -> Any:
    def codegen(context: Any, builder: Any, signature: Any, args: Any) -> Any:
        proxy = context.make_array(signature.args[0])(context, builder, value=args[0])
        return builder.ptrtoint(proxy.meminfo, context.get_value_type(types.intp))

    return types.intp(array), codegen


@numba.njit
def _meminfos(value: Outer) -> tuple[int, int, int, int]:
    return (
        _meminfo_address(value.inner.table),
        _meminfo_address(value.vector),
        _meminfo_address(value.pair[0]),
        _meminfo_address(value.pair[1]),
    )


@numba.njit
def _borrowed_meminfos(value: Outer) -> tuple[int, int, int, int]:
    return _meminfos(borrowed(value))


@numba.njit
def _use(value: Outer, n: int) -> float:
    b = borrowed(value)
    total = 0.0
    for k in range(n):
        b.vector[k % b.vector.shape[0]] += b.inner.scale
        b.pair[1][0] = k
        total += b.inner.table[1, 1] + len(b.name) + b.pair[0].sum()
    return total


def _outer() -> Outer:
    name = "".join(["do", "ck"])  # not interned: its count is this test's alone
    return Outer(
        Inner(np.arange(6.0).reshape(2, 3), 0.5), np.zeros(4), name, (np.ones(2), np.zeros(3))
    )


def test_every_array_of_a_nested_tuple_is_borrowed() -> None:
    value = _outer()
    assert all(address != 0 for address in _meminfos(value))
    assert _borrowed_meminfos(value) == (0, 0, 0, 0)


def test_the_data_is_the_callers_and_no_count_moves() -> None:
    _use(_outer(), 1)  # compiled before counting
    value = _outer()
    arrays = (value.inner.table, value.vector, value.pair[0], value.pair[1], value.name)
    gc.collect()
    before = [sys.getrefcount(a) for a in arrays]
    total = _use(value, 10)
    assert total == 10 * (4.0 + 4 + 2.0)
    np.testing.assert_array_equal(value.vector, [1.5, 1.5, 1.0, 1.0])  # written through
    assert value.pair[1][0] == 9.0
    for _ in range(1000):
        _use(value, 3)
    gc.collect()
    assert [sys.getrefcount(a) for a in arrays] == before


_SIZE = 6


@numba.njit
def _scratch(n: int) -> tuple[int, int, float, float]:
    a = stack_array(_SIZE, np.float64)  # a module's constant
    idx = stack_array(3, np.int64)
    total = 0.0
    for k in range(n):  # one array a call: each pass sees what the last one wrote
        a[k % _SIZE] = k
        idx[k % 3] = k
    m = a[1:5].reshape((2, 2))
    for i in range(_SIZE):
        total += a[i]
    return _meminfo_address(a), _meminfo_address(m), total + idx[0], m[1, 0]


def test_stack_scratch_is_uncounted_and_holds_what_was_written() -> None:
    address, view, total, corner = _scratch(6)
    assert (address, view) == (0, 0)
    assert (total, corner) == (15.0 + 3.0, 3.0)
    with pytest.raises(numba.TypingError):  # its size must be known when compiling
        numba.njit(lambda n: stack_array(n, np.float64)[0])(3)
