"""One physics step of the plant, compiled: ``mj_step1``, the touch-down, the foam law, the Stribeck friction,
``mj_step2``.

Oracle: :meth:`vicbench.robot.plant.MocaPlant.step_bindings` (the same C functions through the Python bindings, the
law through :class:`vicbench.robot.foam.FoamContact`, the friction law in Python); the two agree bit for bit
(``tests/test_plant.py``). The plant's constants are one flat array (``PP_*``, from
:meth:`vicbench.robot.plant.MocaPlant.kernel_step_args`), its running state another (``PS_*``).
"""

from __future__ import annotations

import math

import numpy as np

from vicbench.kernels import mujoco_api as api
from vicbench.kernels.foam import apply_foam, match_table_velocity
from vicbench.kernels.jit import kernel

# constants
PP_STRIBECK = 0  # 1: the friction coefficient follows the slip speed each step
PP_MU_STATIC = 1
PP_MU_KINETIC = 2
PP_STRIBECK_VELOCITY = 3  # m/s
PP_SKIN_BODY = 4  # the pad's contact layer (its slip speed)
PP_PAIR = 5  # the sponge-table contact pair
PP_PLASTIC = 6  # 1: the plastic touch-down (kernels.foam.match_table_velocity) on the step contact begins
PP_NCON = 7  # offset of mjData.ncon (kernels.mujoco_api.DATA_LAYOUT)
PP_SIZE = 8

# running state
PS_FRICTION = 0  # the pair's friction coefficient in the last step
PS_FRICTION_SCALE = 1  # this episode's surface variation
PS_CONTACT = 2  # 1: the layer touched the table in the last step (mjData.ncon > 0 after its mj_step1)
PS_SIZE = 3


@kernel
def physics_step(
    model: int,
    data: int,
    site_xpos: np.ndarray,
    qpos: np.ndarray,
    qvel: np.ndarray,
    qfrc_applied: np.ndarray,
    pair_friction: np.ndarray,
    foam_par: np.ndarray,
    foam_state: np.ndarray,
    par: np.ndarray,
    state: np.ndarray,
    buf: np.ndarray,
) -> None:
    """One step of the ``MjModel``/``MjData`` at ``model``/``data`` (the arrays are views of their memory)."""
    api.mj_step1(model, data)
    if par[PP_PLASTIC] != 0.0:
        touching = api.load_i32(data + int(par[PP_NCON])) > 0
        if touching and state[PS_CONTACT] == 0.0:
            if match_table_velocity(model, data, site_xpos, qvel, foam_par, buf):
                api.mj_fwd_velocity(model, data)
        state[PS_CONTACT] = 1.0 if touching else 0.0
    apply_foam(model, data, site_xpos, qpos, qvel, qfrc_applied, foam_par, foam_state, buf)
    if par[PP_STRIBECK] != 0.0:
        api.mj_object_velocity(model, data, api.OBJ_BODY, int(par[PP_SKIN_BODY]), buf, 0)
        vx = buf[3]
        vy = buf[4]
        slip = math.sqrt(vx * vx + vy * vy)  # as the oracle (math.hypot rounds differently in Python and libm)
        mu_s = par[PP_MU_STATIC]
        mu_k = par[PP_MU_KINETIC]
        u = slip / par[PP_STRIBECK_VELOCITY]
        mu = mu_k + (mu_s - mu_k) * math.exp(-(u * u))
        mu *= state[PS_FRICTION_SCALE]
        state[PS_FRICTION] = mu
        pair = int(par[PP_PAIR])
        pair_friction[pair, 0] = mu
        pair_friction[pair, 1] = mu
    api.mj_step2(model, data)
