"""MuJoCo's C entry points, callable from compiled kernels: ``mj_step1``, ``mj_step2``, ``mj_objectVelocity``.

The Python bindings (``mujoco``) ship the C library they wrap (``libmujoco``) in their package directory.
This module makes its symbols visible to numba's linker (``llvmlite.binding.load_library_permanently``:
the same library the bindings already loaded, so the same code and no second copy of any state) and declares
each function as a numba intrinsic that calls the symbol by name. A kernel then steps the physics without
returning to Python, on the ``MjModel``/``MjData`` the bindings own (their addresses: ``model._address``,
``data._address``). Calls by symbol name keep the kernels cacheable on disk (no function address is baked
into the compiled code).

:data:`AVAILABLE` is False when no such library is found next to the bindings (a build of ``mujoco`` that
links it statically): the plant then steps through the bindings (:meth:`vicbench.robot.plant.MocaPlant.step`,
this module's oracle, the same C functions called from Python).
"""

from __future__ import annotations

import sys
from pathlib import Path

import llvmlite.binding as llvm
import llvmlite.ir as ir
import mujoco
from numba import types
from numba.core import cgutils
from numba.extending import intrinsic

__all__ = ["AVAILABLE", "LIBRARY", "mj_object_velocity", "mj_step1", "mj_step2"]

OBJ_BODY = int(mujoco.mjtObj.mjOBJ_BODY)
OBJ_SITE = int(mujoco.mjtObj.mjOBJ_SITE)


def _library() -> Path | None:
    """The C library of the installed bindings (newest version if several), or None."""
    folder = Path(mujoco.__file__).resolve().parent
    patterns = {"win32": ("mujoco*.dll",), "darwin": ("libmujoco*.dylib",)}.get(sys.platform, ("libmujoco.so*",))
    found = sorted(p for pattern in patterns for p in folder.glob(pattern) if p.is_file())
    return found[-1] if found else None


LIBRARY: Path | None = _library()
"""The ``libmujoco`` the kernels call (the one inside the ``mujoco`` package), or None."""

AVAILABLE = False
"""Whether compiled kernels can call MuJoCo (its library was found and loaded)."""
if LIBRARY is not None:
    try:
        llvm.load_library_permanently(str(LIBRARY))
        AVAILABLE = True
    except RuntimeError:  # pragma: no cover - a library numba's linker cannot open
        AVAILABLE = False

_BYTE_PTR = ir.IntType(8).as_pointer()
_DOUBLE_PTR = ir.DoubleType().as_pointer()
_INT = ir.IntType(32)


def _pointer(builder: ir.IRBuilder, address: ir.Value) -> ir.Value:
    return builder.inttoptr(address, _BYTE_PTR)


def _model_data_call(symbol: str):
    """An intrinsic ``symbol(model_address, data_address)`` for ``void symbol(const mjModel*, mjData*)``."""

    def typer(typingctx, model, data):
        def codegen(context, builder, signature, args):
            fnty = ir.FunctionType(ir.VoidType(), [_BYTE_PTR, _BYTE_PTR])
            fn = cgutils.get_or_insert_function(builder.module, fnty, symbol)
            builder.call(fn, [_pointer(builder, args[0]), _pointer(builder, args[1])])
            return context.get_dummy_value()

        return types.void(types.intp, types.intp), codegen

    typer.__name__ = symbol
    return intrinsic(typer)


mj_step1 = _model_data_call("mj_step1")
"""``mj_step1(model_address, data_address)``: position- and velocity-dependent computations of a step."""
mj_step2 = _model_data_call("mj_step2")
"""``mj_step2(model_address, data_address)``: forces, acceleration and integration, after ``mj_step1``."""


@intrinsic
def mj_object_velocity(typingctx, model, data, objtype, objid, res, local):
    """``mj_objectVelocity(m, d, objtype, objid, res, flg_local)``: the object's 6-D velocity (rotation first)
    into the float64 array ``res`` (6,), in the world frame (``local`` 0) or the object's own (1)."""

    def codegen(context, builder, signature, args):
        m, d, kind, oid, arr, flg = args
        fnty = ir.FunctionType(ir.VoidType(), [_BYTE_PTR, _BYTE_PTR, _INT, _INT, _DOUBLE_PTR, _INT])
        fn = cgutils.get_or_insert_function(builder.module, fnty, "mj_objectVelocity")
        ary = context.make_array(signature.args[4])(context, builder, value=arr)
        data_ptr = builder.bitcast(ary.data, _DOUBLE_PTR)
        as_int = [builder.trunc(v, _INT) for v in (kind, oid, flg)]
        builder.call(fn, [_pointer(builder, m), _pointer(builder, d), as_int[0], as_int[1], data_ptr, as_int[2]])
        return context.get_dummy_value()

    if not (isinstance(res, types.Array) and res.dtype == types.float64 and res.layout == "C"):
        raise TypeError("mj_object_velocity: res must be a C-contiguous float64 array")
    return types.void(types.intp, types.intp, types.intp, types.intp, res, types.intp), codegen
