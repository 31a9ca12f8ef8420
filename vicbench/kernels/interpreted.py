"""The kernels run by CPython: the same source as the compiled ones, for the seconds numba takes to compile them.

A kernel module's interpreted twin is a namespace of the module's own functions, rebuilt from their source
(``Dispatcher.py_func``) with their globals pointing at the other interpreted twins instead of numba's
dispatchers, and the few numba intrinsics (MuJoCo's C entry points, raw loads from ``mjData``, stack arrays,
arrays at an address) replaced by Python that does the same through the bindings, :mod:`ctypes` and NumPy.
Nothing is written twice: what runs is the kernels' source, line for line.

Arithmetic is IEEE double in both (numba compiles without fast-math, so no reassociation and no fused
multiply-add; the libm functions are the same), so an interpreted tick gives the compiled tick's bits
(``tests/test_kernel_tiers.py`` holds them equal over an episode whose kernels run interpreted for a window:
a landing, a disturbance on the per-tick path, the OS policy's exact QP). The kernels keep to what both run
alike: no ``**`` (numba turns ``x ** 2`` into ``x * x``, CPython calls ``pow``), ``math.sin``/``math.cos`` on
scalars (not NumPy's ufunc loops); only failing cases differ (NaN against an exception).
It is slow (milliseconds a tick): :mod:`vicbench.kernels.tiers` uses it only while a cold kernel
cache is being filled in the background.
"""

from __future__ import annotations

import ctypes
import importlib
import types
import weakref
from typing import Any

import mujoco
import numpy as np
from numba.core.dispatcher import Dispatcher
from numba.core.extending import _Intrinsic

__all__ = ["MODULES", "interpreted", "register_mujoco"]

MODULES = (
    "linalg", "scratch", "packed", "mujoco_api", "rigid_body", "kinematics", "damping", "impedance", "observer",
    "tank", "exact_qp", "foam", "plant", "env_tick",
)  # fmt: skip
"""The kernel modules with an interpreted twin (every module of :mod:`vicbench.kernels` that defines kernels)."""

_MUJOCO: weakref.WeakValueDictionary[int, Any] = weakref.WeakValueDictionary()


def register_mujoco(*objects: Any) -> None:
    """Make the ``MjModel``/``MjData`` objects findable by their address (what the kernels are given)."""
    for obj in objects:
        _MUJOCO[obj._address] = obj


def _obj(address: int) -> Any:
    try:
        return _MUJOCO[int(address)]
    except KeyError:
        raise RuntimeError(
            f"interpreted kernels: no MjModel/MjData registered at address {address:#x} "
            "(vicbench.kernels.interpreted.register_mujoco)"
        ) from None


def _model_data(fn: Any) -> Any:
    def call(model: int, data: int) -> None:
        fn(_obj(model), _obj(data))

    return call


def _object_velocity(model: int, data: int, objtype: int, objid: int, res: np.ndarray, local: int) -> None:
    mujoco.mj_objectVelocity(_obj(model), _obj(data), int(objtype), int(objid), res, int(local))


def _pointer(ctype: Any) -> Any:
    def pointer(address: int) -> Any:
        return ctypes.cast(int(address), ctypes.POINTER(ctype))

    return pointer


def _carray(pointer: Any, shape: tuple[Any, ...]) -> np.ndarray:
    return np.ctypeslib.as_array(pointer, shape=tuple(int(s) for s in shape))


def _load(ctype: Any) -> Any:
    def load(address: int) -> Any:
        return ctype.from_address(int(address)).value

    return load


def _empty(*shape: int) -> np.ndarray:
    return np.empty(shape)


_SHIMS: dict[tuple[str, str], Any] = {
    ("mujoco_api", "mj_step1"): _model_data(mujoco.mj_step1),
    ("mujoco_api", "mj_step2"): _model_data(mujoco.mj_step2),
    ("mujoco_api", "mj_fwd_velocity"): _model_data(mujoco.mj_fwdVelocity),
    ("mujoco_api", "mj_object_velocity"): _object_velocity,
    ("mujoco_api", "load_f64"): _load(ctypes.c_double),
    ("mujoco_api", "load_i32"): _load(ctypes.c_int32),
    ("mujoco_api", "load_i64"): _load(ctypes.c_int64),
    ("scratch", "empty1"): _empty,
    ("scratch", "empty2"): _empty,
    ("scratch", "empty3"): _empty,
    ("packed", "_f64_pointer"): _pointer(ctypes.c_double),
    ("packed", "_i64_pointer"): _pointer(ctypes.c_int64),
    ("packed", "carray"): _carray,
}
"""Python for each numba intrinsic (and ``numba.carray``) the kernels call: ``(module, name)`` -> callable."""

_SPACES: dict[str, types.SimpleNamespace] = {}


def _module(name: str) -> types.ModuleType:
    return importlib.import_module(f"vicbench.kernels.{name}")


def _build() -> None:
    modules = {name: _module(name) for name in MODULES}
    by_module = {m.__name__: name for name, m in modules.items()}
    shims = {id(getattr(modules[m], attr)): fn for (m, attr), fn in _SHIMS.items()}
    spaces = {name: types.SimpleNamespace() for name in MODULES}
    scopes: dict[str, dict[str, Any]] = {name: {} for name in MODULES}
    functions: dict[int, Any] = {}

    def function(dispatcher: Dispatcher) -> Any:
        fn = dispatcher.py_func
        twin = functions.get(id(dispatcher))
        if twin is None:
            scope = scopes[by_module[fn.__module__]]
            twin = types.FunctionType(fn.__code__, scope, fn.__name__, fn.__defaults__, fn.__closure__)
            twin.__doc__, twin.__qualname__, twin.__module__ = fn.__doc__, fn.__qualname__, fn.__module__
            functions[id(dispatcher)] = twin
        return twin

    for name, module in modules.items():
        scope = scopes[name]
        for key, value in vars(module).items():
            if id(value) in shims:
                scope[key] = shims[id(value)]
            elif isinstance(value, Dispatcher):
                scope[key] = function(value)
            elif isinstance(value, _Intrinsic):
                raise RuntimeError(f"interpreted kernels: no Python for the intrinsic {name}.{key}")
            elif isinstance(value, types.ModuleType) and value.__name__ in by_module:
                scope[key] = spaces[by_module[value.__name__]]
            else:
                scope[key] = value
    for name in MODULES:
        spaces[name].__dict__.update(scopes[name])
    _SPACES.update(spaces)


def interpreted(name: str) -> types.SimpleNamespace:
    """The interpreted twin of kernel module ``name`` (e.g. ``"env_tick"``): its attributes are the module's,
    with every kernel a Python function."""
    if not _SPACES:
        _build()
    return _SPACES[name]
