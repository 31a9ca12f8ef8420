"""Scratch arrays on the stack, for the kernels' fixed-size temporaries.

``np.empty((6, 6))`` inside a compiled kernel is a heap allocation with a
reference count (NRT), about 20 ns each way; a 1 kHz tick makes dozens of
them. :func:`empty1` / :func:`empty2` / :func:`empty3` give a C-contiguous
float64 array of the literal shape in the calling function's stack frame
instead: no allocation, no reference count, uninitialised like ``np.empty``.

The shape must be integer literals (``empty2(6, 6)``, not ``empty2(n, n)``)
so that the frame's size is fixed at compile time. The array lives until
the function that created it returns: pass it to callees, never return it
or store it in an array or object that outlives the call (it has no owner).
Each call site is one slot of the frame: inside a loop, every iteration
gets the same memory.
"""

from __future__ import annotations

from typing import Any

from numba import types
from numba.core import cgutils
from numba.extending import intrinsic
from numba.np.arrayobj import make_array, populate_array

__all__ = ["empty1", "empty2", "empty3"]


def _stack_array(shape_types: tuple[Any, ...]) -> Any:
    """The typing and code of a float64 stack array of literal shape ``shape_types`` (None: not literals)."""
    if not all(isinstance(t, types.IntegerLiteral) and t.literal_value >= 1 for t in shape_types):
        return None
    dims = [int(t.literal_value) for t in shape_types]
    array_type = types.Array(types.float64, len(dims), "C")

    def codegen(context: Any, builder: Any, signature: Any, args: Any) -> Any:
        element = context.get_data_type(types.float64)
        itemsize = context.get_abi_sizeof(element)
        size = 1
        for d in dims:
            size *= d
        data = cgutils.alloca_once(builder, element, size=size)  # in the function's entry block: one per call
        strides = []
        step = itemsize
        for d in reversed(dims):
            strides.insert(0, step)
            step *= d
        array = make_array(array_type)(context, builder)
        populate_array(
            array,
            data=data,
            shape=[context.get_constant(types.intp, d) for d in dims],
            strides=[context.get_constant(types.intp, s) for s in strides],
            itemsize=context.get_constant(types.intp, itemsize),
            meminfo=None,
        )
        return array._getvalue()

    return array_type(*shape_types), codegen


@intrinsic
def empty1(typingctx: Any, n: Any) -> Any:
    """A float64 (n,) array on the stack (``n`` a literal)."""
    return _stack_array((n,))


@intrinsic
def empty2(typingctx: Any, n0: Any, n1: Any) -> Any:
    """A float64 (n0, n1) C-contiguous array on the stack (literals)."""
    return _stack_array((n0, n1))


@intrinsic
def empty3(typingctx: Any, n0: Any, n1: Any, n2: Any) -> Any:
    """A float64 (n0, n1, n2) C-contiguous array on the stack (literals)."""
    return _stack_array((n0, n1, n2))
