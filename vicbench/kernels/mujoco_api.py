"""MuJoCo's C entry points, callable from compiled kernels: ``mj_step1``, ``mj_step2``, ``mj_fwdVelocity``,
``mj_objectVelocity``.

The Python bindings (``mujoco``) ship the C library they wrap (``libmujoco``) in their package directory.
This module makes its symbols visible to numba's linker (``llvmlite.binding.load_library_permanently``:
the same library the bindings already loaded, so the same code and no second copy of any state) and declares
each function as a numba intrinsic that calls the symbol by name. A kernel then steps the physics without
returning to Python, on the ``MjModel``/``MjData`` the bindings own (their addresses: ``model._address``,
``data._address``). Calls by symbol name keep the kernels cacheable on disk (no function address is baked
into the compiled code).

:data:`AVAILABLE` is False when no such library is found next to the bindings (a build of ``mujoco`` that
links it statically): the plant then steps through the bindings
(:meth:`vicbench.robot.plant.MocaPlant.step_bindings`, this module's oracle, the same C functions called from
Python).

A MuJoCo *error* (``mju_error``: e.g. its stack allocator out of memory) raised inside a compiled call is not
turned into ``mujoco.FatalError`` as the bindings do for their own calls: MuJoCo's default handler prints it and
ends the process. Warnings (contact or constraint buffers full, a bad acceleration that resets the state) are
unaffected; the scene's buffers are sized so that neither has been seen in the benchmark's episodes. A run
of the benchmark loses that worker's episode (the runner reports it failed), not the run.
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

__all__ = ["AVAILABLE", "LIBRARY", "mj_fwd_velocity", "mj_object_velocity", "mj_step1", "mj_step2"]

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
"""Whether compiled kernels can call MuJoCo: its library was found and loaded, and the bindings give the
addresses of their structs (``MjModel._address``/``MjData._address``, the one private attribute used)."""
if LIBRARY is not None and hasattr(mujoco.MjModel, "_address") and hasattr(mujoco.MjData, "_address"):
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
mj_fwd_velocity = _model_data_call("mj_fwdVelocity")
"""``mj_fwdVelocity(model_address, data_address)``: the velocity-dependent computations of ``mj_step1`` again
(after the plant changed a velocity between ``mj_step1`` and ``mj_step2``)."""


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


# -- reading mjData in compiled code ---------------------------------------------------------------------
_SCALARS = {
    "int": (4, 4), "mjtSize": (8, 8), "size_t": (8, 8), "uintptr_t": (8, 8), "mjtBool": (1, 1),
    "mjtByte": (1, 1), "mjtNum": (8, 8), "uint64_t": (8, 8), "float": (4, 4), "double": (8, 8),
}  # fmt: skip


def _size_align(type_name: str) -> tuple[int, int]:
    """Size and alignment of a C type as :mod:`mujoco.introspect` spells it (x86-64 / AArch64 ABI)."""
    from mujoco.introspect import structs

    t = type_name.strip()
    if t.endswith("*"):
        return 8, 8
    if t.endswith("]"):
        inner, count = t[: t.rindex("[")], int(t[t.rindex("[") + 1 : -1])
        size, align = _size_align(inner)
        return size * count, align
    if t in _SCALARS:
        return _SCALARS[t]
    if t in structs.STRUCTS:
        _, size, align = struct_layout(t)
        return size, align
    raise KeyError(f"no size known for the C type {t!r}")


def struct_layout(name: str) -> tuple[dict[str, int], int, int]:
    """Field offsets, size and alignment of the MuJoCo struct ``name`` (e.g. ``"mjData"``), from the field
    list the bindings ship (:mod:`mujoco.introspect`) and the C rules (each field at the next multiple of its
    alignment, the size a multiple of the largest)."""
    from mujoco.introspect import structs

    offset, align, fields = 0, 1, {}
    for field in structs.STRUCTS[name].fields:
        size, a = _size_align(str(field.type))
        offset = (offset + a - 1) // a * a
        fields[field.name] = offset
        offset += size
        align = max(align, a)
    return fields, (offset + align - 1) // align * align, align


@intrinsic
def load_f64(typingctx, address):
    """The float64 at ``address`` (an integer)."""

    def codegen(context, builder, signature, args):
        return builder.load(builder.inttoptr(args[0], _DOUBLE_PTR))

    return types.float64(types.intp), codegen


@intrinsic
def load_i32(typingctx, address):
    """The int32 at ``address``, as an int64."""

    def codegen(context, builder, signature, args):
        return builder.sext(builder.load(builder.inttoptr(args[0], _INT.as_pointer())), ir.IntType(64))

    return types.int64(types.intp), codegen


@intrinsic
def load_i64(typingctx, address):
    """The int64 (a pointer) at ``address``."""

    def codegen(context, builder, signature, args):
        return builder.load(builder.inttoptr(args[0], ir.IntType(64).as_pointer()))

    return types.int64(types.intp), codegen


# offsets in DATA_LAYOUT
DL_NCON = 0
DL_NL = 1
DL_NEFC = 2
DL_CONTACT = 3  # mjContact *
DL_EFC_FORCE = 4  # mjtNum *
DL_EFC_TYPE = 5  # int *
DL_EFC_ID = 6  # int *
DL_CONTACT_SIZE = 7  # sizeof(mjContact)
DL_CONTACT_FRAME = 8  # offset of mjContact.frame (mjtNum[9])
DL_CONTACT_EFC_ADDRESS = 9  # offset of mjContact.efc_address (int)
DL_SIZE = 10

_DATA_FIELDS = {DL_NCON: "ncon", DL_NL: "nl", DL_NEFC: "nefc", DL_CONTACT: "contact", DL_EFC_FORCE: "efc_force",
                DL_EFC_TYPE: "efc_type", DL_EFC_ID: "efc_id"}  # fmt: skip


def _data_layout():
    """The offsets compiled code reads ``mjData`` and ``mjContact`` with (``DL_*``), or None when they cannot
    be derived or fail the check against the bindings on a scene with contacts and joint limits."""
    import ctypes

    import numpy as np

    try:
        fields, _, _ = struct_layout("mjData")
        contact, contact_size, _ = struct_layout("mjContact")
        layout = np.zeros(DL_SIZE, dtype=np.int64)
        for key, name in _DATA_FIELDS.items():
            layout[key] = fields[name]
        layout[DL_CONTACT_SIZE] = contact_size
        layout[DL_CONTACT_FRAME] = contact["frame"]
        layout[DL_CONTACT_EFC_ADDRESS] = contact["efc_address"]
        m = mujoco.MjModel.from_xml_string(
            '<mujoco><worldbody><geom type="plane" size="1 1 .1"/><body pos="0 0 .04"><joint type="slide"'
            ' axis="1 0 0" range="-.001 .001" limited="true"/><joint type="slide" axis="0 0 1"/>'
            '<geom type="box" size=".1 .1 .05"/></body></worldbody></mujoco>'
        )
        d = mujoco.MjData(m)
        d.qvel[0] = 1.0
        for _ in range(5):
            mujoco.mj_step(m, d)
        base = d._address

        def read(key: int, ctype: type) -> int:
            return ctype.from_address(base + int(layout[key])).value

        ok = d.ncon > 1 and d.nl > 0 and d.nefc > 0
        ok = ok and read(DL_NCON, ctypes.c_int) == d.ncon and read(DL_NL, ctypes.c_int) == d.nl
        ok = ok and read(DL_NEFC, ctypes.c_int) == d.nefc
        ok = ok and read(DL_CONTACT, ctypes.c_uint64) == d.contact.dist.ctypes.data
        for key, name in ((DL_EFC_FORCE, "efc_force"), (DL_EFC_TYPE, "efc_type"), (DL_EFC_ID, "efc_id")):
            ok = ok and read(key, ctypes.c_uint64) == getattr(d, name).ctypes.data
        ok = ok and d.contact.frame.strides[0] == contact_size
        ok = ok and d.contact.frame.ctypes.data - d.contact.dist.ctypes.data == layout[DL_CONTACT_FRAME]
        ok = ok and d.contact.efc_address.ctypes.data - d.contact.dist.ctypes.data == layout[DL_CONTACT_EFC_ADDRESS]
    except (KeyError, AttributeError, ValueError, TypeError):  # pragma: no cover - another bindings version
        return None
    return layout if ok else None


DATA_LAYOUT = _data_layout() if AVAILABLE else None
"""Where compiled code finds ``ncon``, ``nl``, ``nefc``, the contacts and the constraint forces in an
``mjData`` (``DL_*`` offsets, checked against the bindings at import), or None: then the environment reads
them through the bindings every tick."""
