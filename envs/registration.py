"""Registering the environments with Gymnasium: the env checker on, the episode length declared.

``gym.make(id)`` wraps each env in Gymnasium's ``PassiveEnvChecker`` (its checks run on the first
``reset``/``step``/``render`` only) and in a ``TimeLimit`` of ``max_episode_steps``: the number of steps of
an episode with the registered defaults, one 1 kHz tick per step, ``ceil((t_end + end_hold) / dt)`` with
``t_end`` the last tick of the shipped reference (about 62.6 thousand). The env ends its episodes itself
(``terminated`` at the task's end or a safety stop, ``truncated`` at ``max_episode_seconds``), so the
limit only makes the length visible as ``env.spec.max_episode_steps``; at the defaults the last step is
also flagged ``truncated`` by ``TimeLimit``, as Gymnasium allows (``terminated`` is what counts for a
bootstrapped value). Shorter episodes (``decision_every > 1``, ``max_episode_seconds``) end before it;
with a longer ``reference=`` model pass ``max_episode_steps=None`` (or the new length) to ``gym.make``.

The length is read from the shipped model's metadata (its time range), not by evaluating the model, so
``import vicbench`` stays cheap.
"""

from __future__ import annotations

import json
import math
import zipfile
from pathlib import Path

from vicbench.envs.interface import CONDITIONS

__all__ = ["ENTRY_POINT", "default_episode_steps", "register_envs"]

ENTRY_POINT = "vicbench.envs.table_cleaning:TableCleaningEnv"
_TICK_S = 0.001  # TableCleaningParams.dt and the reference grid (1 kHz)
_END_HOLD_S = 0.5  # TableCleaningParams.end_hold


def default_episode_steps(model_path: str | Path | None = None) -> int | None:
    """Steps of an episode at the registered defaults (one tick per step); None if the model cannot be read.

    The same arithmetic as the env: the reference grid ``k / 1 kHz`` up to the model's time range
    (``floor(t_max 1000 + 1e-9) + 1`` samples), plus ``end_hold``, in ticks rounded up.
    """
    if model_path is None:
        from importlib.resources import files

        model_path = str(files("vicbench") / "data" / "reference_default.npz")
    path = Path(model_path)
    try:
        with zipfile.ZipFile(path) as z, z.open("metadata.npy") as f:
            import numpy as np

            metadata = json.loads(str(np.lib.format.read_array(f, allow_pickle=False)))
        t_max = float(metadata["time_range_s"][1])
    except (OSError, KeyError, ValueError, TypeError, IndexError, zipfile.BadZipFile):
        return None
    n = math.floor(t_max / _TICK_S + 1e-9) + 1
    t_end = (n - 1) * _TICK_S
    return max(1, math.ceil((t_end + _END_HOLD_S) / _TICK_S - 1e-9))


def register_envs() -> None:
    """Register every condition's id (``vicbench.envs.interface.CONDITIONS``) unless it already is."""
    import gymnasium as gym

    steps = default_episode_steps()
    for condition in CONDITIONS:
        if condition.env_id not in gym.registry:
            gym.register(
                id=condition.env_id,
                entry_point=ENTRY_POINT,
                kwargs={"condition": condition.name},
                max_episode_steps=steps,
            )
