"""Feasibility of the compiled tick (issue 18 item 2): numba calling MuJoCo's C entry points, cached, bit for bit.

The environment's tick still returns to Python between the physics step and Pinocchio's model evaluation.
A loop over a decision's ticks in one compiled call needs MuJoCo's own functions callable from numba. This
script checks, on the environment's own model and a contact state of stroke 1:

1. ``mj_step1`` / ``mj_objectVelocity`` / ``mj_step2`` declared as numba ``ExternalFunction`` symbols of
   ``libmujoco`` (loaded with ``llvmlite.binding.load_library_permanently``) and called with
   ``MjModel._address`` / ``MjData._address``: the state after ``--ticks`` steps equals the Python bindings'
   bit for bit (``same_state``), and so does the site velocity (``same_velocity``);
2. the Python bindings' cost per step against the same step from one compiled loop (``python_step_us``,
   ``compiled_step_us``: the difference is the per-call overhead a compiled tick saves);
3. numba's ``math.exp`` and ``math.hypot`` against CPython's on the Stribeck law's inputs (``exp_same``,
   ``hypot_same``: whether the friction update can move into compiled code bit for bit).

The compiled function is cached like vicbench's kernels would be (a second run prints ``cached: true``).
Ends with ``RESULT {json}``.

    python experiments/mujoco_from_numba.py [--ticks 2000]
"""

from __future__ import annotations

import argparse
import json
import math
import os
import tempfile
import time
from pathlib import Path

import gymnasium as gym
import llvmlite.binding as llvm
import mujoco
import numba
import numpy as np
from numba import types

import vicbench
from vicbench.robot.mujoco_model import TCP_SITE

_LIB = next(Path(os.path.dirname(mujoco.__file__)).glob("libmujoco.so*"), None)
if _LIB is None:  # pragma: no cover - other platforms name it differently
    raise SystemExit("libmujoco.so* not found next to the mujoco package")
llvm.load_library_permanently(str(_LIB))

_PTR = types.intp  # pointers passed as addresses (same register class on x86-64 and aarch64)
mj_step1 = types.ExternalFunction("mj_step1", types.void(_PTR, _PTR))
mj_step2 = types.ExternalFunction("mj_step2", types.void(_PTR, _PTR))
mj_object_velocity = types.ExternalFunction(
    "mj_objectVelocity", types.void(_PTR, _PTR, types.int32, types.int32, _PTR, types.int32)
)

_CACHE = Path(tempfile.gettempdir()) / "vicbench-mujoco-from-numba"
numba.config.CACHE_DIR = str(_CACHE)


@numba.njit(cache=True)
def compiled_steps(m: int, d: int, n: int, site: int, vel: np.ndarray) -> None:
    """``n`` physics steps as ``mj_step1`` + ``mj_step2`` (the plant's split), then the site's velocity."""
    for _ in range(n):
        mj_step1(m, d)
        mj_step2(m, d)
    mj_object_velocity(m, d, np.int32(6), np.int32(site), vel.ctypes.data, np.int32(0))  # 6: mjOBJ_SITE


@numba.njit(cache=True)
def stribeck(slip_x: np.ndarray, slip_y: np.ndarray, v_s: float, out_exp: np.ndarray, out_hyp: np.ndarray) -> None:
    for i in range(slip_x.shape[0]):
        h = math.hypot(slip_x[i], slip_y[i])
        out_hyp[i] = h
        out_exp[i] = math.exp(-((h / v_s) ** 2))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--ticks", type=int, default=2000)
    args = ap.parse_args()
    cached = any(_CACHE.glob("**/*compiled_steps*.nbi"))
    env = gym.make(vicbench.ENV_IDS["nominal"])
    env.reset(seed=0)
    k = env.unwrapped.action_space.low.copy()
    for _ in range(2500):  # into stroke 1
        env.step(k)
    plant = env.unwrapped.loop.plant
    model, data = plant.model, plant.data
    site = model.site(TCP_SITE).id
    a, b = mujoco.MjData(model), mujoco.MjData(model)
    mujoco.mj_copyData(a, model, data)
    mujoco.mj_copyData(b, model, data)
    vel_c, vel_p = np.zeros(6), np.zeros(6)
    compiled_steps(model._address, b._address, 1, site, vel_c)  # compile or load
    mujoco.mj_copyData(b, model, data)

    t0 = time.perf_counter()
    for _ in range(args.ticks):
        mujoco.mj_step1(model, a)
        mujoco.mj_step2(model, a)
    python_s = time.perf_counter() - t0
    mujoco.mj_objectVelocity(model, a, mujoco.mjtObj.mjOBJ_SITE, site, vel_p, 0)
    t0 = time.perf_counter()
    compiled_steps(model._address, b._address, args.ticks, site, vel_c)
    compiled_s = time.perf_counter() - t0
    same_state = (
        all(getattr(a, f).tobytes() == getattr(b, f).tobytes() for f in ("qpos", "qvel", "act", "qacc", "efc_force"))
        and a.time == b.time
    )

    rng = np.random.default_rng(0)
    sx, sy = rng.normal(size=100_000) * 0.05, rng.normal(size=100_000) * 0.05
    e_c, h_c = np.empty_like(sx), np.empty_like(sx)
    v_s = plant.params.sponge.stribeck_velocity
    stribeck(sx, sy, v_s, e_c, h_c)
    h_p = np.array([math.hypot(x, y) for x, y in zip(sx, sy, strict=True)])
    e_p = np.array([math.exp(-((h / v_s) ** 2)) for h in h_c])  # CPython on the same (compiled) slip
    result = {
        "cached": cached,
        "ticks": args.ticks,
        "same_state": bool(same_state),
        "same_velocity": vel_c.tobytes() == vel_p.tobytes(),
        "python_step_us": round(python_s / args.ticks * 1e6, 2),
        "compiled_step_us": round(compiled_s / args.ticks * 1e6, 2),
        "exp_same": bool(e_c.tobytes() == e_p.tobytes()),
        "hypot_same": bool(h_c.tobytes() == h_p.tobytes()),
        "hypot_mismatches": int(np.count_nonzero(h_c != h_p)),
        "exp_mismatches": int(np.count_nonzero(e_c != e_p)),
        "max_ulp": int(
            max(
                np.max(np.abs(h_c.view(np.int64) - h_p.view(np.int64))),
                np.max(np.abs(e_c.view(np.int64) - e_p.view(np.int64))),
            )
        ),
        "loadavg": [round(v, 2) for v in os.getloadavg()],
    }
    print("RESULT " + json.dumps(result))


if __name__ == "__main__":
    main()
