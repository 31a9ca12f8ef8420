"""Many arrays handed to a compiled kernel as one table of addresses: a call that costs a few arguments.

A numba call unboxes every argument: a kernel of 70 arrays pays ~6 us per call with the caches warm and
~25 us with them cold (the 70 array objects are spread through memory), which at one tick per call is as
much as the physics step. :func:`pack` turns a fixed sequence of arrays and scalars into four arrays, the
kernel rebuilds its arrays from them with :func:`f64_1` .. :func:`i64_2` (views of the same memory, no
copy; called as ``f64_2(addr[i], shape[i])``: an index that is a literal would make numba compile the accessor
once per entry) and its scalars from :func:`pack`'s ``ints`` / ``floats``.

A schema (name, kind) per entry says what each one is: ``"f8"`` / ``"i8"`` and the number of dimensions
(``("m", "f8", 2)``; ``("ref", "f8", 2, "readonly")`` for an array the kernel only reads, which may be
read-only: the rebuilt view is writable, so the mark is the kernel's promise), or a scalar ``"int"`` /
``"float"`` / ``"bool"``. :func:`pack` checks every value
against it (dtype, dimensions, C order), so a kernel never reads memory as the wrong type. The packed
arrays hold addresses, not references: whoever packs keeps the arrays alive while the pack is used
(:class:`Pack` does, holding them).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from llvmlite import ir
from numba import carray, types
from numba.extending import intrinsic

from vicbench.kernels.jit import kernel

__all__ = ["Pack", "f64_1", "f64_2", "f64_3", "i64_1", "i64_2", "pack"]

SHAPE_DIMS = 3
"""Columns of ``shape``: the most dimensions an array of a pack has."""

_DTYPES = {"f8": np.dtype(np.float64), "i8": np.dtype(np.int64)}


@intrinsic
def _f64_pointer(typingctx: Any, address: Any) -> Any:
    def codegen(context: Any, builder: Any, signature: Any, args: Any) -> Any:
        return builder.inttoptr(args[0], ir.DoubleType().as_pointer())

    return types.CPointer(types.float64)(types.int64), codegen


@intrinsic
def _i64_pointer(typingctx: Any, address: Any) -> Any:
    def codegen(context: Any, builder: Any, signature: Any, args: Any) -> Any:
        return builder.inttoptr(args[0], ir.IntType(64).as_pointer())

    return types.CPointer(types.int64)(types.int64), codegen


@kernel
def f64_1(address: int, dims: np.ndarray) -> np.ndarray:
    """A packed entry: a float64 1-D array at ``address`` of shape ``dims`` (its row of ``shape``)."""
    return carray(_f64_pointer(address), (dims[0],))


@kernel
def f64_2(address: int, dims: np.ndarray) -> np.ndarray:
    """A packed entry: a float64 2-D array at ``address`` of shape ``dims`` (its row of ``shape``)."""
    return carray(_f64_pointer(address), (dims[0], dims[1]))


@kernel
def f64_3(address: int, dims: np.ndarray) -> np.ndarray:
    """A packed entry: a float64 3-D array at ``address`` of shape ``dims`` (its row of ``shape``)."""
    return carray(_f64_pointer(address), (dims[0], dims[1], dims[2]))


@kernel
def i64_1(address: int, dims: np.ndarray) -> np.ndarray:
    """A packed entry: an int64 1-D array at ``address`` of shape ``dims`` (its row of ``shape``)."""
    return carray(_i64_pointer(address), (dims[0],))


@kernel
def i64_2(address: int, dims: np.ndarray) -> np.ndarray:
    """A packed entry: an int64 2-D array at ``address`` of shape ``dims`` (its row of ``shape``)."""
    return carray(_i64_pointer(address), (dims[0], dims[1]))


@dataclass(frozen=True)
class Pack:
    """A packed argument sequence: ``addr`` / ``shape`` (one row per entry; arrays), ``ints`` / ``floats``
    (one per entry; scalars, bools as 0/1), and the values themselves, kept alive with it."""

    addr: np.ndarray
    shape: np.ndarray
    ints: np.ndarray
    floats: np.ndarray
    values: tuple[Any, ...]

    def args(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """The four arrays a packed kernel takes."""
        return self.addr, self.shape, self.ints, self.floats


def pack(schema: Sequence[tuple[str, ...]], values: Sequence[Any]) -> Pack:
    """Pack ``values`` (one per ``schema`` entry, in order): entry ``i``'s array is read back with the accessor
    of its kind, ``f64_2(addr[i], shape[i])``, its scalar as ``ints[i]`` / ``floats[i]``.

    Raises:
        ValueError: a count, dtype, dimension, memory order or scalar type that does not match the schema.
    """
    if len(values) != len(schema):
        raise ValueError(f"pack: {len(values)} values for a schema of {len(schema)}")
    n = len(schema)
    addr = np.zeros(n, dtype=np.int64)
    shape = np.zeros((n, SHAPE_DIMS), dtype=np.int64)
    ints = np.zeros(n, dtype=np.int64)
    floats = np.zeros(n, dtype=np.float64)
    for i, (entry, value) in enumerate(zip(schema, values, strict=True)):
        name, kind = entry[0], entry[1]
        if kind in _DTYPES:
            ndim = int(entry[2])
            if not isinstance(value, np.ndarray) or value.dtype != _DTYPES[kind] or value.ndim != ndim:
                got = f"{value.dtype} {value.ndim}-D" if isinstance(value, np.ndarray) else type(value).__name__
                raise ValueError(f"pack: {name} must be a {kind} {ndim}-D array, got {got}")
            if not value.flags.c_contiguous:
                raise ValueError(f"pack: {name} must be C-contiguous")
            if not value.flags.writeable and "readonly" not in entry[3:]:
                raise ValueError(f"pack: {name} is read-only, and the schema does not mark it so")
            addr[i] = value.ctypes.data
            shape[i, :ndim] = value.shape
        elif kind == "int":
            if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
                raise ValueError(f"pack: {name} must be an integer, got {type(value).__name__}")
            ints[i] = int(value)
        elif kind == "bool":
            if not isinstance(value, (bool, np.bool_)):
                raise ValueError(f"pack: {name} must be a bool, got {type(value).__name__}")
            ints[i] = 1 if value else 0
        elif kind == "float":
            if isinstance(value, bool) or not isinstance(value, (int, float, np.floating, np.integer)):
                raise ValueError(f"pack: {name} must be a number, got {type(value).__name__}")
            floats[i] = float(value)
        else:
            raise ValueError(f"pack: {name}: unknown kind {kind!r}")
    return Pack(addr, shape, ints, floats, tuple(values))
